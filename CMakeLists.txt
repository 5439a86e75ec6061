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
option(SIXPOLE_WERROR "Treat warnings as errors" ON)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)

include(cmake/warnings.cmake)

add_subdirectory(lib)

if(SIXPOLE_BUILD_TOOLS)
  add_subdirectory(plantfile)
  add_subdirectory(tools)
  add_subdirectory(emulator)
  add_subdirectory(bench)
endif()

# The bare-metal firmware example is built for the microcontroller only.
if(CMAKE_CROSSCOMPILING)
  add_subdirectory(firmware)
endif()

if(SIXPOLE_BUILD_TESTS)
  include(CTest)
  add_subdirectory(tests)
endif()

include(cmake/install.cmake)
