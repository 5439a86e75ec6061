# The firmware example for a Cortex-M4F (cross build only): the default plant as
# constant data from sixpole-gen, the library's emulator core, a SysTick-paced step loop
# and a CAN port (can_port.h; bsp/mps2-an386/can_qemu.c for QEMU).
include(${CMAKE_CURRENT_SOURCE_DIR}/host-tools.cmake)

set(SIXPOLE_FIRMWARE_PLANT ${PROJECT_SOURCE_DIR}/examples/two-mass.yaml CACHE FILEPATH
    "Plant file the firmware example is generated from")
set(SIXPOLE_FIRMWARE_MAX_MASSES 8 CACHE STRING
    "SP_MAX_MASSES of the firmware's library build (sizes sp_plant_t and the step's stack)")

# The float library again, configured for the firmware's SP_MAX_MASSES: its own
# sixpole/config.h, so the firmware and this library agree on the size of sp_plant_t and
# sp_emu_t, and its functions carry the value in their names (sp_step_f_m8).
get_target_property(_lib_sources sixpole_float SOURCES)
get_target_property(_lib_dir sixpole_float SOURCE_DIR)
list(TRANSFORM _lib_sources PREPEND ${_lib_dir}/)
set(_fw_config ${CMAKE_CURRENT_BINARY_DIR}/config)
sixpole_config_header(${_fw_config} ${SIXPOLE_FIRMWARE_MAX_MASSES})
add_library(sixpole_firmware_lib STATIC ${_lib_sources})
target_include_directories(sixpole_firmware_lib PUBLIC ${_lib_dir}/include ${_fw_config})
target_compile_definitions(sixpole_firmware_lib PUBLIC SP_REAL_FLOAT=1)
target_link_libraries(sixpole_firmware_lib PRIVATE sixpole_warnings)

find_package(Python3 REQUIRED COMPONENTS Interpreter)
set(SIXPOLE_FIRMWARE_DIR ${CMAKE_CURRENT_SOURCE_DIR} CACHE INTERNAL "")

# sixpole_firmware_plant(HEADER YAML [OPTION...]): HEADER is sixpole-gen's float header
# for YAML, with further sixpole-gen options (--angles).
function(sixpole_firmware_plant header yaml)
  add_custom_command(OUTPUT ${header}
    COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/cmake/m4data.py capture
            ${header} ${SIXPOLE_HOST_GEN} ${yaml} --real float ${ARGN}
    DEPENDS ${yaml} ${SIXPOLE_HOST_GEN} ${SIXPOLE_HOST_DEPENDS}
    COMMENT "sixpole-gen: ${yaml}")
endfunction()

# sixpole_add_firmware(TARGET YAML): the firmware example for the plant of YAML, as
# TARGET.elf with its link map TARGET.map. The plant integrates the angles of its masses
# (sixpole-gen --angles), so the core has them for the controller.
function(sixpole_add_firmware target yaml)
  set(gen_dir ${CMAKE_CURRENT_BINARY_DIR}/${target}-generated)
  file(MAKE_DIRECTORY ${gen_dir})
  sixpole_firmware_plant(${gen_dir}/plant_gen.h ${yaml} --angles)
  set(src ${SIXPOLE_FIRMWARE_DIR})
  add_executable(${target} ${src}/main.c ${SIXPOLE_BSP_DIR}/can_qemu.c ${gen_dir}/plant_gen.h)
  set_target_properties(${target} PROPERTIES SUFFIX .elf)
  target_include_directories(${target} PRIVATE ${gen_dir} ${src})
  target_link_libraries(${target} PRIVATE sixpole_firmware_lib sixpole_bsp_bare sixpole_warnings)
  target_link_options(${target} PRIVATE -Wl,-Map=${CMAKE_CURRENT_BINARY_DIR}/${target}.map)
endfunction()

sixpole_add_firmware(sixpole-firmware ${SIXPOLE_FIRMWARE_PLANT})
