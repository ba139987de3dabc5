// track/: the motion model the trackers predict with, the confidence gate they judge by, and the
// frame loop that runs both around a tracker's correction.
#include "support.hpp"

#include <posekit/track/frame_loop.hpp>
#include <posekit/track/gate.hpp>
#include <posekit/track/motion.hpp>

#include <catch2/catch.hpp>

using namespace posekit;
using namespace posekit_test;

namespace {
struct NoLose {  // misses lose(): not a motion model
  using Scalar = double;
  void reset(const Isometry3<double>&) {}
  void accept(const Isometry3<double>&) {}
  Isometry3<double> motion() const { return Isometry3<double>::Identity(); }
  Isometry3<double> predict() const { return Isometry3<double>::Identity(); }
  const Isometry3<double>& pose() const { return pose_; }
  Isometry3<double> pose_ = Isometry3<double>::Identity();
};
static_assert(track::is_motion_model_v<track::ConstantVelocity<float>>);
static_assert(track::is_motion_model_v<track::ConstantVelocity<double>>);
static_assert(!track::is_motion_model_v<NoLose>);

template <typename S>
double pose_gap(const Isometry3<S>& A, const Isometry3<S>& B) {
  return relative_error(A.matrix(), B.matrix());
}
}  // namespace

TEMPLATE_TEST_CASE("ConstantVelocity extrapolates the last increment, not the correction of a reset pose", "[track][motion]",
                   float, double) {
  using S = TestType;
  std::mt19937 rng(3);
  const Isometry3<S> T0 = random_pose<S>(rng), M = random_pose<S>(rng, 0.1, 0.02);
  const Isometry3<S> T1 = random_pose<S>(rng, 0.2, 0.05) * T0;  // the first frame corrects T0
  const Isometry3<S> T2 = M * T1;
  track::ConstantVelocity<S> motion;
  motion.reset(T0);
  CHECK(!motion.tracked());
  CHECK(pose_gap(motion.predict(), T0) < Tol<S>::tight * 10);  // T0, normalised
  motion.accept(T1);                                           // no motion yet: the correction of the start is not a velocity
  CHECK(motion.tracked());
  CHECK(pose_gap(motion.predict(), T1) == 0.0);
  motion.accept(T2);
  CHECK(pose_gap(motion.motion(), M) < Tol<S>::tight * 10);
  CHECK(pose_gap(motion.predict(), Isometry3<S>(M * T2)) < Tol<S>::tight * 10);
  CHECK(pose_gap(motion.pose(), T2) == 0.0);

  // A lost frame keeps the pose and forgets the motion; the next pose is again a correction.
  motion.lose();
  CHECK(!motion.tracked());
  CHECK(pose_gap(motion.predict(), T2) == 0.0);
  motion.accept(M * T2);
  CHECK(pose_gap(motion.predict(), Isometry3<S>(M * T2)) == 0.0);

  // Disabled: every frame starts from the last pose.
  track::ConstantVelocity<S> still(typename track::ConstantVelocity<S>::Options{false});
  still.reset(T1);
  still.accept(T1);
  still.accept(T2);
  CHECK(pose_gap(still.predict(), T2) == 0.0);
  CHECK(pose_gap(still.motion(), Isometry3<S>::Identity()) == 0.0);
}

TEMPLATE_TEST_CASE("ConstantVelocity: trust() makes the next pose motion, reset() normalises", "[track][motion]", float, double) {
  using S = TestType;
  std::mt19937 rng(4);
  const Isometry3<S> T0 = random_pose<S>(rng), M = random_pose<S>(rng, 0.1, 0.02);
  track::ConstantVelocity<S> odometry;
  odometry.reset(T0);
  odometry.trust();  // a reference frame: its pose is not an estimate
  odometry.accept(M * T0);
  CHECK(pose_gap(odometry.motion(), M) < Tol<S>::tight * 10);

  Isometry3<S> skewed = T0;
  skewed.linear() *= S(1.001);
  odometry.reset(skewed);
  const Matrix3<S> R = odometry.pose().linear();
  CHECK(relative_error(Matrix3<S>(R * R.transpose()), Matrix3<S>::Identity()) < Tol<S>::tight * 10);
  CHECK(pose_gap(odometry.motion(), Isometry3<S>::Identity()) == 0.0);
}

TEMPLATE_TEST_CASE("ConfidenceGate: Lost, Uncertain and Tracking, each with the first reason that decided", "[track][gate]",
                   float, double) {
  using S = TestType;
  track::GateOptions<S> o;
  o.min_fitness_tracking = S(0.6);
  o.min_fitness_uncertain = S(0.25);
  o.max_residual_tracking = S(0.8);
  o.min_conditioning = S(0.02);
  o.max_see_through = S(0.1);
  o.max_see_through_uncertain = S(0.3);
  REQUIRE(track::validate(o));
  const track::ConfidenceGate<S> gate(o);
  const track::Evidence<S> good{true, S(0.9), S(0.3), S(0.5), S(0.02), S(0.01), S(0.002)};
  const auto judged = [&](auto change) {
    track::Evidence<S> e = good;
    change(e);
    return gate.judge(e);
  };
  const auto is = [](track::Verdict v, TrackingState state, track::Reason reason) {
    return v.state == state && v.reason == reason;
  };
  CHECK(is(gate.judge(good), TrackingState::Tracking, track::Reason::Confident));
  CHECK(is(judged([](auto& e) { e.solved = false; }), TrackingState::Lost, track::Reason::NotSolved));
  CHECK(is(judged([](auto& e) { e.step_rotation = S(0.4); }), TrackingState::Lost, track::Reason::StepTooLarge));
  CHECK(is(judged([](auto& e) { e.step_translation = S(0.09); }), TrackingState::Lost, track::Reason::StepTooLarge));
  CHECK(is(judged([](auto& e) { e.step_rotation = std::numeric_limits<S>::quiet_NaN(); }), TrackingState::Lost,
           track::Reason::StepTooLarge));
  CHECK(is(judged([](auto& e) { e.see_through = S(0.4); }), TrackingState::Lost, track::Reason::SeenThrough));
  CHECK(is(judged([](auto& e) { e.fitness = S(0.2); }), TrackingState::Lost, track::Reason::LowFitness));
  CHECK(is(judged([](auto& e) { e.fitness = S(0.5); }), TrackingState::Uncertain, track::Reason::LowFitness));
  CHECK(is(judged([](auto& e) { e.residual = S(1); }), TrackingState::Uncertain, track::Reason::HighResidual));
  CHECK(is(judged([](auto& e) { e.conditioning = S(0.01); }), TrackingState::Uncertain, track::Reason::IllConditioned));
  CHECK(is(judged([](auto& e) { e.see_through = S(0.2); }), TrackingState::Uncertain, track::Reason::SeenThrough));
  // The first failing check decides: a step too large is Lost whatever the fitness.
  CHECK(is(judged([](auto& e) {
             e.step_rotation = S(1);
             e.fitness = S(0);
           }),
           TrackingState::Lost, track::Reason::StepTooLarge));
  // Unmeasured fields at their defaults pass: default options check fitness and steps only.
  const track::ConfidenceGate<S> plain;
  CHECK(is(plain.judge({true, S(0.5), S(100)}), TrackingState::Tracking, track::Reason::Confident));
  CHECK(std::string(track::to_string(track::Reason::IllConditioned)) == "ill-conditioned");
}

TEMPLATE_TEST_CASE("GateOptions: contradicting thresholds are refused, and step_at measures a step at a point", "[track][gate]",
                   float, double) {
  using S = TestType;
  track::GateOptions<S> o;
  o.min_fitness_tracking = S(0.1);  // below min_fitness_uncertain
  CHECK(track::validate(o).code() == StatusCode::InvalidArgument);
  o = {};
  o.max_see_through = S(0.5);
  o.max_see_through_uncertain = S(0.2);
  CHECK(track::validate(o).code() == StatusCode::InvalidArgument);
  o = {};
  o.max_step_translation = 0;
  CHECK(track::validate(o).code() == StatusCode::InvalidArgument);

  // A turn of 0.1 rad about the point p moves p by nothing and the origin by 0.1 |p| (chord).
  const Vector3<S> p(S(0), S(0), S(0.6));
  Isometry3<S> S_turn = Isometry3<S>::Identity();
  S_turn.linear() = Eigen::AngleAxis<S>(S(0.1), Vector3<S>::UnitY()).toRotationMatrix();
  S_turn.translation() = p - S_turn.linear() * p;
  track::Evidence<S> at_p, at_origin;
  track::step_at(S_turn, p, at_p);
  track::step_at(S_turn, Vector3<S>::Zero(), at_origin);
  CHECK(at_p.step_rotation == Approx(0.1).epsilon(1e-4));
  CHECK(at_p.step_translation == Approx(0).margin(1e-6));
  CHECK(at_origin.step_translation == Approx(2 * 0.6 * std::sin(0.05)).epsilon(1e-4));
}

namespace {
/// A motion model that records the information it was given (the optional accept of the contract).
template <typename S>
struct RecordingMotion : track::ConstantVelocity<S> {
  using track::ConstantVelocity<S>::accept;
  void accept(const Isometry3<S>& T, const Matrix6<S>& information) {
    track::ConstantVelocity<S>::accept(T);
    received = information;
  }
  Matrix6<S> received = Matrix6<S>::Zero();
};
}  // namespace

TEMPLATE_TEST_CASE("FrameLoop: predict, correct, judge, accept or lose, learn, and a refusal changes nothing", "[track][loop]",
                   float, double) {
  using S = TestType;
  std::mt19937 rng(5);
  const Isometry3<S> T0 = random_pose<S>(rng), step = random_pose<S>(rng, 0.05, 0.01);
  track::FrameLoop<RecordingMotion<S>> loop;
  loop.reset(T0);
  const Matrix6<S> info = Matrix6<S>::Identity() * S(7);
  int learnt = 0;
  TrackingState learnt_state = TrackingState::Lost;
  Isometry3<S> seen_prediction = Isometry3<S>::Identity();
  const auto learn = [&](TrackingState state, const Isometry3<S>& T) {
    ++learnt;
    learnt_state = state;
    CHECK(pose_gap(T, loop.pose()) == 0);  // learns at the pose the motion model kept
  };
  const auto confident = [](const track::Correction<S>&, const Isometry3<S>&) {
    return track::Verdict{TrackingState::Tracking, track::Reason::Confident};
  };
  const auto corrected = [&](const Isometry3<S>& T_pred, track::Correction<S>& c) {
    seen_prediction = T_pred;
    c.solved = true;
    c.T = step * T_pred;
    c.information = &info;
    return Status::ok();
  };
  track::Verdict verdict;

  SECTION("a judged frame is accepted with its information and learnt from") {
    REQUIRE(loop.run(nullptr, verdict, corrected, confident, learn));
    CHECK(verdict.state == TrackingState::Tracking);
    CHECK(pose_gap(seen_prediction, T0) < 1e-5);  // no motion known after reset: T_pred = T0
    CHECK(pose_gap(loop.pose(), Isometry3<S>(step * T0)) < 1e-5);
    CHECK(loop.motion().received(0, 0) == S(7));
    CHECK(learnt == 1);
    CHECK(learnt_state == TrackingState::Tracking);
  }
  SECTION("a prior replaces the prediction") {
    const Isometry3<S> prior = random_pose<S>(rng);
    REQUIRE(loop.run(&prior, verdict, corrected, confident, learn));
    CHECK(pose_gap(seen_prediction, prior) < 1e-5);
  }
  SECTION("an unsolved correction is Lost without being judged; the motion model loses the frame") {
    REQUIRE(loop.run(nullptr, verdict, corrected, confident, learn));  // a first frame, tracked
    bool judged = false;
    const auto unsolved = [](const Isometry3<S>&, track::Correction<S>& c) {
      c.solved = false;
      return Status::ok();
    };
    const auto judge = [&](const track::Correction<S>&, const Isometry3<S>&) {
      judged = true;
      return track::Verdict{TrackingState::Tracking, track::Reason::Confident};
    };
    const Isometry3<S> before = loop.pose();
    REQUIRE(loop.run(nullptr, verdict, unsolved, judge, learn));
    CHECK_FALSE(judged);
    CHECK(verdict.state == TrackingState::Lost);
    CHECK(verdict.reason == track::Reason::NotSolved);
    CHECK(pose_gap(loop.pose(), before) == 0);
    CHECK_FALSE(loop.motion().tracked());
    CHECK(learnt == 2);
    CHECK(learnt_state == TrackingState::Lost);
  }
  SECTION("a Lost verdict keeps the last pose") {
    const auto lost = [](const track::Correction<S>&, const Isometry3<S>&) {
      return track::Verdict{TrackingState::Lost, track::Reason::StepTooLarge};
    };
    REQUIRE(loop.run(nullptr, verdict, corrected, lost, learn));
    CHECK(verdict.reason == track::Reason::StepTooLarge);
    CHECK(pose_gap(loop.pose(), T0) < 1e-6);
  }
  SECTION("a refusal returns its Status and leaves the motion model, the verdict and learning alone") {
    REQUIRE(loop.run(nullptr, verdict, corrected, confident, learn));
    const Isometry3<S> before = loop.pose();
    const Isometry3<S> predicted = loop.motion().predict();
    const auto refuse = [](const Isometry3<S>&, track::Correction<S>&) {
      return Status(StatusCode::SizeMismatch, "the frame is another size");
    };
    verdict = track::Verdict{TrackingState::Uncertain, track::Reason::LowFitness};
    const Status s = loop.run(nullptr, verdict, refuse, confident, learn);
    CHECK(s.code() == StatusCode::SizeMismatch);
    CHECK(verdict.state == TrackingState::Uncertain);
    CHECK(pose_gap(loop.pose(), before) == 0);
    CHECK(pose_gap(loop.motion().predict(), predicted) == 0);
    CHECK(learnt == 1);
  }
}
