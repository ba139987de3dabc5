// The Kalman filter on SE(3) (filter/kalman_se3.hpp): on a constant-velocity trajectory with
// noisy pose measurements it is steadier than the measurements and learns the velocity, its
// covariance stays symmetric positive definite and consistent (NEES), a measurement far beyond
// the gate leaves the prediction standing, and bad input returns its Status with the state
// unchanged; as a tracker's motion model it meets the contract. float and double.
#include "support.hpp"

#include <posekit/core/random.hpp>
#include <posekit/filter/kalman_se3.hpp>
#include <posekit/track/motion.hpp>

#include <catch2/catch.hpp>

using namespace posekit;
using namespace posekit_test;

static_assert(track::is_motion_model_v<filter::KalmanMotion<float>>, "KalmanMotion meets the motion-model contract");
static_assert(track::is_motion_model_v<filter::KalmanMotion<double>>, "KalmanMotion meets the motion-model contract");

namespace {

template <typename S>
Vector6<S> draw(Random& random, const Vector6<S>& sigma) {
  Vector6<S> n;
  for (int k = 0; k < 6; ++k) n[k] = S(random.normal()) * sigma[k];
  return n;
}

}  // namespace

TEMPLATE_TEST_CASE("Kalman on SE(3): steadier than its measurements, the velocity learnt, consistent", "[kalman]", float,
                   double) {
  using S = TestType;
  Random random(17);
  Vector6<S> v_true;
  v_true << S(0.004), S(-0.002), S(0.003), S(0.01), S(-0.006), S(0.008);  // per frame
  Isometry3<S> T_true = se3::exp(Vector6<S>((Vector6<S>() << S(0.05), S(-0.02), S(0.6), S(0.3), S(0.2), S(-0.1)).finished()));
  Vector6<S> sigma;
  sigma << Vector3<S>::Constant(S(0.002)), Vector3<S>::Constant(S(0.004));  // 2 mm, 0.23 deg
  const Matrix6<S> R = Matrix6<S>(sigma.array().square().matrix().asDiagonal());
  filter::KalmanOptions<S> options;
  options.acceleration_sigma.setConstant(S(1e-4));
  filter::KalmanSE3<S> kf(options);
  REQUIRE(kf.reset(T_true));
  double raw_t = 0, raw_r = 0, kf_t = 0, kf_r = 0, nees = 0;
  int counted = 0;
  for (int k = 1; k <= 200; ++k) {
    T_true = se3::exp(v_true) * T_true;
    const Isometry3<S> Z = se3::exp(draw(random, sigma)) * T_true;
    kf.predict();
    filter::KalmanUpdate<S> u;
    REQUIRE(kf.update(Z, R, u));
    CHECK(u.accepted);
    const Eigen::Matrix<S, 12, 12>& P = kf.covariance();
    CHECK(P.isApprox(P.transpose()));
    CHECK(Eigen::LLT<Eigen::Matrix<S, 12, 12>>(P).info() == Eigen::Success);
    if (k <= 50) continue;  // settled
    const Vector6<S> e_raw = se3::log(Isometry3<S>(Z * T_true.inverse()));
    const Vector6<S> e_kf = se3::log(Isometry3<S>(kf.pose() * T_true.inverse()));
    raw_t += double(e_raw.template head<3>().squaredNorm());
    raw_r += double(e_raw.template tail<3>().squaredNorm());
    kf_t += double(e_kf.template head<3>().squaredNorm());
    kf_r += double(e_kf.template tail<3>().squaredNorm());
    nees += double(e_kf.dot(P.template topLeftCorner<6, 6>().llt().solve(e_kf)));
    ++counted;
  }
  INFO("rms translation raw " << std::sqrt(raw_t / counted) << " filtered " << std::sqrt(kf_t / counted) << ", rotation raw "
                              << std::sqrt(raw_r / counted) << " filtered " << std::sqrt(kf_r / counted) << ", mean NEES "
                              << nees / counted);
  CHECK(std::sqrt(kf_t / counted) < 0.6 * std::sqrt(raw_t / counted));
  CHECK(std::sqrt(kf_r / counted) < 0.6 * std::sqrt(raw_r / counted));
  CHECK((kf.velocity() - v_true).norm() < S(0.002));
  // Consistency: the pose error's NEES averages near its 6 degrees of freedom.
  CHECK(nees / counted > 2.0);
  CHECK(nees / counted < 12.0);
}

TEMPLATE_TEST_CASE("Kalman on SE(3): a measurement beyond the gate keeps the prediction", "[kalman]", float, double) {
  using S = TestType;
  filter::KalmanSE3<S> kf;
  REQUIRE(kf.reset(Isometry3<S>(Eigen::Translation<S, 3>(0, 0, 1))));
  const Matrix6<S> R = Matrix6<S>::Identity() * S(1e-6);
  filter::KalmanUpdate<S> u;
  Vector6<S> step;
  step << S(0.001), 0, 0, 0, 0, S(0.002);
  Isometry3<S> T = kf.pose();
  for (int k = 0; k < 10; ++k) {
    T = se3::exp(step) * T;
    kf.predict();
    REQUIRE(kf.update(T, R, u));
  }
  kf.predict();
  const Isometry3<S> predicted = kf.pose();
  const Eigen::Matrix<S, 12, 12> P = kf.covariance();
  const Isometry3<S> far = se3::exp(Vector6<S>((Vector6<S>() << S(0.2), 0, 0, 0, S(0.3), 0).finished())) * predicted;
  REQUIRE(kf.update(far, R, u));
  CHECK_FALSE(u.accepted);
  CHECK(u.d2 > kf.options().gate);
  CHECK(kf.pose().matrix() == predicted.matrix());
  CHECK(kf.covariance() == P);
  // The motion model: the first pose after reset starts it (a corrected start is not motion);
  // then a frame solved far off is not taken and the prediction stands, up to max_rejections
  // frames in a row, after which the filter starts again at the frame's pose.
  filter::KalmanMotion<S> motion(filter::KalmanOptions<S>(), 2);
  motion.reset(Isometry3<S>(Eigen::Translation<S, 3>(0, 0, 1)));
  const Isometry3<S> start = se3::exp(Vector6<S>((Vector6<S>() << S(0.01), 0, 0, 0, S(0.05), 0).finished())) *
                             Isometry3<S>(Eigen::Translation<S, 3>(0, 0, 1));
  motion.accept(start);
  CHECK(motion.last_update().accepted);
  CHECK(motion.pose().isApprox(start));
  const Isometry3<S> jump = se3::exp(Vector6<S>((Vector6<S>() << S(0.5), 0, 0, 0, S(0.8), 0).finished())) * start;
  for (int k = 0; k < 2; ++k) {
    const Isometry3<S> ahead = motion.predict();
    motion.accept(jump);
    CHECK_FALSE(motion.last_update().accepted);
    CHECK(motion.pose().isApprox(ahead));
  }
  motion.accept(jump);  // the third in a row: the motion was not constant, start again there
  CHECK(motion.last_update().accepted);
  CHECK(motion.pose().isApprox(jump));
}

TEMPLATE_TEST_CASE("Kalman on SE(3) bad input: a named Status and the state unchanged", "[kalman][status]", float, double) {
  using S = TestType;
  filter::KalmanSE3<S> kf;
  filter::KalmanUpdate<S> u;
  const Matrix6<S> R = Matrix6<S>::Identity() * S(1e-4);
  CHECK(kf.update(Isometry3<S>::Identity(), R, u).code() == StatusCode::InvalidArgument);  // no reset
  Isometry3<S> nan = Isometry3<S>::Identity();
  nan(0, 3) = std::numeric_limits<S>::quiet_NaN();
  CHECK(kf.reset(nan).code() == StatusCode::NonFinite);
  CHECK_FALSE(kf.started());
  REQUIRE(kf.reset(Isometry3<S>(Eigen::Translation<S, 3>(0, 0, 1))));
  const Isometry3<S> pose = kf.pose();
  const Eigen::Matrix<S, 12, 12> P = kf.covariance();
  CHECK(kf.update(nan, R, u).code() == StatusCode::NonFinite);
  Matrix6<S> bad = R;
  bad(2, 2) = -1;
  CHECK(kf.update(pose, bad, u).code() == StatusCode::InvalidArgument);
  Matrix6<S> asymmetric = R;
  asymmetric(0, 1) = S(0.5);
  CHECK(kf.update(pose, asymmetric, u).code() == StatusCode::InvalidArgument);
  CHECK(kf.reset(pose, &bad).code() == StatusCode::InvalidArgument);
  CHECK(kf.pose().matrix() == pose.matrix());
  CHECK(kf.covariance() == P);
  filter::KalmanOptions<S> options;
  options.gate = 0;
  CHECK(filter::KalmanSE3<S>(options).status().code() == StatusCode::InvalidArgument);
  filter::KalmanMotion<S> motion;
  CHECK(motion.set_measurement_covariance(bad).code() == StatusCode::InvalidArgument);
}

TEMPLATE_TEST_CASE("Kalman on SE(3): consistent on the motion it models (NEES within its chi-square bounds)", "[kalman]", float,
                   double) {
  // The truth follows the filter's own model (white-noise acceleration per frame), so the
  // normalised estimation error squared of the pose, e^T P^-1 e, is chi-square with 6 degrees
  // of freedom: over 50 independent runs its mean lies in [4.39, 7.61] with probability 0.998
  // (Bar-Shalom et al. 2001, sec. 5.4: 50 r ~ chi-square(300)).
  using S = TestType;
  Random random(23);
  filter::KalmanOptions<S> options;
  options.acceleration_sigma << Vector3<S>::Constant(S(5e-4)), Vector3<S>::Constant(S(1e-3));
  Vector6<S> sigma;
  sigma << Vector3<S>::Constant(S(0.002)), Vector3<S>::Constant(S(0.004));
  const Matrix6<S> R = Matrix6<S>(sigma.array().square().matrix().asDiagonal());
  double nees = 0;
  constexpr int kRuns = 50;
  for (int run = 0; run < kRuns; ++run) {
    Isometry3<S> T_true = se3::exp(Vector6<S>((Vector6<S>() << S(0.05), S(-0.02), S(0.6), S(0.3), S(0.2), S(-0.1)).finished()));
    Vector6<S> v_true = draw(random, options.initial_velocity_sigma);
    filter::KalmanSE3<S> kf(options);
    REQUIRE(kf.reset(se3::exp(draw(random, options.initial_pose_sigma)) * T_true));
    for (int k = 1; k <= 100; ++k) {
      const Vector6<S> a = draw(random, options.acceleration_sigma);
      T_true = se3::exp(Vector6<S>(v_true + a / 2)) * T_true;
      v_true += a;
      kf.predict();
      filter::KalmanUpdate<S> u;
      REQUIRE(kf.update(se3::exp(draw(random, sigma)) * T_true, R, u));
    }
    const Vector6<S> e = se3::log(Isometry3<S>(kf.pose() * T_true.inverse()));
    nees += double(e.dot(kf.covariance().template topLeftCorner<6, 6>().llt().solve(e)));
  }
  INFO("mean NEES over " << kRuns << " runs: " << nees / kRuns);
  CHECK(nees / kRuns > 4.39);
  CHECK(nees / kRuns < 7.61);
}

TEMPLATE_TEST_CASE("Kalman on SE(3): the prediction bridges 5 dropped measurements", "[kalman]", float, double) {
  // Settled on a constant-velocity trajectory, then 5 frames without a measurement: the
  // prediction stays within 3 sigma of its own covariance and 0.2x the error of holding the
  // last pose, and the first measurement after the gap passes the gate.
  using S = TestType;
  Random random(31);
  Vector6<S> v_true;
  v_true << S(0.004), S(-0.002), S(0.003), S(0.01), S(-0.006), S(0.008);
  Isometry3<S> T_true = se3::exp(Vector6<S>((Vector6<S>() << S(0.05), S(-0.02), S(0.6), S(0.3), S(0.2), S(-0.1)).finished()));
  Vector6<S> sigma;
  sigma << Vector3<S>::Constant(S(0.002)), Vector3<S>::Constant(S(0.004));
  const Matrix6<S> R = Matrix6<S>(sigma.array().square().matrix().asDiagonal());
  filter::KalmanOptions<S> options;
  options.acceleration_sigma.setConstant(S(1e-4));
  filter::KalmanSE3<S> kf(options);
  REQUIRE(kf.reset(T_true));
  filter::KalmanUpdate<S> u;
  for (int k = 1; k <= 60; ++k) {
    T_true = se3::exp(v_true) * T_true;
    kf.predict();
    REQUIRE(kf.update(se3::exp(draw(random, sigma)) * T_true, R, u));
  }
  const Isometry3<S> held = kf.pose();
  const S trace_before = kf.covariance().template topLeftCorner<6, 6>().trace();
  for (int k = 0; k < 5; ++k) {
    T_true = se3::exp(v_true) * T_true;
    kf.predict();
  }
  const Vector6<S> e = se3::log(Isometry3<S>(kf.pose() * T_true.inverse()));
  const Vector6<S> e_held = se3::log(Isometry3<S>(held * T_true.inverse()));
  const Matrix6<S> P = kf.covariance().template topLeftCorner<6, 6>();
  INFO("after 5 predictions: error " << e.norm() << " (holding the last pose: " << e_held.norm() << "), NEES "
                                     << e.dot(P.llt().solve(e)));
  CHECK(e.norm() < S(0.2) * e_held.norm());
  CHECK(double(e.dot(P.llt().solve(e))) < 22.458);  // chi-square, 6 degrees of freedom, p = 0.999
  CHECK(P.trace() > trace_before);
  T_true = se3::exp(v_true) * T_true;
  kf.predict();
  REQUIRE(kf.update(se3::exp(draw(random, sigma)) * T_true, R, u));
  CHECK(u.accepted);
}
