# sixpole-gen: a plant file to a C header of constant coefficients for firmware.
# discretise.c is built once per real-number variant, each against its own library; the
# object libraries link their variant privately, so main.c sees only the double one.
add_library(sixpole_gen_double OBJECT discretise.c)
target_compile_definitions(sixpole_gen_double PRIVATE GEN_DISCRETISE=gen_discretise_double)
target_link_libraries(sixpole_gen_double PRIVATE sixpole::sixpole sixpole_warnings)

add_library(sixpole_gen_float OBJECT discretise.c)
target_compile_definitions(sixpole_gen_float PRIVATE GEN_DISCRETISE=gen_discretise_float)
target_link_libraries(sixpole_gen_float PRIVATE sixpole::sixpole_float sixpole_warnings)

add_executable(sixpole-gen main.c)
target_link_libraries(sixpole-gen PRIVATE sixpole_gen_double sixpole_gen_float
                      sixpole_plantfile sixpole_warnings)
install(TARGETS sixpole-gen RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
