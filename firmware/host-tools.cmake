# Programs of the host build that a cross build needs: sixpole-gen (the plant header)
# and, for the tests, sixpole-sim. Name a host build's bin/ with SIXPOLE_HOST_TOOLS_DIR,
# or leave it empty and they are built here with the host compiler.
# Sets SIXPOLE_HOST_GEN, SIXPOLE_HOST_SIM and SIXPOLE_HOST_DEPENDS (a target to depend on,
# or empty).
include_guard(GLOBAL)
set(SIXPOLE_HOST_TOOLS_DIR "" CACHE PATH
    "Directory with host-built sixpole-gen and sixpole-sim (empty: build them here)")
if(SIXPOLE_HOST_TOOLS_DIR)
  set(_sixpole_host_bin ${SIXPOLE_HOST_TOOLS_DIR})
  set(SIXPOLE_HOST_DEPENDS "" CACHE INTERNAL "")
else()
  include(ExternalProject)
  set(_sixpole_host_bin ${CMAKE_BINARY_DIR}/host-tools/bin)
  ExternalProject_Add(sixpole_host_tools
    SOURCE_DIR ${PROJECT_SOURCE_DIR}
    BINARY_DIR ${CMAKE_BINARY_DIR}/host-tools
    CMAKE_ARGS -DCMAKE_BUILD_TYPE=Release -DSIXPOLE_BUILD_TESTS=OFF
    BUILD_COMMAND ${CMAKE_COMMAND} --build <BINARY_DIR> --target sixpole-gen sixpole-sim
    INSTALL_COMMAND ""
    BUILD_ALWAYS ON
    BUILD_BYPRODUCTS ${_sixpole_host_bin}/sixpole-gen ${_sixpole_host_bin}/sixpole-sim)
  set(SIXPOLE_HOST_DEPENDS sixpole_host_tools CACHE INTERNAL "")
endif()
set(SIXPOLE_HOST_GEN ${_sixpole_host_bin}/sixpole-gen CACHE INTERNAL "")
set(SIXPOLE_HOST_SIM ${_sixpole_host_bin}/sixpole-sim CACHE INTERNAL "")
