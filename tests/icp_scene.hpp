#pragma once
// Synthetic registration scenes shared by the ICP tests and benchmarks: a closed, bumpy,
// asymmetric surface sampled twice independently (so no point has an exact partner), with
// known T_target_source, noise and outliers.
#include <posekit/core/se3.hpp>
#include <posekit/icp/cloud.hpp>

#include <cmath>
#include <random>
#include <vector>

namespace posekit_test {

/// A point on the surface r(theta, phi) = R (1 + 0.25 sin(3 theta) cos(2 phi) + 0.15 cos(5 phi) sin(theta)),
/// theta in [0, pi], phi in [0, 2 pi): no rotational symmetry.
inline Eigen::Vector3d blob_point(double theta, double phi, double radius) {
  const double r = radius * (1.0 + 0.25 * std::sin(3 * theta) * std::cos(2 * phi) + 0.15 * std::cos(5 * phi) * std::sin(theta));
  return {r * std::sin(theta) * std::cos(phi), r * std::sin(theta) * std::sin(phi), r * std::cos(theta) * 1.3};
}

/// n points uniformly on the parameter sphere (cos theta uniform), plus isotropic noise.
template <typename S>
std::vector<posekit::Vector3<S>> sample_blob(std::mt19937& rng, int n, double radius = 0.1, double noise = 0.0) {
  std::uniform_real_distribution<double> u(-1.0, 1.0), a(0.0, 2 * M_PI);
  std::normal_distribution<double> g(0.0, noise > 0 ? noise : 1.0);
  std::vector<posekit::Vector3<S>> out;
  out.reserve(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    Eigen::Vector3d p = blob_point(std::acos(u(rng)), a(rng), radius);
    if (noise > 0) p += Eigen::Vector3d(g(rng), g(rng), g(rng));
    out.push_back(p.cast<S>());
  }
  return out;
}

/// Moves points by T.
template <typename S>
void transform_points(const posekit::Isometry3<S>& T, std::vector<posekit::Vector3<S>>& points) {
  for (auto& p : points) p = T * p;
}

/// The target sampled from the blob, and a source sampled independently and expressed in a
/// frame where T_target_source = T_true (p_target = T_true p_source).
template <typename S>
struct BlobPair {
  posekit::icp::Cloud<S> source, target;
  posekit::Isometry3<S> T_true;
};

template <typename S>
BlobPair<S> make_blob_pair(std::mt19937& rng, const posekit::Isometry3<S>& T_true, int n_target = 4000, int n_source = 3000,
                           double noise = 0.0005) {
  BlobPair<S> pair;
  pair.T_true = T_true;
  pair.target.points = sample_blob<S>(rng, n_target, 0.1, noise);
  pair.source.points = sample_blob<S>(rng, n_source, 0.1, noise);
  transform_points<S>(T_true.inverse(), pair.source.points);
  return pair;
}

}  // namespace posekit_test
