#pragma once
// How far apart two poses put a model in the image: the comparison the edge tools and data
// tests make between two tracks of the same video (posekit against ViSP, or two models).
#include <posekit/core/types.hpp>

#include <cmath>
#include <limits>
#include <vector>

namespace posekit_examples {

/// Mean distance (pixels) between the pinhole projections (focal lengths fx, fy) of
/// `vertices` at poses A and B; infinity when a vertex is behind either camera, 0 without
/// vertices.
inline double vertex_distance(const std::vector<Eigen::Vector3d>& vertices, const posekit::Isometry3<double>& A,
                              const posekit::Isometry3<double>& B, double fx, double fy) {
  double sum = 0;
  for (const Eigen::Vector3d& v : vertices) {
    const Eigen::Vector3d a = A * v, b = B * v;
    if (!(a.z() > 0) || !(b.z() > 0)) return std::numeric_limits<double>::infinity();
    sum += std::hypot(fx * (a.x() / a.z() - b.x() / b.z()), fy * (a.y() / a.z() - b.y() / b.z()));
  }
  return vertices.empty() ? 0 : sum / double(vertices.size());
}

}  // namespace posekit_examples
