# A project outside the tree that uses the installed library, as a user's would.
# CONSUMER_MAX_MASSES, when set, defines SP_MAX_MASSES for the consumer: a value other
# than the installed library's must fail to build (scripts/check-install checks it does).
cmake_minimum_required(VERSION 3.20)
project(sixpole_consumer LANGUAGES C)
find_package(sixpole 0.1 REQUIRED)
set(CONSUMER_MAX_MASSES "" CACHE STRING "SP_MAX_MASSES for the consumer (empty: the library's)")
foreach(_variant sixpole sixpole_float)
  if(_variant STREQUAL "sixpole")
    set(_name consumer)
  else()
    set(_name consumer_float)
  endif()
  add_executable(${_name} consumer.c)
  target_link_libraries(${_name} PRIVATE sixpole::${_variant})
  if(CONSUMER_MAX_MASSES)
    target_compile_definitions(${_name} PRIVATE SP_MAX_MASSES=${CONSUMER_MAX_MASSES})
  endif()
endforeach()
