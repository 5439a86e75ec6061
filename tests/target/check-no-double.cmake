# Fails when the linked program ELF holds a soft-float double routine (libgcc's
# __aeabi_d*, __aeabi_f2d, the int-to-double conversions, the GNU names of the same) or a
# double function of libm. With EXPECT=double it fails when it holds none: the check's
# counter-test on a program that does use double.
#   cmake -DNM=arm-none-eabi-nm -DELF=probe.elf [-DEXPECT=double] -P check-no-double.cmake
if(NOT NM OR NOT ELF)
  message(FATAL_ERROR "usage: cmake -DNM=<nm> -DELF=<program.elf> [-DEXPECT=double] -P check-no-double.cmake")
endif()
execute_process(COMMAND ${NM} ${ELF} OUTPUT_VARIABLE _nm RESULT_VARIABLE _rc)
if(NOT _rc EQUAL 0)
  message(FATAL_ERROR "${NM} failed on ${ELF}")
endif()
string(REPLACE "\n" ";" _lines "${_nm}")
set(_libm_double floor ceil fmod frexp ldexp fabs sqrt exp log log10 sin cos tan atan atan2
    pow scalbn copysign round trunc modf expm1 log1p hypot cbrt nextafter)
set(_double)
set(_count 0)
foreach(_line IN LISTS _lines)
  if(NOT _line MATCHES "^[0-9a-fA-F]+ [TtWw] ([^ ]+)$")
    continue()
  endif()
  math(EXPR _count "${_count} + 1")
  set(_sym ${CMAKE_MATCH_1})
  if(_sym MATCHES "^__aeabi_(d[a-z0-9]+|f2d|i2d|ui2d|l2d|ul2d)$"
     OR _sym MATCHES "^__(add|sub|mul|div|neg)df3$"
     OR _sym MATCHES "^__(fix|fixuns)df[sd]i$" OR _sym MATCHES "^__float(un)?[sd]idf$"
     OR _sym MATCHES "^__(extendsfdf2|truncdfsf2)$" OR _sym MATCHES "^__(eq|ne|lt|le|gt|ge|un)df2$")
    list(APPEND _double ${_sym})
  endif()
  list(FIND _libm_double ${_sym} _m)
  if(NOT _m EQUAL -1)
    list(APPEND _double ${_sym})
  endif()
endforeach()
if(_count EQUAL 0)
  message(FATAL_ERROR "${ELF}: no code symbols read from ${NM}")
endif()
get_filename_component(_name ${ELF} NAME)
if(EXPECT STREQUAL "double")
  if(NOT _double)
    message(FATAL_ERROR "${_name}: expected soft-float double routines and found none: the check would miss them")
  endif()
  message(STATUS "${_name}: the check finds its double routines: ${_double}")
elseif(_double)
  message(FATAL_ERROR "${_name}: soft-float double reachable from the per-step path: ${_double}")
else()
  message(STATUS "${_name}: ${_count} functions, no soft-float double routine")
endif()
