#pragma once
// Synthetic registration scenes shared by the ICP tests and benchmarks: a closed, bumpy,
// asymmetric surface sampled twice independently (so no point has an exact partner), with
// known T_target_source, noise and outliers.
#include "support.hpp"

#include <posekit/core/se3.hpp>
#include <posekit/camera/camera.hpp>
#include <posekit/icp/cloud.hpp>

#include <array>
#include <limits>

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
    const double theta = std::acos(u(rng));
    const double phi = a(rng);
    Eigen::Vector3d p = blob_point(theta, phi, radius);
    if (noise > 0) p += posekit_test::draw3<double>(g, rng);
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

/// An organised cloud of a scene seen by a pinhole camera: a back wall, a slanted floor and
/// three spheres, ray-cast exactly (NaN where a ray hits nothing or beyond |x| = 0.6 m).
template <typename S>
posekit::icp::Cloud<S> render_scene(const posekit::camera::Camera<posekit::camera::Pinhole<S>>& cam,
                                    const posekit::Isometry3<S>& T_camera_world) {
  posekit::icp::Cloud<S> cloud;
  cloud.width = cam.width();
  cloud.height = cam.height();
  const posekit::Isometry3<double> T_world_camera = T_camera_world.inverse().template cast<double>();
  const Eigen::Vector3d o = T_world_camera.translation();
  const std::array<Eigen::Vector4d, 3> spheres{Eigen::Vector4d(0.1, 0.05, 1.2, 0.2), Eigen::Vector4d(-0.3, -0.12, 1.3, 0.12),
                                               Eigen::Vector4d(0.3, -0.18, 1.0, 0.08)};  // centre, radius
  for (int v = 0; v < cam.height(); ++v) {
    for (int u = 0; u < cam.width(); ++u) {
      posekit::Vector3<S> ray_c = posekit::Vector3<S>::Zero();
      if (!cam.ray(posekit::Vector2<S>(S(u), S(v)), ray_c)) {
        cloud.points.push_back(posekit::Vector3<S>::Constant(std::numeric_limits<S>::quiet_NaN()));
        continue;
      }
      const Eigen::Vector3d d = (T_world_camera.linear() * ray_c.template cast<double>()).normalized();
      double best = 1e9;
      // wall z = 1.6, floor y = 0.3 + 0.2 (z - 1) (tilted, 10 cm below the camera at z = 0),
      // three spheres.
      if (d.z() > 1e-9) best = std::min(best, (1.6 - o.z()) / d.z());
      const double denom = d.y() - 0.2 * d.z();
      if (std::abs(denom) > 1e-9) {
        const double t = (0.3 + 0.2 * (o.z() - 1) - o.y()) / denom;
        if (t > 0) best = std::min(best, t);
      }
      for (const Eigen::Vector4d& sphere : spheres) {
        const Eigen::Vector3d oc = o - sphere.head<3>();
        const double b = oc.dot(d), c = oc.squaredNorm() - sphere(3) * sphere(3), disc = b * b - c;
        if (disc > 0 && -b - std::sqrt(disc) > 0) best = std::min(best, -b - std::sqrt(disc));
      }
      const Eigen::Vector3d p_world = o + best * d;
      const bool hit = best < 1e8 && p_world.x() > -0.6 && p_world.x() < 0.6;
      const posekit::Vector3<S> p_camera = (T_camera_world.template cast<double>() * p_world).template cast<S>();
      cloud.points.push_back(hit ? p_camera : posekit::Vector3<S>::Constant(std::numeric_limits<S>::quiet_NaN()));
    }
  }
  return cloud;
}

}  // namespace posekit_test
