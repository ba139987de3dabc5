// SQPnP (pose/sqpnp.hpp): the exact pose from exact bearings for random non-planar, planar,
// nearly planar and wide-angle (beyond 90 deg) scenes; with noise, an object-space error no
// larger than at the truth, EPnP's pose or the reprojection optimum (it is the global minimum);
// a Status for bad input with the pose unchanged; float and double.
#include "pnp_scene.hpp"
#include "support.hpp"

#include <posekit/pose/epnp.hpp>
#include <posekit/pose/pnp.hpp>
#include <posekit/pose/sqpnp.hpp>

#include <catch2/catch.hpp>

using namespace posekit;
using namespace posekit_test;

namespace {

template <typename S>
double sqpnp_angle(const Isometry3<S>& A, const Isometry3<S>& B) {
  return Eigen::AngleAxisd((A.linear().transpose() * B.linear()).template cast<double>()).angle();
}

/// The object-space error sum_i |Q_i (T X_i)|^2 at the translation that minimises it for T's
/// rotation (the quantity SQPnP minimises), computed directly.
template <typename S>
double sqpnp_object_space_error(const Isometry3<S>& T, const std::vector<Vector3<S>>& y, const std::vector<Vector3<S>>& X) {
  Eigen::Matrix3d sumQ = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  const Eigen::Matrix3d R = T.linear().template cast<double>();
  for (std::size_t i = 0; i < X.size(); ++i) {
    const Eigen::Vector3d u = y[i].template cast<double>().normalized();
    const Eigen::Matrix3d Q = Eigen::Matrix3d::Identity() - u * u.transpose();
    sumQ += Q;
    b -= Q * R * X[i].template cast<double>();
  }
  const Eigen::Vector3d t = sumQ.ldlt().solve(b);
  double e = 0;
  for (std::size_t i = 0; i < X.size(); ++i) {
    const Eigen::Vector3d u = y[i].template cast<double>().normalized();
    const Eigen::Vector3d p = R * X[i].template cast<double>() + t;
    e += (p - u * u.dot(p)).squaredNorm();
  }
  return e;
}

enum class SqpnpShape { NonPlanar, Planar, NearlyPlanar, WideAngle };

const char* shape_name(SqpnpShape s) {
  switch (s) {
    case SqpnpShape::NonPlanar: return "non-planar";
    case SqpnpShape::Planar: return "planar";
    case SqpnpShape::NearlyPlanar: return "nearly planar (1e-5 thick)";
    case SqpnpShape::WideAngle: return "wide-angle";
  }
  return "";
}

/// A random pose and 4-23 points of the given shape seen from it, with exact unit bearings.
template <typename S>
void sqpnp_scene(std::mt19937& rng, SqpnpShape shape, int n, Isometry3<S>& T_true, std::vector<Vector3<S>>& X,
                 std::vector<Vector3<S>>& y) {
  std::uniform_real_distribution<double> u(-0.3, 0.3), wide(-3, 3);
  Vector6<S> xi;
  for (int k = 0; k < 6; ++k) xi[k] = S(k < 3 ? u(rng) : 3 * u(rng));
  if (shape != SqpnpShape::WideAngle) xi[2] += S(2);  // in front; a wide-angle camera sits among the points
  T_true = se3::exp(xi);
  X.clear(), y.clear();
  while (static_cast<int>(X.size()) < n) {
    Vector3<S> p(S(u(rng)), S(u(rng)), S(u(rng)));
    if (shape == SqpnpShape::Planar) p.z() = 0;
    if (shape == SqpnpShape::NearlyPlanar) p.z() = S(1e-5 * u(rng));
    if (shape == SqpnpShape::WideAngle) p = Vector3<S>(S(wide(rng)), S(wide(rng)), S(wide(rng)));
    const Vector3<S> c = T_true * p;
    if (shape != SqpnpShape::WideAngle && !(c.z() > S(0.1))) continue;
    if (!(c.norm() > S(0.2))) continue;
    X.push_back(p);
    y.push_back(c.normalized());
  }
}

}  // namespace

TEMPLATE_TEST_CASE("SQPnP: exact poses from exact bearings, planar, near-degenerate and wide-angle scenes", "[sqpnp]", float,
                   double) {
  using S = TestType;
  std::mt19937 rng(34);
  const double tol = std::is_same_v<S, float> ? 2e-3 : 1e-7;
  for (const SqpnpShape shape : {SqpnpShape::NonPlanar, SqpnpShape::Planar, SqpnpShape::NearlyPlanar, SqpnpShape::WideAngle}) {
    double worst_angle = 0, worst_t = 0;
    int behind = 0;
    for (int trial = 0; trial < 200; ++trial) {
      Isometry3<S> T_true;
      std::vector<Vector3<S>> X, y;
      sqpnp_scene(rng, shape, 4 + trial % 20, T_true, X, y);
      for (const auto& b : y) behind += b.z() < 0;
      Isometry3<S> T = Isometry3<S>::Identity();
      pose::SqpnpSummary summary;
      REQUIRE(pose::sqpnp(y.data(), X.data(), X.size(), T, &summary));
      CHECK(summary.in_front == X.size());
      worst_angle = std::max(worst_angle, sqpnp_angle(T, T_true));
      worst_t = std::max(worst_t, double((T.translation() - T_true.translation()).norm()));
    }
    INFO(shape_name(shape) << ": worst " << worst_angle << " rad, " << worst_t << " m");
    CHECK(worst_angle < tol);
    CHECK(worst_t < 3 * tol);
    if (shape == SqpnpShape::WideAngle) CHECK(behind > 100);  // rays beyond 90 deg were part of it
  }
}

TEMPLATE_TEST_CASE("SQPnP with 1 px noise is the global minimum of the object-space error", "[sqpnp]", float, double) {
  using S = TestType;
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0, 1.0);
  const double slack = std::is_same_v<S, float> ? 1e-4 : 1e-9;  // relative
  for (int trial = 0; trial < 50; ++trial) {
    PnpScene<S> scene = make_pnp_scene<S>(rng, 6 + trial % 40, 0.0);
    std::vector<Vector3<S>> y;
    for (auto& px : scene.pixels) {
      px += Vector2<S>(S(noise(rng)), S(noise(rng)));
      Vector3<S> ray;
      REQUIRE(scene.camera.ray(px, ray));
      y.push_back(ray);
    }
    Isometry3<S> T = Isometry3<S>::Identity(), T_epnp = T, T_opt = scene.T_camera_object;
    pose::SqpnpSummary summary;
    REQUIRE(pose::sqpnp(y.data(), scene.points.data(), y.size(), T, &summary));
    REQUIRE(pose::epnp(y.data(), scene.points.data(), y.size(), T_epnp));
    REQUIRE(pose::refine_pnp(scene.camera, scene.points.data(), scene.pixels.data(), y.size(), T_opt).usable());
    const double e = sqpnp_object_space_error(T, y, scene.points);
    INFO("trial " << trial << ": n = " << y.size() << ", cost " << e << " (summary " << summary.cost << ")");
    CHECK(e == Approx(summary.cost).epsilon(std::is_same_v<S, float> ? 1e-2 : 1e-6));
    for (const Isometry3<S>* other : {&scene.T_camera_object, &T_epnp, &T_opt})
      CHECK(e <= sqpnp_object_space_error(*other, y, scene.points) * (1 + slack));
    // Near, not at, the reprojection optimum: the two errors weigh the points differently,
    // which shows most with few points.
    const double near = y.size() >= 20 ? 0.5 : 2.0;
    CHECK(sqpnp_angle(T, T_opt) < near * kPi / 180);
    CHECK(double((T.translation() - T_opt.translation()).norm()) < near * 0.02);
  }
}

TEMPLATE_TEST_CASE("SQPnP bad input: a named Status and the pose unchanged", "[sqpnp][status]", float, double) {
  using S = TestType;
  std::vector<Vector3<S>> X{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 1}};
  std::vector<Vector3<S>> y{{0, 0, 1}, {S(0.1), 0, 1}, {0, S(0.1), 1}, {S(0.05), S(0.05), 1}, {S(-0.1), S(0.1), 1}};
  const Isometry3<S> start(Eigen::Translation<S, 3>(1, 2, 3));
  Isometry3<S> T = start;
  CHECK(pose::sqpnp(y.data(), X.data(), 3, T).code() == StatusCode::TooFewCorrespondences);
  CHECK(pose::sqpnp<S>(nullptr, X.data(), X.size(), T).code() == StatusCode::TooFewCorrespondences);
  auto line = X;
  for (std::size_t i = 0; i < line.size(); ++i) line[i] = Vector3<S>(S(i), 0, 0);
  CHECK(pose::sqpnp(y.data(), line.data(), line.size(), T).code() == StatusCode::Degenerate);
  auto same = X;
  for (auto& p : same) p = X[0];
  CHECK(pose::sqpnp(y.data(), same.data(), same.size(), T).code() == StatusCode::Degenerate);
  auto parallel = y;
  for (auto& b : parallel) b = y[0];
  CHECK(pose::sqpnp(parallel.data(), X.data(), X.size(), T).code() == StatusCode::Degenerate);
  auto zero = y;
  zero[2].setZero();
  CHECK(pose::sqpnp(zero.data(), X.data(), X.size(), T).code() == StatusCode::InvalidArgument);
  auto nan = X;
  nan[1].y() = std::numeric_limits<S>::quiet_NaN();
  CHECK(pose::sqpnp(y.data(), nan.data(), nan.size(), T).code() == StatusCode::NonFinite);
  auto inf = y;
  inf[4].x() = std::numeric_limits<S>::infinity();
  CHECK(pose::sqpnp(inf.data(), X.data(), X.size(), T).code() == StatusCode::NonFinite);
  CHECK(T.matrix() == start.matrix());
}
