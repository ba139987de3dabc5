// The joint RGB-D tracker: edges (edge/modality.hpp) and dense depth (depth/dense.hpp) in one
// robust solve (track/tracker.hpp), on a synthetic scene where each cue alone slides.
#include "support.hpp"

#include <posekit/depth/dense.hpp>
#include <posekit/depth/projective.hpp>
#include <posekit/edge/modality.hpp>
#include <posekit/edge/synthetic.hpp>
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
using Edges = edge::EdgeModality<camera::PinholeCamera<S>>;
template <typename S>
using Depth = depth::DenseDepth<camera::PinholeCamera<S>>;
template <typename S>
using Motion = track::ConstantVelocity<S>;

/// A plate (16 x 11 x 1 cm) 0.8 m ahead, tilted 9 and 6 degrees, swaying a centimetre and turning
/// about its normal. Depth sees one plane: the plate's in-plane position and turn are not in
/// it. The edges see the outline of a small far plate: its distance and tilt are weak in them.
template <typename S>
Isometry3<S> plate_pose(int k) {
  Isometry3<S> T = Isometry3<S>::Identity();
  T.linear() = (Eigen::AngleAxis<S>(S(0.02 * std::sin(0.3 * k)), Vector3<S>::UnitZ()) *
                Eigen::AngleAxis<S>(S(0.15), Vector3<S>::UnitX()) * Eigen::AngleAxis<S>(S(0.1), Vector3<S>::UnitY()))
                   .toRotationMatrix();
  T.translation() = Vector3<S>(S(0.01 * std::sin(0.2 * k)), S(0.008 * std::cos(0.25 * k)), S(0.8 + 0.005 * std::sin(0.15 * k)));
  return T;
}

template <typename S>
struct PlateScene {
  render::Mesh<S> mesh = render::make_box<S>(Vector3<S>(S(0.16), S(0.11), S(0.01)));
  camera::Pinhole<S> pinhole{S(525), S(525), S(319.5), S(239.5), 640, 480};
  Image<std::uint8_t> grey;
  Image<S> depth{640, 480};
  render::Renderer<S> renderer;
  render::RenderMaps<S> maps;
  std::mt19937 rng{5};

  /// Frame k: the grey image (flat shading, a cluttered background, noise 2 grey levels) and
  /// the depth (exact, plus 1 mm Gaussian noise; 0 off the plate).
  track::RgbdFrame<S> frame(int k) {
    edge::SceneOptions<S> scene;
    scene.seed = unsigned(k + 1);
    REQUIRE(edge::render_scene(mesh.view(), pinhole, plate_pose<S>(k), scene, grey));
    REQUIRE(renderer.render(mesh.view(), pinhole, plate_pose<S>(k), maps));
    std::normal_distribution<double> noise(0, 0.001);
    for (int y = 0; y < pinhole.height; ++y)
      for (int x = 0; x < pinhole.width; ++x) {
        const S d = maps.depth(x, y);
        depth(x, y) = std::isfinite(d) ? S(double(d) + noise(rng)) : S(0);
      }
    track::RgbdFrame<S> f;
    f.grey = ImageView<const std::uint8_t>(grey.view());
    f.depth = ImageView<const S>(depth.view());
    return f;
  }
};

/// The dense cue's plane rows only (without its occluding contour, which holds the plate's
/// in-plane position: the last test case).
template <typename S>
depth::DenseDepthOptions<S> planes_only() {
  depth::DenseDepthOptions<S> o;
  o.contour = false;
  return o;
}

/// The plate scene and its two cues, their models set.
template <typename S>
struct PlateCues {
  PlateScene<S> scene;
  camera::PinholeCamera<S> camera{scene.pinhole};
  Edges<S> edges{camera};
  Depth<S> depth{camera, Isometry3<S>::Identity(), planes_only<S>()};
  PlateCues() {
    REQUIRE(edges.set_model(scene.mesh.view()));
    REQUIRE(depth.set_model(scene.mesh.view()));
  }
};

struct PlateRun {
  std::vector<double> deg;         ///< per frame from 3 on: rotation error
  double worst_mm = 0;             ///< the plate centre's largest error from frame 3 on
  double worst_in_plane_mm = 0;    ///< its component across the line of sight
  double worst_along_axis_mm = 0;  ///< and along it
  int tracking = 0;
};

/// Tracks 20 frames of the plate (8 under the sanitizers) from a start 1.7 deg and 6 mm off.
template <typename S, typename Tracker>
PlateRun track_plate(Tracker& tracker) {
  PlateScene<S> scene;
  Isometry3<S> T0 = plate_pose<S>(0);
  T0.linear() = Eigen::AngleAxis<S>(S(0.03), Vector3<S>(1, 1, 0).normalized()).toRotationMatrix() * T0.linear();
  T0.translation() += Vector3<S>(S(0.004), S(-0.003), S(0.004));
  REQUIRE(tracker.reset(T0));
  typename Tracker::Report report;
  PlateRun run;
  for (int k = 0; k < full_or_instrumented(20, 8); ++k) {
    REQUIRE(tracker.track(scene.frame(k), report));
    run.tracking += report.state == TrackingState::Tracking;
    if (k < 3) continue;  // the start's error is being corrected
    const Isometry3<S> T = plate_pose<S>(k);
    const Isometry3<S> E = report.T_camera_object * T.inverse();
    const Vector3<S> centre = T.translation(), moved = E * centre - centre;
    run.deg.push_back(double(so3::angle(so3::log(Matrix3<S>(E.linear())))) * 180 / kPi);
    run.worst_mm = std::max(run.worst_mm, double(moved.norm()) * 1000);
    run.worst_in_plane_mm = std::max(run.worst_in_plane_mm, double(moved.template head<2>().norm()) * 1000);
    run.worst_along_axis_mm = std::max(run.worst_along_axis_mm, double(std::abs(moved.z())) * 1000);
  }
  return run;
}

/// A cue of `rows` unit rows pulling the model's origin to `target` (camera frame, metres) and
/// the rotation to the identity, at a fixed robust scale `sigma`: alone, its optimum is the target.
template <typename S>
struct PullTo {
  using Scalar = S;
  Vector3<S> target = Vector3<S>::Zero();
  S sigma = 1;
  int rows = 1;
  track::GateOptions<S> thresholds;

  Status prepare(const track::RgbdFrame<S>&, const Isometry3<S>&, int) { return Status::ok(); }
  bool active() const { return true; }
  Result<S> update_scale(const Isometry3<S>&) { return sigma; }
  /// r = (t - target, log R); for the left increment (v, w), dt = v + w x t and dlog R = w at R = I.
  template <typename Accumulator>
  Status linearize(const Isometry3<S>& T, Accumulator& ne) {
    Eigen::Matrix<S, 6, 6> J = Eigen::Matrix<S, 6, 6>::Identity();
    J.template topRightCorner<3, 3>() = -so3::hat(T.translation());
    Vector6<S> r;
    r << T.translation() - target, so3::log(Matrix3<S>(T.linear()));
    ne.add(J, r, S(rows));
    return Status::ok();
  }
  track::Evidence<S> evidence(const Isometry3<S>&) {
    track::Evidence<S> e;
    e.solved = true;
    e.fitness = 1;
    return e;
  }
  S weight() const { return 1; }
  const track::GateOptions<S>& gate() const { return thresholds; }
};

/// The same cue with a fixed noise (the contract's optional noise()).
template <typename S>
struct NoisyPullTo : PullTo<S> {
  S nu = 0;
  S noise() const { return nu; }
};

}  // namespace

TEMPLATE_TEST_CASE("The joint solve weighs each cue by lambda / s^2: its robust scale, or its fixed noise when it states one",
                   "[track][joint]", float, double) {
  using S = TestType;
  PullTo<S> a;  // no noise(): weighed by its robust scale
  a.target = Vector3<S>(S(0.01), S(0), S(0.5));
  a.sigma = S(0.5);
  a.rows = 3;
  NoisyPullTo<S> b;
  b.target = Vector3<S>(S(-0.01), S(0.004), S(0.52));
  b.sigma = S(4);
  b.rows = 2;
  static_assert(track::is_modality_v<PullTo<S>, track::RgbdFrame<S>>);
  static_assert(track::is_modality_v<NoisyPullTo<S>, track::RgbdFrame<S>>);
  CHECK(track::noise_of(a) == 0);

  // The optimum is the mean of the targets weighed by f_k = rows_k / s_k^2, and the information
  // about the translation is (f_a + f_b) I.
  const auto check = [&](S nu_b, S s_b) {
    b.nu = nu_b;
    track::Tracker<Motion<S>, PullTo<S>, NoisyPullTo<S>> tracker(std::make_tuple(a, b));
    Isometry3<S> start = Isometry3<S>::Identity();
    start.translation() = Vector3<S>(0, 0, S(0.51));
    REQUIRE(tracker.reset(start));
    typename decltype(tracker)::Report report;
    REQUIRE(tracker.track(track::RgbdFrame<S>{}, report));
    const S f_a = S(3) / (a.sigma * a.sigma), f_b = S(2) / (s_b * s_b);
    const Vector3<S> expected = (f_a * a.target + f_b * b.target) / (f_a + f_b);
    CAPTURE(nu_b, report.T_camera_object.translation().transpose(), expected.transpose());
    CHECK((report.T_camera_object.translation() - expected).norm() < S(1e-5));
    CHECK(so3::angle(so3::log(Matrix3<S>(report.T_camera_object.linear()))) < S(1e-5));
    const Matrix3<S> H_t = report.information.template topLeftCorner<3, 3>();
    CHECK((H_t - (f_a + f_b) * Matrix3<S>::Identity()).norm() < S(1e-3) * (f_a + f_b));
  };
  check(S(0), b.sigma);     // b without a noise: its scale, 4, weighs it; the result lies near a's target
  check(S(0.5), S(0.5));    // its noise, 0.5, in place of its scale: the two count as their rows
  check(S(0.05), S(0.05));  // a small noise: b's target dominates
}

TEMPLATE_TEST_CASE("Edges alone slide along the line of sight and depth alone across it, together they hold", "[track][joint]",
                   float, double) {
  using S = TestType;
  PlateCues<S> cues;

  track::Tracker<Motion<S>, Edges<S>> edges_alone(std::make_tuple(cues.edges));
  const PlateRun e = track_plate<S>(edges_alone);
  track::Tracker<Motion<S>, Depth<S>> depth_alone(std::make_tuple(cues.depth));
  const PlateRun d = track_plate<S>(depth_alone);
  track::Tracker<Motion<S>, Edges<S>, Depth<S>> joint(std::make_tuple(cues.edges, cues.depth));
  const PlateRun j = track_plate<S>(joint);
  CAPTURE(percentile(e.deg, 0.9), e.worst_along_axis_mm, e.worst_in_plane_mm, percentile(d.deg, 0.9), d.worst_in_plane_mm,
          d.worst_along_axis_mm, percentile(j.deg, 0.9), j.worst_mm, j.tracking);
  // Measured (float): edges alone p90 3.0 deg, 3.1 mm along the axis, 0.19 mm across it; depth
  // alone 13.2 mm across, 1.3 mm along; joint p90 0.11 deg, 0.19 mm at worst.
  CHECK(j.tracking == full_or_instrumented(20, 8));
  CHECK(percentile(j.deg, 0.9) < 0.2);
  CHECK(*std::max_element(j.deg.begin(), j.deg.end()) < 0.3);
  CHECK(j.worst_mm < 1.0);
  if (kSanitized) return;  // the slides grow over the whole run
  CHECK(e.worst_along_axis_mm > 1.5);
  CHECK(d.worst_in_plane_mm > 5.0);
}

TEST_CASE("The joint tracker: a cue with no data leaves the frame to the others, and bad input names its Status",
          "[track][joint]") {
  using S = float;
  PlateCues<S> cues;
  track::Tracker<Motion<S>, Edges<S>, Depth<S>> joint(std::make_tuple(cues.edges, cues.depth));
  REQUIRE(joint.reset(plate_pose<S>(0)));
  decltype(joint)::Report report;
  track::RgbdFrame<S> frame = cues.scene.frame(0);
  REQUIRE(joint.track(frame, report));
  CHECK(report.state == TrackingState::Tracking);

  // The depth camera sees nothing this frame: the edges carry it.
  Image<S> none(640, 480, S(0));
  frame = cues.scene.frame(1);
  frame.depth = ImageView<const S>(none.view());
  REQUIRE(joint.track(frame, report));
  CHECK(report.modalities[0].active);
  CHECK(!report.modalities[1].active);
  CHECK(report.modalities[1].status.code() == StatusCode::TooFewCorrespondences);
  CHECK(report.state == TrackingState::Tracking);

  // Colour and depth of different sizes: the depth cue's SizeMismatch, the pose unchanged.
  const Isometry3<S> before = joint.pose();
  Image<S> small(320, 240, S(0.8));
  frame = cues.scene.frame(2);
  frame.depth = ImageView<const S>(small.view());
  CHECK(joint.track(frame, report).code() == StatusCode::SizeMismatch);
  CHECK(report.state == TrackingState::Lost);
  CHECK(joint.pose().isApprox(before));
  // No grey image: the edge cue's EmptyInput.
  frame = cues.scene.frame(2);
  frame.grey = ImageView<const std::uint8_t>();
  CHECK(joint.track(frame, report).code() == StatusCode::EmptyInput);
  CHECK(joint.pose().isApprox(before));
  // An edge cue with bad options, and one without a model.
  edge::EdgeModalityOptions<S> bad;
  bad.min_scale = 0;
  CHECK(Edges<S>(cues.camera, bad).status().code() == StatusCode::InvalidArgument);
  Edges<S> no_model(cues.camera);
  CHECK(no_model.prepare(cues.scene.frame(3), plate_pose<S>(3), 0).code() == StatusCode::InvalidArgument);
}

TEST_CASE("Round tolerances: a further round only after a correction larger than them", "[track][joint]") {
  using S = float;
  PlateCues<S> cues;
  const track::RgbdFrame<S> still = cues.scene.frame(0);  // the plate stands still: shown 6 times
  const auto run = [&](const track::TrackerOptions<S>& options, std::vector<int>& rounds) {
    track::Tracker<Motion<S>, Edges<S>, Depth<S>> tracker(std::make_tuple(cues.edges, cues.depth), options);
    REQUIRE(tracker.status());
    Isometry3<S> T0 = plate_pose<S>(0);
    T0.translation() += Vector3<S>(S(0.004), S(-0.003), S(0.004));  // the first frame corrects 6 mm
    REQUIRE(tracker.reset(T0));
    typename decltype(tracker)::Report report;
    for (int k = 0; k < 6; ++k) {
      REQUIRE(tracker.track(still, report));
      CHECK(report.state == TrackingState::Tracking);
      rounds.push_back(report.rounds);
    }
    return double((report.T_camera_object.translation() - plate_pose<S>(0).translation()).norm()) * 1000;
  };
  std::vector<int> always, settled;
  track::TrackerOptions<S> every;
  every.round_rotation_tolerance = every.round_translation_tolerance = 0;
  const double mm_always = run(every, always);
  track::TrackerOptions<S> tolerant;  // the defaults: 0.25 deg, 1 mm
  const double mm_settled = run(tolerant, settled);
  CAPTURE(always, settled, mm_always, mm_settled);
  CHECK(always == std::vector<int>(6, 2));
  CHECK(settled.front() == 2);                                                            // the start's 6 mm, then prepared again
  CHECK(std::vector<int>(settled.begin() + 2, settled.end()) == std::vector<int>(4, 1));  // nothing left to correct
  CHECK(mm_settled < 0.5);
  CHECK(std::abs(mm_settled - mm_always) < 0.1);
  // A coarse-to-fine cue's levels are all run: the projective depth cue's min_rounds().
  depth::ProjectiveDepthOptions<S> icp_options;
  icp_options.pyramid.levels = 2;
  depth::ProjectiveDepth<camera::PinholeCamera<S>> icp(cues.camera, Isometry3<S>::Identity(), icp_options);
  REQUIRE(icp.set_model(cues.scene.mesh.view()));
  CHECK(icp.min_rounds() == 2);
  track::Tracker<Motion<S>, Edges<S>, depth::ProjectiveDepth<camera::PinholeCamera<S>>> coarse_to_fine(
      std::make_tuple(cues.edges, icp));
  REQUIRE(coarse_to_fine.reset(plate_pose<S>(0)));
  decltype(coarse_to_fine)::Report report;
  for (int k = 0; k < 3; ++k) {
    REQUIRE(coarse_to_fine.track(still, report));
    CHECK(report.rounds == 2);
  }
  tolerant.round_translation_tolerance = S(-1);
  CHECK(track::validate(tolerant).code() == StatusCode::InvalidArgument);
}

TEMPLATE_TEST_CASE("Dense depth's occluding contour holds the plate in the plane its face alone leaves free", "[track][joint]",
                   float, double) {
  using S = TestType;
  PlateCues<S> cues;
  Depth<S> with_contour(cues.camera);
  REQUIRE(with_contour.set_model(cues.scene.mesh.view()));
  track::Tracker<Motion<S>, Depth<S>> depth_alone(std::make_tuple(with_contour));
  const PlateRun d = track_plate<S>(depth_alone);
  CAPTURE(percentile(d.deg, 0.9), d.worst_in_plane_mm, d.worst_along_axis_mm, d.tracking);
  // Measured (float / double): p90 0.34 / 0.55 deg (the turn about the normal, from an outline
  // of 1.5 mm pixels at the half-resolution render), 0.96 / 1.24 mm across the line of sight at
  // worst (13.2 mm without the contour: the first test case), 0.20 / 0.25 mm along it.
  CHECK(d.tracking == full_or_instrumented(20, 8));
  CHECK(percentile(d.deg, 0.9) < 1.0);
  CHECK(d.worst_in_plane_mm < 2.5);
  CHECK(d.worst_along_axis_mm < 1.0);
}
