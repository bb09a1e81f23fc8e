cmake_minimum_required(VERSION 3.18)
# One version for the Python package and the C++ library: pyproject.toml's.
file(STRINGS "${CMAKE_CURRENT_SOURCE_DIR}/pyproject.toml" HSUV_VERSION_LINE REGEX "^version = \"[0-9.]+\"$" LIMIT_COUNT 1)
string(REGEX MATCH "[0-9]+\\.[0-9]+\\.[0-9]+" HSUV_VERSION "${HSUV_VERSION_LINE}")
if(NOT HSUV_VERSION)
  message(FATAL_ERROR "no 'version = \"X.Y.Z\"' line in pyproject.toml")
endif()
project(hsuv VERSION ${HSUV_VERSION} LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(HSUV_BUILD_TESTS "Build the gtest suite" OFF)
option(HSUV_BUILD_BENCHMARKS "Build the Google Benchmark microbenchmarks" OFF)
option(HSUV_BUILD_PYTHON "Build the pybind11 extension hsuv._core" OFF)

# Eigen from the system (Debian: libeigen3-dev). Nothing is downloaded.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)

add_library(hsuv_core STATIC
  cpp/src/params.cpp
  cpp/src/model.cpp
  cpp/src/reference.cpp
  cpp/src/controllers.cpp
  cpp/src/perturbation.cpp
  cpp/src/simulator.cpp
  cpp/src/scenario.cpp
  cpp/src/batch.cpp
  cpp/src/lanes.cpp
  cpp/src/lanes_rk4.cpp
  cpp/src/lanes_dopri5.cpp
  cpp/src/lanes_dop853.cpp
  cpp/src/linearize.cpp
  cpp/src/sea.cpp
)
# The lanes kernel: no errno and no trapping math, so sqrt is one instruction per vector.
set_source_files_properties(cpp/src/lanes_rk4.cpp cpp/src/lanes_dopri5.cpp cpp/src/lanes_dop853.cpp PROPERTIES COMPILE_OPTIONS
  "$<$<CXX_COMPILER_ID:GNU,Clang>:-fno-math-errno;-fno-trapping-math>")
# The closed loop (target 1): no auto-vectorisation. Its loops are 13 entries long and read what
# the right-hand side has just stored as scalars; 2-wide loads of those miss store forwarding
# and stall (measured: RK4 closed-loop step 5 % faster without, bench_closed_loop.cpp).
set_source_files_properties(cpp/src/simulator.cpp PROPERTIES COMPILE_OPTIONS
  "$<$<CXX_COMPILER_ID:GNU>:-fno-tree-vectorize>")
include(GNUInstallDirs)
target_include_directories(hsuv_core PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/cpp/include>
                                            $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(hsuv_core PUBLIC cxx_std_17)
target_link_libraries(hsuv_core PUBLIC Eigen3::Eigen Threads::Threads)
add_library(hsuv::hsuv_core ALIAS hsuv_core)
target_compile_options(hsuv_core PRIVATE $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic>)
# No fused multiply-add contraction anywhere the templated physics is instantiated (the core, the
# bindings, the tests, a consumer's code): every scalar type and vector width then performs the
# same IEEE operations, so the batch lanes equal the double instance bit for bit.
target_compile_options(hsuv_core PUBLIC $<$<CXX_COMPILER_ID:GNU,Clang>:-ffp-contract=off>)
# GCC's note that a 32-byte vector argument has another ABI with and without AVX is moot: every
# function with a Batch (hsuv/scalar.hpp) in its signature is forced inline.
target_compile_options(hsuv_core PUBLIC $<$<CXX_COMPILER_ID:GNU>:-Wno-psabi>)

if(HSUV_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  file(GLOB HSUV_CPP_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/cpp/test_*.cpp)
  add_executable(hsuv_tests ${HSUV_CPP_TESTS})
  target_link_libraries(hsuv_tests PRIVATE hsuv_core GTest::gtest GTest::gtest_main)
  target_compile_definitions(hsuv_tests PRIVATE HSUV_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/tests/data")
  include(GoogleTest)
  gtest_discover_tests(hsuv_tests DISCOVERY_TIMEOUT 60)
endif()

if(HSUV_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  file(GLOB HSUV_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench/bench_*.cpp)
  add_executable(hsuv_bench ${HSUV_BENCH_SOURCES})
  target_link_libraries(hsuv_bench PRIVATE hsuv_core benchmark::benchmark benchmark::benchmark_main)
endif()

if(HSUV_BUILD_PYTHON OR SKBUILD)
  find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
  find_package(pybind11 CONFIG REQUIRED)
  pybind11_add_module(_core MODULE cpp/bindings/module.cpp)
  target_link_libraries(_core PRIVATE hsuv_core)
  install(TARGETS _core LIBRARY DESTINATION hsuv COMPONENT python)
endif()

# The C++ library for other CMake projects: `cmake --install build --prefix P` installs the static
# library, the headers under include/hsuv and lib/cmake/hsuv (find_package(hsuv CONFIG), target
# hsuv::hsuv_core). Component "cpp"; the wheel installs only component "python".
include(CMakePackageConfigHelpers)
set(HSUV_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/hsuv)
install(TARGETS hsuv_core EXPORT hsuvTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT cpp)
install(DIRECTORY cpp/include/hsuv DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} COMPONENT cpp
  FILES_MATCHING PATTERN "*.hpp")
install(EXPORT hsuvTargets NAMESPACE hsuv:: DESTINATION ${HSUV_INSTALL_CMAKEDIR} COMPONENT cpp)
configure_package_config_file(cmake/hsuvConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/hsuvConfig.cmake
  INSTALL_DESTINATION ${HSUV_INSTALL_CMAKEDIR})
# 0.x: a minor release may break the API, so only the same minor version is compatible.
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/hsuvConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/hsuvConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/hsuvConfigVersion.cmake
  DESTINATION ${HSUV_INSTALL_CMAKEDIR} COMPONENT cpp)

option(HSUV_BUILD_EXAMPLES "Build the numbered C++ examples (examples/NN_*.cpp)" OFF)
if(HSUV_BUILD_EXAMPLES)
  file(GLOB HSUV_EXAMPLES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/examples/[0-9][0-9]_*.cpp)
  foreach(source ${HSUV_EXAMPLES})
    get_filename_component(name ${source} NAME_WE)
    add_executable(example_${name} ${source})
    target_link_libraries(example_${name} PRIVATE hsuv_core)
  endforeach()
endif()
