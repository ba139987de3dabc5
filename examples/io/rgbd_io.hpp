#pragma once
// RGB-D frame and pose reading for the examples and data tests (the library does no I/O):
// depth PNGs (16- or 8-bit) and colour JPG/PNG decoded by image_io.hpp, printf patterns,
// TUM RGB-D folders (rgb.txt / depth.txt associated by timestamp), and poses as a 4x4 JSON
// array (row-major cMo), a ViSP .pos file (tx ty tz theta-u) or "tx ty tz qx qy qz qw".
// Errors name the file and the problem.

#include "image_io.hpp"
#include "limits.hpp"

#include <posekit/core/image.hpp>
#include <posekit/core/types.hpp>
#include <posekit/track2d/histogram.hpp>

#include <nlohmann/json.hpp>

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
inline const unsigned char* as_bytes(const std::string& s) { return reinterpret_cast<const unsigned char*>(s.data()); }
}  // namespace detail

/// An encoded single-channel depth image (a 16- or 8-bit PNG or PGM; image_io.hpp) in memory:
/// metres = raw * scale (0 stays 0). `path` names it in errors; `depth` is unchanged on failure.
inline bool decode_depth(const unsigned char* data, std::size_t size, const std::string& path, float scale,
                         posekit::Image<float>& depth, std::string& error) {
  DecodedImage image;
  if (!decode_image(data, size, path, "depth image", ImageForm::Depth, image, error)) return false;
  depth.resize(image.width, image.height);
  for (std::size_t i = 0; i < std::size_t(image.width) * std::size_t(image.height); ++i) {
    std::uint16_t raw = image.bytes[i];
    if (image.wide) std::memcpy(&raw, &image.bytes[2 * i], 2);
    depth.data()[i] = raw ? float(raw) * scale : 0.0f;
  }
  return true;
}

/// An 8-bit RGB image (grey or colour PNG, JPEG, PGM/PPM) in memory.
inline bool decode_rgb(const unsigned char* data, std::size_t size, const std::string& path, std::vector<unsigned char>& rgb,
                       int& width, int& height, std::string& error) {
  DecodedImage image;
  if (!decode_image(data, size, path, "colour image", ImageForm::Rgb8, image, error)) return false;
  rgb = std::move(image.bytes);
  width = image.width;
  height = image.height;
  return true;
}

/// An 8-bit grey image (grey or colour PNG, JPEG, PGM/PPM; colour through image_io.hpp's luma)
/// in memory.
inline bool decode_grey(const unsigned char* data, std::size_t size, const std::string& path, posekit::Image<std::uint8_t>& grey,
                        std::string& error) {
  DecodedImage image;
  if (!decode_image(data, size, path, "frame", ImageForm::Grey8, image, error)) return false;
  grey.resize(image.width, image.height);
  std::copy(image.bytes.begin(), image.bytes.end(), grey.data());
  return true;
}

/// The file readers: `path` read whole (at most kMaxImageBytes), then decoded as above. Depth:
/// metres = scale * raw + offset for each measured pixel (raw > 0; 0 stays "no measurement").
inline bool read_depth(const std::string& path, float scale, posekit::Image<float>& depth, std::string& error,
                       float offset = 0.0f) {
  std::string bytes;
  if (!detail::read_image_bytes(path, "depth image", bytes, error) ||
      !decode_depth(detail::as_bytes(bytes), bytes.size(), path, scale, depth, error))
    return false;
  if (offset != 0)
    for (std::size_t i = 0; i < depth.size(); ++i)
      if (depth.data()[i] > 0) depth.data()[i] += offset;
  return true;
}
inline bool read_rgb(const std::string& path, std::vector<unsigned char>& rgb, int& width, int& height, std::string& error) {
  std::string bytes;
  return detail::read_image_bytes(path, "colour image", bytes, error) &&
         decode_rgb(detail::as_bytes(bytes), bytes.size(), path, rgb, width, height, error);
}
/// An 8-bit RGB image as track2d's pixels (the same bytes, R G B).
inline bool read_rgb(const std::string& path, posekit::Image<posekit::track2d::Rgb8>& image, std::string& error) {
  std::vector<unsigned char> bytes;
  int width = 0, height = 0;
  if (!read_rgb(path, bytes, width, height, error)) return false;
  image.resize(width, height);
  std::memcpy(static_cast<void*>(image.data()), bytes.data(), bytes.size());
  return true;
}

/// A window "x y w h" (top-left corner, width and height, pixels; w, h >= 1) as the PixelBox it
/// covers; false for anything else.
inline bool parse_pixel_window(const std::string& text, posekit::PixelBox& box) {
  std::istringstream in(text);
  int x, y, w, h;
  std::string rest;
  if (!(in >> x >> y >> w >> h) || (in >> rest) || w < 1 || h < 1) return false;
  box = posekit::PixelBox{x, y, x + w - 1, y + h - 1};
  return true;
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
