#pragma once
/// \file
/// Edge primitives (Armstrong & Zisserman, "Robust object tracking", ACCV 1995; S1 sec. 3.2):
/// the control points of one straight model edge must find image edges that lie on one image
/// line. Per model edge, RANSAC fits a 2D line to the points m = p + d n of all hypotheses of
/// its control points; each control point then keeps only its hypothesis on that line (within
/// `inlier_distance`), points with none lose their measurement, and an edge whose line
/// explains too few of its points is dropped whole. Scattered matches on texture, and a
/// distractor that only some points of an edge latched onto, no longer pull the pose.
///
///     edge::search_edges(gradient, points, search_options, measurements);
///     edge::fit_edge_primitives(points, measurements, primitive_options);   // in place
///
/// The line must also run within `max_angle` of the projected model edge (the control points'
/// normals give its direction): a texture line crossing the edge is not its primitive.
/// Deterministic (a fixed-seed generator) and allocation-free: measurements of one model edge
/// are contiguous (control points are sampled edge by edge), so it works run by run.

#include <posekit/core/status.hpp>
#include <posekit/edge/search.hpp>

#include <cmath>
#include <cstdint>
#include <vector>

namespace posekit {
namespace edge {

template <typename Scalar>
struct PrimitiveOptions {
  bool enabled = true;
  int iterations = 40;                       ///< RANSAC line samples per model edge
  Scalar inlier_distance = Scalar(1);        ///< pixels from the line
  Scalar min_inlier_fraction = Scalar(0.5);  ///< of the edge's measured points, else the edge is dropped
  int min_points = 5;                        ///< edges with fewer measured points are left as they are
  Scalar max_angle = Scalar(0.26);           ///< radians between the line and the projected model edge
};

template <typename Scalar>
Status validate(const PrimitiveOptions<Scalar>& o) {
  if (o.iterations < 1 || !(o.inlier_distance > 0) || !(o.min_inlier_fraction >= 0) || !(o.min_inlier_fraction <= 1) ||
      o.min_points < 2 || !(o.max_angle > 0))
    return Status(StatusCode::InvalidArgument,
                  "PrimitiveOptions: need iterations >= 1, inlier_distance > 0, min_inlier_fraction in [0, 1], "
                  "min_points >= 2, max_angle > 0");
  return Status::ok();
}

namespace detail {
/// The image line through the most hypotheses of measurements [begin, end) of one model edge
/// (RANSAC over pairs of hypotheses, lines within max_angle of the edge's direction only), as a
/// point and a unit normal; `count` is how many measurements have a hypothesis on it.
template <typename Scalar>
struct EdgeLine {
  std::size_t count = 0;
  Vector2<Scalar> origin = Vector2<Scalar>::Zero(), normal = Vector2<Scalar>::Zero();
};

/// A measurement's hypothesis j as an image point.
template <typename Scalar>
Vector2<Scalar> hypothesis_point(const std::vector<ControlPoint<Scalar>>& points, const EdgeMeasurement<Scalar>& m, int j) {
  const ControlPoint<Scalar>& cp = points[static_cast<std::size_t>(m.point)];
  return Vector2<Scalar>(cp.pixel + m.offset[static_cast<std::size_t>(j)] * cp.normal);
}

template <typename Scalar, typename Random>
EdgeLine<Scalar> fit_edge_line(const std::vector<ControlPoint<Scalar>>& points,
                               const std::vector<EdgeMeasurement<Scalar>>& measurements, std::size_t begin, std::size_t end,
                               const PrimitiveOptions<Scalar>& options, Random& next) {
  const std::size_t n = end - begin;
  const Scalar cos_max = std::cos(options.max_angle);
  // The projected model edge's direction, from the first point's normal.
  const Vector2<Scalar> n0 = points[static_cast<std::size_t>(measurements[begin].point)].normal;
  const Vector2<Scalar> edge_dir(-n0.y(), n0.x());
  EdgeLine<Scalar> best;
  for (int it = 0; it < options.iterations; ++it) {
    const std::size_t a = begin + next() % n, b = begin + next() % n;
    if (a == b) continue;
    const Vector2<Scalar> qa = hypothesis_point(points, measurements[a], int(next() % std::uint32_t(measurements[a].count)));
    const Vector2<Scalar> qb = hypothesis_point(points, measurements[b], int(next() % std::uint32_t(measurements[b].count)));
    const Vector2<Scalar> d = qb - qa;
    const Scalar len = d.norm();
    if (!(len > Scalar(2) * options.inlier_distance)) continue;
    if (std::abs(d.dot(edge_dir)) < cos_max * len) continue;  // not along the model edge
    const Vector2<Scalar> normal(-d.y() / len, d.x() / len);
    std::size_t count = 0;
    for (std::size_t i = begin; i < end; ++i)
      for (int j = 0; j < measurements[i].count; ++j)
        if (std::abs(normal.dot(hypothesis_point(points, measurements[i], j) - qa)) <= options.inlier_distance) {
          ++count;
          break;
        }
    if (count > best.count) best = EdgeLine<Scalar>{count, qa, normal};
  }
  return best;
}

/// Measurement m reduced to its hypothesis nearest to `line` if within inlier_distance; false otherwise.
template <typename Scalar>
bool keep_on_line(const std::vector<ControlPoint<Scalar>>& points, const EdgeLine<Scalar>& line,
                  const PrimitiveOptions<Scalar>& options, EdgeMeasurement<Scalar>& m) {
  int keep = -1;
  Scalar keep_distance = options.inlier_distance;
  for (int j = 0; j < m.count; ++j) {
    const Scalar dist = std::abs(line.normal.dot(hypothesis_point(points, m, j) - line.origin));
    if (dist <= keep_distance) {
      keep = j;
      keep_distance = dist;
    }
  }
  if (keep < 0) return false;
  const auto k = static_cast<std::size_t>(keep);
  m.offset[0] = m.offset[k];
  m.strength[0] = m.strength[k];
  m.sign[0] = m.sign[k];
  m.count = 1;
  return true;
}
}  // namespace detail

/// Applies the edge-primitive test to `measurements` (see the file comment), in place.
/// Returns the number of model edges dropped; InvalidArgument for bad options (nothing changed).
template <typename Scalar>
Result<std::size_t> fit_edge_primitives(const std::vector<ControlPoint<Scalar>>& points,
                                        std::vector<EdgeMeasurement<Scalar>>& measurements,
                                        const PrimitiveOptions<Scalar>& options) {
  if (const Status s = validate(options); !s) return s;
  if (!options.enabled) return std::size_t(0);
  std::uint32_t state = 0x9E3779B9u;  // xorshift32, fixed seed: the same frame gives the same result
  auto next = [&state]() {
    state ^= state << 13;
    state ^= state >> 17;
    state ^= state << 5;
    return state;
  };
  std::size_t dropped = 0, write = 0;
  for (std::size_t begin = 0; begin < measurements.size();) {
    const std::int32_t edge = points[static_cast<std::size_t>(measurements[begin].point)].edge;
    std::size_t end = begin + 1;
    while (end < measurements.size() && points[static_cast<std::size_t>(measurements[end].point)].edge == edge) ++end;
    const std::size_t n = end - begin;
    if (n < static_cast<std::size_t>(options.min_points)) {  // too few to test: kept as they are
      for (std::size_t i = begin; i < end; ++i) measurements[write++] = measurements[i];
      begin = end;
      continue;
    }
    const detail::EdgeLine<Scalar> line = detail::fit_edge_line(points, measurements, begin, end, options, next);
    if (Scalar(line.count) < options.min_inlier_fraction * Scalar(n) || line.count < 2) {
      ++dropped;  // no line explains this edge's matches: drop them all
      begin = end;
      continue;
    }
    for (std::size_t i = begin; i < end; ++i) {
      EdgeMeasurement<Scalar> m = measurements[i];
      if (detail::keep_on_line(points, line, options, m)) measurements[write++] = m;
    }
    begin = end;
  }
  measurements.resize(write);  // shrinking never allocates
  return dropped;
}

}  // namespace edge
}  // namespace posekit
