# The firmware example for a Cortex-M4F (cross build only): the default plant as
# constant data from sixpole-gen, the library's emulator core, a SysTick-paced step loop
# and a CAN port (can_port.h; bsp/mps2-an386/can_qemu.c for QEMU).
include(${CMAKE_CURRENT_SOURCE_DIR}/host-tools.cmake)

set(SIXPOLE_FIRMWARE_PLANT ${PROJECT_SOURCE_DIR}/examples/two-mass.yaml CACHE FILEPATH
    "Plant file the firmware example is generated from")
set(SIXPOLE_FIRMWARE_MAX_MASSES 8 CACHE STRING
    "SP_MAX_MASSES of the firmware's library build (sizes sp_plant_t and the step's stack)")

set(SIXPOLE_FIRMWARE_PROFILES native CACHE STRING
    "Profiles of the firmware's library build (as SIXPOLE_PROFILES: 'all' or a list; native is always built)")

# The float library again, configured for the firmware's SP_MAX_MASSES and profiles: its
# own sixpole/config.h, so the firmware and this library agree on the size of sp_plant_t
# and sp_emu_t, and its functions carry the value in their names (sp_step_f_m8).
sixpole_library(sixpole_firmware_lib 1 ${SIXPOLE_FIRMWARE_MAX_MASSES}
                PROFILES ${SIXPOLE_FIRMWARE_PROFILES})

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

# sixpole_add_firmware(TARGET YAML [LIBRARY LIB]): the firmware example for the plant of
# YAML, as TARGET.elf with its link map TARGET.map, linked with LIB (a float
# sixpole_library, default sixpole_firmware_lib). The plant integrates the angles of its
# masses (sixpole-gen --angles), so the core has them for the controller.
function(sixpole_add_firmware target yaml)
  cmake_parse_arguments(PARSE_ARGV 2 arg "" "LIBRARY" "")
  if(NOT arg_LIBRARY)
    set(arg_LIBRARY sixpole_firmware_lib)
  endif()
  set(gen_dir ${CMAKE_CURRENT_BINARY_DIR}/${target}-generated)
  file(MAKE_DIRECTORY ${gen_dir})
  sixpole_firmware_plant(${gen_dir}/plant_gen.h ${yaml} --angles)
  set(src ${SIXPOLE_FIRMWARE_DIR})
  add_executable(${target} ${src}/main.c ${SIXPOLE_BSP_DIR}/can_qemu.c ${gen_dir}/plant_gen.h)
  set_target_properties(${target} PROPERTIES SUFFIX .elf)
  target_include_directories(${target} PRIVATE ${gen_dir} ${src})
  target_link_libraries(${target} PRIVATE ${arg_LIBRARY} sixpole_bsp_bare sixpole_warnings)
  target_link_options(${target} PRIVATE -Wl,-Map=${CMAKE_CURRENT_BINARY_DIR}/${target}.map)
endfunction()

sixpole_add_firmware(sixpole-firmware ${SIXPOLE_FIRMWARE_PLANT})
