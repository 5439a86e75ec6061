# Fails when the archive ARCHIVE needs anything from the C runtime beyond libm, the
# mem* functions a compiler may emit and the compiler's own helpers: the portable library
# never allocates, never touches stdio, errno, the OS or time.
#   cmake -DNM=nm -DARCHIVE=libsixpole.a -P check-symbols.cmake
if(NOT NM OR NOT ARCHIVE)
  message(FATAL_ERROR "usage: cmake -DNM=<nm> -DARCHIVE=<archive.a> -P check-symbols.cmake")
endif()
execute_process(COMMAND ${NM} -g ${ARCHIVE} OUTPUT_VARIABLE _nm RESULT_VARIABLE _rc)
if(NOT _rc EQUAL 0)
  message(FATAL_ERROR "${NM} failed on ${ARCHIVE}")
endif()

string(REPLACE "\n" ";" _lines "${_nm}")
set(_defined)
set(_undefined)
foreach(_line IN LISTS _lines)
  if(_line MATCHES "^ +U ([^ ]+)$")
    list(APPEND _undefined ${CMAKE_MATCH_1})
  elseif(_line MATCHES "^[0-9a-fA-F]+ [A-TV-Z] ([^ ]+)$")
    list(APPEND _defined ${CMAKE_MATCH_1})
  endif()
endforeach()
list(REMOVE_DUPLICATES _undefined)
list(LENGTH _defined _n_defined)
if(_n_defined EQUAL 0)
  message(FATAL_ERROR "${ARCHIVE}: no defined symbols read from ${NM}")
endif()

# Named so the failure says which rule broke; the allow-list below catches the rest.
set(_forbidden malloc free calloc realloc aligned_alloc posix_memalign sbrk _sbrk
    printf fprintf sprintf snprintf vprintf vfprintf vsprintf vsnprintf puts fputs putchar
    fputc putc fwrite fread fopen fclose fflush fgets fgetc getc getchar fscanf scanf sscanf
    perror stdin stdout stderr _impure_ptr __errno __errno_location errno abort exit
    time clock gettimeofday clock_gettime)
set(_libm acos asin atan atan2 cos sin tan cosh sinh tanh exp exp2 expm1 log log10 log1p
    log2 pow sqrt cbrt hypot fabs floor ceil fmod frexp ldexp modf round trunc fmin fmax fma
    copysign nextafter scalbn ilogb
    __fpclassifyd __fpclassifyf __isinfd __isnand __isinff __isnanf __finite __isinf __isnan
    __fpclassify finite isinf isnan
    # gcc merges a sin and a cos of one argument (Box-Muller's pair) into sincos, a libm
    # function of glibc and newlib alike.
    sincos)
# The linker defines _GLOBAL_OFFSET_TABLE_ for position-independent code on i386 (-m32).
# __builtin_cpu_supports reads __cpu_model, which __cpu_indicator_init fills from cpuid:
# the compiler's runtime (libgcc, compiler-rt), in x86-64 host builds with
# SIXPOLE_DISPATCH (the banded step's choice of instruction set).
set(_compiler memcpy memset memmove memcmp _GLOBAL_OFFSET_TABLE_ __cpu_model __cpu_features2
    __cpu_indicator_init)

set(_bad)
set(_unknown)
set(_external)
foreach(_sym IN LISTS _undefined)
  list(FIND _defined ${_sym} _own)
  if(NOT _own EQUAL -1)
    continue()
  endif()
  list(APPEND _external ${_sym})
  string(REGEX REPLACE "f$" "" _base ${_sym})
  list(FIND _forbidden ${_sym} _f)
  list(FIND _libm ${_sym} _m)
  list(FIND _libm ${_base} _mf)
  list(FIND _compiler ${_sym} _c)
  if(NOT _f EQUAL -1)
    list(APPEND _bad ${_sym})
  elseif(_m EQUAL -1 AND _mf EQUAL -1 AND _c EQUAL -1
         AND NOT _sym MATCHES "^__(aeabi_|gnu_|[a-z]+[sdt]f[0-9]|fix|float|extend|trunc)")
    list(APPEND _unknown ${_sym})
  endif()
endforeach()

get_filename_component(_name ${ARCHIVE} NAME)
if(_bad OR _unknown)
  message(FATAL_ERROR "${_name} needs symbols the portable library must not use:\n"
          "  forbidden: ${_bad}\n  neither libm nor compiler helpers: ${_unknown}")
endif()
message(STATUS "${_name}: ${_n_defined} symbols defined; it needs only libm, mem* and "
        "compiler helpers: ${_external}")
