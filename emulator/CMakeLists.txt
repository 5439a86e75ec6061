# sixpole-emu: the Linux shell (SocketCAN, clock, configuration, command line) around the
# portable emulator core in lib/ (sixpole/emu.h).
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

# The latency histograms, shared with bench/emu.
add_library(sixpole_emu_stats STATIC stats.c)
target_include_directories(sixpole_emu_stats PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sixpole_emu_stats PRIVATE sixpole_warnings)

# The emulator takes chains up to SIXPOLE_EMU_MAX_MASSES (finite-element shaft lines,
# stepped by the banded kernel) whatever SIXPOLE_MAX_MASSES the rest of the build has:
# where that is smaller, the emulator gets a library build of its own (its functions
# carry _m<max>) and the plant-file reader compiled against it, so that every build's
# sixpole-emu accepts the same plants.
set(SIXPOLE_EMU_MAX_MASSES 1024 CACHE STRING
    "Largest chain sixpole-emu accepts (SP_MAX_MASSES of its library build, 1 to 1024)")
if(SIXPOLE_MAX_MASSES EQUAL SIXPOLE_EMU_MAX_MASSES)
  set(_emu_libs sixpole_plantfile sixpole::sixpole)
else()
  sixpole_library(sixpole_emu_lib 0 ${SIXPOLE_EMU_MAX_MASSES} PROFILES ${SIXPOLE_PROFILES})
  set_target_properties(sixpole_emu_lib PROPERTIES C_STANDARD ${SIXPOLE_C_STANDARD}
                        C_EXTENSIONS OFF)
  set(_pf ${PROJECT_SOURCE_DIR}/plantfile)
  add_library(sixpole_emu_plantfile STATIC ${_pf}/plantfile.c ${_pf}/drive.c ${_pf}/scenario.c)
  target_compile_definitions(sixpole_emu_plantfile PRIVATE _POSIX_C_SOURCE=200809L)
  target_include_directories(sixpole_emu_plantfile PUBLIC ${_pf})
  target_link_libraries(sixpole_emu_plantfile PUBLIC sixpole_emu_lib PkgConfig::YAML
                        PRIVATE sixpole_warnings)
  set(_emu_libs sixpole_emu_plantfile sixpole_emu_lib)
endif()

add_executable(sixpole-emu main.c run.c config.c dbc.c dbc_odrive.c eds.c socketcan.c dbc_map.c)
# CPU affinity (sched_setaffinity, CPU_SET) and the SocketCAN headers are GNU/Linux.
target_compile_definitions(sixpole-emu PRIVATE _GNU_SOURCE)
target_link_libraries(sixpole-emu PRIVATE ${_emu_libs} sixpole_emu_stats sixpole_host_common
                      sixpole_warnings)
install(TARGETS sixpole-emu RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
