# The portable library, built twice: double (sixpole::sixpole) and float
# (sixpole::sixpole_float, SP_REAL_FLOAT=1). Both are tested in every run.
set(SIXPOLE_LIB_SOURCES
  src/model/status.c
  src/model/linalg.c
  src/model/chain.c
  src/model/plant.c
  src/model/step.c
  src/model/angle.c
  src/model/component.c
  src/emu/emu_codec.c
  src/emu/emu_core.c
  src/emu/emu_layout.c
  src/emu/emu_pace.c
  src/emu/profile_native.c
  src/emu/profile_odrive.c
  src/emu/canopen_od.c
  src/emu/canopen_sdo.c
  src/emu/canopen_nmt.c
  src/emu/canopen_pdo.c
  src/emu/profile_cia402.c
  src/emu/udbc_signal.c
  src/emu/profile_udbc.c
)

# libm where the toolchain has one. A link test asks the compiler itself, so -m32 and other
# multilib builds find their own (find_library looks in the host's folders only and
# misses /usr/lib32); a toolchain file may name it beforehand (cmake/arm-none-eabi.cmake).
if(NOT DEFINED SIXPOLE_LIBM)
  include(CheckLibraryExists)
  check_library_exists(m cos "" SIXPOLE_HAVE_LIBM)
  if(SIXPOLE_HAVE_LIBM)
    set(SIXPOLE_LIBM m CACHE STRING "libm as the compiler driver names it")
  else()
    set(SIXPOLE_LIBM "" CACHE STRING "libm as the compiler driver names it (none here)")
  endif()
endif()

set(SIXPOLE_MAX_MASSES 64 CACHE STRING
    "Largest chain of the library build (SP_MAX_MASSES, 1 to 64): sizes sp_plant_t and sp_emu_t; programs take it from the generated sixpole/config.h")

# sixpole_config_header(DIR MAX): writes DIR/sixpole/config.h for a library build with
# SP_MAX_MASSES = MAX. For a value other than the default every public function gets the
# value in its name: the functions are the ones the headers name for the float variant
# (#define sp_x sp_x_f), which is every public function.
function(sixpole_config_header dir max)
  if(NOT max MATCHES "^[1-9][0-9]*$" OR max GREATER 64)
    message(FATAL_ERROR "SIXPOLE_MAX_MASSES is '${max}': it must be a whole number from 1 to 64")
  endif()
  set(include_dir ${CMAKE_CURRENT_FUNCTION_LIST_DIR}/include/sixpole)
  file(GLOB headers ${include_dir}/*.h)
  set_property(DIRECTORY ${CMAKE_CURRENT_FUNCTION_LIST_DIR} APPEND PROPERTY
               CMAKE_CONFIGURE_DEPENDS ${headers} ${CMAKE_CURRENT_FUNCTION_LIST_DIR}/config.h.in)
  set(SIXPOLE_CONFIG_MAX_MASSES ${max})
  set(SIXPOLE_CONFIG_RENAMES "")
  if(NOT max EQUAL 64)
    set(names "")
    foreach(header IN LISTS headers)
      file(STRINGS ${header} lines REGEX "^#define sp_[a-z0-9_]+ sp_[a-z0-9_]+_f$")
      foreach(line IN LISTS lines)
        string(REGEX REPLACE "^#define (sp_[a-z0-9_]+) .*" "\\1" name "${line}")
        list(APPEND names ${name})
      endforeach()
    endforeach()
    list(SORT names)
    set(float_block "")
    set(double_block "")
    foreach(name IN LISTS names)
      string(APPEND float_block "#define ${name}_f ${name}_f_m${max}\n")
      string(APPEND double_block "#define ${name} ${name}_m${max}\n")
    endforeach()
    set(SIXPOLE_CONFIG_RENAMES
        "\n/// This build's functions carry _m${max} (SP_MAX_MASSES ${max}).\n#if SP_REAL_IS_FLOAT\n${float_block}#else\n${double_block}#endif\n")
  endif()
  configure_file(${CMAKE_CURRENT_FUNCTION_LIST_DIR}/config.h.in ${dir}/sixpole/config.h @ONLY)
endfunction()

set(SIXPOLE_CONFIG_DIR ${CMAKE_CURRENT_BINARY_DIR}/include CACHE INTERNAL "")
sixpole_config_header(${SIXPOLE_CONFIG_DIR} ${SIXPOLE_MAX_MASSES})

function(sixpole_add_variant name real_float)
  add_library(${name} STATIC ${SIXPOLE_LIB_SOURCES})
  add_library(sixpole::${name} ALIAS ${name})
  target_include_directories(${name} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<BUILD_INTERFACE:${SIXPOLE_CONFIG_DIR}>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_compile_definitions(${name} PUBLIC SP_REAL_FLOAT=${real_float})
  target_link_libraries(${name} PRIVATE $<BUILD_INTERFACE:sixpole_warnings>)
  if(SIXPOLE_LIBM)
    target_link_libraries(${name} PUBLIC m)
  endif()
  set_target_properties(${name} PROPERTIES C_STANDARD ${SIXPOLE_C_STANDARD} C_EXTENSIONS OFF)
endfunction()

sixpole_add_variant(sixpole 0)
sixpole_add_variant(sixpole_float 1)
