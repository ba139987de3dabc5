// depth/projective.hpp: the projective (ICP) depth modality of the tracker skeleton: its
// residual's Jacobian against finite differences (symmetric and point-to-plane), the synthetic
// sequence tracked with the depth camera there or beside the tracked one, and bad input.
#include "support.hpp"

#include <posekit/depth/projective.hpp>
#include <posekit/depth/synthetic.hpp>
#include <posekit/track/tracker.hpp>

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

using namespace posekit;
using namespace posekit_test;

namespace {
template <typename S>
using Projective = depth::ProjectiveDepth<camera::PinholeCamera<S>>;
template <typename S>
using ProjectiveTracker = track::Tracker<track::ConstantVelocity<S>, Projective<S>>;
static_assert(track::is_modality_v<Projective<float>, track::RgbdFrame<float>>);
static_assert(track::is_modality_v<Projective<double>, track::RgbdFrame<double>>);

template <typename S>
Isometry3<S> turned(const Isometry3<S>& T, S degrees, const Vector3<S>& axis, const Vector3<S>& shift) {
  Isometry3<S> D = T;
  D.linear() = Eigen::AngleAxis<S>(degrees * S(kPi / 180), axis.normalized()).toRotationMatrix() * T.linear();
  D.translation() += shift;
  return D;
}
}  // namespace

TEMPLATE_TEST_CASE("projective_residual: symmetric and point-to-plane, with analytic Jacobians", "[depth][projective]", float,
                   double) {
  using S = TestType;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int trial = 0; trial < 20; ++trial) {
    const Isometry3<S> T = random_pose<S>(rng, 0.5, 0.3);
    const Isometry3<S> M = random_pose<S>(rng, 0.3, 0.1);
    const Vector3<S> X = draw3<S>(u, rng) * S(0.05);
    const Vector3<S> n_X = draw3<S>(u, rng).normalized();
    const Vector3<S> q = M * (T * X) + draw3<S>(u, rng) * S(0.01);
    const Vector3<S> n_q = draw3<S>(u, rng).normalized();
    for (bool symmetric : {true, false}) {
      Eigen::Matrix<S, 1, 6> J;
      const S r = depth::projective_residual(X, n_X, q, n_q, M, T, symmetric, &J);
      const Vector3<S> e = M * (T * X) - q;
      const S expected = symmetric ? e.dot(M.linear() * T.linear() * n_X + n_q) / 2 : e.dot(n_q);
      CHECK(std::abs(r - expected) < Tol<S>::tight * 100);
      const auto residual = [&](const Isometry3<S>& A) {
        return Eigen::Matrix<S, 1, 1>(depth::projective_residual(X, n_X, q, n_q, M, A, symmetric));
      };
      CAPTURE(symmetric);
      CHECK(relative_error(numeric_pose_jacobian<1>(residual, T), J) < Tol<S>::jacobian);
    }
  }
}

TEMPLATE_TEST_CASE("Tracker<ConstantVelocity, ProjectiveDepth> follows the synthetic part, its depth camera there or beside it",
                   "[depth][projective][track]", float, double) {
  using S = TestType;
  const int frames = full_or_instrumented(72, 24);
  for (int beside = 0; beside < 2; ++beside) {
    Isometry3<S> T_depth_camera = Isometry3<S>::Identity();
    if (beside) {  // the tracked camera 10 cm beside the depth camera and turned 5 degrees
      T_depth_camera.linear() = Eigen::AngleAxis<S>(S(5 * kPi / 180), Vector3<S>::UnitY()).toRotationMatrix();
      T_depth_camera.translation() = Vector3<S>(S(-0.1), S(0.01), S(0.005));
    }
    depth::SyntheticSequence<S> seq;
    Projective<S> projective(seq.camera(), T_depth_camera);
    REQUIRE(projective.status());
    REQUIRE(projective.set_model(seq.model().view()));
    ProjectiveTracker<S> tracker(std::make_tuple(projective));
    REQUIRE(tracker.set_pivot(Vector3<S>(0, 0, S(0.03))));
    const Isometry3<S> T_camera_depth = T_depth_camera.inverse();
    // A 4 deg / 1.5 cm start.
    REQUIRE(tracker.reset(turned<S>(Isometry3<S>(T_camera_depth * seq.pose(0)), S(4), Vector3<S>(1, -2, 1),
                                    Vector3<S>(S(0.01), S(-0.01), S(0.005)))));
    Image<S> depth;
    typename ProjectiveTracker<S>::Report report;
    std::vector<double> deg, m;
    int lost = 0;
    for (int k = 0; k < frames; ++k) {
      Isometry3<S> T_gt;
      REQUIRE(seq.frame(k, depth, T_gt));
      track::RgbdFrame<S> frame;
      frame.depth = ImageView<const S>(depth.view());
      REQUIRE(tracker.track(frame, report));
      lost += report.state == TrackingState::Lost;
      if (k < 3) continue;  // the start's error is being corrected
      const Isometry3<S> T_true = T_camera_depth * T_gt;
      deg.push_back(double(se3::rotation_distance(report.T_camera_object, T_true)) * 180 / kPi);
      const Vector3<S> centre = T_true * Vector3<S>(0, 0, S(0.03));
      m.push_back(double((report.T_camera_object * T_true.inverse() * centre - centre).norm()));
    }
    CAPTURE(beside, percentile(deg, 0.9), percentile(m, 0.9), lost);
    CHECK(lost == 0);
    CHECK(percentile(deg, 0.9) < 0.5);
    CHECK(percentile(m, 0.9) < 0.002);
  }
}

TEST_CASE("ProjectiveDepth: bad input gives a named Status and leaves the pose unchanged", "[depth][projective][track]") {
  using S = float;
  depth::SyntheticSequence<S> seq;
  Image<S> depth;
  Isometry3<S> T_gt;
  REQUIRE(seq.frame(0, depth, T_gt));
  Projective<S> projective(seq.camera());
  ProjectiveTracker<S> no_model(std::make_tuple(projective));
  REQUIRE(no_model.reset(T_gt));
  track::RgbdFrame<S> frame;
  frame.depth = ImageView<const S>(depth.view());
  ProjectiveTracker<S>::Report report;
  CHECK(no_model.track(frame, report).code() == StatusCode::InvalidArgument);  // no model
  REQUIRE(projective.set_model(seq.model().view()));
  ProjectiveTracker<S> tracker(std::make_tuple(projective));
  REQUIRE(tracker.reset(T_gt));
  Image<S> small(320, 240);
  frame.depth = ImageView<const S>(small.view());
  CHECK(tracker.track(frame, report).code() == StatusCode::SizeMismatch);
  CHECK(tracker.pose().isApprox(T_gt));
  // Options out of range and a non-finite depth_M_color: status() says so.
  depth::ProjectiveDepthOptions<S> bad;
  bad.max_points = 2;
  CHECK(Projective<S>(seq.camera(), Isometry3<S>::Identity(), bad).status().code() == StatusCode::InvalidArgument);
  Isometry3<S> nan = Isometry3<S>::Identity();
  nan.translation().x() = std::numeric_limits<S>::quiet_NaN();
  CHECK(Projective<S>(seq.camera(), nan).status().code() == StatusCode::NonFinite);
  // A model out of view: no data, the frame Lost and the pose kept.
  frame.depth = ImageView<const S>(depth.view());
  Isometry3<S> away = T_gt;
  away.translation().z() = -1;
  REQUIRE(tracker.track(frame, report, &away));
  CHECK(report.state == TrackingState::Lost);
  CHECK(tracker.pose().isApprox(T_gt));
}
