cmake_minimum_required(VERSION 3.20)
project(sixpole VERSION 0.1.0 DESCRIPTION "Multi-mass elastic drive trains as six-pole chains"
        LANGUAGES C)

include(GNUInstallDirs)

# Host-only parts (YAML tools, the SocketCAN emulator, Eigen tests, benchmarks) are off
# when cross-compiling for a microcontroller; the library and its unit tests stay.
if(CMAKE_CROSSCOMPILING)
  set(_sixpole_host OFF)
else()
  set(_sixpole_host ON)
endif()
option(SIXPOLE_BUILD_TOOLS "Build sixpole-sim, sixpole-gen and sixpole-emu" ${_sixpole_host})
option(SIXPOLE_BUILD_TESTS "Build the test suite" ON)
option(SIXPOLE_BUILD_BENCH "Build the benchmarks of bench/ with the tools (no test runs them; \
scripts/bench builds its own)" ON)
option(SIXPOLE_WERROR "Treat warnings as errors" ON)
option(SIXPOLE_FUZZ "Build the libFuzzer harnesses of tests/fuzz (clang; instruments the \
whole build with ASan and UBSan)" OFF)
option(SIXPOLE_EIGEN_TESTS "Build the tests against Eigen (host only; the slowest to compile)" ON)
option(SIXPOLE_EXHAUSTIVE_TESTS "Run the float codec against the double code on every float32 \
pattern (about a minute of CPU on a 64-bit host, in four slices ctest runs side by side; \
minutes in a 32-bit or instrumented build)" ON)
set(SIXPOLE_QUANTIZE_THIN 1 CACHE STRING "Divides the float codec's sampled test counts (1: \
all; scripts/matrix and the instrumented build thin it, every threshold is still reached)")
if(NOT SIXPOLE_QUANTIZE_THIN MATCHES "^[1-9][0-9]*$")
  message(FATAL_ERROR "SIXPOLE_QUANTIZE_THIN must be a whole number >= 1 (got '${SIXPOLE_QUANTIZE_THIN}')")
endif()
option(SIXPOLE_PYTHON "Build the Python extension sixpole._core (python/; its pyproject.toml \
sets this for scikit-build-core)" OFF)
option(SIXPOLE_NATIVE "Compile the library for the build machine's CPU (-march=native): \
everything gets its wider vectors and fused multiply-adds (the banded kernel measured no \
faster than the default build's, which SIXPOLE_DISPATCH runs at the CPU's level on x86-64, \
bench/lib/bench_long.c); host builds only, and the result runs only on CPUs with the build \
machine's instruction set. Off: portable code for the target's baseline" OFF)
# The library is C99; scripts/matrix builds everything as C11 as well.
set(SIXPOLE_C_STANDARD 99 CACHE STRING "C standard of the project's C code (99 or 11)")
set_property(CACHE SIXPOLE_C_STANDARD PROPERTY STRINGS 99 11)
if(NOT SIXPOLE_C_STANDARD MATCHES "^(99|11)$")
  message(FATAL_ERROR "SIXPOLE_C_STANDARD must be 99 or 11 (got '${SIXPOLE_C_STANDARD}')")
endif()

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

if(SIXPOLE_NATIVE)
  include(CheckCCompilerFlag)
  check_c_compiler_flag(-march=native SIXPOLE_NATIVE_FLAG_WORKS)
  if(CMAKE_CROSSCOMPILING OR NOT SIXPOLE_NATIVE_FLAG_WORKS)
    message(FATAL_ERROR "SIXPOLE_NATIVE needs a host build with a compiler that takes "
                        "-march=native (cross-compiling: set the target CPU's flags in the "
                        "toolchain file instead)")
  endif()
endif()
# The flags of a build for this machine (SIXPOLE_NATIVE, the benchmark's native build):
# -march=native and, where the compiler takes it, 512-bit vectors for what it vectorises
# (gcc and clang default to 256 bits on AVX-512 CPUs; the banded kernel's tiles are laid
# out for 512, lib/src/model/band.c).
include(CheckCCompilerFlag)
set(SIXPOLE_NATIVE_FLAGS -march=native)
check_c_compiler_flag(-mprefer-vector-width=512 SIXPOLE_HAVE_PREFER_512)
if(SIXPOLE_HAVE_PREFER_512)
  list(APPEND SIXPOLE_NATIVE_FLAGS -mprefer-vector-width=512)
endif()

# Run-time dispatch of the banded step (lib/src/model/band_kernel.h): compiled for the
# baseline, x86-64-v3 and x86-64-v4, one chosen at sp_plant_init from the CPU's features,
# so that a portable build (the wheel, the FMU, a packaged emulator) steps long chains at
# the speed of a -march=native one. Possible in 64-bit x86 host builds with gcc or clang
# that take both levels' flags; a SIXPOLE_NATIVE build has no use for it.
set(_sixpole_dispatch_why "")
if(CMAKE_CROSSCOMPILING)
  set(_sixpole_dispatch_why "a cross build (the target's CPU is not the build machine's)")
elseif(NOT CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
  set(_sixpole_dispatch_why "the compiler ${CMAKE_C_COMPILER_ID} (gcc or clang only)")
elseif(NOT CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$" OR
       NOT CMAKE_SIZEOF_VOID_P EQUAL 8)
  set(_sixpole_dispatch_why "a build for ${CMAKE_SYSTEM_PROCESSOR} with ${CMAKE_SIZEOF_VOID_P}-byte pointers (64-bit x86 only)")
else()
  check_c_compiler_flag("-march=x86-64-v3 -ffp-contract=off" SIXPOLE_HAVE_MARCH_V3)
  check_c_compiler_flag("-march=x86-64-v4 -mprefer-vector-width=512 -mtune=icelake-server"
                        SIXPOLE_HAVE_MARCH_V4)
  if(NOT SIXPOLE_HAVE_MARCH_V3 OR NOT SIXPOLE_HAVE_MARCH_V4)
    set(_sixpole_dispatch_why "a compiler without -march=x86-64-v3 and -march=x86-64-v4 (and -mtune=icelake-server)")
  endif()
endif()
if(_sixpole_dispatch_why STREQUAL "" AND NOT SIXPOLE_NATIVE)
  set(_sixpole_dispatch_default ON)
else()
  set(_sixpole_dispatch_default OFF)
endif()
option(SIXPOLE_DISPATCH "Compile the banded kernel's step for the x86-64 baseline, \
x86-64-v3 (AVX2, FMA) and x86-64-v4 (AVX-512) and choose one at sp_plant_init from the CPU \
(default ON for 64-bit x86 host builds with gcc or clang without SIXPOLE_NATIVE). Off: the \
target's baseline only" ${_sixpole_dispatch_default})
if(SIXPOLE_DISPATCH AND NOT _sixpole_dispatch_why STREQUAL "")
  message(FATAL_ERROR "SIXPOLE_DISPATCH is not possible for ${_sixpole_dispatch_why}: "
                      "configure with -DSIXPOLE_DISPATCH=OFF")
endif()
if(SIXPOLE_DISPATCH AND SIXPOLE_NATIVE)
  message(STATUS "SIXPOLE_NATIVE: the library is this machine's code, SIXPOLE_DISPATCH unused")
endif()
# The levels' flags (lib/CMakeLists.txt, sixpole_dispatch): no contraction (clang's default
# contracts), so only the kernel's own fma calls round differently from the baseline. v4 is
# tuned for the AVX-512 server cores (Ice Lake; tuning chooses instructions and their
# order, never the arithmetic): measured with gcc 12 on a Xeon with AVX-512, about 15 %
# faster than the generic tuning in double at 64 and 1024 masses, 13 to 22 % in float from
# 32 to 128 masses (bench/lib/bench_long.c).
set(SIXPOLE_ISA_V3_FLAGS -march=x86-64-v3 -ffp-contract=off)
set(SIXPOLE_ISA_V4_FLAGS -march=x86-64-v4 -mprefer-vector-width=512 -mtune=icelake-server
    -ffp-contract=off)

set(CMAKE_C_STANDARD ${SIXPOLE_C_STANDARD})
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)

include(cmake/warnings.cmake)
# compile_commands.json in every build tree: scripts/analyse runs clang-tidy and cppcheck
# on exactly what the build compiles.
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# Fuzzing instruments every target for coverage (fuzzer-no-link) and the sanitizers, so
# that libFuzzer sees into the library and the readers it drives; only the harnesses link
# libFuzzer itself (tests/fuzz/CMakeLists.txt).
if(SIXPOLE_FUZZ)
  if(NOT CMAKE_C_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "SIXPOLE_FUZZ needs clang (libFuzzer): configure with "
                        "-DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++")
  endif()
  if(CMAKE_CROSSCOMPILING)
    message(FATAL_ERROR "SIXPOLE_FUZZ is for host builds")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined
                      -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
endif()

# The extension module links the static archives into a shared object.
if(SIXPOLE_PYTHON)
  if(CMAKE_CROSSCOMPILING)
    message(FATAL_ERROR "SIXPOLE_PYTHON is for host builds")
  endif()
  set(CMAKE_POSITION_INDEPENDENT_CODE ON)
endif()

add_subdirectory(lib)

if(SIXPOLE_BUILD_TOOLS OR SIXPOLE_PYTHON)
  add_subdirectory(plantfile)
  add_subdirectory(tools/common)
endif()
if(SIXPOLE_PYTHON)
  add_subdirectory(python)
endif()

if(SIXPOLE_BUILD_TOOLS)
  add_subdirectory(tools)
  add_subdirectory(emulator)
  if(SIXPOLE_BUILD_BENCH)
    add_subdirectory(bench)
  endif()
  # scripts/vcan-run's preloaded shim (user-mode Linux on x86-64 Linux hosts).
  if(CMAKE_SYSTEM_NAME STREQUAL "Linux")
    add_subdirectory(scripts/vcan)
  endif()
endif()

# For the microcontroller only: the board support package (QEMU's mps2-an386), the
# bare-metal firmware example and the M4 benchmark's programs; the tests on the target
# (tests/target) link the same board support.
if(CMAKE_CROSSCOMPILING)
  # Generated headers and test data are written by Python scripts in every folder below.
  find_package(Python3 REQUIRED COMPONENTS Interpreter)
  add_subdirectory(firmware/bsp/mps2-an386)
  add_subdirectory(firmware)
  add_subdirectory(bench/m4)
endif()

if(SIXPOLE_BUILD_TESTS)
  include(CTest)
  add_subdirectory(tests)
endif()

include(cmake/install.cmake)
