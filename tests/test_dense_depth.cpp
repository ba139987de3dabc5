// depth/dense.hpp and track/tracker.hpp: the dense-depth modality (point-to-plane against the
// model's faces) and the tracker skeleton it runs in, on the synthetic depth sequence.
#include "support.hpp"

#include <posekit/depth/dense.hpp>
#include <posekit/depth/synthetic.hpp>
#include <posekit/filter/kalman_se3.hpp>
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
using Dense = depth::DenseDepth<camera::PinholeCamera<S>>;
template <typename S>
using DenseTracker = track::Tracker<track::ConstantVelocity<S>, Dense<S>>;

struct NoGate {  // a modality without gate(): not a modality
  using Scalar = float;
  template <typename Frame>
  Status prepare(const Frame&, const Isometry3<float>&, int) {
    return Status::ok();
  }
  bool active() const { return false; }
  Result<float> update_scale(const Isometry3<float>&) { return 1.f; }
  template <typename A>
  Status linearize(const Isometry3<float>&, A&) const {
    return Status::ok();
  }
  track::Evidence<float> evidence(const Isometry3<float>&) const { return {}; }
  float weight() const { return 1; }
};
static_assert(track::is_modality_v<Dense<float>, track::RgbdFrame<float>>);
static_assert(track::is_modality_v<Dense<double>, track::RgbdFrame<double>>);
static_assert(!track::is_modality_v<NoGate, track::RgbdFrame<float>>);

template <typename S>
Isometry3<S> disturbed(const Isometry3<S>& T, S degrees, const Vector3<S>& axis, const Vector3<S>& shift) {
  Isometry3<S> D = T;
  D.linear() = Eigen::AngleAxis<S>(degrees * S(kPi / 180), axis.normalized()).toRotationMatrix() * T.linear();
  D.translation() += shift;
  return D;
}

template <typename S>
double rotation_deg(const Isometry3<S>& A, const Isometry3<S>& B) {
  return double(se3::rotation_distance(A, B)) * 180 / kPi;
}

struct SequenceRun {
  double p90_deg = 0, p90_m = 0;  ///< 90th percentiles of the rotation and the part centre's errors from frame 3
  int lost = 0;
  int uncertain = 0, ill_conditioned = 0;  ///< Uncertain frames, and of them those the conditioning flagged
};

/// Tracks the synthetic sequence's first `frames` frames from a 4 deg / 1.5 cm start with the
/// depth camera at T_depth_camera from the tracking camera.
template <typename S, typename Motion = track::ConstantVelocity<S>>
SequenceRun track_sequence(const Isometry3<S>& T_depth_camera, int frames, const Motion& motion = Motion()) {
  typename depth::SyntheticSequence<S>::Options so;
  so.frames = 72;  // up to ~2.5 degrees per frame (the dense modality has no pyramid)
  depth::SyntheticSequence<S> seq(so);
  Dense<S> dense(seq.camera(), T_depth_camera);
  REQUIRE(dense.status());
  REQUIRE(dense.set_model(seq.model().view()));
  track::Tracker<Motion, Dense<S>> tracker(std::make_tuple(dense), track::TrackerOptions<S>(), motion);
  REQUIRE(tracker.status());
  REQUIRE(tracker.set_pivot(Vector3<S>(0, 0, S(0.03))));
  const Isometry3<S> T_camera_depth = T_depth_camera.inverse();
  REQUIRE(tracker.reset(disturbed<S>(Isometry3<S>(T_camera_depth * seq.pose(0)), S(4), Vector3<S>(1, -2, 1),
                                     Vector3<S>(S(0.01), S(-0.01), S(0.005)))));
  Image<S> depth;
  typename track::Tracker<Motion, Dense<S>>::Report report;
  std::vector<double> deg, m;
  SequenceRun run;
  for (int k = 0; k < frames; ++k) {
    Isometry3<S> T_gt;
    REQUIRE(seq.frame(k, depth, T_gt));
    track::RgbdFrame<S> frame;
    frame.depth = ImageView<const S>(depth.view());
    REQUIRE(tracker.track(frame, report));
    const Isometry3<S> T_true = T_camera_depth * T_gt;
    run.lost += report.state == TrackingState::Lost;
    run.uncertain += report.state == TrackingState::Uncertain;
    run.ill_conditioned += report.reason == track::Reason::IllConditioned;
    if (k < 3) continue;  // the start's error is being corrected
    deg.push_back(rotation_deg(report.T_camera_object, T_true));
    const Vector3<S> centre = T_true * Vector3<S>(0, 0, S(0.03));
    m.push_back(double((report.T_camera_object * T_true.inverse() * centre - centre).norm()));
  }
  run.p90_deg = percentile(deg, 0.9);
  run.p90_m = percentile(m, 0.9);
  return run;
}

/// Depth alone sees the part's faces from some views nearly along one plane (the plate
/// frontal): those frames are Uncertain for their conditioning, and only those.
void check_run(const SequenceRun& run) {
  CAPTURE(run.p90_deg, run.p90_m, run.lost, run.uncertain, run.ill_conditioned);
  CHECK(run.lost == 0);
  CHECK(run.uncertain == run.ill_conditioned);
  CHECK(run.uncertain <= 6);  // of 72 (24 instrumented)
  CHECK(run.p90_deg < 0.5);
  CHECK(run.p90_m < 0.002);
}
/// Frame k of the synthetic sequence, its truth, and a dense modality with the part's model.
template <typename S>
struct SyntheticFrame {
  depth::SyntheticSequence<S> seq;
  Image<S> depth;
  Isometry3<S> T_gt;
  track::RgbdFrame<S> frame;
  Dense<S> dense{seq.camera()};
  explicit SyntheticFrame(int k) {
    REQUIRE(seq.frame(k, depth, T_gt));
    frame.depth = ImageView<const S>(depth.view());
    REQUIRE(dense.set_model(seq.model().view()));
  }
};

/// J_c of a contour site against central differences at T (Tol<S>::jacobian, relative to J's size).
template <typename S, typename DenseCue, typename Site>
void check_contour_jacobian(const DenseCue& dense, const Site& c, const Isometry3<S>& T) {
  Eigen::Matrix<S, 1, 6> J;
  S r;
  REQUIRE(dense.contour_residual(c, T, r, &J));
  const auto f = [&](const Isometry3<S>& X) {
    S v = 0;
    REQUIRE(dense.contour_residual(c, X, v));
    return Eigen::Matrix<S, 1, 1>(v);
  };
  const Eigen::Matrix<S, 1, 6> numeric = numeric_pose_jacobian<1>(f, T);
  CAPTURE(J, numeric);
  CHECK((numeric - J).cwiseAbs().maxCoeff() < Tol<S>::jacobian * (S(1) + J.cwiseAbs().maxCoeff()));
}
}  // namespace

TEMPLATE_TEST_CASE("plane_residual: a signed distance with its analytic Jacobian", "[depth][dense]", float, double) {
  using S = TestType;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int trial = 0; trial < 20; ++trial) {
    const Isometry3<S> T = random_pose<S>(rng, 0.5, 0.3);
    const Vector3<S> n = draw3<S>(u, rng).normalized();
    const Vector4<S> plane = (Vector4<S>() << n, S(0.05)).finished();
    const Vector3<S> p = draw3<S>(u, rng) * S(0.2) + Vector3<S>(0, 0, S(0.6));
    Eigen::Matrix<S, 1, 6> J;
    const S r = depth::plane_residual(plane, p, T, &J);
    // The same distance from the point moved into the object frame.
    CHECK(std::abs(r - (n.dot(T.inverse() * p) + S(0.05))) < Tol<S>::tight * 100);
    const auto residual = [&](const Isometry3<S>& X) { return Eigen::Matrix<S, 1, 1>(depth::plane_residual(plane, p, X)); };
    CHECK(relative_error(numeric_pose_jacobian<1>(residual, T), J) < Tol<S>::jacobian);
  }
}

TEST_CASE("DenseDepth: the gradient of its robust cost is the finite difference of the cost", "[depth][dense]") {
  using S = double;  // a float sum of a thousand residuals keeps no digits for a difference quotient
  SyntheticFrame<S> f(3);
  Dense<S>& dense = f.dense;
  const Isometry3<S> T = disturbed<S>(f.T_gt, S(1), Vector3<S>(0, 1, 1), Vector3<S>(S(0.002), S(0), S(-0.001)));
  REQUIRE(dense.prepare(f.frame, T));
  REQUIRE(dense.active());
  CHECK(dense.samples() > 1000);  // of ~1900 grid points on the part
  REQUIRE(dense.update_scale(T));
  solve::NormalEquations<S, 6> ne;
  REQUIRE(dense.linearize(T, ne));
  const auto cost = [&](const Isometry3<S>& X) {
    solve::NormalEquations<S, 6> at;
    REQUIRE(dense.linearize(X, at));
    return Eigen::Matrix<S, 1, 1>(at.cost);
  };
  // d/d delta of 0.5 sum rho(r^2) is sum rho'(r^2) r J = g.
  const Eigen::Matrix<S, 1, 6> numeric = numeric_pose_jacobian<1>(cost, T);
  CAPTURE(numeric, ne.g.transpose());
  CHECK((numeric - ne.g.transpose()).cwiseAbs().maxCoeff() < 1e-6 * ne.g.cwiseAbs().maxCoeff());
}

TEMPLATE_TEST_CASE("DenseDepth's contour rows: J_c is the finite difference of r_c, and r_c measures a known shift",
                   "[depth][dense]", float, double) {
  using S = TestType;
  SyntheticFrame<S> f(3);
  Dense<S>& dense = f.dense;
  const track::RgbdFrame<S>& frame = f.frame;
  const Isometry3<S>& T_gt = f.T_gt;
  // At the truth the model's contour is the measured one: the residuals are within a pixel.
  REQUIRE(dense.prepare(frame, T_gt));
  const auto& at_truth = dense.contour_sites();
  REQUIRE(at_truth.size() > 100);
  std::vector<double> px;
  for (const auto& c : at_truth) {
    S r;
    REQUIRE(dense.contour_residual(c, T_gt, r));
    px.push_back(std::abs(double(r / c.metres_per_pixel)));
  }
  CAPTURE(at_truth.size(), percentile(px, 0.5), percentile(px, 0.9));
  CHECK(percentile(px, 0.5) < 0.75);
  // Shifted 4 mm sideways, the sites whose normal is along the shift see it in their residual.
  Isometry3<S> T = T_gt;
  T.translation().x() += S(0.004);
  REQUIRE(dense.prepare(frame, T));
  std::vector<double> along;
  for (const auto& c : dense.contour_sites()) {
    if (!(std::abs(c.normal.x()) > S(0.95))) continue;
    S r;
    REQUIRE(dense.contour_residual(c, T, r));
    along.push_back(double(r) / double(c.normal.x()));  // metres moved along +x at the site
  }
  REQUIRE(along.size() > 10);
  CAPTURE(along.size(), percentile(along, 0.5));
  CHECK(std::abs(percentile(along, 0.5) - 0.004) < 0.0015);
  // J_c against central differences, at a pose away from the sites' own.
  const Isometry3<S> T_eval = disturbed<S>(T, S(0.5), Vector3<S>(1, 0, 1), Vector3<S>(S(0.001), S(-0.001), S(0)));
  int checked = 0;
  for (std::size_t i = 0; i < dense.contour_sites().size(); i += 7, ++checked) {
    CAPTURE(i);
    check_contour_jacobian(dense, dense.contour_sites()[i], T_eval);
  }
  CHECK(checked > 10);
}

TEMPLATE_TEST_CASE(
    "DenseDepth's contour rows through a lens: the per-round linearisation is the projection at the "
    "round's pose, close to it nearby, and J_c its finite difference",
    "[depth][dense]", float, double) {
  using S = TestType;
  using LensCamera = camera::Camera<camera::Pinhole<S>, camera::InverseBrownConrady<S>>;
  static_assert(depth::DenseDepth<LensCamera>::kDistorted && !Dense<S>::kDistorted);
  SyntheticFrame<S> f(3);
  // The castle's RealSense coefficients (pixels to rays); the synthetic depth is a pinhole's, so
  // the contours searched are off by the lens, which the properties below do not depend on.
  const LensCamera lens(f.seq.camera().projection(),
                        camera::InverseBrownConrady<S>(S(0.165), S(-0.0508), S(0.00436), S(0.00541), S(0.250)));
  depth::DenseDepth<LensCamera> dense(lens);
  REQUIRE(dense.set_model(f.seq.model().view()));
  const Isometry3<S> T = disturbed<S>(f.T_gt, S(1), Vector3<S>(0, 1, 1), Vector3<S>(S(0.002), 0, 0));
  REQUIRE(dense.prepare(f.frame, T));
  REQUIRE(dense.contour_sites().size() > 50);
  const S half = S(0.5) * S(dense.options().step);
  const auto exact = [&](const auto& c, const Isometry3<S>& X) {  // (z / f) (n . (pi(M X X_o) - e) + step / 2)
    Vector2<S> u = Vector2<S>::Zero();
    REQUIRE(lens.project_unbounded(X * c.point, u));
    return c.metres_per_pixel * (c.normal.dot(u - c.edge) + half);
  };
  const Isometry3<S> T_near = disturbed<S>(T, S(0.3), Vector3<S>(1, 0, 1), Vector3<S>(S(0.0005), S(-0.0005), 0));
  double worst_at = 0, worst_near = 0;
  int checked = 0;
  for (std::size_t i = 0; i < dense.contour_sites().size(); i += 5, ++checked) {
    const auto& c = dense.contour_sites()[i];
    S r;
    REQUIRE(dense.contour_residual(c, T, r));
    worst_at = std::max(worst_at, std::abs(double(r - exact(c, T)) / double(c.metres_per_pixel)));
    REQUIRE(dense.contour_residual(c, T_near, r));
    worst_near = std::max(worst_near, std::abs(double(r - exact(c, T_near)) / double(c.metres_per_pixel)));
    CAPTURE(i);
    check_contour_jacobian(dense, c, T_near);
  }
  CAPTURE(checked, worst_at, worst_near);
  CHECK(checked > 10);
  CHECK(worst_at < (std::is_same_v<S, float> ? 2e-3 : 1e-6));  // pixels
  CHECK(worst_near < 0.02);                                    // pixels, 0.3 deg / 0.7 mm from the round's pose
}

TEMPLATE_TEST_CASE("DenseDepth's contour rows: none where the image's edge cuts the model", "[depth][dense]", float, double) {
  using S = TestType;
  SyntheticFrame<S> f(3);
  const camera::Pinhole<S> K = f.seq.camera().projection();
  // The part moved sideways until its centre is on the image's left edge, and its depth rendered there.
  Isometry3<S> T = f.T_gt;
  const Vector3<S> c = T.translation();
  T.translation().x() -= (K.fx * c.x() / c.z() + K.cx) * c.z() / K.fx;
  render::Renderer<S> renderer;
  render::RenderMaps<S> maps;
  REQUIRE(renderer.render(f.seq.model().view(), K, T, maps));
  Image<S> depth(K.width, K.height);
  for (int y = 0; y < K.height; ++y)
    for (int x = 0; x < K.width; ++x) depth(x, y) = std::isfinite(maps.depth(x, y)) ? maps.depth(x, y) : S(0);
  REQUIRE(maps.bounds.x0 == 0);  // the image's edge cuts it
  track::RgbdFrame<S> frame;
  frame.depth = ImageView<const S>(depth.view());
  REQUIRE(f.dense.prepare(frame, T));
  REQUIRE(f.dense.contour_sites().size() > 50);  // its top, bottom and right-hand outline
  // The cut would give sites facing left at the edge; the outline's own reach it facing up or down.
  double nearest = 1e9;
  for (const auto& site : f.dense.contour_sites())
    if (site.normal.x() < S(-0.7)) nearest = std::min(nearest, double(site.edge.x()));
  CAPTURE(nearest);
  CHECK(nearest > 4.0);
}

TEMPLATE_TEST_CASE("Tracker<ConstantVelocity, DenseDepth> follows the synthetic part, its depth camera there or beside it",
                   "[depth][dense][track]", float, double) {
  using S = TestType;
  check_run(track_sequence<S>(Isometry3<S>::Identity(), full_or_instrumented(72, 24)));
  // The tracked camera 10 cm beside the depth camera and turned 5 degrees (the frame's depth
  // is the depth camera's): the pose follows in the tracked camera's frame.
  Isometry3<S> T_depth_camera = Isometry3<S>::Identity();
  T_depth_camera.linear() = Eigen::AngleAxis<S>(S(5 * kPi / 180), Vector3<S>::UnitY()).toRotationMatrix();
  T_depth_camera.translation() = Vector3<S>(S(-0.1), S(0.01), S(0.005));
  check_run(track_sequence<S>(T_depth_camera, full_or_instrumented(72, 24)));
}

TEMPLATE_TEST_CASE("Tracker<KalmanMotion, DenseDepth>: the Kalman filter on SE(3) as the motion model",
                   "[depth][dense][track][kalman]", float, double) {
  using S = TestType;
  filter::KalmanMotion<S> motion;
  Matrix6<S> R = Matrix6<S>::Zero();  // the frame's pose: about 1 mm and 0.2 deg
  R.diagonal() << Vector3<S>::Constant(S(1e-6)), Vector3<S>::Constant(S(1.2e-5));
  REQUIRE(motion.set_measurement_covariance(R));
  // With the fixed covariance (information scale 0), then with the solve's information
  // (R = H^-1, the default): the same sequence, no frame lost. The information trusts the
  // prediction along the directions the frame constrains weakly; from the disturbed start, with
  // the velocity not yet learnt, that costs a transient of up to 5.5 mm around the ill-conditioned
  // frames 8-11 (hence 3 mm on the first 24 frames), and over the whole sequence it is the better.
  motion.set_information_scale(S(0));
  const SequenceRun fixed = track_sequence<S>(Isometry3<S>::Identity(), full_or_instrumented(72, 24), motion);
  motion.set_information_scale(S(1));
  const SequenceRun informed = track_sequence<S>(Isometry3<S>::Identity(), full_or_instrumented(72, 24), motion);
  CAPTURE(fixed.p90_deg, fixed.p90_m, informed.p90_deg, informed.p90_m, fixed.lost, informed.lost);
  CHECK(fixed.lost == 0);
  CHECK(fixed.p90_deg < 0.5);
  CHECK(fixed.p90_m < 0.002);
  CHECK(informed.lost == 0);
  CHECK(informed.p90_deg < 0.5);
  CHECK(informed.p90_m < 0.003);
  if (!kSanitized) {  // the whole sequence
    CHECK(informed.p90_deg < 1.1 * fixed.p90_deg);
    CHECK(informed.p90_m < 1.1 * fixed.p90_m);
  }
}

TEMPLATE_TEST_CASE("Tracker: the report's information is the joint H about the camera, whatever the pivot",
                   "[depth][dense][track][kalman]", float, double) {
  // The solve steps about a pivot; the report moves its H to the camera's origin. Two
  // trackers with pivots 10 cm apart solve the same frame to the same pose, so their reported
  // information must agree (H about the pivot differs between them by the pivot's adjoint).
  using S = TestType;
  depth::SyntheticSequence<S> seq;
  Image<S> depth;
  Isometry3<S> T_gt;
  REQUIRE(seq.frame(5, depth, T_gt));
  track::RgbdFrame<S> frame;
  frame.depth = ImageView<const S>(depth.view());
  const Isometry3<S> start = disturbed<S>(T_gt, S(1), Vector3<S>(1, -2, 1), Vector3<S>(S(0.003), S(-0.002), S(0.002)));
  std::array<Matrix6<S>, 2> H;
  std::array<Isometry3<S>, 2> T;
  const std::array<Vector3<S>, 2> pivots = {Vector3<S>(0, 0, S(0.03)), Vector3<S>(S(0.08), S(-0.06), 0)};
  for (int i = 0; i < 2; ++i) {
    Dense<S> dense(seq.camera());
    REQUIRE(dense.set_model(seq.model().view()));
    DenseTracker<S> tracker(std::make_tuple(dense));
    REQUIRE(tracker.set_pivot(pivots[std::size_t(i)]));
    REQUIRE(tracker.reset(start));
    typename DenseTracker<S>::Report report;
    REQUIRE(tracker.track(frame, report));
    REQUIRE(report.state != TrackingState::Lost);
    H[std::size_t(i)] = report.information;
    T[std::size_t(i)] = report.T_camera_object;
  }
  const double tol = std::is_same_v<S, float> ? 1e-2 : 1e-5;
  CHECK(double((T[0].matrix() - T[1].matrix()).norm()) < tol);
  CAPTURE(H[0], H[1]);
  INFO("relative difference " << double((H[0] - H[1]).norm()) / double(H[0].norm()));
  CHECK(double((H[0] - H[1]).norm()) < (std::is_same_v<S, float> ? 1e-3 : 1e-9) * double(H[0].norm()));  // 0.14 untransformed
  CHECK(Eigen::LLT<Matrix6<S>>(H[0]).info() == Eigen::Success);  // the part's depth constrains every direction
}

TEST_CASE("Tracker and DenseDepth: bad input gives a named Status and leaves the pose unchanged", "[depth][dense][track]") {
  using S = float;
  depth::SyntheticSequence<S> seq;
  Image<S> depth;
  Isometry3<S> T_gt;
  REQUIRE(seq.frame(0, depth, T_gt));
  Dense<S> dense(seq.camera());
  REQUIRE(dense.set_model(seq.model().view()));
  DenseTracker<S> tracker(std::make_tuple(dense));
  track::RgbdFrame<S> frame;
  frame.depth = ImageView<const S>(depth.view());
  DenseTracker<S>::Report report;
  CHECK(tracker.track(frame, report).code() == StatusCode::InvalidArgument);  // no pose yet
  REQUIRE(tracker.reset(T_gt));

  // A depth image of another size, an empty one: the modality's Status, the pose unchanged.
  Image<S> small(320, 240);
  frame.depth = ImageView<const S>(small.view());
  CHECK(tracker.track(frame, report).code() == StatusCode::SizeMismatch);
  CHECK(report.state == TrackingState::Lost);
  CHECK(tracker.pose().isApprox(T_gt));
  frame.depth = ImageView<const S>();
  CHECK(tracker.track(frame, report).code() == StatusCode::EmptyInput);
  CHECK(tracker.pose().isApprox(T_gt));

  // No data this frame (nothing measured): processed, Lost for want of a solve, pose kept.
  Image<S> none(depth.width(), depth.height());
  none.fill(S(0));
  frame.depth = ImageView<const S>(none.view());
  CHECK(tracker.track(frame, report));
  CHECK(report.state == TrackingState::Lost);
  CHECK(report.reason == track::Reason::NotSolved);
  CHECK(report.modalities[0].status.code() == StatusCode::TooFewCorrespondences);
  CHECK(tracker.pose().isApprox(T_gt));

  // A non-finite prior, a non-finite reset, a pose behind the camera.
  Isometry3<S> nan_pose = T_gt;
  nan_pose(0, 3) = std::numeric_limits<S>::quiet_NaN();
  frame.depth = ImageView<const S>(depth.view());
  CHECK(tracker.track(frame, report, &nan_pose).code() == StatusCode::NonFinite);
  CHECK(tracker.reset(nan_pose).code() == StatusCode::NonFinite);
  Isometry3<S> behind = T_gt;
  behind.translation().z() = -1;
  CHECK(tracker.reset(behind).code() == StatusCode::BehindCamera);
  CHECK(tracker.pose().isApprox(T_gt));
  CHECK(tracker.track(frame, report));  // and the good frame still tracks
  CHECK(report.state == TrackingState::Tracking);

  // A non-finite depth_M_color, bad options, no model.
  Isometry3<S> bad_M = Isometry3<S>::Identity();
  bad_M(1, 1) = std::numeric_limits<S>::infinity();
  CHECK(Dense<S>(seq.camera(), bad_M).status().code() == StatusCode::NonFinite);
  depth::DenseDepthOptions<S> bad;
  bad.step = 0;
  CHECK(Dense<S>(seq.camera(), Isometry3<S>::Identity(), bad).status().code() == StatusCode::InvalidArgument);
  bad = {};
  bad.max_scale = bad.min_scale / 2;
  CHECK(Dense<S>(seq.camera(), Isometry3<S>::Identity(), bad).status().code() == StatusCode::InvalidArgument);
  Dense<S> no_model(seq.camera());
  CHECK(no_model.prepare(frame, T_gt).code() == StatusCode::InvalidArgument);
  bad = {};
  bad.gate.max_step_rotation = 0;  // the step bound lives in the modality's gate
  CHECK(Dense<S>(seq.camera(), Isometry3<S>::Identity(), bad).status().code() == StatusCode::InvalidArgument);
  track::TrackerOptions<S> bad_tracker;
  bad_tracker.rounds = 0;
  CHECK(DenseTracker<S>(std::make_tuple(dense), bad_tracker).status().code() == StatusCode::InvalidArgument);
}
