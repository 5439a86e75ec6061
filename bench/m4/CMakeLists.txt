# Programs that bench/m4/report measures (cross build only, from the root project).
#  - bench_m4_step_<plant>: sp_step of a generated two-mass and eight-mass plant on the
#    firmware's library build (newlib runtime of the board support);
#  - bench_m4_emu_<plant>_<real>_<opt>: sp_step, one whole sp_emu_step with its frames and
#    one sp_emu_receive, for both plants, the float and the double library, at -O2 and
#    -Os (native profile, SP_MAX_MASSES = SIXPOLE_FIRMWARE_MAX_MASSES);
#  - bench_m4_probe_<real>_<opt>: a bare program (the firmware's runtime, no C library
#    I/O) that calls only sp_emu_step and sp_emu_receive: the helpers its link map holds
#    are what the per-step path needs (tests/target checks the float ones for soft-float
#    double);
#  - bench-firmware-<plant>: the firmware example for both plants, and
#    bench-firmware-all-two-mass the same with every profile built in.
set(_bench_libs "")
foreach(_real float double)
  if(_real STREQUAL "float")
    set(_rf 1)
  else()
    set(_rf 0)
  endif()
  foreach(_opt O2 Os)
    sixpole_library(bench_m4_lib_${_real}_${_opt} ${_rf} ${SIXPOLE_FIRMWARE_MAX_MASSES}
                    PROFILES native OPTIONS -${_opt})
    add_executable(bench_m4_probe_${_real}_${_opt} probe.c)
    set_target_properties(bench_m4_probe_${_real}_${_opt} PROPERTIES SUFFIX .elf)
    target_link_libraries(bench_m4_probe_${_real}_${_opt} PRIVATE bench_m4_lib_${_real}_${_opt}
                          sixpole_bsp_bare sixpole_warnings)
    target_link_options(bench_m4_probe_${_real}_${_opt} PRIVATE
                        -Wl,-Map=${CMAKE_CURRENT_BINARY_DIR}/bench_m4_probe_${_real}_${_opt}.map)
  endforeach()
endforeach()
sixpole_library(bench_m4_lib_all 1 ${SIXPOLE_FIRMWARE_MAX_MASSES} PROFILES all)

foreach(_plant two_mass eight_mass)
  string(REPLACE "_" "-" _file ${_plant})
  set(_yaml ${PROJECT_SOURCE_DIR}/examples/${_file}.yaml)
  set(_dir ${CMAKE_CURRENT_BINARY_DIR}/${_plant})
  file(MAKE_DIRECTORY ${_dir} ${_dir}/double)
  sixpole_firmware_plant(${_dir}/plant_gen.h ${_yaml})
  add_executable(bench_m4_step_${_plant} step_bench.c ${_dir}/plant_gen.h)
  target_include_directories(bench_m4_step_${_plant} PRIVATE ${_dir})
  target_link_libraries(bench_m4_step_${_plant} PRIVATE sixpole_firmware_lib
                        sixpole_bsp_newlib sixpole_warnings)
  add_custom_command(OUTPUT ${_dir}/double/plant_gen.h
    COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/cmake/m4data.py capture
            ${_dir}/double/plant_gen.h ${SIXPOLE_HOST_GEN} ${_yaml} --real double
    DEPENDS ${_yaml} ${SIXPOLE_HOST_GEN} ${SIXPOLE_HOST_DEPENDS}
    COMMENT "sixpole-gen: ${_yaml} in double")
  foreach(_real float double)
    if(_real STREQUAL "float")
      set(_header_dir ${_dir})
    else()
      set(_header_dir ${_dir}/double)
    endif()
    foreach(_opt O2 Os)
      set(_t bench_m4_emu_${_plant}_${_real}_${_opt})
      add_executable(${_t} emu_bench.c ${_header_dir}/plant_gen.h)
      target_include_directories(${_t} PRIVATE ${_header_dir})
      target_link_libraries(${_t} PRIVATE bench_m4_lib_${_real}_${_opt} sixpole_bsp_newlib
                            sixpole_warnings)
    endforeach()
  endforeach()
  string(REPLACE "_" "-" _fw ${_plant})
  sixpole_add_firmware(bench-firmware-${_fw} ${_yaml})
endforeach()
sixpole_add_firmware(bench-firmware-all-two-mass ${PROJECT_SOURCE_DIR}/examples/two-mass.yaml
                     LIBRARY bench_m4_lib_all)
