# The sandbox's XSAVE shim. scripts/vcan-run compiles its own copy at run time (so it
# needs no build); it is built here as well to hold it to the strict warnings with every
# compiler of the tool matrix, and to give the static analysis its compile command.
add_library(sixpole_vcan_xsave_shim MODULE xsave-shim.c)
target_link_libraries(sixpole_vcan_xsave_shim PRIVATE sixpole_warnings ${CMAKE_DL_LIBS})
