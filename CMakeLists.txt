cmake_minimum_required(VERSION 3.16)
project(posekit VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Header-only C++17 templates for 6-DoF rigid object pose estimation and tracking")

# Tests, examples and benchmarks are built by default only when posekit is the top-level
# project; a parent that does add_subdirectory(posekit) gets just the target.
if(CMAKE_CURRENT_SOURCE_DIR STREQUAL CMAKE_SOURCE_DIR)
  set(POSEKIT_IS_TOP_LEVEL ON)
else()
  set(POSEKIT_IS_TOP_LEVEL OFF)
endif()
option(POSEKIT_BUILD_TESTS "Build posekit's Catch2 tests" ${POSEKIT_IS_TOP_LEVEL})
option(POSEKIT_BUILD_EXAMPLES "Build posekit's example programs" ${POSEKIT_IS_TOP_LEVEL})
option(POSEKIT_BUILD_BENCH "Build posekit's Google Benchmark microbenchmarks" ${POSEKIT_IS_TOP_LEVEL})
option(POSEKIT_WARNINGS_AS_ERRORS "Treat warnings as errors in posekit's own targets" OFF)
option(POSEKIT_SANITIZE "Build tests with -fsanitize=address,undefined" OFF)
option(POSEKIT_BUILD_FUZZERS "Build the libFuzzer targets of the examples' readers (Clang; fuzz/)" OFF)

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nanoflann REQUIRED)

add_library(posekit INTERFACE)
add_library(posekit::posekit ALIAS posekit)
target_compile_features(posekit INTERFACE cxx_std_17)
target_include_directories(posekit INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(posekit INTERFACE Eigen3::Eigen nanoflann::nanoflann)

# ---- install + package config ------------------------------------------------------------
set(POSEKIT_CMAKE_DIR ${CMAKE_INSTALL_DATADIR}/posekit/cmake)
install(DIRECTORY include/posekit DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS posekit EXPORT posekitTargets)
install(EXPORT posekitTargets NAMESPACE posekit:: DESTINATION ${POSEKIT_CMAKE_DIR})
configure_package_config_file(cmake/posekitConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/posekitConfig.cmake INSTALL_DESTINATION ${POSEKIT_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/posekitConfigVersion.cmake
  COMPATIBILITY SameMinorVersion ARCH_INDEPENDENT)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/posekitConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/posekitConfigVersion.cmake
        DESTINATION ${POSEKIT_CMAKE_DIR})

# ---- posekit's own programs ---------------------------------------------------------------
if(POSEKIT_BUILD_TESTS OR POSEKIT_BUILD_EXAMPLES OR POSEKIT_BUILD_BENCH OR POSEKIT_BUILD_FUZZERS)
  add_library(posekit_warnings INTERFACE)
  target_compile_options(posekit_warnings INTERFACE -Wall -Wextra -Wpedantic
    $<$<BOOL:${POSEKIT_WARNINGS_AS_ERRORS}>:-Werror>)
  if(POSEKIT_SANITIZE)
    # GCC 12's -Wmaybe-uninitialized reports false positives in libstdc++ (<regex>, used by
    # Catch2) under -fsanitize; the Release build keeps that warning as an error.
    target_compile_options(posekit_warnings INTERFACE -fsanitize=address,undefined
      -fno-sanitize-recover=undefined -fno-omit-frame-pointer $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)
    target_link_options(posekit_warnings INTERFACE -fsanitize=address,undefined)
  endif()
  # icp::register_clouds for float and double, compiled once for the programs that call it
  # (examples/io/register_instances.hpp declares the instantiations).
  # With OpenMP when it is installed, so RegistrationOptions::threads works in those programs.
  # The examples' image decoding (examples/io/image_io.hpp): libpng and libjpeg-turbo.
  find_package(PNG REQUIRED)
  find_package(JPEG REQUIRED)
  add_library(posekit_image_io INTERFACE)
  target_link_libraries(posekit_image_io INTERFACE PNG::PNG JPEG::JPEG)
  add_library(posekit_register_instances OBJECT examples/io/register_instances.cpp)
  target_link_libraries(posekit_register_instances PUBLIC posekit::posekit posekit_warnings)
  find_package(OpenMP)
  if(OpenMP_CXX_FOUND)
    target_link_libraries(posekit_register_instances PUBLIC OpenMP::OpenMP_CXX)
  endif()
endif()

if(POSEKIT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(POSEKIT_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
if(POSEKIT_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(POSEKIT_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()
