# The six-pole component's transfer matrix and transient functions, against an
# independent matrix-exponential reference. One executable per real-number variant.
# On the emulated Cortex-M4 (cross build) doubles are software: a coarser time grid.
if(CMAKE_CROSSCOMPILING)
  set(_component_grid 21)
else()
  set(_component_grid 61)
endif()
foreach(_variant sixpole sixpole_float)
  add_executable(test_component_${_variant} test_component.c reference.c)
  target_link_libraries(test_component_${_variant} PRIVATE sixpole::${_variant} sixpole_warnings)
  add_test(NAME component_${_variant} COMMAND test_component_${_variant} ${_component_grid})
endforeach()
