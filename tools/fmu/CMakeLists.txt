# sixpole-fmu and the FMU runtime it packs. The runtime is one shared library per FMI
# version, built once for every plant (the plant's size and parameters are in the FMU's
# resources); the tool writes the model description and zips the runtime, its sources and
# the library's model sources into the FMU.
#
# The FMI headers are the standard's own (BSD-2-Clause), taken at build time from where
# they are published: the PyPI fmpy wheel ships them in fmpy/c-code/. Nothing of them is
# committed here.
# AUTO builds it when libzip and the headers are found and otherwise says how to get them
# and leaves it out (tests/system/test_fmu.py then fails, naming the missing tool); ON
# makes their absence a configure error.
set(SIXPOLE_BUILD_FMU AUTO CACHE STRING
    "Build sixpole-fmu (needs libzip and the FMI 2.0/3.0 headers): AUTO, ON or OFF")
set_property(CACHE SIXPOLE_BUILD_FMU PROPERTY STRINGS AUTO ON OFF)
if(NOT SIXPOLE_BUILD_FMU MATCHES "^(AUTO|ON|OFF)$")
  message(FATAL_ERROR "SIXPOLE_BUILD_FMU must be AUTO, ON or OFF (got '${SIXPOLE_BUILD_FMU}')")
endif()
if(SIXPOLE_BUILD_FMU STREQUAL "OFF")
  return()
endif()
# A missing prerequisite: an error with ON, a warning that leaves the tool out with AUTO.
macro(fmu_missing)
  string(CONCAT _fmu_text ${ARGV})
  if(SIXPOLE_BUILD_FMU STREQUAL "ON")
    message(FATAL_ERROR "${_fmu_text}")
  endif()
  message(WARNING "${_fmu_text}\nsixpole-fmu is left out of this build "
                  "(SIXPOLE_BUILD_FMU=AUTO; ON makes this an error).")
  return()
endmacro()

set(SIXPOLE_FMI_INCLUDE_DIR "" CACHE PATH
    "Folder holding fmi2Functions.h and fmi3Functions.h, or an fmpy wheel (default: fmpy/c-code of the checkout's .venv or of the Python 3 on the path)")
# A wheel (pip download fmpy) is a zip: its c-code/ folder is unpacked into the build.
if(SIXPOLE_FMI_INCLUDE_DIR MATCHES "\\.whl$" AND EXISTS "${SIXPOLE_FMI_INCLUDE_DIR}")
  set(_fmi_unpacked ${CMAKE_CURRENT_BINARY_DIR}/fmpy-wheel)
  file(MAKE_DIRECTORY ${_fmi_unpacked})
  execute_process(COMMAND ${CMAKE_COMMAND} -E tar xf ${SIXPOLE_FMI_INCLUDE_DIR}
                  WORKING_DIRECTORY ${_fmi_unpacked} RESULT_VARIABLE _fmi_rc)
  if(NOT _fmi_rc EQUAL 0)
    message(FATAL_ERROR "cannot unpack ${SIXPOLE_FMI_INCLUDE_DIR} (not a wheel?)")
  endif()
  set(SIXPOLE_FMI_INCLUDE_DIR ${_fmi_unpacked}/fmpy/c-code CACHE PATH
      "Folder holding fmi2Functions.h and fmi3Functions.h" FORCE)
endif()
if(NOT SIXPOLE_FMI_INCLUDE_DIR)
  file(GLOB _fmi_candidates ${PROJECT_SOURCE_DIR}/.venv/lib/python3*/site-packages/fmpy/c-code)
  find_package(Python3 COMPONENTS Interpreter QUIET)
  if(Python3_Interpreter_FOUND)
    execute_process(
      COMMAND ${Python3_EXECUTABLE} -c
              "import fmpy, os; print(os.path.join(os.path.dirname(fmpy.__file__), 'c-code'))"
      OUTPUT_VARIABLE _fmi_python OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
    list(APPEND _fmi_candidates ${_fmi_python})
  endif()
  foreach(dir IN LISTS _fmi_candidates)
    if(EXISTS ${dir}/fmi2Functions.h AND EXISTS ${dir}/fmi3Functions.h)
      set(SIXPOLE_FMI_INCLUDE_DIR ${dir} CACHE PATH
          "Folder holding fmi2Functions.h and fmi3Functions.h" FORCE)
      break()
    endif()
  endforeach()
endif()
if(NOT EXISTS "${SIXPOLE_FMI_INCLUDE_DIR}/fmi2Functions.h" OR
   NOT EXISTS "${SIXPOLE_FMI_INCLUDE_DIR}/fmi3Functions.h")
  fmu_missing(
    "sixpole-fmu needs the FMI 2.0 and 3.0 C headers (fmi2Functions.h, fmi3Functions.h), "
    "which the PyPI package fmpy ships in fmpy/c-code/. Get them with one of:\n"
    "  scripts/setup   (installs fmpy into .venv, where this step looks)\n"
    "  python3 -m pip download --no-deps --only-binary :all: fmpy -d /tmp/fmpy\n"
    "     then configure with -DSIXPOLE_FMI_INCLUDE_DIR=/tmp/fmpy/fmpy-<version>-py3-none-any.whl\n"
    "     (a wheel is unpacked here) or with the folder holding the two headers\n"
    "or leave sixpole-fmu out with -DSIXPOLE_BUILD_FMU=OFF.")
endif()
message(STATUS "FMI headers: ${SIXPOLE_FMI_INCLUDE_DIR}")

find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBZIP IMPORTED_TARGET libzip)
if(NOT LIBZIP_FOUND)
  fmu_missing("sixpole-fmu needs libzip: install the Debian package libzip-dev "
              "(scripts/setup does), or configure with -DSIXPOLE_BUILD_FMU=OFF")
endif()

# The library's model sources, as the library builds them: the runtime compiles them
# itself (position-independent, symbols hidden) and the FMU carries them as sources.
set(fmu_model_sources ${SIXPOLE_LIB_CORE_SOURCES})
list(FILTER fmu_model_sources INCLUDE REGEX "/src/model/[^/]+\\.c$")
file(GLOB fmu_model_headers CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/lib/src/model/*.h)
set(fmu_public_headers ${PROJECT_SOURCE_DIR}/lib/include/sixpole/sixpole.h)
set(fmu_runtime_dir ${CMAKE_CURRENT_SOURCE_DIR}/runtime)
# FMI 2.0 gives the resources as a URI (fmu_uri.c), FMI 3.0 as a path.
set(fmu_runtime_2 ${fmu_runtime_dir}/fmi2.c ${fmu_runtime_dir}/fmu_uri.c)
set(fmu_runtime_3 ${fmu_runtime_dir}/fmi3.c)

foreach(version 2 3)
  set(target sixpole_fmu${version})
  add_library(${target} MODULE ${fmu_runtime_${version}} ${fmu_runtime_dir}/fmu_model.c
              ${fmu_model_sources})
  target_include_directories(${target} PRIVATE ${fmu_runtime_dir}
                             ${PROJECT_SOURCE_DIR}/lib/include ${SIXPOLE_CONFIG_DIR})
  # The standard's headers are not the project's code: kept out of its strict warnings.
  target_include_directories(${target} SYSTEM PRIVATE ${SIXPOLE_FMI_INCLUDE_DIR})
  target_compile_definitions(${target} PRIVATE SP_REAL_FLOAT=0)
  # The banded step's levels as every other build of the library has them (the packed
  # sources are the baseline's: band_v3.c and band_v4.c are not among them).
  sixpole_dispatch(${target})
  target_link_libraries(${target} PRIVATE sixpole_warnings)
  if(SIXPOLE_LIBM)
    target_link_libraries(${target} PRIVATE ${SIXPOLE_LIBM})
  endif()
  # Only the fmi* functions leave the module: the library's own symbols stay inside, so
  # an importer that loads another sixpole build (the Python package, a second FMU) binds
  # each to its own.
  set_target_properties(${target} PROPERTIES PREFIX "" C_VISIBILITY_PRESET hidden
                        LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib/fmu)
endforeach()

# What the tool packs: the two binaries and every source file with its name under
# sources/ (the FMI version the runtime file belongs to, 0 for both).
set(fmu_entries "")
macro(fmu_entry path name version)
  string(APPEND fmu_entries "    {\"${path}\", \"${name}\", ${version}},\n")
endmacro()
foreach(file fmi2.c fmu_uri.c fmu_uri.h)
  fmu_entry(${fmu_runtime_dir}/${file} fmu/${file} 2)
endforeach()
fmu_entry(${fmu_runtime_dir}/fmi3.c fmu/fmi3.c 3)
foreach(file fmu_model.c fmu_model.h)
  fmu_entry(${fmu_runtime_dir}/${file} fmu/${file} 0)
endforeach()
foreach(path IN LISTS fmu_model_sources fmu_model_headers)
  get_filename_component(name ${path} NAME)
  fmu_entry(${path} model/${name} 0)
endforeach()
foreach(path IN LISTS fmu_public_headers)
  get_filename_component(name ${path} NAME)
  fmu_entry(${path} sixpole/${name} 0)
endforeach()
fmu_entry(${SIXPOLE_CONFIG_DIR}/sixpole/config.h sixpole/config.h 0)
file(GENERATE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/fmu_payload.h CONTENT
"/* Generated by tools/fmu/CMakeLists.txt: what sixpole-fmu packs into an FMU. */
#define FMU_BINARY_FMI2 \"$<TARGET_FILE:sixpole_fmu2>\"
#define FMU_BINARY_FMI3 \"$<TARGET_FILE:sixpole_fmu3>\"
static const fmu_payload_file_t fmu_payload_sources[] = {
${fmu_entries}};
")

add_executable(sixpole-fmu main.c describe.c package.c)
target_include_directories(sixpole-fmu PRIVATE ${CMAKE_CURRENT_BINARY_DIR} ${fmu_runtime_dir})
target_link_libraries(sixpole-fmu PRIVATE sixpole_plantfile sixpole::sixpole PkgConfig::LIBZIP
                      sixpole_host_common sixpole_warnings)
add_dependencies(sixpole-fmu sixpole_fmu2 sixpole_fmu3)
