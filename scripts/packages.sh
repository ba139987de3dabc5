# The Debian packages each job needs (sourced by demo.sh and test.sh).
POSEKIT_BUILD_PACKAGES=(g++ cmake make libeigen3-dev libnanoflann-dev)
POSEKIT_EXAMPLE_PACKAGES=(libstb-dev libcli11-dev nlohmann-json3-dev liblzf-dev libtinyobjloader-dev)
POSEKIT_TEST_PACKAGES=(catch2 libbenchmark-dev clang-format python3)
