include(CMakePackageConfigHelpers)

install(TARGETS sixpole sixpole_float EXPORT sixpoleTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY lib/include/sixpole DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
# The build's configuration (SP_MAX_MASSES), beside the headers that include it.
install(FILES ${SIXPOLE_CONFIG_DIR}/sixpole/config.h
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/sixpole)
install(EXPORT sixpoleTargets NAMESPACE sixpole:: FILE sixpoleTargets.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/sixpole)

configure_package_config_file(cmake/sixpoleConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/sixpoleConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/sixpole)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/sixpoleConfigVersion.cmake
  COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/sixpoleConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/sixpoleConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/sixpole)

foreach(_variant sixpole sixpole_float)
  if(_variant STREQUAL "sixpole_float")
    set(SIXPOLE_PC_CFLAGS "-DSP_REAL_FLOAT=1")
  else()
    set(SIXPOLE_PC_CFLAGS "")
  endif()
  set(SIXPOLE_PC_NAME ${_variant})
  configure_file(cmake/sixpole.pc.in ${CMAKE_CURRENT_BINARY_DIR}/${_variant}.pc @ONLY)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/${_variant}.pc
          DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
endforeach()
