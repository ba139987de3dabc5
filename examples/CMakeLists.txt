find_package(CLI11 REQUIRED)
find_path(STB_INCLUDE_DIR stb/stb_image_write.h REQUIRED)
find_library(STB_LIBRARY stb REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_path(LZF_INCLUDE_DIR liblzf/lzf.h REQUIRED)
find_library(LZF_LIBRARY lzf REQUIRED)
find_package(OpenMP)

add_executable(pnp_demo pnp_demo.cpp)
target_include_directories(pnp_demo SYSTEM PRIVATE ${STB_INCLUDE_DIR})
target_link_libraries(pnp_demo PRIVATE posekit::posekit CLI11::CLI11 ${STB_LIBRARY} posekit_warnings)

if(POSEKIT_BUILD_TESTS)
  add_test(NAME pnp_demo_runs COMMAND pnp_demo --frames 20 --quiet)
endif()

add_executable(plot_kernels plot_kernels.cpp)
target_link_libraries(plot_kernels PRIVATE posekit::posekit posekit_warnings)

# icp_register: PLY / PCD in, the transform out (readable or --json).
add_executable(icp_register icp_register.cpp)
target_include_directories(icp_register SYSTEM PRIVATE ${LZF_INCLUDE_DIR})
target_link_libraries(icp_register PRIVATE posekit::posekit CLI11::CLI11 nlohmann_json::nlohmann_json ${LZF_LIBRARY} posekit_warnings)
if(OpenMP_CXX_FOUND)
  target_link_libraries(icp_register PRIVATE OpenMP::OpenMP_CXX)
endif()


# depth_demo: the README's main job (a synthesised depth sequence, tracked against its ground truth).
add_executable(depth_demo depth_demo.cpp)
target_include_directories(depth_demo SYSTEM PRIVATE ${STB_INCLUDE_DIR})
target_link_libraries(depth_demo PRIVATE posekit::posekit CLI11::CLI11 ${STB_LIBRARY} posekit_warnings)
if(POSEKIT_BUILD_TESTS)
  add_test(NAME depth_demo_runs COMMAND depth_demo --frames 40 --quiet)
endif()
