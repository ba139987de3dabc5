#pragma once
// Limits the examples' readers hold a file's header to, so a hostile or corrupt file cannot
// make them allocate or loop without bound; each refusal names the file and the limit.

#include <algorithm>
#include <cstddef>
#include <fstream>
#include <istream>
#include <limits>
#include <string>

namespace posekit_examples {

/// Items per element (points, vertices, faces) a header may declare.
inline constexpr std::size_t kMaxItems = std::size_t(1) << 28;
/// Values per PLY list or per PCD field (COUNT) a header may declare.
inline constexpr std::size_t kMaxListLength = std::size_t(1) << 16;

/// Pixels (width x height) an image may hold: 8192 x 8192.
inline constexpr std::size_t kMaxPixels = std::size_t(1) << 26;
/// Bytes of an encoded image file, and of a model file (OBJ).
inline constexpr std::size_t kMaxImageBytes = std::size_t(1) << 28;
inline constexpr std::size_t kMaxModelBytes = std::size_t(1) << 30;
/// Frames a TUM RGB-D list may name.
inline constexpr std::size_t kMaxFrames = std::size_t(1) << 24;

namespace detail {
/// Bytes left in `in` from its position: 0 at its end (a header whose last line has no
/// newline ends the stream, and tellg() then fails), SIZE_MAX when it cannot seek.
inline std::size_t bytes_left(std::istream& in) {
  if (in.eof()) return 0;
  const std::streampos at = in.tellg();
  if (at < 0) return std::numeric_limits<std::size_t>::max();
  in.seekg(0, std::ios::end);
  const std::streampos end = in.tellg();
  in.seekg(at);
  return end >= at ? static_cast<std::size_t>(end - at) : 0;
}

/// Items to reserve for a declared count (the file may still be shorter than it says).
inline std::size_t reserve_for(std::size_t declared) { return std::min<std::size_t>(declared, std::size_t(1) << 20); }
}  // namespace detail

/// What read_bounded found.
enum class ReadResult { Ok, CannotOpen, TooLarge };

/// The whole of `path` into `bytes`, read in 64 KiB pieces so a short file costs what it holds;
/// TooLarge (and `bytes` cleared) past max_bytes.
inline ReadResult read_bounded(const std::string& path, std::size_t max_bytes, std::string& bytes) {
  bytes.clear();
  std::ifstream in(path, std::ios::binary);
  if (!in) return ReadResult::CannotOpen;
  char piece[1 << 16];
  while (in.read(piece, sizeof piece) || in.gcount() > 0) {
    if (bytes.size() + static_cast<std::size_t>(in.gcount()) > max_bytes) {
      bytes.clear();
      return ReadResult::TooLarge;
    }
    bytes.append(piece, static_cast<std::size_t>(in.gcount()));
  }
  return ReadResult::Ok;
}

/// "N MiB" (or "N bytes" below one MiB) for a limit in a message.
inline std::string size_text(std::size_t bytes) {
  return bytes >= (std::size_t(1) << 20) ? std::to_string(bytes >> 20) + " MiB" : std::to_string(bytes) + " bytes";
}

}  // namespace posekit_examples
