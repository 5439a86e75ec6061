# Each area of the design keeps its tests in its own folder.
add_subdirectory(c)
add_subdirectory(component)
if(NOT CMAKE_CROSSCOMPILING AND SIXPOLE_EIGEN_TESTS)
  add_subdirectory(eigen)
endif()
add_subdirectory(can)
add_subdirectory(m4)
