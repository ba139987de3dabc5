#pragma once
/// \file
/// SO(3): the rotation group. hat/vee, exp/log, and the left/right Jacobians with inverses.
///
/// Conventions (used everywhere in posekit):
/// - A rotation vector `phi` (axis * angle, radians) maps to a rotation by `exp(phi)`.
/// - Perturbations are *left*: `R' = exp(delta) * R` (delta expressed in the target frame).
/// - The left Jacobian satisfies `exp(phi + d) ~= exp(J_l(phi) d) * exp(phi)` and the right one
///   `exp(phi + d) ~= exp(phi) * exp(J_r(phi) d)`, with `J_r(phi) = J_l(-phi) = J_l(phi)^T`.
///
/// Formulas: Barfoot, "State Estimation for Robotics" (2017), ch. 7 (Rodrigues' exp, J_l and
/// its inverse); log through the unit quaternion as in Sophus (`SO3::logAndTheta`), which is
/// accurate near 0 and near pi. Scalar coefficients are evaluated in double with Taylor series
/// below a small angle, so float and double instantiations are equally well-behaved near 0.

#include <posekit/core/types.hpp>

#include <cmath>

namespace posekit {
namespace so3 {
namespace detail {

/// The coefficients of the closed forms, for t = |phi| >= 0, evaluated in double. Below
/// t = 0.1 each uses its Taylor series (first omitted term below 1e-15 relative); above, the
/// closed form (each needs one sin or cos).
///   a = sin(t)/t                      b = (1 - cos t)/t^2
///   c = (t - sin t)/t^3               d = (1/t^2)(1 - (t/2)cot(t/2)),  cot(t/2) = sin t/(1 - cos t)
/// d is the coefficient of Phi^2 in J_l^{-1}; the sin t/(1 - cos t) form stays accurate up to
/// t = pi (where both factors of the usual (1 + cos t)/sin t vanish).
inline constexpr double kTaylorBelow = 0.1;

/// a = sin(t)/t.
inline double coefficient_a(double t) {
  const double t2 = t * t;
  return t < kTaylorBelow ? 1.0 - t2 / 6.0 * (1.0 - t2 / 20.0 * (1.0 - t2 / 42.0)) : std::sin(t) / t;
}

/// b = (1 - cos t)/t^2.
inline double coefficient_b(double t) {
  const double t2 = t * t;
  return t < kTaylorBelow ? 0.5 - t2 / 24.0 * (1.0 - t2 / 30.0 * (1.0 - t2 / 56.0)) : (1.0 - std::cos(t)) / t2;
}

/// c = (t - sin t)/t^3.
inline double coefficient_c(double t) {
  const double t2 = t * t;
  return t < kTaylorBelow ? 1.0 / 6.0 - t2 / 120.0 * (1.0 - t2 / 42.0 * (1.0 - t2 / 72.0)) : (t - std::sin(t)) / (t2 * t);
}

/// d = (1/t^2)(1 - (t/2)cot(t/2)). Finite for t < 2 pi.
inline double coefficient_d(double t) {
  const double t2 = t * t;
  if (t < kTaylorBelow) return 1.0 / 12.0 + t2 / 720.0 + t2 * t2 / 30240.0 + t2 * t2 * t2 / 1209600.0;
  return (1.0 - 0.5 * t * std::sin(t) / (1.0 - std::cos(t))) / t2;
}

}  // namespace detail

/// The skew-symmetric matrix with `hat(w) * v == w.cross(v)`.
template <typename Derived>
Matrix3<typename Derived::Scalar> hat(const Eigen::MatrixBase<Derived>& w) {
  EIGEN_STATIC_ASSERT_VECTOR_SPECIFIC_SIZE(Derived, 3);
  using S = typename Derived::Scalar;
  Matrix3<S> W;
  W << S(0), -w(2), w(1), w(2), S(0), -w(0), -w(1), w(0), S(0);
  return W;
}

/// The inverse of hat: the vector of a skew-symmetric matrix (its antisymmetric part).
template <typename Derived>
Vector3<typename Derived::Scalar> vee(const Eigen::MatrixBase<Derived>& W) {
  using S = typename Derived::Scalar;
  return Vector3<S>(W(2, 1) - W(1, 2), W(0, 2) - W(2, 0), W(1, 0) - W(0, 1)) * S(0.5);
}

/// Rotation angle of a rotation vector, |phi|.
template <typename Derived>
typename Derived::Scalar angle(const Eigen::MatrixBase<Derived>& phi) {
  return phi.norm();
}

/// exp: rotation vector -> rotation matrix, R = I + (sin t / t) Phi + ((1 - cos t)/t^2) Phi^2
/// (Rodrigues' formula in Phi form; Barfoot 2017 ch. 7).
template <typename Derived>
Matrix3<typename Derived::Scalar> exp(const Eigen::MatrixBase<Derived>& phi) {
  using S = typename Derived::Scalar;
  const Vector3<S> w = phi;
  const double t = static_cast<double>(w.norm());
  const double a = detail::coefficient_a(t), b = detail::coefficient_b(t);
  // Phi^2 = w w^T - |w|^2 I, without the 3x3 product.
  Matrix3<S> R = S(b) * (w * w.transpose());
  R.diagonal().array() += S(1) - S(b) * w.squaredNorm();
  R += S(a) * hat(w);
  return R;
}

/// log: rotation matrix -> rotation vector with angle in [0, pi].
///
/// Through the unit quaternion (w, v): phi = 2 atan(|v| / w) v / |v| (Sophus), which keeps full
/// precision near 0 (Taylor 2/w - 2|v|^2/(3 w^3)) and near pi (w -> 0). The input should be a
/// rotation; small deviations from orthonormality are absorbed by the quaternion normalisation.
template <typename Derived>
Vector3<typename Derived::Scalar> log(const Eigen::MatrixBase<Derived>& R) {
  using S = typename Derived::Scalar;
  const Eigen::Matrix3d Rd = R.template cast<double>();
  Eigen::Quaterniond q(Rd);
  q.normalize();
  const double n2 = q.vec().squaredNorm();
  const double n = std::sqrt(n2);
  const double w = q.w();
  double two_atan_n_over_w_by_n;
  if (n < 1e-8) {
    two_atan_n_over_w_by_n = 2.0 / w - 2.0 * n2 / (3.0 * w * w * w);
  } else if (std::abs(w) < 1e-12) {
    two_atan_n_over_w_by_n = (w > 0 ? kPi : -kPi) / n;
  } else {
    two_atan_n_over_w_by_n = 2.0 * std::atan(n / w) / n;
  }
  return (two_atan_n_over_w_by_n * q.vec()).template cast<S>();
}

/// Left Jacobian of SO(3): J_l(phi) = I + ((1 - cos t)/t^2) Phi + ((t - sin t)/t^3) Phi^2
/// (Barfoot 2017 ch. 7, in Phi form).
template <typename Derived>
Matrix3<typename Derived::Scalar> left_jacobian(const Eigen::MatrixBase<Derived>& phi) {
  using S = typename Derived::Scalar;
  const double t = static_cast<double>(phi.norm());
  const double b = detail::coefficient_b(t), c = detail::coefficient_c(t);
  const Matrix3<S> Phi = hat(phi);
  return Matrix3<S>::Identity() + S(b) * Phi + S(c) * (Phi * Phi);
}

/// Inverse left Jacobian: J_l^{-1}(phi) = I - Phi/2 + (1/t^2)(1 - (t/2)cot(t/2)) Phi^2
/// (Barfoot 2017 ch. 7). Defined for t < 2 pi; log() returns t <= pi.
template <typename Derived>
Matrix3<typename Derived::Scalar> left_jacobian_inverse(const Eigen::MatrixBase<Derived>& phi) {
  using S = typename Derived::Scalar;
  const double d = detail::coefficient_d(static_cast<double>(phi.norm()));
  const Matrix3<S> Phi = hat(phi);
  return Matrix3<S>::Identity() - S(0.5) * Phi + S(d) * (Phi * Phi);
}

/// Right Jacobian: J_r(phi) = J_l(-phi).
template <typename Derived>
Matrix3<typename Derived::Scalar> right_jacobian(const Eigen::MatrixBase<Derived>& phi) {
  return left_jacobian((-phi).eval());
}

/// Inverse right Jacobian: J_r^{-1}(phi) = J_l^{-1}(-phi).
template <typename Derived>
Matrix3<typename Derived::Scalar> right_jacobian_inverse(const Eigen::MatrixBase<Derived>& phi) {
  return left_jacobian_inverse((-phi).eval());
}

/// Angle in [0, pi] of the relative rotation R_a^T R_b: the geodesic distance on SO(3).
template <typename DerivedA, typename DerivedB>
typename DerivedA::Scalar angular_distance(const Eigen::MatrixBase<DerivedA>& R_a, const Eigen::MatrixBase<DerivedB>& R_b) {
  return log((R_a.transpose() * R_b).eval()).norm();
}

/// Sample i (0 <= i < n) of n rotations spread evenly over SO(3): Alexa's super-Fibonacci
/// spiral (CVPR 2022, Algorithm 1), the unit quaternion
///
///     s = i + 1/2,  r = sqrt(s / n),  R = sqrt(1 - s / n),  a = 2 pi s / sqrt(2),  b = 2 pi s / psi,
///     q = (x, y, z, w) = (r sin a, r cos a, R sin b, R cos b),     psi^4 = psi + 4 (psi = 1.5337...).
///
/// Deterministic and low-discrepancy for every n (no grid size to round to); the samples'
/// covering radius shrinks as n^(-1/3). Precondition: n > 0.
template <typename Scalar>
Matrix3<Scalar> super_fibonacci(std::size_t i, std::size_t n) {
  constexpr double kPsi = 1.533751168755204288118041;
  const double s = double(i) + 0.5, t = s / double(n);
  const double r = std::sqrt(t), R = std::sqrt(1 - t);
  const double a = 2 * kPi * s / std::sqrt(2.0), b = 2 * kPi * s / kPsi;
  const Eigen::Quaterniond q(R * std::cos(b), r * std::sin(a), r * std::cos(a), R * std::sin(b));
  return q.normalized().toRotationMatrix().cast<Scalar>();
}

}  // namespace so3
}  // namespace posekit
