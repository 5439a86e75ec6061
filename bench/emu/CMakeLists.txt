# sixpole-emu-bench: the emulator against bare clock_nanosleep and C-echo baselines,
# measured in the same run (prints a table; not a test). Run it under scripts/vcan-run.
add_executable(sixpole-emu-bench emu_bench.c)
set_target_properties(sixpole-emu-bench PROPERTIES
                      RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
target_compile_definitions(sixpole-emu-bench PRIVATE _GNU_SOURCE
  EMU_BENCH_DEFAULT_CONFIG="${PROJECT_SOURCE_DIR}/examples/two-mass.yaml"
  EMU_BENCH_CIA402_CONFIG="${PROJECT_SOURCE_DIR}/examples/cia402.yaml")
target_link_libraries(sixpole-emu-bench PRIVATE sixpole_emu_stats sixpole_warnings)
add_dependencies(sixpole-emu-bench sixpole-emu)
