# Kernel and discretisation benchmark, once per real-number variant; run by scripts/bench
# through bench.py, which adds the openTorsion comparison. Not a test.
foreach(_variant sixpole sixpole_float)
  set(_target sixpole-bench-lib-${_variant})
  add_executable(${_target} bench_step.c)
  target_link_libraries(${_target} PRIVATE sixpole::${_variant} sixpole_warnings)
  set_target_properties(${_target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
endforeach()

# Long chains: the library again with SP_MAX_MASSES 1024 (its functions carry _m1024).
foreach(_real 0 1)
  set(_name sixpole-bench-long-${_real})
  sixpole_library(bench_long_lib_${_real} ${_real} 1024 PROFILES native)
  add_executable(${_name} bench_long.c)
  target_link_libraries(${_name} PRIVATE bench_long_lib_${_real} sixpole_warnings)
  set_target_properties(${_name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
endforeach()
