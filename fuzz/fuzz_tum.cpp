// libFuzzer target: the TUM RGB-D list reader and association (examples/io/rgbd_io.hpp) and
// the frame-pattern check and formatting, on any text: the bytes before the first NUL are
// depth.txt, those after it rgb.txt; the first line doubles as a frame pattern.
#include "../examples/io/rgbd_io.hpp"

#include <cstdint>
#include <sstream>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const std::size_t split = text.find('\0');
  std::istringstream depth_in(text.substr(0, split));
  std::istringstream rgb_in(split == std::string::npos ? std::string() : text.substr(split + 1));
  posekit_examples::TumList depth, rgb;
  std::string error;
  const bool ok_depth = posekit_examples::parse_tum_list(depth_in, "depth.txt", "dir", depth, error);
  const bool ok_rgb = posekit_examples::parse_tum_list(rgb_in, "rgb.txt", "dir", rgb, error);
  if (ok_depth && ok_rgb) posekit_examples::associate_tum(depth, rgb);
  const std::string pattern = text.substr(0, text.find_first_of("\n", 0));
  if (posekit_examples::valid_pattern(pattern)) posekit_examples::format_frame(pattern, int(size) - 2048);
  return 0;
}
