// track/: the motion model the trackers predict with.
#include "support.hpp"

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
