# Programs that bench/m4/report measures (cross build only, from the root project): sp_step
# of a generated two-mass and eight-mass plant on the newlib runtime of the board support, and the firmware example for both
# plants (the firmware library build, SP_MAX_MASSES = SIXPOLE_FIRMWARE_MAX_MASSES).
foreach(_plant two_mass eight_mass)
  string(REPLACE "_" "-" _file ${_plant})
  set(_yaml ${PROJECT_SOURCE_DIR}/examples/${_file}.yaml)
  set(_dir ${CMAKE_CURRENT_BINARY_DIR}/${_plant})
  file(MAKE_DIRECTORY ${_dir})
  sixpole_firmware_plant(${_dir}/plant_gen.h ${_yaml})
  add_executable(bench_m4_step_${_plant} step_bench.c ${_dir}/plant_gen.h)
  target_include_directories(bench_m4_step_${_plant} PRIVATE ${_dir})
  target_link_libraries(bench_m4_step_${_plant} PRIVATE sixpole_firmware_lib
                        sixpole_bsp_newlib sixpole_warnings)
  string(REPLACE "_" "-" _fw ${_plant})
  sixpole_add_firmware(bench-firmware-${_fw} ${_yaml})
endforeach()
