// filter/edge_likelihood.hpp and filter/particle_tracker.hpp: the edge likelihood peaks at the
// true pose and its spread widens its reach; the particle tracker converges from a start the
// IRLS edge tracker does not, is Lost on black frames without drifting and re-acquires the
// object after them; bad input.
#include "support.hpp"

#include <posekit/edge/synthetic.hpp>
#include <posekit/edge/tracker.hpp>
#include <posekit/filter/depth_likelihood.hpp>
#include <posekit/filter/edge_likelihood.hpp>
#include <posekit/filter/joint_likelihood.hpp>
#include <posekit/filter/particle_tracker.hpp>
#include <posekit/render/mesh.hpp>

#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <vector>

using namespace posekit;
using namespace posekit::filter;

namespace {
template <typename S>
camera::Pinhole<S> test_camera() {
  return camera::Pinhole<S>(S(600), S(600), S(320), S(240), 640, 480);
}

/// The bracket 0.45 m in front of the camera, turned so that three of its sides show.
template <typename S>
Isometry3<S> bracket_pose(S turn = S(0)) {
  Isometry3<S> T = Isometry3<S>::Identity();
  T.linear() = (Eigen::AngleAxis<S>(S(2.3), Vector3<S>::UnitX()) * Eigen::AngleAxis<S>(S(0.5) + turn, Vector3<S>::UnitZ()))
                   .toRotationMatrix();
  T.translation() = Vector3<S>(S(0.01), S(-0.01), S(0.45));
  return T;
}

template <typename S>
Vector6<S> twist(double a, double b, double c, double d, double e, double f) {
  return (Vector6<S>() << S(a), S(b), S(c), S(d), S(e), S(f)).finished();
}

template <typename S>
double rotation_deg(const Isometry3<S>& a, const Isometry3<S>& b) {
  return double(se3::rotation_distance(a, b)) * 180 / kPi;
}
template <typename S>
double translation_mm(const Isometry3<S>& a, const Isometry3<S>& b) {
  return double((a.translation() - b.translation()).norm()) * 1000;
}

template <typename S>
Image<std::uint8_t> scene_at(const render::Mesh<S>& mesh, const Isometry3<S>& T, unsigned seed = 1) {
  edge::SceneOptions<S> scene;
  scene.seed = seed;
  Image<std::uint8_t> frame;
  REQUIRE(edge::render_scene(mesh.view(), test_camera<S>(), T, scene, frame));
  return frame;
}
}  // namespace

TEMPLATE_TEST_CASE("EdgeLikelihood: highest at the true pose in each direction, and the spread reaches further",
                   "[filter][edge_likelihood]", float, double) {
  using S = TestType;
  const render::Mesh<S> mesh = render::make_bracket<S>();
  const Isometry3<S> T_true = bracket_pose<S>();
  const Image<std::uint8_t> frame = scene_at(mesh, T_true);
  EdgeLikelihood<camera::Pinhole<S>> likelihood(test_camera<S>());
  REQUIRE(likelihood.set_model(mesh.view()));
  REQUIRE(likelihood.prepare(ImageView<const std::uint8_t>(frame.view()), T_true));
  CHECK(likelihood.samples().size() == likelihood.options().samples);
  PoseParticle<S> truth;
  truth.T = T_true;
  const S at_truth = likelihood.log_likelihood(truth);
  CHECK(likelihood.evidence(truth) > S(0.6));
  CHECK(at_truth == Approx(-likelihood.options().sharpness * (S(1) - likelihood.evidence(truth))).epsilon(1e-4));
  for (int k = 0; k < 6; ++k) {
    for (double sign : {1.0, -1.0}) {
      Vector6<S> d = Vector6<S>::Zero();
      d(k) = S(sign * (k < 3 ? 0.004 : 0.03));  // 4 mm or 1.7 deg about the object's origin
      PoseParticle<S> off;
      off.T = T_true * se3::exp(d);
      INFO("direction " << k << " sign " << sign);
      CHECK(likelihood.log_likelihood(off) < at_truth);
    }
  }
  // A 5-px shift sideways: the narrow box (s = 1) finds almost nothing there, the wide one (s = 6) much of it.
  PoseParticle<S> shifted;
  shifted.T = T_true;
  shifted.T.translation().x() += S(5) * T_true.translation().z() / S(600);
  likelihood.set_spread(1);
  const S narrow = likelihood.evidence(shifted);
  likelihood.set_spread(6);
  const S wide = likelihood.evidence(shifted);
  CHECK(wide > narrow + S(0.15));
  // begin_recursion: first_spread at r = 0, last_spread at the last.
  likelihood.begin_recursion(0, 3);
  CHECK(likelihood.spread() == likelihood.options().first_spread);
  likelihood.begin_recursion(2, 3);
  CHECK(likelihood.spread() == likelihood.options().last_spread);
}

TEMPLATE_TEST_CASE("EdgeLikelihood: a black frame has no evidence, and bad input is refused", "[filter][edge_likelihood]", float,
                   double) {
  using S = TestType;
  const render::Mesh<S> mesh = render::make_bracket<S>();
  const Isometry3<S> T_true = bracket_pose<S>();
  EdgeLikelihood<camera::Pinhole<S>> likelihood(test_camera<S>());
  Image<std::uint8_t> black(640, 480, 0), small(320, 240, 0);
  PoseParticle<S> truth;
  truth.T = T_true;
  CHECK(likelihood.prepare(ImageView<const std::uint8_t>(black.view()), T_true).code() == StatusCode::InvalidArgument);
  REQUIRE(likelihood.set_model(mesh.view()));
  CHECK(likelihood.prepare(ImageView<const std::uint8_t>(small.view()), T_true).code() == StatusCode::SizeMismatch);
  const Image<std::uint8_t> empty;
  CHECK(likelihood.prepare(ImageView<const std::uint8_t>(empty.view()), T_true).code() == StatusCode::EmptyInput);
  CHECK(likelihood.log_likelihood(truth) == -std::numeric_limits<S>::infinity());
  Isometry3<S> behind = T_true;
  behind.translation().z() = S(-0.4);
  CHECK(likelihood.prepare(ImageView<const std::uint8_t>(black.view()), behind).code() == StatusCode::BehindCamera);
  Isometry3<S> away = T_true;
  away.translation().x() = S(5);  // far out of view: no visible samples
  CHECK(likelihood.prepare(ImageView<const std::uint8_t>(black.view()), away).code() == StatusCode::TooFewCorrespondences);
  Isometry3<S> nan = T_true;
  nan(0, 3) = std::numeric_limits<S>::quiet_NaN();
  CHECK(likelihood.prepare(ImageView<const std::uint8_t>(black.view()), nan).code() == StatusCode::NonFinite);
  REQUIRE(likelihood.prepare(ImageView<const std::uint8_t>(black.view()), T_true));
  CHECK(likelihood.evidence(truth) == S(0));
  CHECK(likelihood.log_likelihood(truth) == -likelihood.options().sharpness);
  EdgeLikelihoodOptions<S> bad;
  bad.first_spread = 0;
  CHECK(EdgeLikelihood<camera::Pinhole<S>>(test_camera<S>(), bad).status().code() == StatusCode::InvalidArgument);
  bad = EdgeLikelihoodOptions<S>();
  bad.contrast = S(0);
  CHECK(EdgeLikelihood<camera::Pinhole<S>>(test_camera<S>(), bad).status().code() == StatusCode::InvalidArgument);
}

TEMPLATE_TEST_CASE("ParticleTracker: bad options and input give their Status with the state unchanged",
                   "[filter][particle_tracker]", float, double) {
  using S = TestType;
  ParticleTrackerOptions<S> o;
  o.filter.particles = 0;
  CHECK(ParticleTracker<S>(o).status().code() == StatusCode::InvalidArgument);
  o = ParticleTrackerOptions<S>();
  o.motion.sigma(2) = std::numeric_limits<S>::quiet_NaN();
  CHECK(ParticleTracker<S>(o).status().code() == StatusCode::InvalidArgument);
  o = ParticleTrackerOptions<S>();
  o.lost_below = S(0.8);  // above tracking_above
  CHECK(ParticleTracker<S>(o).status().code() == StatusCode::InvalidArgument);

  ParticleTracker<S> tracker;
  EdgeLikelihood<camera::Pinhole<S>> likelihood(test_camera<S>());
  CHECK(tracker.track(likelihood).status.code() == StatusCode::InvalidArgument);  // no reset yet
  const Isometry3<S> T = bracket_pose<S>();
  REQUIRE(tracker.reset(T));
  Isometry3<S> behind = T;
  behind.translation().z() = S(-1);
  CHECK(tracker.reset(behind).code() == StatusCode::BehindCamera);
  CHECK(tracker.reference_pose().isApprox(T));
  // An unprepared likelihood: every particle impossible: NumericalFailure, Lost, the pose kept.
  const ParticleFrameReport<S> r = tracker.track(likelihood);
  CHECK(r.status.code() == StatusCode::NumericalFailure);
  CHECK(r.state == TrackingState::Lost);
  CHECK(tracker.reference_pose().isApprox(T));
}

TEST_CASE("ParticleTracker with the edge likelihood: from 20 deg / 5 cm off, where the IRLS tracker fails",
          "[filter][particle_tracker]") {
  using S = float;
  const render::Mesh<S> mesh = render::make_bracket<S>();
  const camera::Pinhole<S> cam = test_camera<S>();
  // Start off by 5 cm along the image's x and turned 20 deg about the viewing direction and an oblique axis.
  const Isometry3<S> T0 = bracket_pose<S>();
  Isometry3<S> T_start = T0;
  T_start.linear() = (Eigen::AngleAxis<S>(S(20 * kPi / 180), Vector3<S>(S(0.3), S(0.4), S(1)).normalized()) * T0.linear());
  T_start.translation() += Vector3<S>(S(0.05), S(0), S(0));
  REQUIRE(rotation_deg(T0, T_start) > 19.9);
  REQUIRE(translation_mm(T0, T_start) > 49);

  edge::EdgeTracker<camera::Pinhole<S>> irls(cam);
  REQUIRE(irls.set_model(mesh.view()));
  REQUIRE(irls.reset(T_start));
  ParticleTrackerOptions<S> o;
  o.filter.particles = 300;
  o.motion.sigma << S(0.01), S(0.01), S(0.01), S(0.06), S(0.06), S(0.06);
  o.anneal.recursions = 6;
  o.anneal.refine = 3;
  ParticleTracker<S> pf(o);
  REQUIRE(pf.reset(T_start, true));  // a rough start: the first frame searches about it
  EdgeLikelihoodOptions<S> lo;
  lo.first_spread = 8;
  EdgeLikelihood<camera::Pinhole<S>> likelihood(cam, lo);
  REQUIRE(likelihood.set_model(mesh.view()));
  edge::EdgeTracker<camera::Pinhole<S>> refining(cam);
  REQUIRE(refining.set_model(mesh.view()));
  REQUIRE(refining.reset(T_start));
  bool irls_ever_close = false;
  ParticleFrameReport<S> r;
  Isometry3<S> T_k = T0;
  for (int k = 0; k < 8; ++k) {
    T_k = bracket_pose<S>(S(0.01) * S(k));  // turning slowly
    const Image<std::uint8_t> frame = scene_at(mesh, T_k, unsigned(k + 1));
    const ImageView<const std::uint8_t> view(frame.view());
    edge::EdgeFrameReport<S> er;
    REQUIRE(irls.track(view, er));
    irls_ever_close =
        irls_ever_close || (rotation_deg(er.T_camera_object, T_k) < 1 && translation_mm(er.T_camera_object, T_k) < 5);
    REQUIRE(likelihood.prepare(view, pf.reference_pose()));
    REQUIRE(refining.prepare_hypotheses(view));
    EdgeRefiner<edge::EdgeTracker<camera::Pinhole<S>>> refiner{&refining, view, 2, S(0.3)};
    r = pf.track(likelihood, &refiner);
    REQUIRE(r.status);
  }
  INFO("particle filter: " << rotation_deg(r.T_camera_object, T_k) << " deg, " << translation_mm(r.T_camera_object, T_k)
                           << " mm, evidence " << r.evidence << ", state " << to_string(r.state));
  CHECK_FALSE(irls_ever_close);
  CHECK(rotation_deg(r.T_camera_object, T_k) < 1.0);
  CHECK(translation_mm(r.T_camera_object, T_k) < 5.0);
  CHECK(r.state == TrackingState::Tracking);
}

TEST_CASE("ParticleTracker: Lost on black frames with the pose kept, re-acquired after them", "[filter][particle_tracker]") {
  using S = float;
  const render::Mesh<S> mesh = render::make_bracket<S>();
  const camera::Pinhole<S> cam = test_camera<S>();
  ParticleTrackerOptions<S> o;
  o.filter.particles = 500;
  o.motion.sigma << S(0.004), S(0.004), S(0.004), S(0.02), S(0.02), S(0.02);
  o.anneal.refine = 3;  // as track_edges does: the heaviest particles refined by the IRLS tracker
  ParticleTracker<S> pf(o);
  EdgeLikelihood<camera::Pinhole<S>> likelihood(cam);
  REQUIRE(likelihood.set_model(mesh.view()));
  REQUIRE(pf.reset(bracket_pose<S>()));
  edge::EdgeTracker<camera::Pinhole<S>> refining(cam);
  REQUIRE(refining.set_model(mesh.view()));
  REQUIRE(refining.reset(bracket_pose<S>()));
  Image<std::uint8_t> black(640, 480, 0);
  std::vector<TrackingState> states;
  Isometry3<S> kept = Isometry3<S>::Identity(), T_k = Isometry3<S>::Identity();
  ParticleFrameReport<S> r;
  for (int k = 0; k < 16; ++k) {
    // The object turns 1.5 deg and moves 2 mm a frame; frames 4-7 are black (it moves meanwhile).
    T_k = bracket_pose<S>(S(0.026) * S(k));
    T_k.translation().x() += S(0.002) * S(k);
    const bool blank = k >= 4 && k <= 7;
    const Image<std::uint8_t> frame = blank ? black : scene_at(mesh, T_k, unsigned(k + 1));
    const ImageView<const std::uint8_t> view(frame.view());
    REQUIRE(likelihood.prepare(view, pf.reference_pose()));
    REQUIRE(refining.prepare_hypotheses(view));
    EdgeRefiner<edge::EdgeTracker<camera::Pinhole<S>>> refiner{&refining, view, 2, S(0.3)};
    r = pf.track(likelihood, &refiner);
    REQUIRE(r.status);
    states.push_back(r.state);
    if (k == 3) kept = r.T_camera_object;
    if (blank) {
      INFO("frame " << k);
      CHECK(r.state == TrackingState::Lost);
      CHECK(r.reason == ParticleReason::NoEvidence);
      CHECK(r.T_camera_object.isApprox(kept));  // not drifting
    }
  }
  CHECK(states[3] == TrackingState::Tracking);
  CHECK(states[8] != TrackingState::Lost);
  CHECK(states[15] == TrackingState::Tracking);
  INFO("last frame: " << rotation_deg(r.T_camera_object, T_k) << " deg, " << translation_mm(r.T_camera_object, T_k) << " mm");
  CHECK(rotation_deg(r.T_camera_object, T_k) < 1.0);
  CHECK(translation_mm(r.T_camera_object, T_k) < 5.0);
}

TEST_CASE("JointLikelihood: edges of one camera and depth of another add, and a blank depth frame has no evidence",
          "[filter][joint_likelihood]") {
  using S = float;
  const render::Mesh<S> mesh = render::make_bracket<S>();
  const camera::Pinhole<S> colour = test_camera<S>();
  const camera::PinholeCamera<S> depth_camera(camera::Pinhole<S>(S(500), S(500), S(320), S(240), 640, 480));
  Isometry3<S> T_depth_colour = Isometry3<S>::Identity();
  T_depth_colour.translation() = Vector3<S>(S(-0.1), S(0), S(0));  // the depth camera 10 cm to the colour camera's side
  const Isometry3<S> T_true = bracket_pose<S>();
  const Image<std::uint8_t> grey = scene_at(mesh, T_true);
  render::Renderer<S> renderer;
  render::RenderMaps<S> maps;
  REQUIRE(renderer.render(mesh.view(), depth_camera.projection(), T_depth_colour * T_true, maps));
  Image<S> depth(640, 480, S(0)), blank(640, 480, S(0));
  for (int y = 0; y < 480; ++y)
    for (int x = 0; x < 640; ++x) depth(x, y) = std::isfinite(maps.depth(x, y)) ? maps.depth(x, y) : S(0.8);  // a wall behind

  using Edges = EdgeLikelihood<camera::Pinhole<S>>;
  using Depth = DepthLikelihood<camera::PinholeCamera<S>>;
  JointLikelihood<Edges, Depth> joint{Edges(colour), Depth(depth_camera)};
  REQUIRE(joint.part<0>().set_model(mesh.view()));
  REQUIRE(joint.part<1>().set_sensor_pose(T_depth_colour));
  REQUIRE(joint.part<0>().prepare(ImageView<const std::uint8_t>(grey.view()), T_true));
  REQUIRE(joint.part<1>().prepare(ImageView<const S>(depth.view()), mesh.view(), T_true));
  PoseParticle<S> truth, off;
  truth.T = T_true;
  off.T = T_true * se3::exp(twist<S>(0.01, 0, 0, 0, 0.05, 0));
  CHECK(joint.log_likelihood(truth) ==
        Approx(joint.part<0>().log_likelihood(truth) + joint.part<1>().log_likelihood(truth)).epsilon(1e-5));
  CHECK(joint.evidence(truth) == Approx((joint.part<0>().evidence(truth) + joint.part<1>().evidence(truth)) / 2).epsilon(1e-5));
  CHECK(joint.part<1>().evidence(truth) > S(0.95));  // the depth camera's view, through T_depth_colour
  CHECK(joint.part<1>().log_likelihood(off) < joint.part<1>().log_likelihood(truth));
  CHECK(joint.log_likelihood(off) < joint.log_likelihood(truth));
  // Weights: {1, 0} is the edges alone; bad weights are refused and leave them as they were.
  REQUIRE(joint.set_weights({S(1), S(0)}));
  CHECK(joint.log_likelihood(truth) == Approx(joint.part<0>().log_likelihood(truth)));
  CHECK(joint.set_weights({S(0), S(0)}).code() == StatusCode::InvalidArgument);
  CHECK(joint.set_weights({S(-1), S(1)}).code() == StatusCode::InvalidArgument);
  CHECK(joint.weights()[1] == S(0));
  // begin_recursion reaches the edge part (the depth part has none).
  joint.begin_recursion(0, 3);
  CHECK(joint.part<0>().spread() == joint.part<0>().options().first_spread);
  // A frame without depth: no depth evidence (not the likelihood's neutral 1/2).
  REQUIRE(joint.part<1>().prepare(ImageView<const S>(blank.view()), mesh.view(), T_true));
  CHECK(joint.part<1>().evidence(truth) == S(0));
  CHECK(joint.part<1>().log_likelihood(truth) == Approx(-joint.part<1>().options().sharpness / 2));
  Isometry3<S> nan = T_depth_colour;
  nan(1, 3) = std::numeric_limits<S>::quiet_NaN();
  CHECK(joint.part<1>().set_sensor_pose(nan).code() == StatusCode::NonFinite);
}
