# The portable library, built twice: double (sixpole::sixpole) and float
# (sixpole::sixpole_float, SP_REAL_FLOAT=1). Both are tested in every run.
set(SIXPOLE_LIB_SOURCES
  src/model/status.c
  src/model/linalg.c
  src/model/chain.c
  src/model/plant.c
  src/model/step.c
  src/model/component.c
  src/emu/emu_codec.c
  src/emu/emu_core.c
  src/emu/emu_pace.c
  src/emu/profile_native.c
  src/emu/profile_odrive.c
  src/emu/canopen_od.c
  src/emu/canopen_sdo.c
  src/emu/canopen_nmt.c
  src/emu/canopen_pdo.c
  src/emu/profile_cia402.c
)

find_library(SIXPOLE_LIBM m)

function(sixpole_add_variant name real_float)
  add_library(${name} STATIC ${SIXPOLE_LIB_SOURCES})
  add_library(sixpole::${name} ALIAS ${name})
  target_include_directories(${name} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_compile_definitions(${name} PUBLIC SP_REAL_FLOAT=${real_float})
  target_link_libraries(${name} PRIVATE $<BUILD_INTERFACE:sixpole_warnings>)
  if(SIXPOLE_LIBM)
    target_link_libraries(${name} PUBLIC m)
  endif()
  set_target_properties(${name} PROPERTIES C_STANDARD 99 C_EXTENSIONS OFF)
endfunction()

sixpole_add_variant(sixpole 0)
sixpole_add_variant(sixpole_float 1)
