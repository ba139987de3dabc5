// libFuzzer target: the examples' PLY mesh reader (examples/io/mesh_io.hpp) on any bytes.
#include "../examples/io/mesh_io.hpp"

#include <cstdint>
#include <sstream>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  posekit::render::Mesh<float> mesh;
  std::string error;
  posekit_examples::read_ply_mesh(in, "fuzz.ply", mesh, error);
  return 0;
}
