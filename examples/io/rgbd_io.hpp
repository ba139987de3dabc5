#pragma once
// RGB-D frame and pose reading for the examples and data tests (the library does no I/O):
// 16-bit depth PNGs and colour JPG/PNG through stb_image (Debian's libstb), printf patterns,
// TUM RGB-D folders (rgb.txt / depth.txt associated by timestamp), and poses as a 4x4 JSON
// array (row-major cMo), a ViSP .pos file (tx ty tz theta-u) or "tx ty tz qx qy qz qw".
// Errors name the file and the problem.

#include <posekit/core/image.hpp>
#include <posekit/core/types.hpp>

#include <nlohmann/json.hpp>
#include <stb/stb_image.h>

#include <cctype>
#include <cmath>
#include <algorithm>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace posekit_examples {

/// pattern with its single printf integer conversion (e.g. %04d) replaced by k.
inline std::string format_frame(const std::string& pattern, int k) {
  std::vector<char> buffer(pattern.size() + 32);
  std::snprintf(buffer.data(), buffer.size(), pattern.c_str(), k);
  return std::string(buffer.data());
}

/// True when `pattern` has exactly one integer conversion and no other (so snprintf is safe).
inline bool valid_pattern(const std::string& pattern) {
  int conversions = 0;
  for (std::size_t i = 0; i < pattern.size(); ++i) {
    if (pattern[i] != '%') continue;
    if (i + 1 < pattern.size() && pattern[i + 1] == '%') {
      ++i;
      continue;
    }
    std::size_t j = i + 1;
    while (j < pattern.size() && (std::isdigit(static_cast<unsigned char>(pattern[j])) || pattern[j] == '0' || pattern[j] == '-'))
      ++j;
    if (j >= pattern.size() || (pattern[j] != 'd' && pattern[j] != 'i' && pattern[j] != 'u')) return false;
    ++conversions;
    i = j;
  }
  return conversions == 1;
}

/// A 16-bit (or 8-bit) single-channel PNG depth image, metres = raw * scale (0 stays 0).
inline bool read_depth(const std::string& path, float scale, posekit::Image<float>& depth, std::string& error) {
  int w = 0, h = 0, channels = 0;
  stbi_us* raw = stbi_load_16(path.c_str(), &w, &h, &channels, 1);
  if (!raw) {
    error =
        path + ": cannot read the depth image (" + std::string(stbi_failure_reason() ? stbi_failure_reason() : "unknown") + ")";
    return false;
  }
  depth.resize(w, h);
  for (int i = 0; i < w * h; ++i) depth.data()[i] = raw[i] ? float(raw[i]) * scale : 0.0f;
  stbi_image_free(raw);
  return true;
}

/// An 8-bit RGB image (grey or colour PNG/JPG, converted to RGB).
inline bool read_rgb(const std::string& path, std::vector<unsigned char>& rgb, int& width, int& height, std::string& error) {
  int channels = 0;
  unsigned char* p = stbi_load(path.c_str(), &width, &height, &channels, 3);
  if (!p) {
    error =
        path + ": cannot read the colour image (" + std::string(stbi_failure_reason() ? stbi_failure_reason() : "unknown") + ")";
    return false;
  }
  rgb.assign(p, p + static_cast<std::size_t>(width) * static_cast<std::size_t>(height) * 3);
  stbi_image_free(p);
  return true;
}

/// An 8-bit grey image (grey or colour PNG/JPG, converted to grey by stb).
inline bool read_grey(const std::string& path, posekit::Image<std::uint8_t>& grey, std::string& error) {
  int w = 0, h = 0, channels = 0;
  unsigned char* p = stbi_load(path.c_str(), &w, &h, &channels, 1);
  if (!p) {
    error = path + ": cannot read the frame (" + std::string(stbi_failure_reason() ? stbi_failure_reason() : "unknown") + ")";
    return false;
  }
  grey.resize(w, h);
  std::copy(p, p + static_cast<std::size_t>(w) * static_cast<std::size_t>(h), grey.data());
  stbi_image_free(p);
  return true;
}

/// The text of a small file (a pose, a matrix): false when it cannot be opened or holds more
/// than max_bytes (1 MiB; /dev/zero is not a pose file).
inline bool read_text(const std::string& path, std::string& text, std::size_t max_bytes = std::size_t(1) << 20) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  text.assign(max_bytes + 1, '\0');
  in.read(&text[0], static_cast<std::streamsize>(text.size()));
  const auto got = static_cast<std::size_t>(in.gcount());
  if (got > max_bytes) return false;
  text.resize(got);
  return true;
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
  const bool is_file = read_text(spec, text);
  if (!is_file) text = spec;
  return parse_pose_text(text, is_file ? spec : "pose \"" + spec + "\"", T, error);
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
inline bool read_tum(const std::string& dir, std::vector<TumFrame>& frames, std::string& error) {
  auto read_list = [&](const std::string& name, std::vector<std::pair<double, std::string>>& out) {
    std::ifstream in(dir + "/" + name);
    if (!in) {
      error = dir + "/" + name + ": cannot open (is this a TUM RGB-D folder?)";
      return false;
    }
    std::string line;
    while (std::getline(in, line)) {
      if (line.empty() || line[0] == '#') continue;
      std::istringstream ls(line);
      double t = 0;
      std::string path;
      if (ls >> t >> path) out.emplace_back(t, dir + "/" + path);
    }
    if (out.empty()) {
      error = dir + "/" + name + ": no frames listed";
      return false;
    }
    return true;
  };
  std::vector<std::pair<double, std::string>> depth, rgb;
  if (!read_list("depth.txt", depth) || !read_list("rgb.txt", rgb)) return false;
  frames.clear();
  std::size_t j = 0;
  for (const auto& d : depth) {
    while (j + 1 < rgb.size() && std::abs(rgb[j + 1].first - d.first) <= std::abs(rgb[j].first - d.first)) ++j;
    frames.push_back(TumFrame{d.first, d.second, rgb[j].second});
  }
  return true;
}

}  // namespace posekit_examples
