# libFuzzer harnesses, one per input surface (SIXPOLE_FUZZ=ON, clang only; README.md here
# says how to add one). The whole build is instrumented for coverage, ASan and UBSan by the
# option (top-level CMakeLists.txt); each harness adds libFuzzer's main.
#
# Every harness gets a ctest test labelled "fuzz": a bounded run of SIXPOLE_FUZZ_SECONDS on
# its seed corpus tests/fuzz/corpus/<corpus>/ (read only; every seed, crash regressions
# included, is replayed first), writing what it finds to <build>/fuzz/corpus/<harness>/
# and crash artefacts to <build>/fuzz/artifacts/. scripts/fuzz runs them for longer.
set(SIXPOLE_FUZZ_SECONDS 20 CACHE STRING "Length of each harness's bounded run in ctest, s")

add_custom_target(sixpole-fuzz)
set(SIXPOLE_FUZZ_NAMES "" CACHE INTERNAL "")

# sixpole_fuzz_harness(<name> CORPUS <dir under corpus/> SOURCES <files> LIBS <targets>)
function(sixpole_fuzz_harness name)
  cmake_parse_arguments(F "" "CORPUS" "SOURCES;LIBS;INCLUDES" ${ARGN})
  set(target fuzz_${name})
  add_executable(${target} ${F_SOURCES})
  target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${F_INCLUDES})
  target_link_libraries(${target} PRIVATE ${F_LIBS} sixpole_warnings)
  target_compile_definitions(${target} PRIVATE _POSIX_C_SOURCE=200809L)
  target_compile_options(${target} PRIVATE -fsanitize=fuzzer)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  set_target_properties(${target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY
                                             ${PROJECT_BINARY_DIR}/fuzz/bin)
  add_dependencies(sixpole-fuzz ${target})
  set(seeds ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${F_CORPUS})
  set(found ${PROJECT_BINARY_DIR}/fuzz/corpus/${name})
  set(artifacts ${PROJECT_BINARY_DIR}/fuzz/artifacts)
  file(MAKE_DIRECTORY ${found} ${artifacts})
  add_test(NAME fuzz_${name}
           COMMAND ${target} -max_total_time=${SIXPOLE_FUZZ_SECONDS} -timeout=10 -seed=1
                   -print_final_stats=1
                   -artifact_prefix=${artifacts}/${name}- ${found} ${seeds})
  set_tests_properties(fuzz_${name} PROPERTIES LABELS fuzz
                       TIMEOUT 0)
  set(SIXPOLE_FUZZ_NAMES ${SIXPOLE_FUZZ_NAMES} "${name}:${F_CORPUS}" CACHE INTERNAL "")
endfunction()

sixpole_fuzz_harness(plantfile CORPUS plantfile
                     SOURCES fuzz_plantfile.c LIBS sixpole_plantfile)

sixpole_fuzz_harness(sim_inputs CORPUS sim_inputs
                     SOURCES fuzz_sim_inputs.c ${PROJECT_SOURCE_DIR}/tools/sim/inputs.c
                             ${PROJECT_SOURCE_DIR}/tools/sim/cli.c
                     INCLUDES ${PROJECT_SOURCE_DIR}/tools/sim
                     LIBS sixpole_plantfile sixpole::sixpole)

# Both real-number variants decode the same frames from the same corpus.
sixpole_fuzz_harness(emu_receive CORPUS emu_receive
                     SOURCES fuzz_emu_receive.c LIBS sixpole::sixpole)
sixpole_fuzz_harness(emu_receive_float CORPUS emu_receive
                     SOURCES fuzz_emu_receive.c LIBS sixpole::sixpole_float)

# The ODrive CANSimple command decoder and controller (lib/src/emu/odrive_core.h).
sixpole_fuzz_harness(odrive_decoder CORPUS odrive_decoder
                     SOURCES fuzz_odrive.c INCLUDES ${PROJECT_SOURCE_DIR}/lib/src/emu
                     LIBS sixpole::sixpole)
# The cia402 profile (CANopen slave) through the same core, both variants, one corpus.
sixpole_fuzz_harness(canopen CORPUS canopen
                     SOURCES fuzz_canopen.c LIBS sixpole::sixpole)
sixpole_fuzz_harness(canopen_float CORPUS canopen
                     SOURCES fuzz_canopen.c LIBS sixpole::sixpole_float)

# The user-DBC profile: sp_udbc_check on arbitrary tables, the codec and the profile on
# the tables it accepts (seeds written by make_udbc_seeds.py).
sixpole_fuzz_harness(udbc CORPUS udbc SOURCES fuzz_udbc.c LIBS sixpole::sixpole)
# The dbc profile's mapping resolver (emulator/dbc_map.c): the can: keys and the DBC
# description sixpole-dbc-table writes, into the layout table the library checks.
sixpole_fuzz_harness(dbc_map CORPUS dbc_map
                     SOURCES fuzz_dbc_map.c ${PROJECT_SOURCE_DIR}/emulator/dbc_map.c
                     INCLUDES ${PROJECT_SOURCE_DIR}/emulator
                     LIBS sixpole_plantfile sixpole::sixpole)
# strcasestr and posix_spawn, as in the emulator's own build.
target_compile_definitions(fuzz_dbc_map PRIVATE _GNU_SOURCE)

# The list scripts/fuzz reads: one "harness corpus" per line.
set(_list "")
foreach(entry ${SIXPOLE_FUZZ_NAMES})
  string(REPLACE ":" " " entry "${entry}")
  string(APPEND _list "${entry}\n")
endforeach()
file(WRITE ${PROJECT_BINARY_DIR}/fuzz/harnesses.txt "${_list}")

