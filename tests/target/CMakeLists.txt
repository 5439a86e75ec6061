# The library on a Cortex-M4F. In the cross build (cmake/arm-none-eabi.cmake) every test
# program runs on QEMU's mps2-an386 through run-qemu, its exit status deciding; the host
# build runs the long single-precision runs at full length and checks the host archives'
# symbols the same way.

# The portable library may not call the C runtime beyond libm and the compiler's helpers.
if(CMAKE_CROSSCOMPILING)
  set(_sixpole_nm ${SIXPOLE_M4_NM})
else()
  set(_sixpole_nm ${CMAKE_NM})
endif()
foreach(_variant sixpole sixpole_float)
  add_test(NAME m4_symbols_${_variant}
           COMMAND ${CMAKE_COMMAND} -DNM=${_sixpole_nm} -DARCHIVE=$<TARGET_FILE:${_variant}>
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/check-symbols.cmake)
endforeach()

# Long runs in single precision against double, and the pole check on a plant that
# rounding makes unstable. Each program links both variants through its own objects.
foreach(_variant sixpole sixpole_float)
  add_library(m4_precision_${_variant} OBJECT precision_kernel.c)
  target_link_libraries(m4_precision_${_variant} PRIVATE sixpole::${_variant} sixpole_warnings)
endforeach()
target_compile_definitions(m4_precision_sixpole PRIVATE PK_NAME=pk_double)
target_compile_definitions(m4_precision_sixpole_float PRIVATE PK_NAME=pk_float)

add_executable(test_m4_longrun longrun.c)
add_executable(test_m4_poles poles.c)
foreach(_test test_m4_longrun test_m4_poles)
  # The header's types only: the real-number variant is each kernel object's business.
  target_include_directories(${_test} PRIVATE
                             $<TARGET_PROPERTY:sixpole,INTERFACE_INCLUDE_DIRECTORIES>)
  target_link_libraries(${_test} PRIVATE m4_precision_sixpole m4_precision_sixpole_float
                        sixpole_warnings)
endforeach()
if(CMAKE_CROSSCOMPILING)
  # Doubles are software on the M4: 10^5 steps there, 10^7 on the host.
  add_test(NAME m4_longrun COMMAND test_m4_longrun 100000)
else()
  add_test(NAME m4_longrun COMMAND test_m4_longrun 10000000)
endif()
add_test(NAME m4_poles COMMAND test_m4_poles)

# The soak program (scripts/soak runs it for 10^8 steps): the default plant's sixpole-gen
# headers in float and double, stepped side by side. Here a short run, its error within
# the bound derived in soak.c: 10^5 steps on the M4 (software doubles), 10^6 on the host.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
if(CMAKE_CROSSCOMPILING)
  set(_gen ${SIXPOLE_HOST_GEN})
  set(_gen_depends ${SIXPOLE_HOST_GEN} ${SIXPOLE_HOST_DEPENDS})
elseif(TARGET sixpole-gen)
  set(_gen $<TARGET_FILE:sixpole-gen>)
  set(_gen_depends sixpole-gen)
endif()
if(DEFINED _gen)
  foreach(_real double float)
    if(_real STREQUAL "float")
      set(_variant sixpole_float)
    else()
      set(_variant sixpole)
    endif()
    set(_dir ${CMAKE_CURRENT_BINARY_DIR}/soak/${_real})
    file(MAKE_DIRECTORY ${_dir})
    add_custom_command(OUTPUT ${_dir}/plant_gen.h
      COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/cmake/m4data.py capture
              ${_dir}/plant_gen.h ${_gen} ${PROJECT_SOURCE_DIR}/examples/two-mass.yaml
              --real ${_real}
      DEPENDS ${PROJECT_SOURCE_DIR}/examples/two-mass.yaml ${_gen_depends}
      COMMENT "sixpole-gen: the default plant in ${_real} for the soak")
    add_library(m4_soak_${_real} OBJECT soak_kernel.c ${_dir}/plant_gen.h)
    target_include_directories(m4_soak_${_real} PRIVATE ${_dir})
    target_compile_definitions(m4_soak_${_real} PRIVATE SK_RESET=sk_${_real}_reset
                               SK_STEP=sk_${_real}_step SK_CHAIN=sk_${_real}_chain)
    target_link_libraries(m4_soak_${_real} PRIVATE sixpole::${_variant} sixpole_warnings)
  endforeach()
  add_executable(test_m4_soak soak.c)
  target_link_libraries(test_m4_soak PRIVATE m4_soak_double m4_soak_float sixpole_warnings)
  if(CMAKE_CROSSCOMPILING)
    add_test(NAME m4_soak COMMAND test_m4_soak check 100000)
  else()
    add_test(NAME m4_soak COMMAND test_m4_soak check 1000000)
  endif()
endif()

if(NOT CMAKE_CROSSCOMPILING)
  return()
endif()

# The firmware example and the board support come from the root project (firmware/).
find_package(Python3 REQUIRED COMPONENTS Interpreter)
set(_m4data_py ${PROJECT_SOURCE_DIR}/cmake/m4data.py)
set(_m4data ${Python3_EXECUTABLE} ${_m4data_py})

# A generated header and a start-up discretisation, each stepped on the target and
# compared with sixpole-sim at the baseline level (the target's only one; the host's
# default steps short chains with fused multiply-adds), for the three example plants (a
# chain, a bench chain, a geared tree) and both real-number variants.
set(_rows 400)
foreach(_plant two_mass:2 eight_mass:8 gearbox_tree:4)
  string(REPLACE ":" ";" _plant ${_plant})
  list(GET _plant 0 _name)
  list(GET _plant 1 _n)
  string(REPLACE "_" "-" _file ${_name})
  set(_yaml ${PROJECT_SOURCE_DIR}/examples/${_file}.yaml)
  set(_dir ${CMAKE_CURRENT_BINARY_DIR}/${_name})
  file(MAKE_DIRECTORY ${_dir})
  add_custom_command(OUTPUT ${_dir}/inputs.csv ${_dir}/inputs.h
    COMMAND ${_m4data} capture ${_dir}/inputs.csv inputs ${_n} ${_rows}
    COMMAND ${_m4data} capture ${_dir}/inputs.h c-array inputs ${_dir}/inputs.csv
    DEPENDS ${_m4data_py}
    COMMENT "M4 test inputs for ${_name}")
  # Each variant without and with angles (sixpole-gen and sixpole-sim --angles).
  foreach(_config double float double:angles float:angles)
    string(REPLACE ":" ";" _config ${_config})
    list(GET _config 0 _real)
    set(_suffix ${_real})
    set(_angles)
    list(LENGTH _config _parts)
    if(_parts GREATER 1)
      set(_suffix ${_real}_angles)
      set(_angles --angles)
    endif()
    if(_real STREQUAL "float")
      set(_variant sixpole_float)
    else()
      set(_variant sixpole)
    endif()
    set(_out ${_dir}/${_suffix})
    file(MAKE_DIRECTORY ${_out})
    add_custom_command(OUTPUT ${_out}/plant_gen.h ${_out}/expected.csv ${_out}/expected.h
      COMMAND ${_m4data} capture ${_out}/plant_gen.h
              ${SIXPOLE_HOST_GEN} ${_yaml} --real ${_real} ${_angles}
      COMMAND ${_m4data} capture ${_out}/expected.csv
              ${SIXPOLE_HOST_SIM} run ${_yaml} --input ${_dir}/inputs.csv --real ${_real}
              --isa baseline ${_angles}
      COMMAND ${_m4data} capture ${_out}/expected.h c-array expected ${_out}/expected.csv
      DEPENDS ${_yaml} ${_dir}/inputs.csv ${_m4data_py}
              ${SIXPOLE_HOST_GEN} ${SIXPOLE_HOST_SIM} ${SIXPOLE_HOST_DEPENDS}
      COMMENT "Host reference for ${_name} in ${_suffix}: sixpole-gen and sixpole-sim")
    set(_target test_m4_plant_${_name}_${_suffix})
    add_executable(${_target} plant_on_target.c ${_out}/plant_gen.h ${_out}/expected.h
                   ${_dir}/inputs.h)
    target_include_directories(${_target} PRIVATE ${_out} ${_dir})
    target_link_libraries(${_target} PRIVATE sixpole::${_variant} sixpole_warnings)
    add_test(NAME m4_plant_${_name}_${_suffix} COMMAND ${_target})
  endforeach()
endforeach()

# The README's "Embedding in firmware" example, compiled as shown (strict warnings,
# the firmware's library build, the default plant's header) and run.
set(_readme_dir ${CMAKE_CURRENT_BINARY_DIR}/readme)
file(MAKE_DIRECTORY ${_readme_dir})
sixpole_firmware_plant(${_readme_dir}/plant_gen.h ${SIXPOLE_FIRMWARE_PLANT})
add_executable(test_m4_readme readme/plant_task.c readme/plant_task_test.c
               ${_readme_dir}/plant_gen.h)
target_include_directories(test_m4_readme PRIVATE ${_readme_dir}
                           ${CMAKE_CURRENT_SOURCE_DIR}/readme)
target_link_libraries(test_m4_readme PRIVATE sixpole_firmware_lib sixpole_warnings)
add_test(NAME m4_readme COMMAND test_m4_readme)

# The firmware example driven through its CAN port on QEMU, against sixpole-sim.
add_test(NAME m4_firmware
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/check_firmware.py
                 ${PROJECT_SOURCE_DIR}/firmware/bsp/mps2-an386/run-qemu $<TARGET_FILE:sixpole-firmware>
                 ${SIXPOLE_FIRMWARE_PLANT} ${SIXPOLE_HOST_SIM}
                 ${CMAKE_CURRENT_BINARY_DIR}/firmware-run)

# The same firmware with a probe on its step (firmware_fz.c, through the linker's --wrap):
# every step checks that it runs with flush-to-zero, as the firmware's start-up sets it,
# and the run is checked against sixpole-sim as above.
sixpole_add_firmware(test_m4_firmware_fz ${SIXPOLE_FIRMWARE_PLANT})
target_sources(test_m4_firmware_fz PRIVATE firmware_fz.c)
if(SIXPOLE_FIRMWARE_MAX_MASSES EQUAL 64)
  set(_fw_step sp_emu_step_f)
else()
  set(_fw_step sp_emu_step_f_m${SIXPOLE_FIRMWARE_MAX_MASSES})
endif()
target_link_options(test_m4_firmware_fz PRIVATE -Wl,--wrap=${_fw_step} -Wl,--wrap=bsp_exit)
add_test(NAME m4_firmware_fz
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/check_firmware.py
                 ${PROJECT_SOURCE_DIR}/firmware/bsp/mps2-an386/run-qemu
                 $<TARGET_FILE:test_m4_firmware_fz> ${SIXPOLE_FIRMWARE_PLANT} ${SIXPOLE_HOST_SIM}
                 ${CMAKE_CURRENT_BINARY_DIR}/firmware-fz-run)

# No soft-float double reachable from sp_emu_step and sp_emu_receive: the probes of
# bench/m4 link only those two with the native-only float library at -O2 and -Os, and
# with the firmware's library build; the same probe with sp_emu_init must show doubles.
add_executable(test_m4_probe_init ${PROJECT_SOURCE_DIR}/bench/m4/probe.c)
target_compile_definitions(test_m4_probe_init PRIVATE PROBE_INIT)
add_executable(test_m4_probe_firmware ${PROJECT_SOURCE_DIR}/bench/m4/probe.c)
foreach(_probe test_m4_probe_init test_m4_probe_firmware)
  set_target_properties(${_probe} PROPERTIES SUFFIX .elf)
  target_link_libraries(${_probe} PRIVATE sixpole_firmware_lib sixpole_bsp_bare sixpole_warnings)
endforeach()
foreach(_probe bench_m4_probe_float_O2 bench_m4_probe_float_Os test_m4_probe_firmware)
  add_test(NAME m4_no_double_${_probe}
           COMMAND ${CMAKE_COMMAND} -DNM=${SIXPOLE_M4_NM} -DELF=$<TARGET_FILE:${_probe}>
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/check-no-double.cmake)
endforeach()
add_test(NAME m4_no_double_counter_test
         COMMAND ${CMAKE_COMMAND} -DNM=${SIXPOLE_M4_NM} -DELF=$<TARGET_FILE:test_m4_probe_init>
                 -DEXPECT=double -P ${CMAKE_CURRENT_SOURCE_DIR}/check-no-double.cmake)

# Every test executable of the suite, here and in the unit tests' folders, runs on the M4
# with the board support's newlib runtime (firmware/bsp/mps2-an386), except those linked
# as the firmware is, without a C runtime (the firmware's probes and its copy).
foreach(_dir unit/plant unit/component unit/emu unit/drive target)
  get_property(_targets DIRECTORY ${PROJECT_SOURCE_DIR}/tests/${_dir}
               PROPERTY BUILDSYSTEM_TARGETS)
  foreach(_target IN LISTS _targets)
    get_target_property(_type ${_target} TYPE)
    get_target_property(_libs ${_target} LINK_LIBRARIES)
    if(_type STREQUAL "EXECUTABLE" AND NOT "sixpole_bsp_bare" IN_LIST _libs)
      target_link_libraries(${_target} PRIVATE sixpole_bsp_newlib)
    endif()
  endforeach()
endforeach()
