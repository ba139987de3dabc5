// track/: the motion model the trackers predict with and the confidence gate they judge by.
#include "support.hpp"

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
