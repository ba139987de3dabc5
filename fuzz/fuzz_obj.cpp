// libFuzzer target: the examples' OBJ reader (examples/io/mesh_io.hpp, tinyobjloader with
// triangulation) on any text.
#include "../examples/io/mesh_io.hpp"

#include <cstdint>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  posekit::render::Mesh<float> mesh;
  std::string error;
  posekit_examples::parse_obj(text, "fuzz.obj", mesh, error);
  return 0;
}
