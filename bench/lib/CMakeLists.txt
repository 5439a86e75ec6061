# Kernel and discretisation benchmark, once per real-number variant; run by scripts/bench
# through bench.py, which adds the openTorsion comparison. Not a test.
foreach(_variant sixpole sixpole_float)
  set(_target sixpole-bench-lib-${_variant})
  add_executable(${_target} bench_step.c)
  target_include_directories(${_target} PRIVATE ${PROJECT_SOURCE_DIR}/lib/src/model)
  target_link_libraries(${_target} PRIVATE sixpole::${_variant} sixpole_warnings)
  set_target_properties(${_target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
endforeach()

# Long chains: the library again with SP_MAX_MASSES 1024 (its functions carry _m1024),
# portable (what every build compiles) and, where the compiler takes it, for this machine's
# vector unit (-march=native: wider vectors; no contraction into FMA under -std=c99, so
# the same numbers).
include(CheckCCompilerFlag)
check_c_compiler_flag(-march=native SIXPOLE_HAVE_MARCH_NATIVE)
set(_long_builds portable)
if(SIXPOLE_HAVE_MARCH_NATIVE)
  list(APPEND _long_builds native)
endif()
foreach(_build IN LISTS _long_builds)
  set(_native "")
  set(_bench_name ${_build})
  if(_build STREQUAL "native")
    set(_native NATIVE)
  elseif(SIXPOLE_DISPATCH AND NOT SIXPOLE_NATIVE)
    set(_bench_name default)
  endif()
  foreach(_real 0 1)
    set(_name sixpole-bench-long-${_build}-${_real})
    sixpole_library(bench_long_lib_${_build}_${_real} ${_real} 1024 PROFILES native ${_native})
    add_executable(${_name} bench_long.c)
    target_compile_definitions(${_name} PRIVATE BENCH_BUILD="${_bench_name}")
    target_include_directories(${_name} PRIVATE ${PROJECT_SOURCE_DIR}/lib/src/model)
    target_link_libraries(${_name} PRIVATE bench_long_lib_${_build}_${_real} sixpole_warnings)
    set_target_properties(${_name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
  endforeach()
endforeach()

# The machine's measured multiply-add rate, for the same two builds: bench.py sets the
# kernels' multiply-adds per step against it.
foreach(_build IN LISTS _long_builds)
  set(_name sixpole-bench-peak-${_build})
  add_executable(${_name} bench_peak.c)
  target_compile_definitions(${_name} PRIVATE BENCH_BUILD="${_build}")
  if(_build STREQUAL "native")
    target_compile_options(${_name} PRIVATE -march=native)
  endif()
  target_link_libraries(${_name} PRIVATE sixpole_warnings)
  if(SIXPOLE_LIBM)
    target_link_libraries(${_name} PRIVATE ${SIXPOLE_LIBM})
  endif()
  set_target_properties(${_name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
endforeach()
