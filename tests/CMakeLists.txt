find_package(Catch2 2 REQUIRED)
include(Catch)

# Catch2's own implementation: nothing in it is timed or posekit's, so it is compiled for
# compile speed (-O1), without posekit's warning flags and, in the sanitizer build, without
# instrumentation (the programs it is linked into still link the sanitizer runtimes).
add_library(posekit_catch_main OBJECT test_main.cpp)
target_link_libraries(posekit_catch_main PUBLIC Catch2::Catch2)
target_compile_options(posekit_catch_main PRIVATE -O1)

# The test programs are built as a few large translation units (unity groups of the files that
# instantiate the same parts, so each part is compiled once per group) at -O1, which GCC
# compiles faster than -O2 (README: Tests); nothing in a test is timed (bench/ and examples/
# keep the build type's flags).
function(posekit_test_target target)
  target_compile_options(${target} PRIVATE $<$<CONFIG:Release>:-O1>)
  if(POSEKIT_SANITIZE)
    target_compile_definitions(${target} PRIVATE POSEKIT_SANITIZED=1)  # tests/support.hpp
  endif()
  set_target_properties(${target} PROPERTIES UNITY_BUILD ON UNITY_BUILD_MODE GROUP)
endfunction()
function(posekit_unity_group group)
  set_source_files_properties(${ARGN} PROPERTIES UNITY_GROUP ${group})
endfunction()

add_executable(posekit_tests
  test_core.cpp
  test_camera.cpp
  test_robust.cpp
  test_track.cpp
  test_solve.cpp
  test_pnp.cpp
  test_p3p.cpp
  test_epnp.cpp
  test_sqpnp.cpp
  test_pnp_ransac.cpp
  test_kalman.cpp
  test_keyframes.cpp
  test_geometry.cpp
  test_icp_metrics.cpp
  test_icp_parts.cpp
  test_icp_driver.cpp
  test_render.cpp
  test_depth.cpp
  test_dense_depth.cpp
  test_projective_depth.cpp
  test_joint.cpp
  test_edge.cpp
  test_edge_texture.cpp
  test_track2d.cpp
  test_window_init.cpp
  test_rgbd_window.cpp
  test_particle_filter.cpp
  test_edge_likelihood.cpp
  test_color_likelihood.cpp
  $<TARGET_OBJECTS:posekit_catch_main>)
target_link_libraries(posekit_tests PRIVATE posekit_register_instances Catch2::Catch2 posekit_warnings)
posekit_test_target(posekit_tests)
posekit_unity_group(core test_core.cpp test_camera.cpp test_robust.cpp test_track.cpp)
posekit_unity_group(solve test_solve.cpp test_pnp.cpp test_geometry.cpp)
posekit_unity_group(pose test_p3p.cpp test_epnp.cpp test_sqpnp.cpp test_pnp_ransac.cpp test_kalman.cpp test_keyframes.cpp)
posekit_unity_group(icp test_icp_metrics.cpp test_icp_parts.cpp)
posekit_unity_group(icp_driver test_icp_driver.cpp)
posekit_unity_group(depth test_render.cpp test_depth.cpp)
posekit_unity_group(track test_dense_depth.cpp test_projective_depth.cpp test_joint.cpp)
posekit_unity_group(edge test_edge.cpp test_edge_texture.cpp)
posekit_unity_group(track2d test_track2d.cpp)
posekit_unity_group(window_init test_window_init.cpp test_rgbd_window.cpp)
posekit_unity_group(particle_filter test_particle_filter.cpp)
posekit_unity_group(edge_likelihood test_edge_likelihood.cpp)
posekit_unity_group(color_likelihood test_color_likelihood.cpp)
# OpenMP is optional for the library; the tests use it when present, so the thread-count
# determinism test runs two real threads.
find_package(OpenMP)
if(OpenMP_CXX_FOUND)
  target_link_libraries(posekit_tests PRIVATE OpenMP::OpenMP_CXX)
endif()
# -w NoTests: a ctest entry whose name matches no test case (e.g. a name cut at a ';') fails
# instead of passing with nothing run.
catch_discover_tests(posekit_tests EXTRA_ARGS -w NoTests)

# Real data (../shared/data beside the repo; each case says when it is absent) and the
# examples' point-cloud reader.
find_path(LZF_INCLUDE_DIR liblzf/lzf.h REQUIRED)
find_library(LZF_LIBRARY lzf REQUIRED)
find_path(STB_INCLUDE_DIR stb/stb_image.h REQUIRED)
find_library(STB_LIBRARY stb REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(tinyobjloader REQUIRED)
add_executable(posekit_data_tests test_icp_data.cpp test_io_hostile.cpp test_depth_data.cpp test_edge_data.cpp test_joint_data.cpp
               $<TARGET_OBJECTS:posekit_catch_main>)
target_include_directories(posekit_data_tests SYSTEM PRIVATE ${LZF_INCLUDE_DIR} ${STB_INCLUDE_DIR})
target_compile_definitions(posekit_data_tests PRIVATE "POSEKIT_SHARED_DATA=\"${PROJECT_SOURCE_DIR}/../shared/data\"")
target_link_libraries(posekit_data_tests PRIVATE posekit_register_instances posekit_image_io Catch2::Catch2 ${LZF_LIBRARY} ${STB_LIBRARY}
                      nlohmann_json::nlohmann_json tinyobjloader::tinyobjloader posekit_warnings)
posekit_test_target(posekit_data_tests)
posekit_unity_group(data_icp test_icp_data.cpp test_io_hostile.cpp)
posekit_unity_group(data_trackers test_depth_data.cpp test_edge_data.cpp)
posekit_unity_group(data_joint test_joint_data.cpp)
catch_discover_tests(posekit_data_tests TEST_PREFIX "data: " EXTRA_ARGS -w NoTests)

# Steady-state allocation checks replace the global operator new: a binary of their own, built
# outside the sanitizer pass (there the allocator is AddressSanitizer's, and the parts these
# tests run are the other tests' parts).
if(NOT POSEKIT_SANITIZE)
  add_executable(posekit_alloc_tests test_allocation.cpp $<TARGET_OBJECTS:posekit_catch_main>)
  target_link_libraries(posekit_alloc_tests PRIVATE posekit::posekit Catch2::Catch2 posekit_warnings)
  posekit_test_target(posekit_alloc_tests)
  catch_discover_tests(posekit_alloc_tests TEST_PREFIX "alloc: " EXTRA_ARGS -w NoTests)
endif()

# A separate project consumes posekit (1) through its installed package config and (2) through
# add_subdirectory. Each builds and runs a small program.
set(POSEKIT_CONSUMER_WORK ${CMAKE_CURRENT_BINARY_DIR}/consumer)
add_test(NAME consumer_find_package
  COMMAND ${CMAKE_COMMAND} -DMODE=find_package -DPOSEKIT_SOURCE=${PROJECT_SOURCE_DIR}
          -DWORK=${POSEKIT_CONSUMER_WORK}/find_package -DGENERATOR=${CMAKE_GENERATOR}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_consumer.cmake)
add_test(NAME consumer_add_subdirectory
  COMMAND ${CMAKE_COMMAND} -DMODE=add_subdirectory -DPOSEKIT_SOURCE=${PROJECT_SOURCE_DIR}
          -DWORK=${POSEKIT_CONSUMER_WORK}/add_subdirectory -DGENERATOR=${CMAKE_GENERATOR}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_consumer.cmake)

# Policy contracts: a user's part that does not fit fails to compile with one sentence.
foreach(case IN ITEMS PROBLEM KERNEL EDGE_KERNEL DISTORTION MODALITY FRAME_LOOP)
  add_test(NAME contract_${case}
    COMMAND ${CMAKE_CXX_COMPILER} -std=c++17 -fsyntax-only -DPOSEKIT_BROKEN_${case}
            -I${PROJECT_SOURCE_DIR}/include
            "-I$<JOIN:$<TARGET_PROPERTY:Eigen3::Eigen,INTERFACE_INCLUDE_DIRECTORIES>,;-I>"
            "-I$<JOIN:$<TARGET_PROPERTY:nanoflann::nanoflann,INTERFACE_INCLUDE_DIRECTORIES>,;-I>"
            ${CMAKE_CURRENT_SOURCE_DIR}/contracts/broken_parts.cpp
    COMMAND_EXPAND_LISTS)
endforeach()
set_tests_properties(contract_PROBLEM PROPERTIES PASS_REGULAR_EXPRESSION
  "the Problem must provide `using Scalar = float\\|double;` and `Status linearize")
set_tests_properties(contract_KERNEL PROPERTIES PASS_REGULAR_EXPRESSION
  "Kernel must provide Scalar, rho\\(s\\), weight\\(s\\) and d2rho\\(s\\)")
set_tests_properties(contract_EDGE_KERNEL PROPERTIES PASS_REGULAR_EXPRESSION
  "EdgeTracker: Kernel must provide Scalar, rho\\(s\\), weight\\(s\\) and d2rho\\(s\\)")
set_tests_properties(contract_DISTORTION PROPERTIES PASS_REGULAR_EXPRESSION
  "the Distortion policy needs Scalar, validate\\(\\), distort")
set_tests_properties(contract_MODALITY PROPERTIES PASS_REGULAR_EXPRESSION
  "a modality needs `const GateOptions<Scalar>& gate\\(\\) const`")
set_tests_properties(contract_FRAME_LOOP PROPERTIES PASS_REGULAR_EXPRESSION
  "FrameLoop::run: the correction must be `Status\\(const Isometry3<Scalar>& T_pred")
