# The drive side's building blocks (actuator, sensors, random numbers), in both variants.
foreach(variant sixpole sixpole_float)
  add_executable(test_rng_${variant} test_rng.c)
  target_link_libraries(test_rng_${variant} PRIVATE sixpole::${variant} sixpole_warnings)
  add_test(NAME rng_${variant} COMMAND test_rng_${variant})
endforeach()
