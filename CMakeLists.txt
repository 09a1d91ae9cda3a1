cmake_minimum_required(VERSION 3.25)
project(glimpse VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")
add_compile_options(-Wall -Wextra)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(OpenMP REQUIRED)
# The BLAS is whatever libblas.so.3 is (Debian's alternatives; scripts/setup.sh points
# it at OpenBLAS). Debian's Ceres target also names ATLAS's libf77blas.so and
# libatlas.so (libceres-dev pulls ATLAS in), and CMake's FindBLAS, which Ceres runs for
# SuiteSparse, prefers ATLAS to the generic library. Linked, ATLAS's sgemm_ served every
# BLAS call of the process, LibTorch's training steps included, whatever libblas.so.3
# pointed at: 0.68 s a train-policy step here against 0.58 s on one OpenBLAS thread
# (test/examples/cli_linkage_test.cc keeps ATLAS out).
set(BLA_VENDOR Generic)
find_package(Ceres 2.1 REQUIRED)
get_target_property(ceres_libraries Ceres::ceres INTERFACE_LINK_LIBRARIES)
if(ceres_libraries)
  list(FILTER ceres_libraries EXCLUDE REGEX "/lib(f77blas|atlas)\\.so$")
  set_target_properties(Ceres::ceres PROPERTIES INTERFACE_LINK_LIBRARIES "${ceres_libraries}")
endif()
# Header-only Boost.Math: the TOMS 748 root bracketing of the interval ends.
find_package(Boost 1.74 REQUIRED CONFIG)
find_path(RANDOM123_INCLUDE_DIR Random123/philox.h REQUIRED)
# Debian's LibTorch (libtorch-dev), for training the diffusion policy only.
find_package(Torch REQUIRED)

# Layers link only downward: models <- inference <- estimators <- examples.
add_subdirectory(models)
add_subdirectory(inference)
add_subdirectory(estimators)
add_subdirectory(examples)

option(GLIMPSE_BUILD_TESTS "Build the test suite" ON)
option(GLIMPSE_BUILD_BENCHMARKS "Build the benchmarks" ON)
if(GLIMPSE_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(test)
endif()
if(GLIMPSE_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_subdirectory(benchmarks)
endif()
