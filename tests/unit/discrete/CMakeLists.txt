# The library's matrix exponential, eigenvalues, discretisation, pole check and kernel against Eigen
# (libeigen3-dev, with its unsupported MatrixFunctions module), in long double.
enable_language(CXX)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)

function(sixpole_eigen_test name source lib)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE ${lib} Eigen3::Eigen)
  set_target_properties(${name} PROPERTIES CXX_STANDARD 11 CXX_STANDARD_REQUIRED ON
                                           CXX_EXTENSIONS OFF)
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    # Eigen's own headers are included as system headers by its imported target.
    target_compile_options(${name} PRIVATE -Wall -Wextra -pedantic
                           $<$<BOOL:${SIXPOLE_WERROR}>:-Werror>)
  endif()
  add_test(NAME ${name} COMMAND ${name})
endfunction()

sixpole_eigen_test(eigen_expm expm_test.cpp sixpole::sixpole)
sixpole_eigen_test(eigen_discrete discrete_test.cpp sixpole::sixpole)
sixpole_eigen_test(eigen_discrete_float discrete_test.cpp sixpole::sixpole_float)

# The eigenvalue routine is internal (lib/src/model/internal.h) and computes in double in
# both variants, so it is tested once, through the static library.
sixpole_eigen_test(eigen_eig eig_test.cpp sixpole::sixpole)
target_include_directories(eigen_eig PRIVATE ${PROJECT_SOURCE_DIR}/lib/src/model)

# The banded kernel against Eigen and the dense kernel (double: the 1e-12 comparison).
sixpole_eigen_test(eigen_band band_test.cpp sixpole::sixpole)
