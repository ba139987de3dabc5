#pragma once
/// \file
/// A Kalman filter on SE(3) (error state, Barfoot 2017 ch. 7 and Barfoot & Furgale 2014 in
/// docs/references.md): the state is a pose T = T_camera_object and its velocity v, a left
/// increment per frame (translation first, as everywhere in posekit), with a 12 x 12 covariance
/// P of the error (d, dv), T = exp(d) T_hat, v = v_hat + dv.
///
/// Constant velocity over dt frames, with white-noise acceleration a (sigma per axis, per
/// frame^2):
///
///     T+ = exp(v dt) T,   v+ = v
///     F = [[Ad(exp(v dt)), J_l(v dt) dt], [0, I]]           (d+ = Ad d + J_l dt dv, to first order)
///     Q = [[dt^4/4 S, dt^3/2 S], [dt^3/2 S, dt^2 S]],  S = diag(sigma_a^2);   P+ = F P F^T + Q
///
/// A measurement Z = exp(n) T of the full pose, n ~ N(0, R):
///
///     y = log(Z T_hat^-1),  S = P_dd + R,  K = P[:, d] S^-1,  d2 = y^T S^-1 y
///
/// accepted when d2 <= Options::gate (chi-square, 6 degrees of freedom), then T_hat <-
/// exp(K_d y) T_hat, v_hat <- v_hat + K_v y and P <- (I - K H) P (I - K H)^T + K R K^T
/// (Joseph's form); a measurement beyond the gate leaves the prediction standing. No allocation.

#include <posekit/core/se3.hpp>
#include <posekit/core/status.hpp>
#include <posekit/core/types.hpp>

#include <Eigen/Cholesky>

#include <cmath>

namespace posekit::filter {

template <typename Scalar>
struct KalmanOptions {
  /// White-noise acceleration, per axis per frame^2: metres (translation) then radians.
  Vector6<Scalar> acceleration_sigma =
      (Vector6<Scalar>() << Vector3<Scalar>::Constant(Scalar(0.002)), Vector3<Scalar>::Constant(Scalar(0.005))).finished();
  /// The covariance reset() starts from, as sigmas: the pose's, then the velocity's (per frame).
  Vector6<Scalar> initial_pose_sigma =
      (Vector6<Scalar>() << Vector3<Scalar>::Constant(Scalar(0.01)), Vector3<Scalar>::Constant(Scalar(0.02))).finished();
  Vector6<Scalar> initial_velocity_sigma =
      (Vector6<Scalar>() << Vector3<Scalar>::Constant(Scalar(0.02)), Vector3<Scalar>::Constant(Scalar(0.05))).finished();
  /// Mahalanobis gate d2 on a measurement: chi-square with 6 degrees of freedom at p = 0.999.
  Scalar gate = Scalar(22.458);
};

template <typename Scalar>
Status validate(const KalmanOptions<Scalar>& o) {
  if (!o.acceleration_sigma.allFinite() || !(o.acceleration_sigma.minCoeff() >= 0) || !o.initial_pose_sigma.allFinite() ||
      !(o.initial_pose_sigma.minCoeff() > 0) || !o.initial_velocity_sigma.allFinite() ||
      !(o.initial_velocity_sigma.minCoeff() > 0) || !(o.gate > 0))
    return Status(StatusCode::InvalidArgument,
                  "filter::KalmanOptions: sigmas must be finite (acceleration >= 0, initial > 0) and the gate > 0");
  return Status::ok();
}

namespace detail {
/// A finite, symmetric (to 1e-6 relative), positive definite 6 x 6 matrix.
template <typename Scalar>
bool symmetric_positive_definite(const Matrix6<Scalar>& A) {
  if (!A.allFinite() || !A.isApprox(A.transpose(), Scalar(1e-6))) return false;
  return Eigen::LLT<Matrix6<Scalar>>(A).info() == Eigen::Success;
}
}  // namespace detail

/// What update() did with a measurement.
template <typename Scalar>
struct KalmanUpdate {
  bool accepted = false;  ///< within the gate, and applied
  Scalar d2 = 0;          ///< its squared Mahalanobis distance from the prediction
};

template <typename Scalar>
class KalmanSE3 {
 public:
  using Matrix12 = Eigen::Matrix<Scalar, 12, 12>;
  using Options = KalmanOptions<Scalar>;

  explicit KalmanSE3(const Options& options = Options()) : options_(options), status_(validate(options)) {}

  const Status& status() const { return status_; }
  const Options& options() const { return options_; }

  /// Starts at T with no velocity and the options' initial covariance (or `pose_covariance`
  /// for the pose block). NonFinite for a non-finite pose; InvalidArgument for a covariance
  /// that is not symmetric positive definite. The state is unchanged unless Ok.
  Status reset(const Isometry3<Scalar>& T, const Matrix6<Scalar>* pose_covariance = nullptr) {
    if (!status_) return status_;
    if (!T.matrix().allFinite()) return Status(StatusCode::NonFinite, "filter::KalmanSE3::reset: the pose is not finite");
    if (pose_covariance && !detail::symmetric_positive_definite(*pose_covariance))
      return Status(StatusCode::InvalidArgument, "filter::KalmanSE3::reset: the covariance is not symmetric positive definite");
    pose_ = se3::normalized(T);
    velocity_.setZero();
    P_.setZero();
    P_.template topLeftCorner<6, 6>() =
        pose_covariance ? *pose_covariance : Matrix6<Scalar>(options_.initial_pose_sigma.array().square().matrix().asDiagonal());
    P_.template bottomRightCorner<6, 6>() = options_.initial_velocity_sigma.array().square().matrix().asDiagonal();
    started_ = true;
    return Status::ok();
  }

  bool started() const { return started_; }
  const Isometry3<Scalar>& pose() const { return pose_; }
  const Vector6<Scalar>& velocity() const { return velocity_; }
  const Matrix12& covariance() const { return P_; }

  /// The pose dt frames ahead, state untouched.
  Isometry3<Scalar> predicted_pose(Scalar dt = Scalar(1)) const {
    return se3::normalized(Isometry3<Scalar>(se3::exp(Vector6<Scalar>(velocity_ * dt)) * pose_));
  }

  /// Moves the state dt frames ahead (constant velocity) and grows its covariance.
  void predict(Scalar dt = Scalar(1)) {
    if (!started_) return;
    const Vector6<Scalar> step = velocity_ * dt;
    const Isometry3<Scalar> M = se3::exp(step);
    Matrix12 F = Matrix12::Identity();
    F.template topLeftCorner<6, 6>() = se3::adjoint(M);
    F.template topRightCorner<6, 6>() = se3::left_jacobian(step) * dt;
    const Vector6<Scalar> s2 = options_.acceleration_sigma.array().square().matrix();
    Matrix12 Q = Matrix12::Zero();
    const Scalar dt2 = dt * dt;
    Q.template topLeftCorner<6, 6>() = (dt2 * dt2 / 4 * s2).asDiagonal();
    Q.template topRightCorner<6, 6>() = (dt2 * dt / 2 * s2).asDiagonal();
    Q.template bottomLeftCorner<6, 6>() = (dt2 * dt / 2 * s2).asDiagonal();
    Q.template bottomRightCorner<6, 6>() = (dt2 * s2).asDiagonal();
    P_ = F * P_ * F.transpose() + Q;
    P_ = Scalar(0.5) * (P_ + P_.transpose()).eval();
    pose_ = se3::normalized(Isometry3<Scalar>(M * pose_));
  }

  /// Fuses a measurement Z of the pose with covariance R (left tangent space at Z, translation
  /// first). Ok with `result` saying whether it passed the gate (else the state is unchanged);
  /// InvalidArgument before reset() or for an R that is not symmetric positive definite,
  /// NonFinite for a non-finite Z, NumericalFailure when the innovation's covariance cannot be
  /// factorised; the state is unchanged unless Ok and accepted.
  Status update(const Isometry3<Scalar>& Z, const Matrix6<Scalar>& R, KalmanUpdate<Scalar>& result) {
    result = KalmanUpdate<Scalar>();
    if (!status_) return status_;
    if (!started_) return Status(StatusCode::InvalidArgument, "filter::KalmanSE3::update: no state (call reset)");
    if (!Z.matrix().allFinite() || !R.allFinite())
      return Status(StatusCode::NonFinite, "filter::KalmanSE3::update: the measurement is not finite");
    if (!detail::symmetric_positive_definite(R))
      return Status(StatusCode::InvalidArgument, "filter::KalmanSE3::update: R is not symmetric positive definite");
    const Vector6<Scalar> y = se3::log(Isometry3<Scalar>(Z * pose_.inverse()));
    const Matrix6<Scalar> S = P_.template topLeftCorner<6, 6>() + R;
    const Eigen::LLT<Matrix6<Scalar>> llt(S);
    if (llt.info() != Eigen::Success)
      return Status(StatusCode::NumericalFailure, "filter::KalmanSE3::update: the innovation covariance is not positive");
    result.d2 = y.dot(llt.solve(y));
    if (!std::isfinite(result.d2))
      return Status(StatusCode::NumericalFailure, "filter::KalmanSE3::update: the innovation is not finite");
    if (result.d2 > options_.gate) return Status::ok();
    // K = P H^T S^-1 with H = [I 0]: the transpose of S^-1 (H P).
    const Eigen::Matrix<Scalar, 12, 6> K = llt.solve(P_.template topRows<6>()).transpose();
    const Eigen::Matrix<Scalar, 12, 1> dx = K * y;
    Matrix12 IKH = Matrix12::Identity();
    IKH.template leftCols<6>() -= K;
    P_ = IKH * P_ * IKH.transpose() + K * R * K.transpose();
    P_ = Scalar(0.5) * (P_ + P_.transpose()).eval();
    pose_ = se3::normalized(Isometry3<Scalar>(se3::exp(Vector6<Scalar>(dx.template head<6>())) * pose_));
    velocity_ += dx.template tail<6>();
    result.accepted = true;
    return Status::ok();
  }

 private:
  Options options_;
  Status status_;
  Isometry3<Scalar> pose_ = Isometry3<Scalar>::Identity();
  Vector6<Scalar> velocity_ = Vector6<Scalar>::Zero();
  Matrix12 P_ = Matrix12::Identity();
  bool started_ = false;
};

/// KalmanSE3 as a tracker's motion model (track/motion.hpp's contract). predict() is the
/// filter's one-frame prediction. accept(T) predicts and fuses T with the measurement
/// covariance (set_measurement_covariance; by default 1 mm and 0.1 deg), so a frame whose pose
/// is beyond the gate keeps the prediction; the first pose after reset() or after a re-start
/// starts the filter there instead (a corrected start is not motion), and so does a pose after
/// `max_rejections` frames in a row beyond the gate (the motion was not constant). lose()
/// predicts without a measurement.
template <typename Scalar_>
class KalmanMotion {
 public:
  using Scalar = Scalar_;
  explicit KalmanMotion(const KalmanOptions<Scalar>& options = KalmanOptions<Scalar>(), int max_rejections = 3)
      : filter_(options), max_rejections_(max_rejections) {
    R_.setZero();
    R_.diagonal() << Vector3<Scalar>::Constant(Scalar(1e-6)), Vector3<Scalar>::Constant(Scalar(3e-6));
  }

  /// The covariance of the poses accept() is given (symmetric positive definite, else refused).
  Status set_measurement_covariance(const Matrix6<Scalar>& R) {
    if (!detail::symmetric_positive_definite(R))
      return Status(StatusCode::InvalidArgument, "filter::KalmanMotion: R is not symmetric positive definite");
    R_ = R;
    return Status::ok();
  }

  void reset(const Isometry3<Scalar>& T) {
    filter_.reset(T);
    started_ = false;
    rejections_ = 0;
  }
  Isometry3<Scalar> motion() const { return se3::exp(filter_.velocity()); }
  Isometry3<Scalar> predict() const { return filter_.predicted_pose(); }
  void accept(const Isometry3<Scalar>& T) { accept_with(T, R_); }

  /// As accept(T), measured with the covariance the solve's information gives,
  /// R = information_scale() H^-1 (left increments at the camera, translation first), when H
  /// is positive definite; with the fixed covariance otherwise.
  void accept(const Isometry3<Scalar>& T, const Matrix6<Scalar>& information) {
    const Eigen::LLT<Matrix6<Scalar>> llt(information);
    if (information_scale_ > 0 && information.allFinite() && llt.info() == Eigen::Success) {
      const Matrix6<Scalar> inverse = llt.solve(Matrix6<Scalar>::Identity());
      const Matrix6<Scalar> R = information_scale_ * Scalar(0.5) * (inverse + inverse.transpose());
      if (detail::symmetric_positive_definite(R)) return accept_with(T, R);
    }
    accept_with(T, R_);
  }

  /// k in R = k H^-1 of accept(T, information), dimensionless (default 1); k <= 0 measures with
  /// the fixed covariance instead.
  void set_information_scale(Scalar k) { information_scale_ = k; }
  Scalar information_scale() const { return information_scale_; }

  void lose() {
    filter_.predict();
    last_ = KalmanUpdate<Scalar>();
  }
  const Isometry3<Scalar>& pose() const { return filter_.pose(); }

  const KalmanSE3<Scalar>& filter() const { return filter_; }
  /// The last accept()'s gate decision and distance.
  const KalmanUpdate<Scalar>& last_update() const { return last_; }

 private:
  /// Fuses T measured with covariance R; starts the filter at T after reset() or after
  /// max_rejections_ gated-out frames in a row.
  void accept_with(const Isometry3<Scalar>& T, const Matrix6<Scalar>& R) {
    last_ = KalmanUpdate<Scalar>();
    if (started_) {
      filter_.predict();
      filter_.update(T, R, last_);
      rejections_ = last_.accepted ? 0 : rejections_ + 1;
      if (rejections_ <= max_rejections_) return;
    }
    filter_.reset(T);  // a start, or a motion the model could not follow
    last_.accepted = true;
    started_ = true;
    rejections_ = 0;
  }

  KalmanSE3<Scalar> filter_;
  Matrix6<Scalar> R_;
  KalmanUpdate<Scalar> last_;
  Scalar information_scale_ = Scalar(1);
  int max_rejections_;
  int rejections_ = 0;
  bool started_ = false;
};

}  // namespace posekit::filter
