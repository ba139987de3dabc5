#pragma once
/// \file
/// Scalar-generic Eigen aliases used throughout posekit.
///
/// Every part of posekit is templated on `Scalar` (float for dense depth work, double where
/// precision matters). These aliases keep signatures short and frame names readable.

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cmath>
#include <limits>
#include <type_traits>

namespace posekit {

/// pi in double precision (M_PI is not standard C++).
inline constexpr double kPi = 3.14159265358979323846;

// One alias a line:
// clang-format off
template <typename Scalar> using Vector2 = Eigen::Matrix<Scalar, 2, 1>;
template <typename Scalar> using Vector3 = Eigen::Matrix<Scalar, 3, 1>;
template <typename Scalar> using Vector4 = Eigen::Matrix<Scalar, 4, 1>;
template <typename Scalar> using Vector6 = Eigen::Matrix<Scalar, 6, 1>;
template <typename Scalar> using Matrix2 = Eigen::Matrix<Scalar, 2, 2>;
template <typename Scalar> using Matrix3 = Eigen::Matrix<Scalar, 3, 3>;
template <typename Scalar> using Matrix6 = Eigen::Matrix<Scalar, 6, 6>;
template <typename Scalar> using Matrix23 = Eigen::Matrix<Scalar, 2, 3>;
template <typename Scalar> using Matrix26 = Eigen::Matrix<Scalar, 2, 6>;
template <typename Scalar> using Matrix36 = Eigen::Matrix<Scalar, 3, 6>;
template <typename Scalar> using RowVector6 = Eigen::Matrix<Scalar, 1, 6>;
// clang-format on

/// A rigid transform. Poses at posekit's API edge are `Isometry3<Scalar>`, named after the
/// frames they map between: `T_target_source * p_source = p_target`.
template <typename Scalar>
using Isometry3 = Eigen::Transform<Scalar, 3, Eigen::Isometry>;

/// Marks the tiny per-point functions of hot loops (projection, association lookups, metric
/// residuals): inside a large ICP loop GCC 12 otherwise leaves some of them as calls.
#if defined(__GNUC__) || defined(__clang__)
#define POSEKIT_ALWAYS_INLINE __attribute__((always_inline)) inline
#else
#define POSEKIT_ALWAYS_INLINE inline
#endif

/// True for the floating-point scalars posekit is instantiated with.
template <typename Scalar>
inline constexpr bool is_supported_scalar_v = std::is_same_v<Scalar, float> || std::is_same_v<Scalar, double>;

/// True if every coefficient of an Eigen expression is finite (not NaN, not +-Inf).
/// Small fixed-size vectors (points, normals, pixels) test each coefficient inline: Eigen's
/// allFinite() goes through an unroller that GCC 12 leaves as a call in hot loops (15% of a
/// projective ICP iteration).
template <typename Derived>
inline bool all_finite(const Eigen::MatrixBase<Derived>& m) {
  if constexpr (Derived::IsVectorAtCompileTime && Derived::SizeAtCompileTime != Eigen::Dynamic &&
                Derived::SizeAtCompileTime <= 4) {
    bool finite = true;
    for (Eigen::Index i = 0; i < Derived::SizeAtCompileTime; ++i) finite &= bool(std::isfinite(m.coeff(i)));
    return finite;
  } else {
    return m.allFinite();
  }
}

/// True if the linear and translation parts of an isometry are finite.
template <typename Scalar>
bool all_finite(const Isometry3<Scalar>& T) {
  return T.matrix().allFinite();
}

}  // namespace posekit
