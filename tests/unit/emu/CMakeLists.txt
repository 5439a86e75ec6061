# The portable emulator core, with frames only (no sockets), in both real-number variants.
# Both read the protocol's shared test vectors, which tests/system/test_dbc_vectors.py
# checks against the DBC as well.
foreach(variant sixpole sixpole_float)
  add_executable(test_emu_${variant} test_emu.c)
  target_link_libraries(test_emu_${variant} PRIVATE sixpole::${variant} sixpole_warnings)
  add_test(NAME emu_core_${variant}
           COMMAND test_emu_${variant} ${CMAKE_CURRENT_SOURCE_DIR}/vectors.csv)
endforeach()
