// libFuzzer target: the examples' pose and intrinsics parsers (examples/io/rgbd_io.hpp) on
// any text: a 4x4 JSON matrix, a ViSP .pos, 7 or 16 numbers; "fx fy cx cy".
#include "../examples/io/rgbd_io.hpp"

#include <cstdint>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  posekit::Isometry3<double> T;
  std::string error;
  posekit_examples::parse_pose_text(text, "fuzz", T, error);
  double fx, fy, cx, cy;
  posekit_examples::parse_intrinsics(text, fx, fy, cx, cy);
  return 0;
}
