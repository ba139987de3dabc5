# The Debian packages each job needs (sourced by demo.sh and test.sh).
POSEKIT_BUILD_PACKAGES=(g++ cmake make libeigen3-dev libnanoflann-dev)
POSEKIT_EXAMPLE_PACKAGES=(libstb-dev libpng-dev libjpeg62-turbo-dev libcli11-dev nlohmann-json3-dev liblzf-dev libtinyobjloader-dev)
POSEKIT_TEST_PACKAGES=(catch2 libbenchmark-dev clang-format python3)
# The sanitizer pass is built by Clang (with its OpenMP runtime, so the thread-count tests run
# two threads there too).
POSEKIT_SANITIZE_PACKAGES=(clang libclang-rt-14-dev libomp-14-dev)
# OpenCV's ORB for the tracking tools' --redetect (optional for the build; the test command
# installs it so the re-initialisation tests run).
POSEKIT_DETECTOR_PACKAGES=(libopencv-features2d-dev)
