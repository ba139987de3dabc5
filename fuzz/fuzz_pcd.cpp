// libFuzzer target: the examples' PCD reader (examples/io/point_cloud_io.hpp) on any bytes:
// DATA ascii, binary and binary_compressed (LZF); the first byte's low bit says whether invalid
// points are kept (the organised layout).
#include "../examples/io/point_cloud_io.hpp"

#include <cstdint>
#include <sstream>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  std::istringstream in(std::string(reinterpret_cast<const char*>(data) + 1, size - 1));
  posekit_examples::PointCloudFile<float> cloud;
  std::string error;
  posekit_examples::detail::read_pcd(in, "fuzz.pcd", cloud, error, (data[0] & 1) != 0);
  return 0;
}
