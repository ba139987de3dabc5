#pragma once
/// \file
/// SE(3): rigid transforms. exp/log, hat/vee, adjoint, left/right Jacobians and inverses,
/// the left retraction used by every solver, and point transforms with their Jacobians.
///
/// **The one ordering of the 6-vector increment in posekit: translation first, rotation second.**
///
///     xi = (rho, phi) = (rho_x, rho_y, rho_z, phi_x, phi_y, phi_z)
///
/// as in Barfoot (2017) and Sophus. Increments are **left** perturbations in the frame the pose
/// maps *into*: a solver updates `T_target_source <- exp(delta) * T_target_source`. With this
/// choice the Jacobian of a transformed point p' = T p is `[I_3, -hat(p')]` (see transform_point).
///
/// Formulas: Barfoot, "State Estimation for Robotics" (2017), ch. 7 (exp T = [exp(phi),
/// J_l(phi) rho], the adjoint, the SE(3) left Jacobian and its inverse), with the Q block of
/// Barfoot & Furgale, "Associating uncertainty with three-dimensional poses for use in
/// estimation problems", IEEE T-RO 2014. Right Jacobians follow from J_r(xi) = J_l(-xi).
/// Every formula here is checked against finite differences in tests/test_core.cpp.

#include <posekit/core/so3.hpp>
#include <posekit/core/types.hpp>

#include <cmath>

namespace posekit {
namespace se3 {
namespace detail {

/// Coefficients of Barfoot's Q(rho, phi) for t = |phi|, evaluated in double.
struct QCoefficients {
  double c1;  ///< (t - sin t)/t^3
  double c2;  ///< (t^2 + 2 cos t - 2)/(2 t^4)
  double c3;  ///< (2t - 3 sin t + t cos t)/(2 t^5)
};

inline QCoefficients q_coefficients(double t) {
  const double t2 = t * t;
  QCoefficients k{};
  k.c1 = so3::detail::coefficient_c(t);
  if (t < 0.1) {
    k.c2 = 1.0 / 24.0 - t2 / 720.0 + t2 * t2 / 40320.0 - t2 * t2 * t2 / 3628800.0;
  } else {
    k.c2 = (t2 + 2.0 * std::cos(t) - 2.0) / (2.0 * t2 * t2);
  }
  if (t < 0.2) {
    k.c3 = 1.0 / 120.0 - t2 / 2520.0 + t2 * t2 / 120960.0 - t2 * t2 * t2 / 9979200.0;
  } else {
    k.c3 = (2.0 * t - 3.0 * std::sin(t) + t * std::cos(t)) / (2.0 * t2 * t2 * t);
  }
  return k;
}

/// Barfoot's Q(rho, phi), the off-diagonal block of the SE(3) left Jacobian.
template <typename Scalar>
Matrix3<Scalar> q_block(const Vector3<Scalar>& rho, const Vector3<Scalar>& phi) {
  const auto k = q_coefficients(static_cast<double>(phi.norm()));
  const Matrix3<Scalar> P = so3::hat(phi);
  const Matrix3<Scalar> Rh = so3::hat(rho);
  const Matrix3<Scalar> PR = P * Rh, RP = Rh * P, PRP = PR * P;
  return Scalar(0.5) * Rh + Scalar(k.c1) * (PR + RP + PRP) + Scalar(k.c2) * (P * PR + RP * P - Scalar(3) * PRP) +
         Scalar(k.c3) * (PRP * P + P * PRP);
}

}  // namespace detail

/// The 4x4 matrix of the Lie-algebra element: hat(xi) = [[hat(phi), rho], [0, 0]].
template <typename Derived>
Eigen::Matrix<typename Derived::Scalar, 4, 4> hat(const Eigen::MatrixBase<Derived>& xi) {
  EIGEN_STATIC_ASSERT_VECTOR_SPECIFIC_SIZE(Derived, 6);
  using S = typename Derived::Scalar;
  Eigen::Matrix<S, 4, 4> X = Eigen::Matrix<S, 4, 4>::Zero();
  X.template topLeftCorner<3, 3>() = so3::hat(xi.template tail<3>());
  X.template topRightCorner<3, 1>() = xi.template head<3>();
  return X;
}

/// The inverse of hat.
template <typename Derived>
Vector6<typename Derived::Scalar> vee(const Eigen::MatrixBase<Derived>& X) {
  using S = typename Derived::Scalar;
  Vector6<S> xi;
  xi.template head<3>() = X.template topRightCorner<3, 1>();
  xi.template tail<3>() = so3::vee(X.template topLeftCorner<3, 3>());
  return xi;
}

/// exp: xi = (rho, phi) -> T = [exp(phi), J_l(phi) rho].
template <typename Derived>
Isometry3<typename Derived::Scalar> exp(const Eigen::MatrixBase<Derived>& xi) {
  EIGEN_STATIC_ASSERT_VECTOR_SPECIFIC_SIZE(Derived, 6);
  using S = typename Derived::Scalar;
  const Vector3<S> rho = xi.template head<3>();
  const Vector3<S> phi = xi.template tail<3>();
  Isometry3<S> T = Isometry3<S>::Identity();
  T.linear() = so3::exp(phi);
  T.translation() = so3::left_jacobian(phi) * rho;
  return T;
}

/// log: T -> xi = (J_l^{-1}(phi) t, phi) with phi = log(R), |phi| <= pi.
template <typename Scalar>
Vector6<Scalar> log(const Isometry3<Scalar>& T) {
  const Vector3<Scalar> phi = so3::log(T.linear());
  Vector6<Scalar> xi;
  xi.template head<3>() = so3::left_jacobian_inverse(phi) * T.translation();
  xi.template tail<3>() = phi;
  return xi;
}

/// Adjoint: Ad(T) xi = vee(T hat(xi) T^{-1}); for xi = (rho, phi): [[R, hat(t) R], [0, R]].
/// Moves a left increment through a pose: exp(xi) T = T exp(Ad(T^{-1}) xi).
template <typename Scalar>
Matrix6<Scalar> adjoint(const Isometry3<Scalar>& T) {
  Matrix6<Scalar> A;
  const Matrix3<Scalar> R = T.linear();
  A.template topLeftCorner<3, 3>() = R;
  A.template topRightCorner<3, 3>() = so3::hat(Vector3<Scalar>(T.translation())) * R;
  A.template bottomLeftCorner<3, 3>().setZero();
  A.template bottomRightCorner<3, 3>() = R;
  return A;
}

/// Left Jacobian of SE(3): exp(xi + d) ~= exp(J_l(xi) d) exp(xi);
/// J_l = [[J_l(phi), Q(rho, phi)], [0, J_l(phi)]].
template <typename Derived>
Matrix6<typename Derived::Scalar> left_jacobian(const Eigen::MatrixBase<Derived>& xi) {
  using S = typename Derived::Scalar;
  const Vector3<S> rho = xi.template head<3>();
  const Vector3<S> phi = xi.template tail<3>();
  const Matrix3<S> J = so3::left_jacobian(phi);
  Matrix6<S> Jl;
  Jl.template topLeftCorner<3, 3>() = J;
  Jl.template topRightCorner<3, 3>() = detail::q_block(rho, phi);
  Jl.template bottomLeftCorner<3, 3>().setZero();
  Jl.template bottomRightCorner<3, 3>() = J;
  return Jl;
}

/// Inverse left Jacobian of SE(3): [[J^{-1}, -J^{-1} Q J^{-1}], [0, J^{-1}]].
template <typename Derived>
Matrix6<typename Derived::Scalar> left_jacobian_inverse(const Eigen::MatrixBase<Derived>& xi) {
  using S = typename Derived::Scalar;
  const Vector3<S> rho = xi.template head<3>();
  const Vector3<S> phi = xi.template tail<3>();
  const Matrix3<S> Ji = so3::left_jacobian_inverse(phi);
  Matrix6<S> Jli;
  Jli.template topLeftCorner<3, 3>() = Ji;
  Jli.template topRightCorner<3, 3>() = -Ji * detail::q_block(rho, phi) * Ji;
  Jli.template bottomLeftCorner<3, 3>().setZero();
  Jli.template bottomRightCorner<3, 3>() = Ji;
  return Jli;
}

/// Right Jacobian of SE(3): exp(xi + d) ~= exp(xi) exp(J_r(xi) d); J_r(xi) = J_l(-xi).
template <typename Derived>
Matrix6<typename Derived::Scalar> right_jacobian(const Eigen::MatrixBase<Derived>& xi) {
  return left_jacobian((-xi).eval());
}

/// Inverse right Jacobian of SE(3): J_r^{-1}(xi) = J_l^{-1}(-xi).
template <typename Derived>
Matrix6<typename Derived::Scalar> right_jacobian_inverse(const Eigen::MatrixBase<Derived>& xi) {
  return left_jacobian_inverse((-xi).eval());
}

/// The left retraction every posekit solver uses: T <- exp(delta) * T.
template <typename Scalar, typename Derived>
Isometry3<Scalar> retract(const Isometry3<Scalar>& T, const Eigen::MatrixBase<Derived>& delta) {
  return exp(delta) * T;
}

/// The inverse of retract: the left increment that takes T_a to T_b, log(T_b T_a^{-1}).
template <typename Scalar>
Vector6<Scalar> local(const Isometry3<Scalar>& T_a, const Isometry3<Scalar>& T_b) {
  return log(Isometry3<Scalar>(T_b * T_a.inverse()));
}

/// p' = T p and, optionally, its Jacobian with respect to a left increment of T:
/// d(exp(delta) T p)/d(delta) at 0 = [I_3, -hat(p')] (3x6, translation columns first).
template <typename Scalar>
Vector3<Scalar> transform_point(const Isometry3<Scalar>& T, const Vector3<Scalar>& p, Matrix36<Scalar>* J_point_pose = nullptr) {
  const Vector3<Scalar> q = T * p;
  if (J_point_pose) {
    J_point_pose->template leftCols<3>().setIdentity();
    J_point_pose->template rightCols<3>() = -so3::hat(q);
  }
  return q;
}

/// Rotation angle (radians, in [0, pi]) between the rotations of two poses.
template <typename Scalar>
Scalar rotation_distance(const Isometry3<Scalar>& T_a, const Isometry3<Scalar>& T_b) {
  return so3::angular_distance(T_a.linear(), T_b.linear());
}

/// Euclidean distance between the translations of two poses.
template <typename Scalar>
Scalar translation_distance(const Isometry3<Scalar>& T_a, const Isometry3<Scalar>& T_b) {
  return (T_a.translation() - T_b.translation()).norm();
}

/// T with its rotation projected back onto SO(3) (through the normalised quaternion, in
/// double). Eigen's Isometry inverse() transposes the linear part, so a rotation that drifted
/// off orthonormality by rounding is amplified by chains like T_k T_{k-1}^-1 T_k (a constant
/// velocity prediction): a tracker that composes poses frame after frame renormalises them.
template <typename Scalar>
Isometry3<Scalar> normalized(const Isometry3<Scalar>& T) {
  Isometry3<Scalar> out = T;
  out.linear() = Eigen::Quaterniond(T.linear().template cast<double>()).normalized().toRotationMatrix().template cast<Scalar>();
  out.makeAffine();
  return out;
}

}  // namespace se3
}  // namespace posekit
