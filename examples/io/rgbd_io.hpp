#pragma once
// RGB-D frame and pose reading for the examples and data tests (the library does no I/O):
// 16-bit depth PNGs and colour JPG/PNG through stb_image (Debian's libstb), printf patterns,
// TUM RGB-D folders (rgb.txt / depth.txt associated by timestamp), and poses as a 4x4 JSON
// array (row-major cMo), a ViSP .pos file (tx ty tz theta-u) or "tx ty tz qx qy qz qw".
// Errors name the file and the problem.

#include "limits.hpp"

#include <posekit/core/image.hpp>
#include <posekit/core/types.hpp>

#include <nlohmann/json.hpp>
#include <stb/stb_image.h>

#include <cctype>
#include <cmath>
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace posekit_examples {

/// pattern with its single printf integer conversion (e.g. %04d) replaced by k; the pattern
/// must pass valid_pattern (below), whose width bound (999) the buffer holds.
inline std::string format_frame(const std::string& pattern, int k) {
  std::vector<char> buffer(pattern.size() + 1024);
  std::snprintf(buffer.data(), buffer.size(), pattern.c_str(), k);
  return std::string(buffer.data());
}

/// True when `pattern` has exactly one integer conversion (d, i or u, with flags and a width
/// of at most 3 characters, as in %04d) and no other, so snprintf is safe and the name short.
inline bool valid_pattern(const std::string& pattern) {
  int conversions = 0;
  for (std::size_t i = 0; i < pattern.size(); ++i) {
    if (pattern[i] != '%') continue;
    if (i + 1 < pattern.size() && pattern[i + 1] == '%') {
      ++i;
      continue;
    }
    std::size_t j = i + 1;
    while (j < pattern.size() && (std::isdigit(static_cast<unsigned char>(pattern[j])) || pattern[j] == '-')) ++j;
    if (j - i - 1 > 3) return false;
    if (j >= pattern.size() || (pattern[j] != 'd' && pattern[j] != 'i' && pattern[j] != 'u')) return false;
    ++conversions;
    i = j;
  }
  return conversions == 1;
}

namespace detail {
/// The bytes of `path` (at most kMaxImageBytes); false with `error` naming the file otherwise.
inline bool read_image_bytes(const std::string& path, const char* what, std::string& bytes, std::string& error) {
  switch (read_bounded(path, kMaxImageBytes, bytes)) {
    case ReadResult::CannotOpen: error = path + ": cannot open the " + std::string(what); return false;
    case ReadResult::TooLarge:
      error = path + ": the " + std::string(what) + " is larger than " + size_text(kMaxImageBytes);
      return false;
    case ReadResult::Ok: return true;
  }
  return false;
}

/// True when every Huffman table (DHT segment) of a JPEG, in its header and between the scans
/// of a progressive one, holds at most 256 codes and the tables fill their segment exactly. stb_image 2.27 copies a
/// table's codes into a 256-byte array without that check (a heap overflow), so posekit checks
/// it first. Segments are walked by their lengths as stb walks them (bytes between segments
/// skipped); entropy-coded data is skipped to the next marker that is neither a stuffed 0xFF00
/// nor a restart marker.
inline bool jpeg_tables_ok(const unsigned char* data, std::size_t size) {
  std::size_t i = 2;  // after SOI
  while (i + 1 < size) {
    if (data[i] != 0xFF) {  // padding between segments, which stb skips byte by byte
      ++i;
      continue;
    }
    while (i + 1 < size && data[i + 1] == 0xFF) ++i;  // fill bytes
    if (i + 1 >= size) return true;
    const unsigned marker = data[i + 1];
    i += 2;
    if (marker == 0xD9) return true;                                     // EOI
    if (marker == 0x01 || (marker >= 0xD0 && marker <= 0xD7)) continue;  // TEM, RSTn: no length
    if (i + 2 > size) return true;                                       // truncated: stb refuses it itself
    const std::size_t length = (std::size_t(data[i]) << 8) | data[i + 1];
    if (length < 2) return true;
    if (marker == 0xC4) {  // stb reads each table whole, past the segment or file end (as zeros)
      std::size_t t = i + 2;
      while (t < i + length) {
        std::size_t codes = 0;
        for (std::size_t k = 1; k <= 16 && t + k < size; ++k) codes += data[t + k];
        if (codes > 256) return false;
        t += 17 + codes;
      }
      if (t != i + length) return false;  // stb refuses this too, after reading past the segment
    }
    i += length;
    if (marker == 0xDA)  // a scan: its entropy-coded data runs to the next real marker
      while (i + 1 < size && !(data[i] == 0xFF && data[i + 1] != 0 && !(data[i + 1] >= 0xD0 && data[i + 1] <= 0xD7))) ++i;
  }
  return true;
}

/// True when every PNG chunk up to IEND declares no more bytes than the file holds after it.
/// stb_image 2.27 allocates an IDAT buffer of the declared length before reading it (2 GiB for
/// a 60-byte file).
inline bool png_chunks_ok(const unsigned char* data, std::size_t size) {
  for (std::size_t i = 8; i + 8 <= size;) {  // after the signature: length, type, data, CRC
    const std::size_t length = (std::size_t(data[i]) << 24) | (std::size_t(data[i + 1]) << 16) | (std::size_t(data[i + 2]) << 8) |
                               std::size_t(data[i + 3]);
    if (length > size - i - 8) return false;
    if (std::memcmp(data + i + 4, "IEND", 4) == 0) return true;
    i += 12 + length;
  }
  return true;  // truncated before IEND: stb refuses it itself
}

/// Pixels a JPEG byte can code at most: a JPEG's first DC scan spends at least one bit on each
/// 8 x 8 block of its first component, so a file of n bytes holds at most 512 n pixels.
inline constexpr std::size_t kJpegPixelsPerByte = 512;

/// True when a binary PGM/PPM header's width, height and maximum value have at most 9 digits
/// each (stb_image 2.27 accumulates them in an int without an overflow check).
inline bool pnm_header_ok(const unsigned char* data, std::size_t size) {
  std::size_t i = 2;  // after P5 / P6
  for (int number = 0; number < 3; ++number) {
    while (i < size && (std::isspace(data[i]) || data[i] == '#'))
      if (data[i] == '#')
        while (i < size && data[i] != '\n' && data[i] != '\r') ++i;
      else
        ++i;
    std::size_t digits = 0;
    for (; i < size && std::isdigit(data[i]); ++i) ++digits;
    if (digits > 9) return false;
  }
  return true;
}

/// Checks an encoded image's header before stb decodes it into `components` channels: false
/// (with `error` naming the file) unless it is a PNG, a JPEG or a binary PGM/PPM (P5/P6; stb's
/// other formats are refused) that stb can read, of at most kMaxPixels pixels, whose size the
/// file can hold. 16-bit PGM/PPM files are refused: stb_image 2.27 reads their samples
/// little-endian (the format is big-endian) and converts their channels as 8-bit data,
/// returning a buffer half the size it reports.
inline bool check_image_header(const unsigned char* data, std::size_t size, const std::string& path, const char* what,
                               std::string& error) {
  const auto starts = [&](const char* magic, std::size_t n) { return size >= n && std::memcmp(data, magic, n) == 0; };
  const bool pnm = starts("P5", 2) || starts("P6", 2);
  if (size == 0) {
    error = path + ": the " + what + " is an empty file";
    return false;
  }
  if (!starts("\x89PNG", 4) && !starts("\xFF\xD8", 2) && !pnm) {
    error = path + ": the " + what + " is not a PNG, JPEG or binary PGM/PPM file";
    return false;
  }
  if (starts("\xFF\xD8", 2) && !jpeg_tables_ok(data, size)) {
    error = path + ": the " + what + " is a corrupt JPEG (a Huffman table of more than 256 codes or not filling its segment)";
    return false;
  }
  if (starts("\x89PNG", 4) && !png_chunks_ok(data, size)) {
    error = path + ": the " + what + " is a truncated PNG (a chunk declares more bytes than the file holds)";
    return false;
  }
  if (pnm && !pnm_header_ok(data, size)) {
    error = path + ": the " + what + " is a corrupt PGM/PPM (a header number of more than 9 digits)";
    return false;
  }
  int w = 0, h = 0, channels = 0;
  if (size > kMaxImageBytes || !stbi_info_from_memory(data, static_cast<int>(size), &w, &h, &channels)) {
    error = path + ": cannot read the " + what + " (" + (stbi_failure_reason() ? stbi_failure_reason() : "unknown") + ")";
    return false;
  }
  if (w <= 0 || h <= 0 || std::size_t(w) * std::size_t(h) > kMaxPixels) {
    error = path + ": the " + what + " is " + std::to_string(w) + " x " + std::to_string(h) + " pixels, more than the " +
            std::to_string(kMaxPixels) + " a frame may hold";
    return false;
  }
  // Short files that declare large images: stb would decode their missing data as zeros (JPEG) or
  // convert a mostly unread buffer (PNM), so the work is bounded by the bytes the file holds.
  const std::size_t pixels = std::size_t(w) * std::size_t(h);
  const bool wide = stbi_is_16_bit_from_memory(data, static_cast<int>(size)) != 0;
  if ((pnm && pixels * std::size_t(channels) * (wide ? 2 : 1) > size) ||
      (starts("\xFF\xD8", 2) && pixels > kJpegPixelsPerByte * size + 65536)) {
    error = path + ": the " + what + " is truncated (" + std::to_string(w) + " x " + std::to_string(h) +
            " pixels cannot be held in " + std::to_string(size) + " bytes)";
    return false;
  }
  if (pnm && wide) {
    error = path + ": the " + what + " is a 16-bit PGM/PPM, which stb_image 2.27 reads in the wrong byte order";
    return false;
  }
  return true;
}

inline const unsigned char* as_bytes(const std::string& s) { return reinterpret_cast<const unsigned char*>(s.data()); }
inline std::string stb_reason() { return stbi_failure_reason() ? stbi_failure_reason() : "unknown"; }
}  // namespace detail

/// An encoded single-channel depth image (a 16- or 8-bit PNG, an 8-bit PGM) in memory:
/// metres = raw * scale (0 stays 0). `path` names it in errors; `depth` is unchanged on failure.
inline bool decode_depth(const unsigned char* data, std::size_t size, const std::string& path, float scale,
                         posekit::Image<float>& depth, std::string& error) {
  if (!detail::check_image_header(data, size, path, "depth image", error)) return false;
  // An 8-bit file's samples are its raw values (stb's 16-bit load would scale them by 257).
  int w = 0, h = 0, channels = 0;
  const bool wide = stbi_is_16_bit_from_memory(data, static_cast<int>(size)) != 0;
  void* raw = wide ? static_cast<void*>(stbi_load_16_from_memory(data, static_cast<int>(size), &w, &h, &channels, 1))
                   : static_cast<void*>(stbi_load_from_memory(data, static_cast<int>(size), &w, &h, &channels, 1));
  if (!raw) {
    error = path + ": cannot read the depth image (" + detail::stb_reason() + ")";
    return false;
  }
  depth.resize(w, h);
  for (std::size_t i = 0; i < std::size_t(w) * std::size_t(h); ++i) {
    const unsigned value = wide ? static_cast<const stbi_us*>(raw)[i] : static_cast<const stbi_uc*>(raw)[i];
    depth.data()[i] = value ? float(value) * scale : 0.0f;
  }
  stbi_image_free(raw);
  return true;
}

/// An 8-bit RGB image (grey or colour PNG/JPG/PGM, converted to RGB) in memory.
inline bool decode_rgb(const unsigned char* data, std::size_t size, const std::string& path, std::vector<unsigned char>& rgb,
                       int& width, int& height, std::string& error) {
  if (!detail::check_image_header(data, size, path, "colour image", error)) return false;
  int w = 0, h = 0, channels = 0;
  unsigned char* p = stbi_load_from_memory(data, static_cast<int>(size), &w, &h, &channels, 3);
  if (!p) {
    error = path + ": cannot read the colour image (" + detail::stb_reason() + ")";
    return false;
  }
  rgb.assign(p, p + std::size_t(w) * std::size_t(h) * 3);
  width = w;
  height = h;
  stbi_image_free(p);
  return true;
}

/// An 8-bit grey image (grey or colour PNG/JPG/PGM, converted to grey by stb) in memory.
inline bool decode_grey(const unsigned char* data, std::size_t size, const std::string& path, posekit::Image<std::uint8_t>& grey,
                        std::string& error) {
  if (!detail::check_image_header(data, size, path, "frame", error)) return false;
  int w = 0, h = 0, channels = 0;
  unsigned char* p = stbi_load_from_memory(data, static_cast<int>(size), &w, &h, &channels, 1);
  if (!p) {
    error = path + ": cannot read the frame (" + detail::stb_reason() + ")";
    return false;
  }
  grey.resize(w, h);
  std::copy(p, p + std::size_t(w) * std::size_t(h), grey.data());
  stbi_image_free(p);
  return true;
}

/// The file readers: `path` read whole (at most kMaxImageBytes), then decoded as above.
inline bool read_depth(const std::string& path, float scale, posekit::Image<float>& depth, std::string& error) {
  std::string bytes;
  return detail::read_image_bytes(path, "depth image", bytes, error) &&
         decode_depth(detail::as_bytes(bytes), bytes.size(), path, scale, depth, error);
}
inline bool read_rgb(const std::string& path, std::vector<unsigned char>& rgb, int& width, int& height, std::string& error) {
  std::string bytes;
  return detail::read_image_bytes(path, "colour image", bytes, error) &&
         decode_rgb(detail::as_bytes(bytes), bytes.size(), path, rgb, width, height, error);
}
inline bool read_grey(const std::string& path, posekit::Image<std::uint8_t>& grey, std::string& error) {
  std::string bytes;
  return detail::read_image_bytes(path, "frame", bytes, error) &&
         decode_grey(detail::as_bytes(bytes), bytes.size(), path, grey, error);
}

/// The text of a small file (a pose, a matrix): false when it cannot be opened or holds more
/// than max_bytes (1 MiB; /dev/zero is not a pose file).
inline bool read_text(const std::string& path, std::string& text, std::size_t max_bytes = std::size_t(1) << 20) {
  return read_bounded(path, max_bytes, text) == ReadResult::Ok;
}

/// Pinhole intrinsics from "fx fy cx cy" (pixels): exactly four numbers, fx and fy > 0, all
/// finite; false otherwise (the outputs are then unspecified).
template <typename Scalar>
bool parse_intrinsics(const std::string& text, Scalar& fx, Scalar& fy, Scalar& cx, Scalar& cy) {
  std::istringstream in(text);
  std::string extra;
  if (!(in >> fx >> fy >> cx >> cy) || (in >> extra)) return false;
  return fx > 0 && fy > 0 && std::isfinite(fx) && std::isfinite(fy) && std::isfinite(cx) && std::isfinite(cy);
}

/// A pose from `spec`: a file holding a 4x4 JSON array (row-major) or a ViSP .pos (6 numbers:
/// tx ty tz theta-u), or the string "tx ty tz qx qy qz qw" itself.
inline bool parse_pose_text(const std::string& text, const std::string& what, posekit::Isometry3<double>& T, std::string& error);

inline bool parse_pose(const std::string& spec, posekit::Isometry3<double>& T, std::string& error) {
  std::string text;
  if (read_text(spec, text)) return parse_pose_text(text, spec, T, error);
  std::istringstream numbers(spec);
  double x = 0;
  while (numbers >> x) {
  }
  if (!numbers.eof()) {  // not numbers either: a file that is not there
    error = spec + ": cannot open the pose file (nor is it a pose string \"tx ty tz qx qy qz qw\")";
    T = posekit::Isometry3<double>::Identity();
    return false;
  }
  return parse_pose_text(spec, "pose \"" + spec + "\"", T, error);
}

/// The pose in `text` (a pose file's content or the pose string itself); `what` names it in
/// the error.
inline bool parse_pose_text(const std::string& text, const std::string& what, posekit::Isometry3<double>& T, std::string& error) {
  T = posekit::Isometry3<double>::Identity();
  const std::size_t first = text.find_first_not_of(" \t\r\n");
  if (first != std::string::npos && text[first] == '[') {
    try {
      const nlohmann::json j = nlohmann::json::parse(text);
      if (!j.is_array() || j.size() != 4) throw std::runtime_error("not 4 rows");
      Eigen::Matrix4d M;
      for (int r = 0; r < 4; ++r) {
        if (!j[std::size_t(r)].is_array() || j[std::size_t(r)].size() != 4) throw std::runtime_error("a row is not 4 numbers");
        for (int c = 0; c < 4; ++c) M(r, c) = j[std::size_t(r)][std::size_t(c)].get<double>();
      }
      T.matrix() = M;
    } catch (const std::exception& e) {
      error = what + ": not a 4x4 JSON matrix (" + e.what() + ")";
      return false;
    }
  } else {
    std::istringstream in(text);
    std::vector<double> v;
    double x = 0;
    while (in >> x) v.push_back(x);
    if (!in.eof()) {
      error = what + ": not a list of numbers";
      return false;
    }
    if (v.size() == 6) {  // ViSP .pos: translation and theta-u
      const Eigen::Vector3d tu(v[3], v[4], v[5]);
      const double angle = tu.norm();
      T.linear() = angle > 0 ? Eigen::AngleAxisd(angle, tu / angle).toRotationMatrix() : Eigen::Matrix3d::Identity();
    } else if (v.size() == 7) {  // tx ty tz qx qy qz qw
      const Eigen::Quaterniond q(v[6], v[3], v[4], v[5]);
      if (!(q.norm() > 1e-9)) {
        error = what + ": the quaternion is zero";
        return false;
      }
      T.linear() = q.normalized().toRotationMatrix();
    } else if (v.size() == 16) {  // a 4x4 matrix, row-major (e.g. ViSP's depth_M_color.txt)
      Eigen::Matrix4d M;
      for (int i = 0; i < 16; ++i) M(i / 4, i % 4) = v[std::size_t(i)];
      if (!M.row(3).isApprox(Eigen::RowVector4d(0, 0, 0, 1))) {
        error = what + ": a 4x4 pose matrix needs the last row 0 0 0 1";
        return false;
      }
      T.matrix() = M;
      v.assign({M(0, 3), M(1, 3), M(2, 3)});
    } else {
      error =
          what +
          ": expected 6 numbers (tx ty tz theta-u), 7 (tx ty tz qx qy qz qw), 16 (a row-major 4x4 matrix) or a 4x4 JSON matrix";
      return false;
    }
    T.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
  }
  if (!T.matrix().allFinite() || !(T.linear().transpose() * T.linear()).isIdentity(1e-4)) {
    error = what + ": the rotation is not orthonormal or the pose is not finite";
    return false;
  }
  return true;
}

/// One line "frame tx ty tz qx qy qz qw" (cMo, metres).
inline std::string pose_line(int frame, const posekit::Isometry3<double>& T) {
  const Eigen::Quaterniond q(T.linear());
  char line[256];
  std::snprintf(line, sizeof line, "%d %.6f %.6f %.6f %.7f %.7f %.7f %.7f", frame, T.translation().x(), T.translation().y(),
                T.translation().z(), q.x(), q.y(), q.z(), q.w());
  return line;
}

/// A TUM RGB-D folder: depth.txt and rgb.txt (timestamp path), each depth frame paired with
/// the colour frame nearest in time.
struct TumFrame {
  double time = 0;
  std::string depth, rgb;
};
using TumList = std::vector<std::pair<double, std::string>>;

/// One TUM list (`name` names it in errors, `dir` is prefixed to each path): '#' comments and
/// blank lines skipped, every other line "timestamp path" with a finite timestamp, the
/// timestamps non-decreasing, at most kMaxFrames lines; false with `error` naming the line.
inline bool parse_tum_list(std::istream& in, const std::string& name, const std::string& dir, TumList& out, std::string& error) {
  TumList list;
  std::string line;
  for (std::size_t number = 1; std::getline(in, line); ++number) {
    const std::size_t first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    std::istringstream ls(line);
    double t = 0;
    std::string path, extra;
    if (!(ls >> t >> path) || (ls >> extra) || !std::isfinite(t)) {
      error = name + ":" + std::to_string(number) + ": expected \"timestamp path\"";
      return false;
    }
    if (!list.empty() && t < list.back().first) {
      error = name + ":" + std::to_string(number) + ": the timestamps go back in time";
      return false;
    }
    if (list.size() == kMaxFrames) {
      error = name + ": more than " + std::to_string(kMaxFrames) + " frames";
      return false;
    }
    list.emplace_back(t, dir.empty() ? path : dir + "/" + path);
  }
  if (list.empty()) {
    error = name + ": no frames listed";
    return false;
  }
  out = std::move(list);
  return true;
}

/// Each depth frame with the colour frame nearest in time (both lists sorted by time).
inline std::vector<TumFrame> associate_tum(const TumList& depth, const TumList& rgb) {
  std::vector<TumFrame> frames;
  frames.reserve(depth.size());
  std::size_t j = 0;
  for (const auto& d : depth) {
    while (j + 1 < rgb.size() && std::abs(rgb[j + 1].first - d.first) <= std::abs(rgb[j].first - d.first)) ++j;
    frames.push_back(TumFrame{d.first, d.second, rgb.empty() ? std::string() : rgb[j].second});
  }
  return frames;
}

inline bool read_tum(const std::string& dir, std::vector<TumFrame>& frames, std::string& error) {
  TumList lists[2];
  const char* names[2] = {"depth.txt", "rgb.txt"};
  for (int k = 0; k < 2; ++k) {
    const std::string path = dir + "/" + names[k];
    std::ifstream in(path);
    if (!in) {
      error = path + ": cannot open (is this a TUM RGB-D folder?)";
      return false;
    }
    if (!parse_tum_list(in, path, dir, lists[k], error)) return false;
  }
  frames = associate_tum(lists[0], lists[1]);
  return true;
}

}  // namespace posekit_examples
