#pragma once
// Keyframes of pose::KeyframeDetector in a text file (--save-keyframes, --keyframes), so a later
// run starts without a pose:
//
//   posekit-keyframes 1
//   keyframes K                                   (1 <= K <= 64)
//   keyframe tx ty tz qx qy qz qw N               (cMo, metres; 1 <= N <= 100000) then N lines:
//   x y z HEX                                     (object frame, metres; the descriptor's 32 bytes in hex)
//
// The reader checks every count, number and descriptor, and names the file and line of the
// first problem; the detector is changed only when the whole file is good.

#include "limits.hpp"
#include "orb_features.hpp"

#include <posekit/pose/keyframes.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace posekit_examples {

inline constexpr std::size_t kMaxKeyframes = 64;
inline constexpr std::size_t kMaxKeyframePoints = 100000;
inline constexpr std::size_t kMaxKeyframeBytes = std::size_t(64) << 20;

struct KeyframeRecord {
  posekit::Isometry3<double> T_camera_object = posekit::Isometry3<double>::Identity();
  std::vector<posekit::Vector3<float>> points;
  std::vector<OrbDescriptor> descriptors;
};

namespace detail {
inline bool parse_hex_descriptor(const std::string& hex, OrbDescriptor& d) {
  if (hex.size() != 2 * d.bits.size()) return false;
  const auto nibble = [](char c) -> int {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
  };
  for (std::size_t i = 0; i < d.bits.size(); ++i) {
    const int hi = nibble(hex[2 * i]), lo = nibble(hex[2 * i + 1]);
    if (hi < 0 || lo < 0) return false;
    d.bits[i] = static_cast<std::uint8_t>(hi * 16 + lo);
  }
  return true;
}

/// The next line of `in` split into words (line_number counts it, also when the text has
/// ended: errors then name the line that is missing); false at the end of the text.
inline bool next_words(std::istringstream& in, int& line_number, std::vector<std::string>& words) {
  std::string line;
  ++line_number;
  words.clear();
  if (!std::getline(in, line)) return false;
  std::istringstream w(line);
  for (std::string word; w >> word;) words.push_back(word);
  return true;
}

inline bool finite_number(const std::string& word, double& value) {
  std::istringstream in(word);
  char extra = 0;
  return (in >> value) && !(in >> extra) && std::isfinite(value);
}

/// "keyframe tx ty tz qx qy qz qw N" into a record's pose and N; false when it is not one.
inline bool parse_keyframe_header(const std::vector<std::string>& w, KeyframeRecord& record, std::size_t& n) {
  if (w.size() != 9 || w[0] != "keyframe") return false;
  double v[7];
  for (int i = 0; i < 7; ++i)
    if (!finite_number(w[std::size_t(i) + 1], v[i])) return false;
  const Eigen::Quaterniond q(v[6], v[3], v[4], v[5]);
  if (!(std::abs(q.norm() - 1) < 1e-3)) return false;
  record.T_camera_object.linear() = q.normalized().toRotationMatrix();
  record.T_camera_object.translation() = posekit::Vector3<double>(v[0], v[1], v[2]);
  double count = 0;
  if (!finite_number(w[8], count) || count < 1 || count > double(kMaxKeyframePoints) || count != std::floor(count)) return false;
  n = static_cast<std::size_t>(count);
  return true;
}
}  // namespace detail

/// Parses keyframes from `text`; `what` names the source in errors.
inline bool parse_keyframes(const std::string& text, const std::string& what, std::vector<KeyframeRecord>& out,
                            std::string& error) {
  std::istringstream in(text);
  std::vector<std::string> w;
  int line = 0;
  const auto bad = [&](const std::string& why) {
    error = what + ":" + std::to_string(line) + ": " + why;
    return false;
  };
  if (!detail::next_words(in, line, w) || w.size() != 2 || w[0] != "posekit-keyframes" || w[1] != "1")
    return bad("not a posekit keyframe file (expected \"posekit-keyframes 1\")");
  double count = 0;
  if (!detail::next_words(in, line, w) || w.size() != 2 || w[0] != "keyframes" || !detail::finite_number(w[1], count) ||
      count < 1 || count > double(kMaxKeyframes) || count != std::floor(count))
    return bad("expected \"keyframes K\" with 1 <= K <= " + std::to_string(kMaxKeyframes));
  std::vector<KeyframeRecord> records(static_cast<std::size_t>(count));
  for (KeyframeRecord& r : records) {
    std::size_t n = 0;
    if (!detail::next_words(in, line, w) || !detail::parse_keyframe_header(w, r, n))
      return bad("expected \"keyframe tx ty tz qx qy qz qw N\" (a unit quaternion, 1 <= N <= " +
                 std::to_string(kMaxKeyframePoints) + ")");
    r.points.reserve(detail::reserve_for(n));
    r.descriptors.reserve(detail::reserve_for(n));
    for (std::size_t i = 0; i < n; ++i) {
      double x = 0, y = 0, z = 0;
      OrbDescriptor d;
      if (!detail::next_words(in, line, w) || w.size() != 4 || !detail::finite_number(w[0], x) ||
          !detail::finite_number(w[1], y) || !detail::finite_number(w[2], z) || !detail::parse_hex_descriptor(w[3], d))
        return bad("expected \"x y z HEX\" (finite metres, 64 hex digits)");
      r.points.emplace_back(float(x), float(y), float(z));
      r.descriptors.push_back(d);
    }
  }
  if (detail::next_words(in, line, w) && !w.empty()) return bad("text after the last keyframe");
  out = std::move(records);
  return true;
}

inline bool read_keyframes(const std::string& path, std::vector<KeyframeRecord>& out, std::string& error) {
  std::string text;
  switch (read_bounded(path, kMaxKeyframeBytes, text)) {
    case ReadResult::Ok: break;
    case ReadResult::CannotOpen: error = path + ": cannot open the keyframe file"; return false;
    case ReadResult::TooLarge: error = path + ": the keyframe file is larger than " + size_text(kMaxKeyframeBytes); return false;
  }
  return parse_keyframes(text, path, out, error);
}

/// Writes the detector's keyframes; false (error set) when the file cannot be written.
template <typename Detector>
bool write_keyframes(const std::string& path, const Detector& detector, std::string& error) {
  std::ofstream out(path);
  if (!out) {
    error = path + ": cannot write";
    return false;
  }
  out << "posekit-keyframes 1\nkeyframes " << detector.size() << "\n";
  char row[160];
  for (std::size_t k = 0; k < detector.size(); ++k) {
    const auto& f = detector.keyframe(k);
    const Eigen::Quaterniond q(f.T_camera_object.linear().template cast<double>());
    const auto t = f.T_camera_object.translation().template cast<double>();
    std::snprintf(row, sizeof row, "keyframe %.9g %.9g %.9g %.9g %.9g %.9g %.9g %zu\n", t.x(), t.y(), t.z(), q.x(), q.y(), q.z(),
                  q.w(), f.points_object.size());
    out << row;
    for (std::size_t i = 0; i < f.points_object.size(); ++i) {
      const auto& p = f.points_object[i];
      std::snprintf(row, sizeof row, "%.7g %.7g %.7g ", double(p.x()), double(p.y()), double(p.z()));
      out << row;
      for (const std::uint8_t b : f.descriptors[i].bits) {
        std::snprintf(row, sizeof row, "%02x", unsigned(b));
        out << row;
      }
      out << "\n";
    }
  }
  if (!out) error = path + ": cannot write";
  return bool(out);
}

}  // namespace posekit_examples
