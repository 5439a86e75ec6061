# Board support for QEMU's mps2-an386 (cross build only): the one copy of the start-up,
# the linker script, semihosting and the exit that the firmware example, the test
# programs and bench/m4 link. The CAN port (can_qemu.c) is the firmware's
# (firmware/can_port.h).
set(SIXPOLE_BSP_DIR ${CMAKE_CURRENT_SOURCE_DIR} CACHE INTERNAL "")
set(_ld ${CMAKE_CURRENT_SOURCE_DIR}/mps2-an386.ld)

add_library(sixpole_bsp OBJECT startup.c semihost.c exit_qemu.c)
target_include_directories(sixpole_bsp PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sixpole_bsp PRIVATE sixpole_warnings)

# Programs on newlib's semihosting runtime (stdio, argv from QEMU's -append, the exit
# status): the test programs and bench/m4.
add_library(sixpole_bsp_newlib INTERFACE)
target_link_libraries(sixpole_bsp_newlib INTERFACE sixpole_bsp $<TARGET_OBJECTS:sixpole_bsp>)
target_link_options(sixpole_bsp_newlib INTERFACE --specs=rdimon.specs -T${_ld})
set_property(TARGET sixpole_bsp_newlib APPEND PROPERTY INTERFACE_LINK_DEPENDS ${_ld})

# Programs without C library start-up or I/O, only what the compiler may call (memcpy,
# memset, libgcc's helpers): the firmware.
add_library(sixpole_bsp_bare_start OBJECT start_bare.c)
target_link_libraries(sixpole_bsp_bare_start PRIVATE sixpole_bsp sixpole_warnings)
add_library(sixpole_bsp_bare INTERFACE)
target_link_libraries(sixpole_bsp_bare INTERFACE sixpole_bsp $<TARGET_OBJECTS:sixpole_bsp>
                      $<TARGET_OBJECTS:sixpole_bsp_bare_start>)
target_link_options(sixpole_bsp_bare INTERFACE -nostartfiles --specs=nano.specs
                    --specs=nosys.specs -T${_ld})
set_property(TARGET sixpole_bsp_bare APPEND PROPERTY INTERFACE_LINK_DEPENDS ${_ld})
