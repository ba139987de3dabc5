// libFuzzer target: the examples' ViSP .cao reader (examples/io/cao_io.hpp) on any bytes,
// through a file of this process's own (load() resolves relative to it): points, lines,
// faces from lines or points, cylinders, circles, free lines.
#include "../examples/io/cao_io.hpp"

#include <unistd.h>

#include <cstdint>
#include <fstream>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  // In memory (/dev/shm) where the system has it: a file is written for every input.
  static const std::string path =
      std::string(access("/dev/shm", W_OK) == 0 ? "/dev/shm" : "/tmp") + "/posekit_fuzz_cao_" + std::to_string(getpid()) + ".cao";
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  posekit::render::Mesh<float> mesh;
  posekit_examples::CaoInfo info;
  std::vector<posekit::edge::ModelLine<float>> free_lines;
  std::string error;
  posekit_examples::read_cao(path, mesh, error, &info, &free_lines);
  return 0;
}
