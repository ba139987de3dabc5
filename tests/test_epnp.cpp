// EPnP (pose/epnp.hpp): the exact pose from exact bearings for random non-planar and planar
// scenes, close to the robust optimum with 0.5 px noise, and a Status for bad input; float
// and double.
#include "pnp_scene.hpp"
#include "support.hpp"

#include <posekit/pose/epnp.hpp>
#include <posekit/pose/pnp.hpp>

#include <catch2/catch.hpp>

using namespace posekit;
using namespace posekit_test;

namespace {

template <typename S>
double angle_between(const Isometry3<S>& A, const Isometry3<S>& B) {
  return Eigen::AngleAxisd((A.linear().transpose() * B.linear()).template cast<double>()).angle();
}

}  // namespace

TEMPLATE_TEST_CASE("EPnP: exact poses from exact bearings, non-planar and planar scenes", "[epnp]", float, double) {
  using S = TestType;
  std::mt19937 rng(21);
  std::uniform_real_distribution<double> u(-0.3, 0.3), depth(0.8, 3.0);
  const double tol = std::is_same_v<S, float> ? 2e-3 : 1e-7;
  for (const bool planar : {false, true}) {
    double worst_angle = 0, worst_t = 0;
    for (int trial = 0; trial < 100; ++trial) {
      Vector6<S> xi;
      for (int k = 0; k < 6; ++k) xi[k] = S(k < 3 ? u(rng) : 3 * u(rng));
      xi[2] += S(2);  // in front
      const Isometry3<S> T_true = se3::exp(xi);
      const int n = 4 + trial % 20;
      std::vector<Vector3<S>> X, y;
      for (int i = 0; i < n; ++i) {
        const Vector3<S> p(S(u(rng)), S(u(rng)), planar ? S(0) : S(u(rng)));
        const Vector3<S> c = T_true * p;
        if (!(c.z() > S(0.1))) continue;
        X.push_back(p);
        y.push_back(c.normalized());
      }
      if (X.size() < 4) continue;
      Isometry3<S> T = Isometry3<S>::Identity();
      REQUIRE(pose::epnp(y.data(), X.data(), X.size(), T));
      worst_angle = std::max(worst_angle, angle_between(T, T_true));
      worst_t = std::max(worst_t, double((T.translation() - T_true.translation()).norm()));
    }
    INFO((planar ? "planar" : "non-planar") << ": worst " << worst_angle << " rad, " << worst_t << " m");
    CHECK(worst_angle < tol);
    CHECK(worst_t < 3 * tol);
  }
}

TEMPLATE_TEST_CASE("EPnP with 0.5 px noise lands near the reprojection optimum", "[epnp]", float, double) {
  using S = TestType;
  std::mt19937 rng(8);
  PnpScene<S> scene = make_pnp_scene<S>(rng, 100, 0.0);
  std::normal_distribution<double> noise(0, 0.5);
  std::vector<Vector3<S>> y;
  for (auto& px : scene.pixels) {
    px += Vector2<S>(S(noise(rng)), S(noise(rng)));
    Vector3<S> ray;
    REQUIRE(scene.camera.ray(px, ray));
    y.push_back(ray);
  }
  Isometry3<S> T = Isometry3<S>::Identity(), T_opt = scene.T_camera_object;
  REQUIRE(pose::epnp(y.data(), scene.points.data(), y.size(), T));
  REQUIRE(pose::refine_pnp(scene.camera, scene.points.data(), scene.pixels.data(), y.size(), T_opt).usable());
  CHECK(angle_between(T, T_opt) < 0.5 * kPi / 180);
  CHECK(double((T.translation() - T_opt.translation()).norm()) < 0.01);
  // And refine_pnp from EPnP's pose reaches the same optimum.
  Isometry3<S> T_ref = T;
  REQUIRE(pose::refine_pnp(scene.camera, scene.points.data(), scene.pixels.data(), y.size(), T_ref).usable());
  CHECK(angle_between(T_ref, T_opt) < (std::is_same_v<S, float> ? 1e-3 : 1e-8));
}

TEMPLATE_TEST_CASE("EPnP bad input: a named Status and the pose unchanged", "[epnp][status]", float, double) {
  using S = TestType;
  std::vector<Vector3<S>> X{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 1}};
  std::vector<Vector3<S>> y{{0, 0, 1}, {S(0.1), 0, 1}, {0, S(0.1), 1}, {S(0.05), S(0.05), 1}, {S(-0.1), S(0.1), 1}};
  const Isometry3<S> start(Eigen::Translation<S, 3>(1, 2, 3));
  Isometry3<S> T = start;
  CHECK(pose::epnp(y.data(), X.data(), 3, T).code() == StatusCode::TooFewCorrespondences);
  auto line = X;
  for (std::size_t i = 0; i < line.size(); ++i) line[i] = Vector3<S>(S(i), 0, 0);
  CHECK(pose::epnp(y.data(), line.data(), line.size(), T).code() == StatusCode::Degenerate);
  auto same = X;
  for (auto& p : same) p = X[0];
  CHECK(pose::epnp(y.data(), same.data(), same.size(), T).code() == StatusCode::Degenerate);
  auto behind = y;
  behind[2].z() = -1;
  CHECK(pose::epnp(behind.data(), X.data(), X.size(), T).code() == StatusCode::InvalidArgument);
  auto nan = X;
  nan[1].y() = std::numeric_limits<S>::quiet_NaN();
  CHECK(pose::epnp(y.data(), nan.data(), nan.size(), T).code() == StatusCode::NonFinite);
  CHECK(T.matrix() == start.matrix());
}
