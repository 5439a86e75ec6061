# The banded step at every instruction-set level the build has (SIXPOLE_DISPATCH) and this
# CPU runs, against the baseline level and the dense kernel; host only (the firmware's
# builds have no banded kernel). SP_TEST_DISPATCH tells the test whether the library was
# built with the levels, so it knows which level sp_plant_init must choose.
foreach(_variant sixpole sixpole_float)
  add_executable(test_band_isa_${_variant} test_band_isa.c)
  target_include_directories(test_band_isa_${_variant} PRIVATE ${PROJECT_SOURCE_DIR}/lib/src/model)
  target_compile_definitions(test_band_isa_${_variant} PRIVATE
                             SP_TEST_DISPATCH=$<BOOL:${SIXPOLE_DISPATCH}>)
  target_link_libraries(test_band_isa_${_variant} PRIVATE sixpole::${_variant} sixpole_warnings)
  add_test(NAME band_isa_${_variant} COMMAND test_band_isa_${_variant})
endforeach()
# The dense step at every level, the same way (test_dense_isa.c).
foreach(_variant sixpole sixpole_float)
  add_executable(test_dense_isa_${_variant} test_dense_isa.c)
  target_include_directories(test_dense_isa_${_variant} PRIVATE ${PROJECT_SOURCE_DIR}/lib/src/model)
  target_compile_definitions(test_dense_isa_${_variant} PRIVATE
                             SP_TEST_DISPATCH=$<BOOL:${SIXPOLE_DISPATCH}>)
  target_link_libraries(test_dense_isa_${_variant} PRIVATE sixpole::${_variant} sixpole_warnings)
  add_test(NAME dense_isa_${_variant} COMMAND test_dense_isa_${_variant})
endforeach()

# The public limit on the level (sp_plant_init_options) against the internal forcing.
foreach(_variant sixpole sixpole_float)
  add_executable(test_isa_option_${_variant} test_isa_option.c)
  target_include_directories(test_isa_option_${_variant} PRIVATE
                             ${PROJECT_SOURCE_DIR}/lib/src/model)
  target_compile_definitions(test_isa_option_${_variant} PRIVATE
                             SP_TEST_DISPATCH=$<BOOL:${SIXPOLE_DISPATCH}>)
  target_link_libraries(test_isa_option_${_variant} PRIVATE sixpole::${_variant}
                        sixpole_warnings)
  add_test(NAME isa_option_${_variant} COMMAND test_isa_option_${_variant})
endforeach()
