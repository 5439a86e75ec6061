# sixpole-emu: the Linux shell (SocketCAN, clock, configuration, command line) around the
# portable emulator core in lib/ (sixpole/emu.h).
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

# The latency histograms, shared with bench/emu.
add_library(sixpole_emu_stats STATIC stats.c)
target_include_directories(sixpole_emu_stats PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sixpole_emu_stats PRIVATE sixpole_warnings)

add_executable(sixpole-emu main.c run.c config.c dbc.c dbc_odrive.c eds.c socketcan.c dbc_map.c)
# CPU affinity (sched_setaffinity, CPU_SET) and the SocketCAN headers are GNU/Linux.
target_compile_definitions(sixpole-emu PRIVATE _GNU_SOURCE)
target_link_libraries(sixpole-emu PRIVATE sixpole_plantfile sixpole::sixpole sixpole_emu_stats
                      sixpole_warnings)
install(TARGETS sixpole-emu RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
