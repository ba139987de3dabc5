find_package(CLI11 REQUIRED)
find_path(STB_INCLUDE_DIR stb/stb_image_write.h REQUIRED)
find_library(STB_LIBRARY stb REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_path(LZF_INCLUDE_DIR liblzf/lzf.h REQUIRED)
find_library(LZF_LIBRARY lzf REQUIRED)
find_package(OpenMP)

# ORB features for --redetect (io/orb_features.hpp): Debian's libopencv-features2d-dev when it
# is installed (its headers and two libraries; libopencv-dev's CMake package is not needed). The
# tools build without it and then say that --redetect needs it.
option(POSEKIT_WITH_ORB "build the tracking tools' --redetect with OpenCV's ORB when it is found" ON)
add_library(posekit_features INTERFACE)
set(POSEKIT_HAVE_ORB 0)
if(POSEKIT_WITH_ORB)
  find_path(POSEKIT_OPENCV_INCLUDE_DIR opencv2/features2d.hpp PATH_SUFFIXES opencv4)
  find_library(POSEKIT_OPENCV_CORE opencv_core)
  find_library(POSEKIT_OPENCV_FEATURES2D opencv_features2d)
  if(POSEKIT_OPENCV_INCLUDE_DIR AND POSEKIT_OPENCV_CORE AND POSEKIT_OPENCV_FEATURES2D)
    set(POSEKIT_HAVE_ORB 1)
    target_include_directories(posekit_features SYSTEM INTERFACE ${POSEKIT_OPENCV_INCLUDE_DIR})
    target_link_libraries(posekit_features INTERFACE ${POSEKIT_OPENCV_FEATURES2D} ${POSEKIT_OPENCV_CORE})
  endif()
endif()
target_compile_definitions(posekit_features INTERFACE POSEKIT_HAVE_ORB=${POSEKIT_HAVE_ORB})
message(STATUS "posekit: --redetect with OpenCV's ORB: ${POSEKIT_HAVE_ORB}")

# A command-line error case: the tool exits non-zero (test NAME) with a message matching
# REGEX (test NAME_message); the command follows the regex.
function(posekit_cli_error_test name regex)
  add_test(NAME ${name} COMMAND ${ARGN})
  set_tests_properties(${name} PROPERTIES WILL_FAIL TRUE)
  add_test(NAME ${name}_message COMMAND ${ARGN})
  set_tests_properties(${name}_message PROPERTIES PASS_REGULAR_EXPRESSION "${regex}")
endfunction()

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
target_link_libraries(icp_register PRIVATE posekit_register_instances CLI11::CLI11 nlohmann_json::nlohmann_json ${LZF_LIBRARY} posekit_warnings)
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

# track_edges: a model (.cao/.obj/.ply) tracked through a video by its edges.
find_package(tinyobjloader REQUIRED)
add_executable(track_edges track_edges.cpp)
target_include_directories(track_edges SYSTEM PRIVATE ${STB_INCLUDE_DIR})
target_link_libraries(track_edges PRIVATE posekit::posekit posekit_image_io posekit_features CLI11::CLI11 nlohmann_json::nlohmann_json tinyobjloader::tinyobjloader
                      ${STB_LIBRARY} posekit_warnings)
if(POSEKIT_BUILD_TESTS)
  posekit_cli_error_test(track_edges_bad_recursions "--recursions: Value 0 not in range" track_edges --model m.cao
                         --frames f_%04d.png --intrinsics "500 500 320 240" --init "0 0 0.5 0 0 0 1" --poses /dev/null
                         --particles 10 --recursions 0)
  posekit_cli_error_test(track_edges_missing_model "no_such_model.cao" track_edges --model no_such_model.cao
                         --frames f_%04d.png --intrinsics "500 500 320 240" --init "0 0 0.5 0 0 0 1" --poses /dev/null)
  # Five numbers where four are expected: refused, naming the flag.
  posekit_cli_error_test(track_edges_bad_intrinsics "--intrinsics \"500 500 320 240 9\"" track_edges --model no_such_model.cao
                         --frames f_%04d.png --intrinsics "500 500 320 240 9" --init "0 0 0.5 0 0 0 1" --poses /dev/null)
  set(POSEKIT_TEABOX ${PROJECT_SOURCE_DIR}/../shared/data/visp_teabox_mono)
  if(EXISTS ${POSEKIT_TEABOX}/teabox.cao)
    add_test(NAME track_edges_teabox_runs COMMAND track_edges --model ${POSEKIT_TEABOX}/teabox.cao
             --frames ${POSEKIT_TEABOX}/frames/frame_%04d.png --first 0 --last 9
             --intrinsics "839.21470 839.44555 325.66776 243.69727" --init ${POSEKIT_TEABOX}/teabox_frame0_DERIVED.0.pos
             --poses track_edges_teabox.txt)
  endif()
endif()

# track_depth: a CAD model tracked through recorded RGB-D frames (16-bit PNG depth or TUM).
find_package(tinyobjloader REQUIRED)
add_executable(track_depth track_depth.cpp)
target_include_directories(track_depth SYSTEM PRIVATE ${STB_INCLUDE_DIR})
target_link_libraries(track_depth PRIVATE posekit::posekit posekit_image_io posekit_features CLI11::CLI11 nlohmann_json::nlohmann_json tinyobjloader::tinyobjloader
                      ${STB_LIBRARY} posekit_warnings)
if(OpenMP_CXX_FOUND)
  target_link_libraries(track_depth PRIVATE OpenMP::OpenMP_CXX)
endif()
if(POSEKIT_BUILD_TESTS)
  posekit_cli_error_test(track_depth_missing_model "no_such_model.obj" track_depth --model no_such_model.obj
                         --depth d_%04d.png --intrinsics "500 500 320 240" --init "0 0 0.5 0 0 0 1" --poses /dev/null)
  posekit_cli_error_test(track_depth_bad_intrinsics "--intrinsics \"500 -500 320 240\"" track_depth --model no_such_model.obj
                         --depth d_%04d.png --intrinsics "500 -500 320 240" --init "0 0 0.5 0 0 0 1" --poses /dev/null)
  set(POSEKIT_RBT ${PROJECT_SOURCE_DIR}/../shared/data/visp_rbt_rgbd_sequence)
  if(EXISTS ${POSEKIT_RBT}/models/dragon/dragon.obj)
    add_test(NAME track_depth_dragon_runs COMMAND track_depth --model ${POSEKIT_RBT}/models/dragon/dragon.obj --model-z-up
             --depth ${POSEKIT_RBT}/depth/depth_image_%04d.png --depth-scale 0.001
             --intrinsics "607.178466796875 607.2342529296875 321.39129638671875 241.91822814941406"
             --first 0 --last 9 --init ${POSEKIT_RBT}/init/dragon.json --poses track_depth_dragon.txt)
    # Started from a window alone (--init-window, depth/window_init.hpp), with depth frames 45-54
    # blanked: they must be Lost, CAMSHIFT's window must re-seed the tracker within 3 frames of
    # the data's return, and from then on the object must stay within 20 mm of a run from the
    # given pose without blanks.
    find_package(Python3 REQUIRED COMPONENTS Interpreter)
    set(rbt_frames --depth ${POSEKIT_RBT}/depth/depth_image_%04d.png --color ${POSEKIT_RBT}/color/color_image_%04d.jpg
        --depth-scale 0.001 --intrinsics "607.178466796875 607.2342529296875 321.39129638671875 241.91822814941406"
        --first 0 --last 98 --model-z-up)
    foreach(case "cube;195 243 148 128" "dragon;449 278 134 100")
      list(GET case 0 object)
      list(GET case 1 window)
      set(model --model ${POSEKIT_RBT}/models/${object}/${object}.obj)
      add_test(NAME track_depth_rbt_${object}_reference COMMAND track_depth ${model} ${rbt_frames}
               --init ${POSEKIT_RBT}/init/${object}.json --poses rbt_${object}_reference.txt)
      set_tests_properties(track_depth_rbt_${object}_reference PROPERTIES FIXTURES_SETUP rbt_${object}_reference)
      add_test(NAME track_depth_rbt_${object}_reseeded
               COMMAND Python3::Interpreter ${PROJECT_SOURCE_DIR}/tests/cli/check_reseed.py rbt_${object}_reseeded.csv
                       rbt_${object}_reseeded.txt rbt_${object}_reference.txt 45 54 3 20 -- $<TARGET_FILE:track_depth> ${model}
                       ${rbt_frames} --init-window ${window} --blank-frames 45-54 --poses rbt_${object}_reseeded.txt
                       --csv rbt_${object}_reseeded.csv)
      set_tests_properties(track_depth_rbt_${object}_reseeded PROPERTIES FIXTURES_REQUIRED rbt_${object}_reference)
    endforeach()
    # --init auto: no pose and no window; the model found among the first depth frame's
    # surfaces off its support planes, then every frame within 5 mm / 2 deg of the given-pose
    # run (the cube up to its 24 symmetries).
    foreach(object cube dragon)
      set(symmetry "")
      if(object STREQUAL "cube")
        set(symmetry --cube)
      endif()
      add_test(NAME track_depth_rbt_${object}_auto
               COMMAND Python3::Interpreter ${PROJECT_SOURCE_DIR}/tests/cli/check_reference.py ${symmetry} rbt_${object}_auto.txt
                       rbt_${object}_reference.txt 0 5 2 -- $<TARGET_FILE:track_depth> --model
                       ${POSEKIT_RBT}/models/${object}/${object}.obj ${rbt_frames} --init auto --poses rbt_${object}_auto.txt)
      set_tests_properties(track_depth_rbt_${object}_auto PROPERTIES FIXTURES_REQUIRED rbt_${object}_reference)
    endforeach()
    # Started with no window or pose, then depth frames 45-54 blanked: CAMSHIFT, learnt under
    # the silhouette at the found pose, re-seeds the tracker within 3 frames of the return.
    add_test(NAME track_depth_rbt_dragon_auto_reseeded
             COMMAND Python3::Interpreter ${PROJECT_SOURCE_DIR}/tests/cli/check_reseed.py rbt_dragon_auto_reseeded.csv
                     rbt_dragon_auto_reseeded.txt rbt_dragon_reference.txt 45 54 3 20 -- $<TARGET_FILE:track_depth> --model
                     ${POSEKIT_RBT}/models/dragon/dragon.obj ${rbt_frames} --init auto --blank-frames 45-54
                     --poses rbt_dragon_auto_reseeded.txt --csv rbt_dragon_auto_reseeded.csv)
    set_tests_properties(track_depth_rbt_dragon_auto_reseeded PROPERTIES FIXTURES_REQUIRED rbt_dragon_reference)
    # The particle filter (--particles) from a start 4 cm / 35 deg off the dragon: every frame
    # from 5 on within 5 mm / 2 deg of the given-pose run; the tracker alone stays Lost.
    set(dragon_off --init "0.1752744218989572 0.05385892028935035 0.5147788347428148 -0.9032883686478808 0.09336711219780941 0.38286264389421365 0.16961397741821374")
    set(check_reference Python3::Interpreter ${PROJECT_SOURCE_DIR}/tests/cli/check_reference.py)
    add_test(NAME track_depth_particles_recover_dragon COMMAND ${check_reference} rbt_dragon_particles.txt
             rbt_dragon_reference.txt 5 5 2 -- $<TARGET_FILE:track_depth> --model ${POSEKIT_RBT}/models/dragon/dragon.obj
             ${rbt_frames} ${dragon_off} --particles 100 --poses rbt_dragon_particles.txt)
    add_test(NAME track_depth_without_particles_stays_lost COMMAND ${check_reference} rbt_dragon_no_particles.txt
             rbt_dragon_reference.txt 5 5 2 -- $<TARGET_FILE:track_depth> --model ${POSEKIT_RBT}/models/dragon/dragon.obj
             ${rbt_frames} ${dragon_off} --poses rbt_dragon_no_particles.txt)
    set_tests_properties(track_depth_particles_recover_dragon track_depth_without_particles_stays_lost PROPERTIES
                         FIXTURES_REQUIRED rbt_dragon_reference)
    set_tests_properties(track_depth_without_particles_stays_lost PROPERTIES WILL_FAIL TRUE)
    # The cube and the dragon at once (track_objects, filter/multi_object.hpp): every frame
    # within 8 mm / 3 deg of each object's given-pose track_depth run; with depth frames 45-54
    # blanked, both Lost there, Tracking again within 4 frames of the return (the dragon is
    # Uncertain on frames 55-57, while its filter is still 20-30 deg off), and within the same
    # bounds from frame 59 on.
    set(rbt_objects ${rbt_frames} --model ${POSEKIT_RBT}/models/cube/cube.obj --init ${POSEKIT_RBT}/init/cube.json
        --model ${POSEKIT_RBT}/models/dragon/dragon.obj --init ${POSEKIT_RBT}/init/dragon.json)
    set(check_objects Python3::Interpreter ${PROJECT_SOURCE_DIR}/tests/cli/check_objects.py --from 0 --max-mm 8 --max-deg 3)
    add_test(NAME track_objects_rbt_cube_and_dragon
             COMMAND ${check_objects} --csv rbt_objects.csv --object rbt_objects_cube.txt rbt_cube_reference.txt
                     --object rbt_objects_dragon.txt rbt_dragon_reference.txt -- $<TARGET_FILE:track_objects> ${rbt_objects}
                     --poses rbt_objects_cube.txt --poses rbt_objects_dragon.txt --csv rbt_objects.csv)
    add_test(NAME track_objects_rbt_reacquire
             COMMAND ${check_objects} --blank 45 54 --within 4 --csv rbt_objects_blank.csv
                     --object rbt_objects_blank_cube.txt rbt_cube_reference.txt
                     --object rbt_objects_blank_dragon.txt rbt_dragon_reference.txt -- $<TARGET_FILE:track_objects>
                     ${rbt_objects} --blank-frames 45-54 --poses rbt_objects_blank_cube.txt --poses rbt_objects_blank_dragon.txt
                     --csv rbt_objects_blank.csv)
    # With the colour likelihood as well (--color-weight 0.5) and the same blank depth frames:
    # the blank frames are not Tracking (the cube is followed by its colours, Uncertain; the
    # dragon, Lost), both Tracking again within 3 frames, within 8 mm / 4 deg from frame 58 on
    # (the colour term costs the dragon up to 3.6 deg).
    add_test(NAME track_objects_rbt_reacquire_with_color
             COMMAND ${check_objects} --max-deg 4 --blank 45 54 --within 3 --blank-states LU --csv rbt_objects_color.csv
                     --object rbt_objects_color_cube.txt rbt_cube_reference.txt
                     --object rbt_objects_color_dragon.txt rbt_dragon_reference.txt -- $<TARGET_FILE:track_objects>
                     ${rbt_objects} --color-weight 0.5 --blank-frames 45-54 --poses rbt_objects_color_cube.txt
                     --poses rbt_objects_color_dragon.txt --csv rbt_objects_color.csv)
    set_tests_properties(track_objects_rbt_cube_and_dragon track_objects_rbt_reacquire track_objects_rbt_reacquire_with_color PROPERTIES
                         FIXTURES_REQUIRED "rbt_cube_reference;rbt_dragon_reference")
  endif()
  posekit_cli_error_test(track_depth_bad_particles "--particles: expected a number >= 0" track_depth --model m.obj
                         --depth d_%04d.png --intrinsics "500 500 320 240" --init "0 0 0.5 0 0 0 1" --poses /dev/null
                         --particles -3)
  posekit_cli_error_test(track_depth_needs_a_start "give --init POSE, --init auto or --init-window" track_depth --model m.obj
                         --depth d_%04d.png --intrinsics "500 500 320 240" --poses /dev/null)
  posekit_cli_error_test(track_depth_auto_needs_registered_depth "--init auto needs registered depth" track_depth --model m.obj
                         --depth d_%04d.png --intrinsics "500 500 320 240" --init auto --depth-M-color "0 0 0 0 0 0 1"
                         --poses /dev/null)
  # The castle: a .cao model, a separate depth camera with inverse Brown-Conrady distortion and
  # depth-to-colour extrinsics, overlays through the colour camera.
  set(POSEKIT_CASTLE ${PROJECT_SOURCE_DIR}/../shared/data/visp_castel_rgbd)
  if(EXISTS ${POSEKIT_CASTLE}/chateau.cao)
    add_test(NAME track_depth_castle_runs COMMAND track_depth --model ${POSEKIT_CASTLE}/chateau.cao
             --depth ${POSEKIT_CASTLE}/depth/depth_image_%04d.png --color ${POSEKIT_CASTLE}/images/image_%04d.png
             --depth-scale 0.000124986647 --intrinsics "476.0536193848 476.0534973145 311.4845581055 246.2832336426"
             --depth-distortion "0.165056542 -0.0508309528 0.00435937941 0.00541406544 0.250085592" --inverse-distortion
             --depth-M-color ${POSEKIT_CASTLE}/depth_M_color.txt
             --color-intrinsics "615.1674804688 615.1675415039 312.1889953613 243.4373779297"
             --init ${POSEKIT_CASTLE}/chateau.0.pos --first 0 --last 2 --poses track_depth_castle.txt
             --overlay ${CMAKE_CURRENT_BINARY_DIR} --every 2)
    posekit_cli_error_test(track_depth_inverse_needs_coefficients "needs --depth-distortion" track_depth
                           --model ${POSEKIT_CASTLE}/chateau.cao --depth ${POSEKIT_CASTLE}/depth/depth_image_%04d.png
                           --intrinsics "476 476 311 246" --inverse-distortion --init ${POSEKIT_CASTLE}/chateau.0.pos --poses /dev/null)
  endif()
endif()

# track_objects: several models at once by particle filters sharing each frame's preparation
# (filter/multi_object.hpp).
add_executable(track_objects track_objects.cpp)
target_include_directories(track_objects SYSTEM PRIVATE ${STB_INCLUDE_DIR})
target_link_libraries(track_objects PRIVATE posekit::posekit posekit_image_io CLI11::CLI11 nlohmann_json::nlohmann_json
                      tinyobjloader::tinyobjloader ${STB_LIBRARY} posekit_warnings)
if(POSEKIT_BUILD_TESTS)
  posekit_cli_error_test(track_objects_missing_model "no_such_model.obj" track_objects --model no_such_model.obj
                         --init "0 0 0.5 0 0 0 1" --poses /dev/null --depth d_%04d.png --intrinsics "500 500 320 240")
  posekit_cli_error_test(track_objects_bad_particles "--particles: Value 0 not in range" track_objects --model a.obj
                         --init "0 0 0.5 0 0 0 1" --poses a.txt --depth d_%04d.png --intrinsics "500 500 320 240" --particles 0)
  posekit_cli_error_test(track_objects_color_weight_needs_color "--color-weight needs --color" track_objects
                         --model a.obj --init "0 0 0.5 0 0 0 1" --poses a.txt --depth d_%04d.png
                         --intrinsics "500 500 320 240" --color-weight 0.5)
  posekit_cli_error_test(track_objects_one_init_per_model "once per --model" track_objects --model a.obj --model b.obj
                         --init "0 0 0.5 0 0 0 1" --poses a.txt --poses b.txt --depth d_%04d.png --intrinsics "500 500 320 240")
endif()

# track_rgbd: edges, dense depth and texture in one robust solve (track/tracker.hpp).
add_executable(track_rgbd track_rgbd.cpp)
target_include_directories(track_rgbd SYSTEM PRIVATE ${STB_INCLUDE_DIR})
target_link_libraries(track_rgbd PRIVATE posekit::posekit posekit_image_io posekit_features CLI11::CLI11 nlohmann_json::nlohmann_json tinyobjloader::tinyobjloader
                      ${STB_LIBRARY} posekit_warnings)
if(POSEKIT_BUILD_TESTS)
  posekit_cli_error_test(track_rgbd_missing_model "no_such_model.cao" track_rgbd --model no_such_model.cao
                         --color c_%04d.png --depth d_%04d.png --intrinsics "500 500 320 240" --init "0 0 0.5 0 0 0 1" --poses /dev/null)
  posekit_cli_error_test(track_rgbd_bad_modality "not \"colour\"" track_rgbd --model no_such_model.cao --color c_%04d.png
                         --intrinsics "500 500 320 240" --modalities edges,colour --init "0 0 0.5 0 0 0 1" --poses /dev/null)
  posekit_cli_error_test(track_rgbd_depth_needs_pattern "needs --depth" track_rgbd --model no_such_model.cao --color c_%04d.png
                         --intrinsics "500 500 320 240" --modalities edges,depth --init "0 0 0.5 0 0 0 1" --poses /dev/null)
  posekit_cli_error_test(track_rgbd_bad_intrinsics "--depth-intrinsics \"600 0 320 240\"" track_rgbd --model no_such_model.cao
                         --color c_%04d.png --depth d_%04d.png --intrinsics "500 500 320 240" --depth-intrinsics "600 0 320 240"
                         --init "0 0 0.5 0 0 0 1" --poses /dev/null)
  set(POSEKIT_TEABOX_RGBD ${PROJECT_SOURCE_DIR}/../shared/data/visp_teabox_blender)
  if(EXISTS ${POSEKIT_TEABOX_RGBD}/model/teabox/teabox.cao)
    set(POSEKIT_TEABOX_RGBD_ARGS --model ${POSEKIT_TEABOX_RGBD}/model/teabox/teabox.cao
        --color ${POSEKIT_TEABOX_RGBD}/color/%04d_L.jpg --intrinsics "700 700 319.5 239.5"
        --depth ${POSEKIT_TEABOX_RGBD}/depth_png/depth_%04d.png --depth-scale 0.0001
        --depth-intrinsics "600 600 319.5 239.5" --init ${POSEKIT_TEABOX_RGBD}/ground-truth/Camera_L_0001.txt --first 1)
    # A depth_M_color that is not a pose (non-finite): refused, naming the flag.
    posekit_cli_error_test(track_rgbd_bad_extrinsics "--depth-M-color" track_rgbd ${POSEKIT_TEABOX_RGBD_ARGS}
                           --depth-M-color "nan 0 0 0 0 0 1" --last 2 --poses /dev/null)
    add_test(NAME track_rgbd_teabox_runs COMMAND track_rgbd ${POSEKIT_TEABOX_RGBD_ARGS}
             --depth-M-color ${POSEKIT_TEABOX_RGBD}/depth_M_color.txt --last 6 --modalities edges,depth,texture
             --poses track_rgbd_teabox.txt --csv track_rgbd_teabox.csv --overlay ${CMAKE_CURRENT_BINARY_DIR} --every 5)
  endif()
endif()

# Re-initialisation (--redetect, io/redetect.hpp): the rendered tea box with frames 21-30
# blanked (the box turns 19 deg and moves 27 mm meanwhile); every frame from 36 on must be
# within 1 deg / 5 mm of the exact ground truth. Without --redetect the same check fails.
set(POSEKIT_TEABOX_RGBD ${PROJECT_SOURCE_DIR}/../shared/data/visp_teabox_blender)
if(POSEKIT_BUILD_TESTS AND POSEKIT_HAVE_ORB AND EXISTS ${POSEKIT_TEABOX_RGBD}/model/teabox/teabox.cao)
  find_package(Python3 REQUIRED COMPONENTS Interpreter)
  set(check ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/tests/cli/check_poses.py)
  set(truth ${POSEKIT_TEABOX_RGBD}/ground-truth/Camera_L_%04d.txt)
  set(colour --model ${POSEKIT_TEABOX_RGBD}/model/teabox/teabox.cao --intrinsics "700 700 319.5 239.5"
      --init ${POSEKIT_TEABOX_RGBD}/ground-truth/Camera_L_0001.txt --first 1 --last 49 --blank-frames 21-30)
  set(depth --depth ${POSEKIT_TEABOX_RGBD}/depth_png/depth_%04d.png --depth-scale 0.000116446 --depth-offset -0.072674
      --depth-M-color ${POSEKIT_TEABOX_RGBD}/depth_M_color.txt)
  add_test(NAME track_edges_redetect_teabox COMMAND ${check} redetect_edges.txt ${truth} 36 1 5 -- $<TARGET_FILE:track_edges>
           ${colour} --frames ${POSEKIT_TEABOX_RGBD}/color/%04d_L.jpg --redetect --poses redetect_edges.txt)
  add_test(NAME track_edges_without_redetect_stays_lost COMMAND ${check} lost_edges.txt ${truth} 36 1 5 --
           $<TARGET_FILE:track_edges> ${colour} --frames ${POSEKIT_TEABOX_RGBD}/color/%04d_L.jpg --poses lost_edges.txt)
  set_tests_properties(track_edges_without_redetect_stays_lost PROPERTIES WILL_FAIL TRUE)
  # Keyframes saved from frames 1-20 start a second run at frame 21 with no --init.
  add_test(NAME track_edges_save_keyframes COMMAND track_edges --model ${POSEKIT_TEABOX_RGBD}/model/teabox/teabox.cao
           --intrinsics "700 700 319.5 239.5" --init ${POSEKIT_TEABOX_RGBD}/ground-truth/Camera_L_0001.txt --first 1 --last 20
           --frames ${POSEKIT_TEABOX_RGBD}/color/%04d_L.jpg --poses saved_keyframes_poses.txt --save-keyframes teabox_keyframes.txt)
  set_tests_properties(track_edges_save_keyframes PROPERTIES FIXTURES_SETUP teabox_keyframes)
  add_test(NAME track_edges_starts_from_keyframes COMMAND ${check} from_keyframes.txt ${truth} 21 1 5 --
           $<TARGET_FILE:track_edges> --model ${POSEKIT_TEABOX_RGBD}/model/teabox/teabox.cao --intrinsics "700 700 319.5 239.5"
           --frames ${POSEKIT_TEABOX_RGBD}/color/%04d_L.jpg --first 21 --last 49 --keyframes teabox_keyframes.txt
           --poses from_keyframes.txt)
  set_tests_properties(track_edges_starts_from_keyframes PROPERTIES FIXTURES_REQUIRED teabox_keyframes)
  add_test(NAME track_rgbd_redetect_teabox COMMAND ${check} redetect_rgbd.txt ${truth} 36 1 5 -- $<TARGET_FILE:track_rgbd>
           ${colour} --color ${POSEKIT_TEABOX_RGBD}/color/%04d_L.jpg ${depth} --depth-intrinsics "600 600 319.5 239.5"
           --modalities edges,depth --redetect --poses redetect_rgbd.txt)
  add_test(NAME track_depth_redetect_teabox COMMAND ${check} redetect_depth.txt ${truth} 36 1 5 -- $<TARGET_FILE:track_depth>
           --model ${POSEKIT_TEABOX_RGBD}/model/teabox/teabox.cao --intrinsics "600 600 319.5 239.5"
           --color-intrinsics "700 700 319.5 239.5" --init ${POSEKIT_TEABOX_RGBD}/ground-truth/Camera_L_0001.txt
           --first 1 --last 49 --blank-frames 21-30 --color ${POSEKIT_TEABOX_RGBD}/color/%04d_L.jpg ${depth}
           --redetect --poses redetect_depth.txt)
endif()

# The Kalman filter as track_rgbd's motion model (--motion kalman): through frames 21-30 blanked
# its prediction carries on, and from frame 31 every frame is within 1 deg / 5 mm of the truth
# (with constant velocity, which stops at a loss, frame 31 is 12 deg and 9 mm off).
if(POSEKIT_BUILD_TESTS AND EXISTS ${POSEKIT_TEABOX_RGBD}/model/teabox/teabox.cao)
  find_package(Python3 REQUIRED COMPONENTS Interpreter)
  add_test(NAME track_rgbd_kalman_bridges_blank_frames
           COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/tests/cli/check_poses.py kalman_rgbd.txt
                   ${POSEKIT_TEABOX_RGBD}/ground-truth/Camera_L_%04d.txt 31 1 5 -- $<TARGET_FILE:track_rgbd>
                   --model ${POSEKIT_TEABOX_RGBD}/model/teabox/teabox.cao --intrinsics "700 700 319.5 239.5"
                   --init ${POSEKIT_TEABOX_RGBD}/ground-truth/Camera_L_0001.txt --first 1 --last 49 --blank-frames 21-30
                   --color ${POSEKIT_TEABOX_RGBD}/color/%04d_L.jpg --depth ${POSEKIT_TEABOX_RGBD}/depth_png/depth_%04d.png
                   --depth-scale 0.000116446 --depth-offset -0.072674 --depth-M-color ${POSEKIT_TEABOX_RGBD}/depth_M_color.txt
                   --depth-intrinsics "600 600 319.5 239.5" --modalities edges,depth --motion kalman --poses kalman_rgbd.txt)
endif()

# The particle filter with the edge likelihood (--particles 1000, filter/particle_tracker.hpp):
# the same blanked frames 21-30 are Lost (the pose kept), and every frame from 36 on is within
# 1 deg / 5 mm of the exact ground truth (docs/filter.md).
if(POSEKIT_BUILD_TESTS AND EXISTS ${POSEKIT_TEABOX_RGBD}/model/teabox/teabox.cao)
  find_package(Python3 REQUIRED COMPONENTS Interpreter)
  add_test(NAME track_edges_particles_reacquire_teabox
           COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/tests/cli/check_poses.py particles_edges.txt
                   ${POSEKIT_TEABOX_RGBD}/ground-truth/Camera_L_%04d.txt 36 1 5 particles_edges.csv 21 30 --
                   $<TARGET_FILE:track_edges> --model ${POSEKIT_TEABOX_RGBD}/model/teabox/teabox.cao
                   --intrinsics "700 700 319.5 239.5" --init ${POSEKIT_TEABOX_RGBD}/ground-truth/Camera_L_0001.txt
                   --first 1 --last 49 --blank-frames 21-30 --frames ${POSEKIT_TEABOX_RGBD}/color/%04d_L.jpg
                   --particles 1000 --poses particles_edges.txt --csv particles_edges.csv)
  # The same with track_rgbd: edges and the depth camera's depth, both blanked.
  add_test(NAME track_rgbd_particles_reacquire_teabox
           COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/tests/cli/check_poses.py particles_rgbd.txt
                   ${POSEKIT_TEABOX_RGBD}/ground-truth/Camera_L_%04d.txt 36 1 5 particles_rgbd.csv 21 30 --
                   $<TARGET_FILE:track_rgbd> --model ${POSEKIT_TEABOX_RGBD}/model/teabox/teabox.cao
                   --intrinsics "700 700 319.5 239.5" --init ${POSEKIT_TEABOX_RGBD}/ground-truth/Camera_L_0001.txt
                   --first 1 --last 49 --blank-frames 21-30 --color ${POSEKIT_TEABOX_RGBD}/color/%04d_L.jpg
                   --depth ${POSEKIT_TEABOX_RGBD}/depth_png/depth_%04d.png --depth-scale 0.000116446 --depth-offset -0.072674
                   --depth-M-color ${POSEKIT_TEABOX_RGBD}/depth_M_color.txt --depth-intrinsics "600 600 319.5 239.5"
                   --modalities edges,depth --particles 1000 --poses particles_rgbd.txt --csv particles_rgbd.csv)
endif()

# track_color: CAMSHIFT on a colour histogram through a video, from a start window (docs/track2d.md).
add_executable(track_color track_color.cpp)
target_include_directories(track_color SYSTEM PRIVATE ${STB_INCLUDE_DIR})
target_link_libraries(track_color PRIVATE posekit::posekit posekit_image_io CLI11::CLI11 ${STB_LIBRARY} posekit_warnings)
if(POSEKIT_BUILD_TESTS)
  # The rbt cube's colours, 10 frames blanked: Lost on them, found again by the whole-frame search.
  set(POSEKIT_RBT_COLOR ${PROJECT_SOURCE_DIR}/../shared/data/visp_rbt_rgbd_sequence/color)
  if(EXISTS ${POSEKIT_RBT_COLOR}/color_image_0000.jpg)
    find_package(Python3 REQUIRED COMPONENTS Interpreter)
    add_test(NAME track_color_rbt_cube_reacquired
             COMMAND Python3::Interpreter ${PROJECT_SOURCE_DIR}/tests/cli/check_windows.py color_windows.txt 40 49 --
                     $<TARGET_FILE:track_color> --frames ${POSEKIT_RBT_COLOR}/color_image_%04d.jpg --window "195 243 148 128"
                     --blank-frames 40-49 --windows color_windows.txt)
    # With the registered depth (track2d/rgbd_window.hpp): the window's centre within 10 px of the
    # projected silhouette's centroid at track_depth's poses on at least 95 % of the frames.
    foreach(case "cube;195 243 148 128" "dragon;449 278 134 100")
      list(GET case 0 object)
      list(GET case 1 window)
      add_test(NAME track_color_rbt_${object}_rgbd
               COMMAND Python3::Interpreter ${PROJECT_SOURCE_DIR}/scripts/track2d_rbt.py score ${object}
                       rbt_${object}_rgbd_windows.txt --poses rbt_${object}_reference.txt --require 0.95 --
                       $<TARGET_FILE:track_color> --frames ${POSEKIT_RBT_COLOR}/color_image_%04d.jpg --window "${window}"
                       --depth ${POSEKIT_RBT_COLOR}/../depth/depth_image_%04d.png --depth-scale 0.001
                       --intrinsics "607.178466796875 607.2342529296875 321.39129638671875 241.91822814941406"
                       --windows rbt_${object}_rgbd_windows.txt)
      set_tests_properties(track_color_rbt_${object}_rgbd PROPERTIES FIXTURES_REQUIRED rbt_${object}_reference)
    endforeach()
  else()
    message(STATUS "posekit: ../shared/data/visp_rbt_rgbd_sequence is absent: track_color_rbt_cube_reacquired is not run")
  endif()
endif()

# The command-line contract of every tool (tests/cli/test_cli.py): each bounded flag out of
# range exits 2 with one line naming the flag; each input file missing, empty, truncated or of
# the wrong kind exits 1 naming the file; --help ends with the exit statuses.
if(POSEKIT_BUILD_TESTS)
  find_package(Python3 REQUIRED COMPONENTS Interpreter)
  foreach(tool icp_register track_edges track_depth track_rgbd track_color depth_demo pnp_demo)
    add_test(NAME cli_contract_${tool}
             COMMAND Python3::Interpreter ${PROJECT_SOURCE_DIR}/tests/cli/test_cli.py $<TARGET_FILE_DIR:${tool}> ${tool})
  endforeach()
endif()
