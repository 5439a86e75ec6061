# Cross-compiling for an Arm Cortex-M4F (single-precision FPU, hard-float ABI) with the
# GNU Arm Embedded toolchain and newlib:
#
#   cmake -S . -B build-m4 -G Ninja -DCMAKE_TOOLCHAIN_FILE=cmake/arm-none-eabi.cmake
#
# Test programs run on QEMU's Cortex-M4 board (mps2-an386) through semihosting, with the
# board support's run-qemu (firmware/bsp/mps2-an386) as the emulator CMake puts in front
# of every add_test command; their exit status is the program's. Doubles are computed in software on this FPU.
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR arm)

set(SIXPOLE_M4_TRIPLE arm-none-eabi)
find_program(CMAKE_C_COMPILER ${SIXPOLE_M4_TRIPLE}-gcc REQUIRED)
find_program(CMAKE_AR ${SIXPOLE_M4_TRIPLE}-ar REQUIRED)
find_program(CMAKE_RANLIB ${SIXPOLE_M4_TRIPLE}-ranlib REQUIRED)
find_program(SIXPOLE_M4_SIZE ${SIXPOLE_M4_TRIPLE}-size)
find_program(SIXPOLE_M4_NM ${SIXPOLE_M4_TRIPLE}-nm)

set(SIXPOLE_M4_CPU_FLAGS "-mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard")
set(CMAKE_C_FLAGS_INIT "${SIXPOLE_M4_CPU_FLAGS} -ffunction-sections -fdata-sections")
set(CMAKE_ASM_FLAGS_INIT "${SIXPOLE_M4_CPU_FLAGS}")
# Executables take the vector table, reset handler and memory map from the board support
# (firmware/bsp/mps2-an386) with one of its two runtimes: sixpole_bsp_newlib (newlib with
# semihosting: the test programs, bench/m4) or sixpole_bsp_bare (no C library I/O at all:
# the firmware example).
set(CMAKE_EXE_LINKER_FLAGS_INIT "-Wl,--gc-sections")
# The library's set-up code calls libm. find_library would pick the sysroot's default
# multilib (Arm state, soft float), which does not link here; "-lm" lets the compiler
# driver choose the Cortex-M4F hard-float one.
set(SIXPOLE_LIBM m CACHE STRING "libm as the compiler driver names it")
set(CMAKE_C_STANDARD_LIBRARIES "-lm")

# A compiler check cannot link without a memory map: let CMake check with an archive.
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)

set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)

set(CMAKE_CROSSCOMPILING_EMULATOR ${CMAKE_CURRENT_LIST_DIR}/../firmware/bsp/mps2-an386/run-qemu)
