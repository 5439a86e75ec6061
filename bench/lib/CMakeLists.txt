# Kernel and discretisation benchmark, once per real-number variant; run by scripts/bench
# through bench.py, which adds the openTorsion comparison. Not a test.
foreach(_variant sixpole sixpole_float)
  set(_target sixpole-bench-lib-${_variant})
  add_executable(${_target} bench_step.c)
  target_link_libraries(${_target} PRIVATE sixpole::${_variant} sixpole_warnings)
  set_target_properties(${_target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
endforeach()
