# The portable library, built twice: double (sixpole::sixpole) and float
# (sixpole::sixpole_float, SP_REAL_FLOAT=1). Both are tested in every run.
# The model and the emulator core with its native profile: in every build.
set(SIXPOLE_LIB_CORE_SOURCES
  src/model/status.c
  src/model/linalg.c
  src/model/chain.c
  src/model/plant.c
  src/model/step.c
  src/model/band.c
  src/model/angle.c
  src/model/component.c
  src/model/nonlinear.c
  src/drive/rng.c
  src/drive/drive.c
  src/drive/scenario.c
  src/drive/scenario_emu.c
  src/emu/emu_codec.c
  src/emu/emu_core.c
  src/emu/emu_drive.c
  src/emu/emu_nonlinear.c
  src/emu/emu_layout.c
  src/emu/emu_pace.c
  src/emu/profile_native.c
)
list(TRANSFORM SIXPOLE_LIB_CORE_SOURCES PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/)
set(SIXPOLE_LIB_CORE_SOURCES ${SIXPOLE_LIB_CORE_SOURCES} CACHE INTERNAL "")
# The banded step and the short chains' dense step at the x86-64 levels above the baseline
# (SIXPOLE_DISPATCH; band.c and step.c have the baseline's): every build of the library's
# sources gets them through sixpole_dispatch.
set(SIXPOLE_LIB_ISA_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/src/model/band_v3.c
    ${CMAKE_CURRENT_SOURCE_DIR}/src/model/band_v4.c
    ${CMAKE_CURRENT_SOURCE_DIR}/src/model/dense_v3.c
    ${CMAKE_CURRENT_SOURCE_DIR}/src/model/dense_v4.c CACHE INTERNAL "")

# sixpole_dispatch(TARGET): with SIXPOLE_DISPATCH (and not SIXPOLE_NATIVE), TARGET, which
# compiles the library's sources, gets the levels' units, each with its own -march, and
# the config macro SP_BAND_DISPATCH that makes band.c choose between them. Every target
# that compiles the library (the variants, sixpole_library, the FMU runtime) calls it, so
# that all of them choose the same level on one machine (their results are compared bit
# for bit). NATIVE: the target is compiled with SIXPOLE_NATIVE_FLAGS instead, and says so.
function(sixpole_dispatch target)
  cmake_parse_arguments(PARSE_ARGV 1 arg "NATIVE" "" "")
  if(arg_NATIVE)
    target_compile_options(${target} PRIVATE ${SIXPOLE_NATIVE_FLAGS})
    target_compile_definitions(${target} PRIVATE SP_BUILD_NATIVE=1)
    return()
  endif()
  if(NOT SIXPOLE_DISPATCH)
    return()
  endif()
  target_sources(${target} PRIVATE ${SIXPOLE_LIB_ISA_SOURCES})
  target_compile_definitions(${target} PRIVATE SP_BAND_DISPATCH=1)
  # Under AddressSanitizer gcc takes minutes a unit for the dense levels' fully unrolled
  # kernels at -O2 (about 3 min against 6 s at -O1, measured): the sanitizer build
  # (scripts/test) and the fuzz build compile them at -O1, the same kernel with every load
  # and store checked.
  set(dense_extra "")
  if(CMAKE_C_FLAGS MATCHES "-fsanitize=[a-z,-]*address" OR SIXPOLE_FUZZ)
    set(dense_extra -O1)
  endif()
  foreach(unit band dense)
    set(v3 ${SIXPOLE_ISA_V3_FLAGS})
    set(v4 ${SIXPOLE_ISA_V4_FLAGS})
    if(unit STREQUAL "dense")
      list(APPEND v3 ${dense_extra})
      list(APPEND v4 ${dense_extra})
    endif()
    set_source_files_properties(${SIXPOLE_LIB_DIR}/src/model/${unit}_v3.c
                                TARGET_DIRECTORY ${target}
                                PROPERTIES COMPILE_OPTIONS "${v3}")
    set_source_files_properties(${SIXPOLE_LIB_DIR}/src/model/${unit}_v4.c
                                TARGET_DIRECTORY ${target}
                                PROPERTIES COMPILE_OPTIONS "${v4}")
  endforeach()
endfunction()

# The drive profiles, each of which a library build may leave out (SIXPOLE_PROFILES).
# sixpole_profile(NAME FN [CONFIG] [COUNTS] SOURCE...): the profile that can.profile
# spells NAME, whose functions (emu_internal.h) are emu_FN_check, emu_FN_reset, ...;
# CONFIG when it has a member sp_FN_config_t in sp_emu_config_t (emu_FN_config_default),
# COUNTS when the core calls its emu_FN_clear_counts. A left-out profile gets the
# functions of src/emu/profile_absent.h instead, whose check makes sp_emu_init reject it
# with key profile. A new profile is one line here (as the user-DBC profile's below).
set(SIXPOLE_PROFILES_KNOWN "" CACHE INTERNAL "")
function(sixpole_profile name fn)
  cmake_parse_arguments(PARSE_ARGV 2 arg "CONFIG;COUNTS" "" "")
  set(sources ${arg_UNPARSED_ARGUMENTS})
  list(TRANSFORM sources PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/)
  set(known ${SIXPOLE_PROFILES_KNOWN})
  list(APPEND known ${name})
  list(REMOVE_DUPLICATES known)
  set(SIXPOLE_PROFILES_KNOWN ${known} CACHE INTERNAL "")
  set(SIXPOLE_PROFILE_${name}_FN ${fn} CACHE INTERNAL "")
  set(SIXPOLE_PROFILE_${name}_CONFIG ${arg_CONFIG} CACHE INTERNAL "")
  set(SIXPOLE_PROFILE_${name}_COUNTS ${arg_COUNTS} CACHE INTERNAL "")
  set(SIXPOLE_PROFILE_${name}_SOURCES ${sources} CACHE INTERNAL "")
endfunction()
sixpole_profile(odrive odrive CONFIG src/emu/profile_odrive.c)
sixpole_profile(cia402 cia402 CONFIG src/emu/canopen_od.c src/emu/canopen_sdo.c
                src/emu/canopen_nmt.c src/emu/canopen_pdo.c src/emu/profile_cia402.c)
sixpole_profile(dbc udbc COUNTS src/emu/udbc_signal.c src/emu/profile_udbc.c)

set(SIXPOLE_PROFILES all CACHE STRING
    "Profiles of the library build: 'all', or a list of can.profile names (native is always built; a firmware that speaks native only gives 'native')")

# sixpole_profiles_resolve(OUT LIST): the drive profiles that LIST (as SIXPOLE_PROFILES)
# selects; an unknown name is an error that lists the known ones.
function(sixpole_profiles_resolve out list)
  if(list STREQUAL "all")
    set(${out} ${SIXPOLE_PROFILES_KNOWN} PARENT_SCOPE)
    return()
  endif()
  set(selected "")
  foreach(p IN LISTS list)
    if(p STREQUAL "native")
      continue()
    endif()
    if(NOT p IN_LIST SIXPOLE_PROFILES_KNOWN)
      string(REPLACE ";" ", " known "native;${SIXPOLE_PROFILES_KNOWN}")
      message(FATAL_ERROR "profile '${p}' in the profile list '${list}' is not one of the library's profiles: ${known} (or 'all')")
    endif()
    list(APPEND selected ${p})
  endforeach()
  set(${out} ${selected} PARENT_SCOPE)
endfunction()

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
    "Largest chain of the library build (SP_MAX_MASSES, 1 to 1024): sizes sp_plant_t and sp_emu_t; programs take it from the generated sixpole/config.h")

# sixpole_config_header(DIR MAX [PROFILES LIST]): writes DIR/sixpole/config.h for a
# library build with SP_MAX_MASSES = MAX and the profiles of LIST (default 'all'). For a
# value other than the default every public function gets the value in its name: the
# functions are the ones the headers name for the float variant (#define sp_x sp_x_f),
# which is every public function.
function(sixpole_config_header dir max)
  cmake_parse_arguments(PARSE_ARGV 2 arg "" "" "PROFILES")
  if(NOT DEFINED arg_PROFILES)
    set(arg_PROFILES all)
  endif()
  if(NOT max MATCHES "^[1-9][0-9]*$" OR max GREATER 1024)
    message(FATAL_ERROR "SIXPOLE_MAX_MASSES is '${max}': it must be a whole number from 1 to 1024")
  endif()
  sixpole_profiles_resolve(selected "${arg_PROFILES}")
  set(SIXPOLE_CONFIG_PROFILES "")
  foreach(p IN LISTS SIXPOLE_PROFILES_KNOWN)
    string(TOUPPER ${SIXPOLE_PROFILE_${p}_FN} upper)
    if(p IN_LIST selected)
      string(APPEND SIXPOLE_CONFIG_PROFILES "#define SP_CONFIG_PROFILE_${upper} 1\n")
    else()
      string(APPEND SIXPOLE_CONFIG_PROFILES "#define SP_CONFIG_PROFILE_${upper} 0\n")
    endif()
  endforeach()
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
sixpole_config_header(${SIXPOLE_CONFIG_DIR} ${SIXPOLE_MAX_MASSES} PROFILES ${SIXPOLE_PROFILES})

# sixpole_library_sources(OUT DIR LIST): the sources of a library build with the
# profiles of LIST: the core, the selected profiles', and for each left-out profile a
# file in DIR that compiles src/emu/profile_absent.h for it.
function(sixpole_library_sources out dir list)
  sixpole_profiles_resolve(selected "${list}")
  set(sources ${SIXPOLE_LIB_CORE_SOURCES})
  foreach(p IN LISTS SIXPOLE_PROFILES_KNOWN)
    if(p IN_LIST selected)
      list(APPEND sources ${SIXPOLE_PROFILE_${p}_SOURCES})
    else()
      set(fn ${SIXPOLE_PROFILE_${p}_FN})
      set(config 0)
      set(counts 0)
      if(SIXPOLE_PROFILE_${p}_CONFIG)
        set(config 1)
      endif()
      if(SIXPOLE_PROFILE_${p}_COUNTS)
        set(counts 1)
      endif()
      set(absent ${dir}/profile_absent_${fn}.c)
      file(CONFIGURE OUTPUT ${absent} CONTENT
"/* Generated by lib/CMakeLists.txt: the ${p} profile is not built into this library. */
#define EMU_ABSENT ${fn}
#define EMU_ABSENT_CONFIG ${config}
#define EMU_ABSENT_COUNTS ${counts}
#include \"${SIXPOLE_LIB_DIR}/src/emu/profile_absent.h\"
")
      list(APPEND sources ${absent})
    endif()
  endforeach()
  set(${out} ${sources} PARENT_SCOPE)
endfunction()
set(SIXPOLE_LIB_DIR ${CMAKE_CURRENT_SOURCE_DIR} CACHE INTERNAL "")

# sixpole_library(NAME REAL_FLOAT MAX_MASSES PROFILES LIST [NATIVE] [OPTIONS...]): a further
# library build for a firmware or a benchmark, with its own sixpole/config.h (in the
# binary folder NAME-config), the profiles of LIST and compile OPTIONS (-Os, ...); the
# run-time dispatch as the main build's (sixpole_dispatch), or with NATIVE compiled for
# this machine.
function(sixpole_library name real_float max)
  cmake_parse_arguments(PARSE_ARGV 3 arg "NATIVE" "" "PROFILES;OPTIONS")
  set(dir ${CMAKE_CURRENT_BINARY_DIR}/${name}-config)
  sixpole_config_header(${dir} ${max} PROFILES ${arg_PROFILES})
  sixpole_library_sources(sources ${dir} "${arg_PROFILES}")
  add_library(${name} STATIC ${sources})
  target_include_directories(${name} PUBLIC ${SIXPOLE_LIB_DIR}/include ${dir})
  target_compile_definitions(${name} PUBLIC SP_REAL_FLOAT=${real_float})
  target_compile_options(${name} PRIVATE ${arg_OPTIONS})
  if(arg_NATIVE)
    sixpole_dispatch(${name} NATIVE)
  else()
    sixpole_dispatch(${name})
  endif()
  target_link_libraries(${name} PRIVATE sixpole_warnings)
  if(SIXPOLE_LIBM)
    target_link_libraries(${name} PUBLIC ${SIXPOLE_LIBM})
  endif()
endfunction()

sixpole_library_sources(SIXPOLE_LIB_SOURCES ${SIXPOLE_CONFIG_DIR} "${SIXPOLE_PROFILES}")
function(sixpole_add_variant name real_float)
  add_library(${name} STATIC ${SIXPOLE_LIB_SOURCES})
  add_library(sixpole::${name} ALIAS ${name})

  target_include_directories(${name} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<BUILD_INTERFACE:${SIXPOLE_CONFIG_DIR}>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_compile_definitions(${name} PUBLIC SP_REAL_FLOAT=${real_float})
  if(SIXPOLE_NATIVE)
    sixpole_dispatch(${name} NATIVE)
  else()
    sixpole_dispatch(${name})
  endif()
  target_link_libraries(${name} PRIVATE $<BUILD_INTERFACE:sixpole_warnings>)
  if(SIXPOLE_LIBM)
    target_link_libraries(${name} PUBLIC m)
  endif()
  set_target_properties(${name} PROPERTIES C_STANDARD ${SIXPOLE_C_STANDARD} C_EXTENSIONS OFF)
endfunction()

sixpole_add_variant(sixpole 0)
sixpole_add_variant(sixpole_float 1)
