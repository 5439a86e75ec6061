# The library's own unit tests, built and run for both real-number variants (on the
# host, and on the emulated Cortex-M4 in the cross build).
foreach(_variant sixpole sixpole_float)
  add_executable(test_plant_${_variant} test_plant.c)
  target_link_libraries(test_plant_${_variant} PRIVATE sixpole::${_variant} sixpole_warnings)
  add_test(NAME plant_${_variant} COMMAND test_plant_${_variant})
endforeach()
