# Grouped by level, one folder per stage of scripts/test (tests/README.md).
add_subdirectory(unit)
add_subdirectory(target)
if(SIXPOLE_FUZZ)
  add_subdirectory(fuzz)
endif()
