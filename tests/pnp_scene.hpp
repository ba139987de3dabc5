#pragma once
// A synthetic PnP scene shared by the PnP tests, the allocation test (and mirrored in the
// demo): object points in a box in front of a 640x480 camera, exact projections, and a
// fraction replaced by gross outliers displaced 20-200 px from their true pixel.

#include "support.hpp"

#include <posekit/camera/camera.hpp>

#include <vector>

namespace posekit_test {

template <typename S>
struct PnpScene {
  posekit::camera::PinholeCamera<S> camera{posekit::camera::Pinhole<S>(S(600), S(600), S(320), S(240), 640, 480)};
  Isometry3<S> T_camera_object = Isometry3<S>::Identity();
  std::vector<Vector3<S>> points;
  std::vector<posekit::Vector2<S>> pixels;
  std::vector<bool> is_outlier;
};

template <typename S>
PnpScene<S> make_pnp_scene(std::mt19937& rng, int n, double outlier_fraction) {
  PnpScene<S> scene;
  Vector6<S> xi;
  xi << S(0.05), S(-0.03), S(1.6), S(0.3), S(-0.4), S(0.2);
  scene.T_camera_object = posekit::se3::exp(xi);
  std::uniform_real_distribution<double> u(-0.25, 0.25), angle(0, 2 * posekit::kPi), offset(20, 200);
  const int outliers = static_cast<int>(outlier_fraction * n + 0.5);
  while (static_cast<int>(scene.points.size()) < n) {
    const Vector3<S> X = draw3<S>(u, rng);
    posekit::Vector2<S> pixel;
    if (!scene.camera.project(scene.T_camera_object * X, pixel)) continue;
    const bool outlier = static_cast<int>(scene.points.size()) < outliers;
    if (outlier) {
      const double a = angle(rng), d = offset(rng);
      pixel += posekit::Vector2<S>(S(d * std::cos(a)), S(d * std::sin(a)));
    }
    scene.points.push_back(X);
    scene.pixels.push_back(pixel);
    scene.is_outlier.push_back(outlier);
  }
  return scene;
}

/// The truth perturbed by a rotation of exactly `angle` about a random axis and a translation
/// of up to `max_t` per axis.
template <typename S>
Isometry3<S> perturb(std::mt19937& rng, const Isometry3<S>& T, double angle, double max_t) {
  std::uniform_real_distribution<double> t(-max_t, max_t);
  Vector6<S> d;
  d.template head<3>() = draw3<S>(t, rng);
  d.template tail<3>() = random_rotation_vector<S>(rng, angle);
  return posekit::se3::retract(T, d);
}

}  // namespace posekit_test
