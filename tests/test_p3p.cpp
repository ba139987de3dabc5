// P3P (pose/p3p.hpp): the true pose among the solutions for random scenes, every solution
// consistent with the three rays, the expected number of solutions on a known symmetric case,
// and a Status for bad input; float and double.
#include "support.hpp"

#include <posekit/pose/p3p.hpp>

#include <catch2/catch.hpp>

#include <random>

using namespace posekit;
using namespace posekit_test;

namespace {

/// Rotation angle (rad) and translation distance between two poses.
template <typename S>
std::pair<double, double> pose_error(const Isometry3<S>& A, const Isometry3<S>& B) {
  const Eigen::Matrix3d dR = A.linear().template cast<double>().transpose() * B.linear().template cast<double>();
  const double angle = Eigen::AngleAxisd(dR).angle();
  return {angle, (A.translation() - B.translation()).template cast<double>().norm()};
}

}  // namespace

TEMPLATE_TEST_CASE("P3P: the true pose is among at most four solutions, each on the three rays", "[p3p]", float, double) {
  using S = TestType;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-0.3, 0.3), depth(0.5, 3.0);
  const double tol_angle = std::is_same_v<S, float> ? 2e-3 : 1e-7;  // rad
  int found = 0, trials = 500, max_count = 0;
  for (int trial = 0; trial < trials; ++trial) {
    Vector6<S> xi;
    for (int k = 0; k < 6; ++k) xi[k] = S(k < 3 ? u(rng) : 3 * u(rng));
    const Isometry3<S> T_true = se3::exp(xi);
    std::array<Vector3<S>, 3> X, y;
    for (int i = 0; i < 3; ++i) {
      // A point in front of the camera, expressed in the object frame.
      const Vector3<S> p_camera(S(u(rng) * 2), S(u(rng) * 2), S(depth(rng)));
      X[i] = T_true.inverse() * p_camera;
      y[i] = p_camera.normalized();
    }
    pose::P3PSolutions<S> solutions;
    REQUIRE(pose::p3p(y, X, solutions));
    REQUIRE(solutions.count <= 4);
    max_count = std::max(max_count, solutions.count);
    bool has_truth = false;
    for (int k = 0; k < solutions.count; ++k) {
      const Isometry3<S>& T = solutions.T_camera_object[k];
      // Every solution puts each point on its ray, in front.
      for (int i = 0; i < 3; ++i) {
        const Vector3<S> p = T * X[i];
        CHECK(p.z() > 0);
        CHECK(double(p.normalized().cross(y[i]).norm()) < (std::is_same_v<S, float> ? 1e-3 : 1e-8));
      }
      const auto [angle, distance] = pose_error(T, T_true);
      has_truth = has_truth || (angle < tol_angle && distance < tol_angle * 3);
    }
    found += has_truth;
  }
  INFO("found the truth in " << found << " of " << trials << ", at most " << max_count << " solutions");
  CHECK(found == trials);  // (computed in double, so float inputs lose nothing either)
  CHECK(max_count == 4);
}

TEMPLATE_TEST_CASE("P3P: a symmetric known case has its four solutions", "[p3p]", float, double) {
  using S = TestType;
  // An equilateral triangle seen head-on along its axis, from far enough that the ray pairs
  // are narrow: the classic configuration with four real solutions (Fischler & Bolles).
  std::array<Vector3<S>, 3> X, y;
  for (int i = 0; i < 3; ++i) {
    const double a = 2 * kPi * i / 3;
    X[i] = Vector3<S>(S(0.1 * std::cos(a)), S(0.1 * std::sin(a)), S(0));
    y[i] = Vector3<S>(S(0.1 * std::cos(a)), S(0.1 * std::sin(a)), S(1)).normalized();
  }
  pose::P3PSolutions<S> solutions;
  REQUIRE(pose::p3p(y, X, solutions));
  CHECK(solutions.count == 4);
  bool identity = false;
  for (int k = 0; k < solutions.count; ++k) {
    const auto [angle, distance] = pose_error(solutions.T_camera_object[k], Isometry3<S>(Eigen::Translation<S, 3>(0, 0, 1)));
    identity = identity || (angle < 1e-3 && distance < 1e-3);
  }
  CHECK(identity);
}

TEMPLATE_TEST_CASE("P3P bad input: a named Status and no solution", "[p3p][status]", float, double) {
  using S = TestType;
  std::array<Vector3<S>, 3> X{Vector3<S>(0, 0, 0), Vector3<S>(1, 0, 0), Vector3<S>(0, 1, 0)};
  std::array<Vector3<S>, 3> y{Vector3<S>(0, 0, 1), Vector3<S>(S(0.1), 0, 1), Vector3<S>(0, S(0.1), 1)};
  pose::P3PSolutions<S> solutions;
  solutions.count = 3;
  auto collinear = X;
  collinear[2] = Vector3<S>(2, 0, 0);
  CHECK(pose::p3p(y, collinear, solutions).code() == StatusCode::Degenerate);
  CHECK(solutions.count == 0);
  auto same_ray = y;
  same_ray[1] = y[0] * S(2);
  CHECK(pose::p3p(same_ray, X, solutions).code() == StatusCode::Degenerate);
  auto zero = y;
  zero[2].setZero();
  CHECK(pose::p3p(zero, X, solutions).code() == StatusCode::InvalidArgument);
  auto nan = X;
  nan[0].x() = std::numeric_limits<S>::quiet_NaN();
  CHECK(pose::p3p(y, nan, solutions).code() == StatusCode::NonFinite);
  CHECK(solutions.count == 0);
}
