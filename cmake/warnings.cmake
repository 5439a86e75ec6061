# Strict warnings for the project's own C code (the libcanard set).
add_library(sixpole_warnings INTERFACE)
if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(sixpole_warnings INTERFACE
    $<$<COMPILE_LANGUAGE:C>:-Wall -Wextra -pedantic -Wconversion -Wsign-conversion
      -Wdouble-promotion -Wfloat-equal -Wswitch-enum -Wundef -Wshadow -Wcast-qual
      -Wstrict-prototypes -Wmissing-prototypes>
    $<$<BOOL:${SIXPOLE_WERROR}>:-Werror>)
endif()
