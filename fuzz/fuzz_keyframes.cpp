// libFuzzer target: the keyframe file reader (examples/io/keyframes_io.hpp) on any text; what
// it accepts must be within its limits, every keyframe with points and one descriptor each.
#include "../examples/io/keyframes_io.hpp"

#include <cstdint>
#include <cstdlib>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  std::vector<posekit_examples::KeyframeRecord> records;
  std::string error;
  if (!posekit_examples::parse_keyframes(text, "fuzz", records, error)) return 0;
  std::size_t points = 0;
  for (const auto& r : records) {
    if (r.points.size() != r.descriptors.size() || r.points.empty()) std::abort();
    points += r.points.size();
  }
  if (records.empty() || records.size() > posekit_examples::kMaxKeyframes || points == 0) std::abort();
  return 0;
}
