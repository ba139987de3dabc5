# libFuzzer targets for the examples' readers (POSEKIT_BUILD_FUZZERS=ON, Clang only): each is
# built with -fsanitize=fuzzer,address,undefined; scripts/fuzz.sh runs them on the seeds fuzz/make_corpus.py writes.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "POSEKIT_BUILD_FUZZERS needs Clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++")
endif()
find_path(LZF_INCLUDE_DIR liblzf/lzf.h REQUIRED)
find_library(LZF_LIBRARY lzf REQUIRED)
find_path(TINYOBJ_INCLUDE_DIR tiny_obj_loader.h REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
set(POSEKIT_FUZZ_FLAGS -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g)

# tinyobjloader from source with the same instrumentation (third_party.cpp); its own warnings
# are its own, so posekit's warning flags are not applied to it, and its undefined behaviour is
# reported and the run goes on (-fsanitize-recover; scripts/fuzz.sh lists each site): it is in
# Debian's package, outside posekit's reach. Memory errors in it still stop the run
# (AddressSanitizer does not recover), and posekit's own code stops at its first undefined
# behaviour. libpng and libjpeg-turbo are linked as Debian ships them (uninstrumented; both are
# fuzzed continuously upstream): fuzz_image covers posekit's checks around them.
add_library(posekit_fuzz_third_party STATIC third_party.cpp)
target_include_directories(posekit_fuzz_third_party SYSTEM PRIVATE ${TINYOBJ_INCLUDE_DIR})
target_compile_options(posekit_fuzz_third_party PRIVATE ${POSEKIT_FUZZ_FLAGS} -fsanitize-recover=undefined -w)

foreach(target fuzz_ply_cloud fuzz_pcd fuzz_ply_mesh fuzz_obj fuzz_pose fuzz_cao fuzz_image fuzz_tum fuzz_keyframes)
  add_executable(${target} ${target}.cpp)
  target_include_directories(${target} SYSTEM PRIVATE ${LZF_INCLUDE_DIR} ${TINYOBJ_INCLUDE_DIR})
  target_compile_options(${target} PRIVATE ${POSEKIT_FUZZ_FLAGS})
  target_link_options(${target} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(${target} PRIVATE posekit::posekit posekit_image_io nlohmann_json::nlohmann_json posekit_fuzz_third_party ${LZF_LIBRARY}
                        posekit_warnings)
endforeach()
