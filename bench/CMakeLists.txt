find_package(benchmark REQUIRED)
add_executable(bench_core bench_core.cpp)
target_link_libraries(bench_core PRIVATE posekit::posekit benchmark::benchmark posekit_warnings)
target_include_directories(bench_core PRIVATE ${PROJECT_SOURCE_DIR}/tests)
if(POSEKIT_BUILD_TESTS)
  add_test(NAME bench_core_smoke COMMAND bench_core --benchmark_min_time=0.001)
endif()

find_package(CLI11 QUIET)
find_path(LZF_INCLUDE_DIR liblzf/lzf.h)
find_library(LZF_LIBRARY lzf)
if(CLI11_FOUND AND LZF_INCLUDE_DIR AND LZF_LIBRARY)
  # The convergence-basin study of docs/icp.md (bunny pairs; needs ../shared/data).
  add_executable(icp_basin icp_basin.cpp)
  target_include_directories(icp_basin SYSTEM PRIVATE ${LZF_INCLUDE_DIR})
  target_link_libraries(icp_basin PRIVATE posekit_register_instances CLI11::CLI11 ${LZF_LIBRARY} posekit_warnings)
endif()

if(CLI11_FOUND)
  # The synthetic convergence basin of docs/edge.md.
  add_executable(edge_basin edge_basin.cpp)
  target_link_libraries(edge_basin PRIVATE posekit::posekit CLI11::CLI11 posekit_warnings)
  target_include_directories(edge_basin PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  if(POSEKIT_BUILD_TESTS)
    add_test(NAME edge_basin_smoke COMMAND edge_basin --starts 2 --degrees 3 --metres 0.005)
  endif()
endif()

add_executable(bench_edge bench_edge.cpp)
target_link_libraries(bench_edge PRIVATE posekit::posekit benchmark::benchmark posekit_warnings)
if(POSEKIT_BUILD_TESTS)
  add_test(NAME bench_edge_smoke COMMAND bench_edge --benchmark_min_time=0.001)
endif()

# The joint RGB-D frame against EdgeTracker + DepthTracker (docs/track.md).
add_executable(bench_track bench_track.cpp)
target_link_libraries(bench_track PRIVATE posekit::posekit benchmark::benchmark posekit_warnings)
if(POSEKIT_BUILD_TESTS)
  add_test(NAME bench_track_smoke COMMAND bench_track --benchmark_min_time=0.001)
endif()

# The particle filter's frame with the edge likelihood against the IRLS edge tracker's (docs/filter.md).
add_executable(bench_filter bench_filter.cpp)
target_link_libraries(bench_filter PRIVATE posekit::posekit benchmark::benchmark posekit_warnings)
if(POSEKIT_BUILD_TESTS)
  add_test(NAME bench_filter_smoke COMMAND bench_filter --benchmark_min_time=0.001 "--benchmark_filter=Tracker|/150/200/1")
endif()

add_executable(bench_icp bench_icp.cpp)
target_link_libraries(bench_icp PRIVATE posekit::posekit benchmark::benchmark posekit_warnings)
target_include_directories(bench_icp PRIVATE ${PROJECT_SOURCE_DIR}/tests)
if(POSEKIT_BUILD_TESTS)
  add_test(NAME bench_icp_smoke COMMAND bench_icp --benchmark_min_time=0.001 "--benchmark_filter=/10000|640")
endif()

# PnP with no guess against OpenCV's solvePnPRansac in the same run (optional peer: built only
# when Debian's OpenCV is installed; docs/solve.md).
find_package(OpenCV QUIET COMPONENTS core calib3d)
if(OpenCV_FOUND)
  add_executable(pnp_vs_opencv pnp_vs_opencv.cpp)
  target_include_directories(pnp_vs_opencv PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_include_directories(pnp_vs_opencv SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
  target_link_libraries(pnp_vs_opencv PRIVATE posekit::posekit benchmark::benchmark ${OpenCV_LIBS} posekit_warnings)
  # Success rates over random trials (minimal solvers, RANSAC at 10-90 % outliers), same run.
  add_executable(pnp_study pnp_study.cpp)
  target_include_directories(pnp_study PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_include_directories(pnp_study SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
  target_link_libraries(pnp_study PRIVATE posekit::posekit ${OpenCV_LIBS} posekit_warnings)
  if(POSEKIT_BUILD_TESTS)
    add_test(NAME pnp_study_smoke COMMAND pnp_study --trials 200 --ransac-trials 2)
  endif()
endif()
# The Kalman filter on SE(3) beside OpenCV's pose-tutorial filter (cv::KalmanFilter, video module).
find_package(OpenCV QUIET COMPONENTS core calib3d video)
if(OpenCV_FOUND)
  add_executable(kalman_vs_opencv kalman_vs_opencv.cpp)
  target_include_directories(kalman_vs_opencv SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
  target_link_libraries(kalman_vs_opencv PRIVATE posekit::posekit ${OpenCV_LIBS} posekit_warnings)
  if(POSEKIT_BUILD_TESTS)
    add_test(NAME kalman_vs_opencv_smoke COMMAND kalman_vs_opencv --frames 40)
  endif()
endif()
# CAMSHIFT beside OpenCV's demo on real frames (docs/track2d.md; imgproc and video modules).
find_package(OpenCV QUIET COMPONENTS core imgproc video)
if(OpenCV_FOUND AND CLI11_FOUND AND TARGET posekit_image_io)
  add_executable(camshift_vs_opencv camshift_vs_opencv.cpp)
  target_include_directories(camshift_vs_opencv SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
  target_link_libraries(camshift_vs_opencv PRIVATE posekit::posekit posekit_image_io CLI11::CLI11 ${OpenCV_LIBS} posekit_warnings)
endif()

# Side by side with PCL and Open3D (optional peers, never required: built only when both are
# installed; -DPOSEKIT_BENCH_PEERS=OFF skips them). PCL is found by its headers and libraries
# rather than PCLConfig.cmake, whose VTK dependency fails to configure on Debian 12 without MPI.
option(POSEKIT_BENCH_PEERS "Build bench_icp_peers when PCL and Open3D are installed" ON)
if(POSEKIT_BENCH_PEERS)
  # ViSP's edge tracker against posekit's on the same frames (Debian's libvisp-dev). ViSP's
  # config appends -fopenmp and -fPIC (and coverage flags in Debug) to this directory's
  # CMAKE_CXX_FLAGS, which would build every benchmark here with them (the S0 case 1.15-1.2x
  # slower): they are put back as they were.
  set(POSEKIT_CXX_FLAGS_BEFORE_VISP "${CMAKE_CXX_FLAGS}")
  set(POSEKIT_CXX_FLAGS_DEBUG_BEFORE_VISP "${CMAKE_CXX_FLAGS_DEBUG}")
  find_package(VISP QUIET)
  set(CMAKE_CXX_FLAGS "${POSEKIT_CXX_FLAGS_BEFORE_VISP}")
  set(CMAKE_CXX_FLAGS_DEBUG "${POSEKIT_CXX_FLAGS_DEBUG_BEFORE_VISP}")
  find_package(nlohmann_json 3 QUIET)
  find_package(CLI11 QUIET)
  find_path(STB_INCLUDE_DIR stb/stb_image.h)
  find_library(STB_LIBRARY stb)
  if(VISP_FOUND AND CLI11_FOUND AND STB_INCLUDE_DIR AND STB_LIBRARY)
    message(STATUS "posekit: ViSP ${VISP_VERSION} found: building edge_vs_visp and rgbd_vs_visp")
    add_executable(edge_vs_visp edge_vs_visp.cpp)
    target_include_directories(edge_vs_visp SYSTEM PRIVATE ${VISP_INCLUDE_DIRS} ${STB_INCLUDE_DIR})
    target_link_libraries(edge_vs_visp PRIVATE posekit::posekit posekit_image_io CLI11::CLI11 nlohmann_json::nlohmann_json ${VISP_LIBRARIES}
                          ${STB_LIBRARY} posekit_warnings)
    # The particle filter's basin and large-motion study beside ViSP's edges (docs/filter.md).
    add_executable(filter_vs_visp filter_vs_visp.cpp)
    target_include_directories(filter_vs_visp SYSTEM PRIVATE ${VISP_INCLUDE_DIRS} ${STB_INCLUDE_DIR})
    target_link_libraries(filter_vs_visp PRIVATE posekit::posekit posekit_image_io CLI11::CLI11 nlohmann_json::nlohmann_json
                          ${VISP_LIBRARIES} ${STB_LIBRARY} posekit_warnings)
    add_executable(rgbd_vs_visp rgbd_vs_visp.cpp)
    target_include_directories(rgbd_vs_visp SYSTEM PRIVATE ${VISP_INCLUDE_DIRS} ${STB_INCLUDE_DIR})
    target_link_libraries(rgbd_vs_visp PRIVATE posekit::posekit posekit_image_io CLI11::CLI11 nlohmann_json::nlohmann_json ${VISP_LIBRARIES}
                          ${STB_LIBRARY} posekit_warnings)
  endif()
  find_path(POSEKIT_PCL_INCLUDE_DIR pcl/registration/icp.h PATH_SUFFIXES pcl-1.14 pcl-1.13 pcl-1.12 pcl-1.11)
  set(POSEKIT_PCL_LIBRARIES)
  foreach(component common kdtree search features registration)
    find_library(POSEKIT_PCL_${component} pcl_${component})
    list(APPEND POSEKIT_PCL_LIBRARIES ${POSEKIT_PCL_${component}})
  endforeach()
  # posekit's particle filter beside PCL's KLD particle-filter tracker (docs/filter.md).
  find_path(POSEKIT_PCL_TRACKING_INCLUDE pcl/tracking/kld_adaptive_particle_filter_omp.h
            PATH_SUFFIXES pcl-1.14 pcl-1.13 pcl-1.12 pcl-1.11)
  find_library(POSEKIT_PCL_tracking pcl_tracking)
  find_library(POSEKIT_PCL_filters pcl_filters)
  find_library(POSEKIT_PCL_octree pcl_octree)
  find_package(OpenMP QUIET)
  find_package(tinyobjloader QUIET)
  if(POSEKIT_PCL_TRACKING_INCLUDE AND POSEKIT_PCL_tracking AND POSEKIT_PCL_filters AND POSEKIT_PCL_octree AND OpenMP_CXX_FOUND
     AND CLI11_FOUND AND STB_INCLUDE_DIR AND STB_LIBRARY AND nlohmann_json_FOUND AND tinyobjloader_FOUND)
    add_executable(pf_vs_pcl pf_vs_pcl.cpp)
    target_include_directories(pf_vs_pcl SYSTEM PRIVATE ${POSEKIT_PCL_TRACKING_INCLUDE} ${STB_INCLUDE_DIR})
    target_link_libraries(pf_vs_pcl PRIVATE posekit::posekit posekit_image_io CLI11::CLI11 nlohmann_json::nlohmann_json
                          ${POSEKIT_PCL_tracking} ${POSEKIT_PCL_filters} ${POSEKIT_PCL_octree} ${POSEKIT_PCL_search}
                          ${POSEKIT_PCL_kdtree} ${POSEKIT_PCL_common} ${STB_LIBRARY} OpenMP::OpenMP_CXX
                          tinyobjloader::tinyobjloader posekit_warnings)
  endif()
  find_path(POSEKIT_FLANN_INCLUDE_DIR flann/flann.hpp)
  find_package(Open3D QUIET)
  find_package(OpenMP QUIET)
  if(POSEKIT_PCL_INCLUDE_DIR AND POSEKIT_PCL_registration AND POSEKIT_PCL_features AND POSEKIT_FLANN_INCLUDE_DIR
     AND Open3D_FOUND AND OpenMP_CXX_FOUND AND LZF_INCLUDE_DIR AND LZF_LIBRARY)
    message(STATUS "posekit: PCL (${POSEKIT_PCL_INCLUDE_DIR}) and Open3D ${Open3D_VERSION} found: building bench_icp_peers")
    add_executable(bench_icp_peers bench_icp_peers.cpp)
    target_include_directories(bench_icp_peers SYSTEM PRIVATE ${POSEKIT_PCL_INCLUDE_DIR} ${POSEKIT_FLANN_INCLUDE_DIR} ${LZF_INCLUDE_DIR})
    target_compile_definitions(bench_icp_peers PRIVATE "POSEKIT_SHARED_DATA=\"${PROJECT_SOURCE_DIR}/../shared/data\"")
    target_link_libraries(bench_icp_peers PRIVATE posekit::posekit benchmark::benchmark ${POSEKIT_PCL_LIBRARIES} Open3D::Open3D
                          OpenMP::OpenMP_CXX ${LZF_LIBRARY})
    if(TARGET icp_basin)
      add_executable(icp_basin_peers icp_basin.cpp)
      target_compile_definitions(icp_basin_peers PRIVATE POSEKIT_WITH_PEERS)
      target_include_directories(icp_basin_peers SYSTEM PRIVATE ${POSEKIT_PCL_INCLUDE_DIR} ${POSEKIT_FLANN_INCLUDE_DIR} ${LZF_INCLUDE_DIR})
      target_link_libraries(icp_basin_peers PRIVATE posekit_register_instances CLI11::CLI11 ${POSEKIT_PCL_LIBRARIES} Open3D::Open3D
                            OpenMP::OpenMP_CXX ${LZF_LIBRARY})
    endif()
  else()
    message(STATUS "posekit: PCL and/or Open3D not installed: bench_icp_peers is not built (optional)")
  endif()
endif()

# Depth tracking per frame and its stages (reads the dragon mesh from ../shared/data when present).
find_package(tinyobjloader QUIET)
if(tinyobjloader_FOUND)
  add_executable(bench_depth bench_depth.cpp)
  target_compile_definitions(bench_depth PRIVATE "POSEKIT_SHARED_DATA=\"${PROJECT_SOURCE_DIR}/../shared/data\"")
  target_link_libraries(bench_depth PRIVATE posekit::posekit benchmark::benchmark tinyobjloader::tinyobjloader posekit_warnings)
  if(POSEKIT_BUILD_TESTS)
    add_test(NAME bench_depth_smoke COMMAND bench_depth --benchmark_min_time=0.001)
  endif()
endif()
