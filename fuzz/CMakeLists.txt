# libFuzzer targets for the examples' readers (POSEKIT_BUILD_FUZZERS=ON, Clang only): each is
# built with -fsanitize=fuzzer,address,undefined; scripts/fuzz.sh runs them on the seeds fuzz/make_corpus.py writes.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "POSEKIT_BUILD_FUZZERS needs Clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++")
endif()
find_path(LZF_INCLUDE_DIR liblzf/lzf.h REQUIRED)
find_library(LZF_LIBRARY lzf REQUIRED)
find_path(STB_INCLUDE_DIR stb/stb_image.h REQUIRED)
find_library(STB_LIBRARY stb REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(tinyobjloader REQUIRED)
foreach(target fuzz_ply_cloud fuzz_pcd fuzz_ply_mesh fuzz_pose fuzz_cao)
  add_executable(${target} ${target}.cpp)
  target_include_directories(${target} SYSTEM PRIVATE ${LZF_INCLUDE_DIR} ${STB_INCLUDE_DIR})
  target_compile_options(${target} PRIVATE -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined
                         -fno-omit-frame-pointer -g)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(${target} PRIVATE posekit::posekit nlohmann_json::nlohmann_json tinyobjloader::tinyobjloader
                        ${LZF_LIBRARY} ${STB_LIBRARY} posekit_warnings)
endforeach()
