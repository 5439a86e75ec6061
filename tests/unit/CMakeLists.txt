# The library's units in both real-number variants, against independent references; built
# and run on the host and again on the emulated Cortex-M4 (cross build). Eigen's oracle
# is a host program.
add_subdirectory(plant)
add_subdirectory(component)
if(NOT CMAKE_CROSSCOMPILING AND SIXPOLE_EIGEN_TESTS)
  add_subdirectory(discrete)
endif()
if(NOT CMAKE_CROSSCOMPILING)
  add_subdirectory(band)
endif()
add_subdirectory(emu)
add_subdirectory(drive)
