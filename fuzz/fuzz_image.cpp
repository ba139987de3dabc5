// libFuzzer target: the examples' image decoders (examples/io/rgbd_io.hpp, stb_image behind
// posekit's header check and kMaxPixels bound) on any bytes: PNG (8- and 16-bit), JPG, PGM/PPM.
// The first byte picks the decoder (depth, colour or grey), the rest is the file.
#include "../examples/io/rgbd_io.hpp"

#include <cstdint>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const unsigned char* file = data + 1;
  const std::size_t bytes = size - 1;
  std::string error;
  switch (data[0] % 3) {
    case 0: {
      posekit::Image<float> depth;
      posekit_examples::decode_depth(file, bytes, "fuzz.png", 0.001f, depth, error);
      break;
    }
    case 1: {
      std::vector<unsigned char> rgb;
      int width = 0, height = 0;
      posekit_examples::decode_rgb(file, bytes, "fuzz.jpg", rgb, width, height, error);
      break;
    }
    default: {
      posekit::Image<std::uint8_t> grey;
      posekit_examples::decode_grey(file, bytes, "fuzz.pgm", grey, error);
      break;
    }
  }
  return 0;
}
