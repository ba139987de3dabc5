// libFuzzer target: the examples' PLY point-cloud reader (examples/io/point_cloud_io.hpp) on
// any bytes: ASCII and binary PLY of both endians, with list properties and other elements.
#include "../examples/io/point_cloud_io.hpp"

#include <cstdint>
#include <sstream>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  std::string magic;
  if (!std::getline(in, magic) || magic.rfind("ply", 0) != 0) return 0;
  posekit_examples::PointCloudFile<float> cloud;
  std::string error;
  posekit_examples::detail::read_ply(in, "fuzz.ply", cloud, error);
  return 0;
}
