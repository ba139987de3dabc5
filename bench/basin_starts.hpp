// The starts of icp_basin's convergence study, shared with the data test that replays one.
#pragma once

#include <posekit/core/se3.hpp>

#include <cmath>
#include <random>

namespace posekit_bench {

/// The starts for one initial angle: start k is a rotation of exactly `angle_deg` about a
/// random axis through the source centroid C (target frame) plus a translation of up to 1 cm in
/// a random direction, applied to the ground truth T_gt. The sequence is seeded by the angle
/// (1000 + angle), so every configuration sees the same starts. One draw a statement, z before
/// y before x: the same starts on every compiler (arguments are evaluated in an unspecified
/// order), and the ones docs/icp.md's tables were measured from.
class BasinStarts {
 public:
  explicit BasinStarts(double angle_deg) : rng_(static_cast<unsigned>(1000 + int(angle_deg))), angle_deg_(angle_deg) {}

  Eigen::Isometry3d next(const Eigen::Isometry3d& C, const Eigen::Isometry3d& T_gt) {
    const Eigen::Vector3d axis = unit_vector();
    const Eigen::Vector3d dir_t = unit_vector();
    const double t = 0.01 * uniform_(rng_);
    posekit::Vector6<double> xi;
    xi << dir_t * t, axis * (angle_deg_ * M_PI / 180.0);
    return C * posekit::se3::exp(xi) * C.inverse() * T_gt;
  }

 private:
  Eigen::Vector3d unit_vector() {
    const double z = normal_(rng_);
    const double y = normal_(rng_);
    const double x = normal_(rng_);
    return Eigen::Vector3d(x, y, z).normalized();
  }

  std::mt19937 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  std::uniform_real_distribution<double> uniform_{0.0, 1.0};
  double angle_deg_;
};

}  // namespace posekit_bench
