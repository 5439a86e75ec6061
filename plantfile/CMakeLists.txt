# The plant-file reader: a host library (libyaml) shared by sixpole-sim, sixpole-gen and
# sixpole-emu. It turns YAML into the portable library's components and says which file,
# line, key, mass and parameter is wrong; the portable library itself never sees YAML.
find_package(PkgConfig REQUIRED)
pkg_check_modules(YAML REQUIRED IMPORTED_TARGET GLOBAL yaml-0.1)

add_library(sixpole_plantfile STATIC plantfile.c drive.c scenario.c)
target_compile_definitions(sixpole_plantfile PRIVATE _POSIX_C_SOURCE=200809L)
target_include_directories(sixpole_plantfile PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sixpole_plantfile PUBLIC sixpole::sixpole PkgConfig::YAML
                      PRIVATE sixpole_warnings)
