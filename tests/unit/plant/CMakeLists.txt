# The library's own unit tests, built and run for both real-number variants (on the
# host, and on the emulated Cortex-M4 in the cross build).
foreach(_variant sixpole sixpole_float)
  add_executable(test_plant_${_variant} test_plant.c)
  target_include_directories(test_plant_${_variant} PRIVATE ${PROJECT_SOURCE_DIR}/lib/src/model)
  target_link_libraries(test_plant_${_variant} PRIVATE sixpole::${_variant} sixpole_warnings)
  add_test(NAME plant_${_variant} COMMAND test_plant_${_variant})
  add_executable(test_angles_${_variant} test_angles.c)
  target_link_libraries(test_angles_${_variant} PRIVATE sixpole::${_variant} sixpole_warnings)
  add_test(NAME angles_${_variant} COMMAND test_angles_${_variant})
  add_executable(test_nonlinear_${_variant} test_nonlinear.c)
  target_link_libraries(test_nonlinear_${_variant} PRIVATE sixpole::${_variant} sixpole_warnings)
  add_test(NAME nonlinear_${_variant} COMMAND test_nonlinear_${_variant})
endforeach()
