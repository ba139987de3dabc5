#pragma once
// ViSP CAO model reading for the examples and tests (the library itself does no I/O).
//
// The format ("V1", ViSP's vpMbTracker::loadCAOModel): after the header line,
//   load("other.cao")            any number of includes, relative to this file's folder
//   N   then N lines  x y z                         3D points (metres)
//   L   then L lines  i j                           3D lines (point indices)
//   F   then F lines  n l_1 .. l_n                  faces from lines (a closed chain)
//   P   then P lines  n p_1 .. p_n                  faces from points (a polygon)
//   C   then C lines  i j r                         cylinders: axis from point i to j, radius r
//   K   then K lines  r c p_1 p_2                   circles: radius, centre, two points of its plane
// with '#' starting a comment; a face line may end with attributes such as name=... that are
// ignored. The result is a triangle mesh for posekit (render::Mesh): polygons are
// fan-triangulated (ViSP's faces are convex), cylinders become closed 32-sided prisms, circles
// 32-gons. Windings are kept as in the file (ViSP's models list faces counter-clockwise seen
// from outside, which is the renderer's convention). Lines that belong to no face have no
// surface to render: they are counted in `CaoInfo::free_lines` and, when asked for, returned
// as segments for the edge model's free lines. Errors name the file and the line.

#include <posekit/edge/model.hpp>
#include <posekit/render/mesh.hpp>

#include <cmath>
#include <cstdint>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace posekit_examples {

struct CaoInfo {
  int points = 0, lines = 0, faces = 0, cylinders = 0, circles = 0;
  int free_lines = 0;  ///< lines used by no face (not in the mesh)
};

namespace detail {
struct CaoLines {
  std::vector<std::string> text;
  std::vector<int> number;  ///< line number in the file
  std::size_t next = 0;
  bool done() const { return next >= text.size(); }
};

inline std::string folder_of(const std::string& path) {
  const std::size_t slash = path.find_last_of('/');
  return slash == std::string::npos ? std::string() : path.substr(0, slash + 1);
}

template <typename Scalar>
void add_polygon(posekit::render::Mesh<Scalar>& mesh, const std::vector<std::int32_t>& loop) {
  for (std::size_t k = 1; k + 1 < loop.size(); ++k) mesh.triangles.emplace_back(loop[0], loop[k], loop[k + 1]);
}

/// A closed prism approximating a cylinder of radius r around the axis a -> b.
template <typename Scalar>
void add_cylinder(posekit::render::Mesh<Scalar>& mesh, const posekit::Vector3<Scalar> a, const posekit::Vector3<Scalar> b,
                  Scalar r) {
  // a and b by value: they may be elements of mesh.vertices, which grows below.
  const int segments = 32;
  const posekit::Vector3<Scalar> axis = (b - a).normalized();
  const posekit::Vector3<Scalar> u = axis.unitOrthogonal(), v = axis.cross(u);
  const auto base = static_cast<std::int32_t>(mesh.vertices.size());
  for (int i = 0; i < segments; ++i) {
    const Scalar t = Scalar(2 * 3.14159265358979323846) * Scalar(i) / Scalar(segments);
    const posekit::Vector3<Scalar> d = r * (std::cos(t) * u + std::sin(t) * v);
    mesh.vertices.push_back(a + d);
    mesh.vertices.push_back(b + d);
  }
  mesh.vertices.push_back(a);
  mesh.vertices.push_back(b);
  const std::int32_t ca = base + 2 * segments, cb = ca + 1;
  for (int i = 0; i < segments; ++i) {
    const std::int32_t a0 = base + 2 * i, b0 = a0 + 1, a1 = base + 2 * ((i + 1) % segments), b1 = a1 + 1;
    mesh.triangles.emplace_back(a0, a1, b1);  // (u, v, axis) right-handed: outward
    mesh.triangles.emplace_back(a0, b1, b0);
    mesh.triangles.emplace_back(ca, a1, a0);
    mesh.triangles.emplace_back(cb, b0, b1);
  }
}

template <typename Scalar>
bool read_cao_into(const std::string& path, posekit::render::Mesh<Scalar>& mesh, CaoInfo& info, int depth, std::string& error,
                   std::vector<posekit::edge::ModelLine<Scalar>>& free_lines) {
  if (depth > 8) {
    error = path + ": load() nested too deep (a cycle?)";
    return false;
  }
  std::ifstream in(path);
  if (!in) {
    error = path + ": cannot open the CAO model";
    return false;
  }
  CaoLines lines;
  std::string raw;
  int number = 0;
  while (std::getline(in, raw)) {
    ++number;
    const std::size_t hash = raw.find('#');
    if (hash != std::string::npos) raw.resize(hash);
    if (raw.find_first_not_of(" \t\r") == std::string::npos) continue;
    lines.text.push_back(raw);
    lines.number.push_back(number);
  }
  auto where = [&](std::size_t i) { return path + ":" + std::to_string(i < lines.number.size() ? lines.number[i] : number); };
  if (lines.done() || lines.text[0].find('V') == std::string::npos) {
    error = path + ": not a ViSP CAO model (no V1 header)";
    return false;
  }
  lines.next = 1;
  while (!lines.done() && lines.text[lines.next].find("load(") != std::string::npos) {
    const std::string& l = lines.text[lines.next];
    const std::size_t q0 = l.find('"'), q1 = l.rfind('"');
    if (q0 == std::string::npos || q1 <= q0) {
      error = where(lines.next) + ": malformed load(\"...\")";
      return false;
    }
    if (!read_cao_into(folder_of(path) + l.substr(q0 + 1, q1 - q0 - 1), mesh, info, depth + 1, error, free_lines)) return false;
    ++lines.next;
  }
  // Reads a count line, then returns the numbers of each of its `count` lines.
  auto section = [&](const char* what, std::vector<std::vector<double>>& rows) {
    rows.clear();
    if (lines.done()) return true;  // trailing sections may be omitted
    std::istringstream c(lines.text[lines.next]);
    long count = -1;
    if (!(c >> count) || count < 0) {
      error = where(lines.next) + ": expected the number of " + what;
      return false;
    }
    ++lines.next;
    for (long k = 0; k < count; ++k) {
      if (lines.done()) {
        error = path + ": the file ends inside its " + what + " (" + std::to_string(count) + " announced)";
        return false;
      }
      std::istringstream row(lines.text[lines.next]);
      std::vector<double> values;
      std::string token;
      while (row >> token) {
        if (token.find('=') != std::string::npos) break;  // attributes (name=..., useLod=...)
        try {
          std::size_t used = 0;
          values.push_back(std::stod(token, &used));
          if (used != token.size()) throw std::invalid_argument(token);
        } catch (const std::exception&) {
          error = where(lines.next) + ": \"" + token + "\" is not a number (in the " + what + ")";
          return false;
        }
      }
      rows.push_back(values);
      ++lines.next;
    }
    return true;
  };
  std::vector<std::vector<double>> points, segs, line_faces, point_faces, cylinders, circles;
  if (!section("3D points", points) || !section("3D lines", segs) || !section("faces from lines", line_faces) ||
      !section("faces from points", point_faces) || !section("cylinders", cylinders) || !section("circles", circles))
    return false;

  const auto base = static_cast<std::int32_t>(mesh.vertices.size());
  const long n_points = static_cast<long>(points.size());
  for (const auto& p : points) {
    if (p.size() < 3) {
      error = path + ": a 3D point needs x y z";
      return false;
    }
    mesh.vertices.emplace_back(Scalar(p[0]), Scalar(p[1]), Scalar(p[2]));
  }
  auto point_index = [&](double v, std::int32_t& out) {
    const long i = std::lround(v);
    if (i < 0 || i >= n_points || double(i) != v) return false;
    out = base + static_cast<std::int32_t>(i);
    return true;
  };
  std::vector<std::pair<std::int32_t, std::int32_t>> segments;
  for (const auto& s : segs) {
    std::int32_t a = 0, b = 0;
    if (s.size() < 2 || !point_index(s[0], a) || !point_index(s[1], b)) {
      error = path + ": a 3D line needs two valid point indices";
      return false;
    }
    segments.emplace_back(a, b);
  }
  std::vector<bool> used(segments.size(), false);
  for (const auto& f : line_faces) {
    const long n = f.empty() ? 0 : std::lround(f[0]);
    if (n < 3 || static_cast<long>(f.size()) < n + 1) {
      error = path + ": a face from lines needs a count >= 3 and that many line indices";
      return false;
    }
    std::vector<std::int32_t> loop;
    for (long k = 0; k < n; ++k) {
      const long li = std::lround(f[static_cast<std::size_t>(k + 1)]);
      if (li < 0 || li >= static_cast<long>(segments.size())) {
        error = path + ": a face refers to a missing 3D line";
        return false;
      }
      used[static_cast<std::size_t>(li)] = true;
      const auto [a, b] = segments[static_cast<std::size_t>(li)];
      if (loop.empty()) {
        loop = {a, b};
      } else if (loop.back() == a) {
        loop.push_back(b);
      } else if (loop.back() == b) {
        loop.push_back(a);
      } else if (loop.size() == 2 && (loop.front() == a || loop.front() == b)) {  // first line was reversed
        std::swap(loop[0], loop[1]);
        loop.push_back(loop.back() == a ? b : a);
      } else {
        error = path + ": the lines of a face do not form a chain";
        return false;
      }
    }
    if (loop.size() > 1 && loop.back() == loop.front()) loop.pop_back();
    add_polygon(mesh, loop);
    ++info.faces;
  }
  for (const auto& f : point_faces) {
    const long n = f.empty() ? 0 : std::lround(f[0]);
    if (n < 3 || static_cast<long>(f.size()) < n + 1) {
      error = path + ": a face from points needs a count >= 3 and that many point indices";
      return false;
    }
    std::vector<std::int32_t> loop(static_cast<std::size_t>(n));
    for (long k = 0; k < n; ++k)
      if (!point_index(f[static_cast<std::size_t>(k + 1)], loop[static_cast<std::size_t>(k)])) {
        error = path + ": a face refers to a missing 3D point";
        return false;
      }
    add_polygon(mesh, loop);
    ++info.faces;
  }
  for (const auto& c : cylinders) {
    std::int32_t a = 0, b = 0;
    if (c.size() < 3 || !point_index(c[0], a) || !point_index(c[1], b) || !(c[2] > 0)) {
      error = path + ": a cylinder needs two point indices and a positive radius";
      return false;
    }
    add_cylinder(mesh, mesh.vertices[static_cast<std::size_t>(a)], mesh.vertices[static_cast<std::size_t>(b)], Scalar(c[2]));
    ++info.cylinders;
  }
  for (const auto& c : circles) {
    std::int32_t centre = 0, p1 = 0, p2 = 0;
    if (c.size() < 4 || !(c[0] > 0) || !point_index(c[1], centre) || !point_index(c[2], p1) || !point_index(c[3], p2)) {
      error = path + ": a circle needs a positive radius, a centre and two point indices";
      return false;
    }
    const posekit::Vector3<Scalar> o = mesh.vertices[static_cast<std::size_t>(centre)];  // a copy: vertices grow below
    const posekit::Vector3<Scalar> u = (mesh.vertices[static_cast<std::size_t>(p1)] - o).normalized();
    const posekit::Vector3<Scalar> n = u.cross(mesh.vertices[static_cast<std::size_t>(p2)] - o).normalized();
    const posekit::Vector3<Scalar> v = n.cross(u);
    std::vector<std::int32_t> loop;
    for (int i = 0; i < 32; ++i) {
      const Scalar t = Scalar(2 * 3.14159265358979323846) * Scalar(i) / Scalar(32);
      loop.push_back(static_cast<std::int32_t>(mesh.vertices.size()));
      mesh.vertices.push_back(o + Scalar(c[0]) * (std::cos(t) * u + std::sin(t) * v));
    }
    add_polygon(mesh, loop);
    ++info.circles;
  }
  info.points += static_cast<int>(points.size());
  info.lines += static_cast<int>(segments.size());
  for (std::size_t i = 0; i < used.size(); ++i) {
    if (used[i]) continue;
    ++info.free_lines;
    free_lines.push_back({mesh.vertices[static_cast<std::size_t>(segments[i].first)],
                          mesh.vertices[static_cast<std::size_t>(segments[i].second)]});
  }
  return true;
}
}  // namespace detail

/// Reads a ViSP .cao model (and what it load()s) into `mesh`; false with `error` naming the
/// file (and line) otherwise. `info` counts what was read; `free_lines`, if given, receives
/// the lines that bound no face (for EdgeTracker::set_model).
template <typename Scalar>
bool read_cao(const std::string& path, posekit::render::Mesh<Scalar>& mesh, std::string& error, CaoInfo* info = nullptr,
              std::vector<posekit::edge::ModelLine<Scalar>>* free_lines = nullptr) {
  posekit::render::Mesh<Scalar> out;
  CaoInfo counts;
  std::vector<posekit::edge::ModelLine<Scalar>> lines;
  if (!detail::read_cao_into(path, out, counts, 0, error, lines)) return false;
  if (out.triangles.empty()) {
    error = path + ": the CAO model has no faces, cylinders or circles to track";
    return false;
  }
  if (posekit::Status s = out.view().validate(); !s) {
    error = path + ": " + s.message();
    return false;
  }
  mesh = std::move(out);
  if (info) *info = counts;
  if (free_lines) *free_lines = std::move(lines);
  return true;
}

}  // namespace posekit_examples
