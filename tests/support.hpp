#pragma once
// Shared test support: scalar-dependent tolerances, central finite differences, random poses.
// One generic harness for float and double (Sophus / manif style): every TEMPLATE_TEST_CASE
// runs the same assertions over both, with tolerances from Tol<Scalar>.

#include <posekit/core/se3.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

namespace posekit_test {

/// The sanitizer pass (CMake's POSEKIT_SANITIZE defines POSEKIT_SANITIZED) runs the first
/// frames or trials of a long real-data run only: the same code paths, instrumented; the
/// Release pass runs them whole and asserts their accuracy.
#if defined(POSEKIT_SANITIZED)
inline constexpr bool kSanitized = true;
#else
inline constexpr bool kSanitized = false;
#endif

/// `full`, or `instrumented` in the sanitizer pass.
constexpr int full_or_instrumented(int full, int instrumented) { return kSanitized ? instrumented : full; }

/// The q-quantile of v (q in [0, 1]): its element at rank floor(q n), the last for q = 1.
inline double percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * double(v.size())))];
}

using posekit::Isometry3;
using posekit::Vector3;
using posekit::Vector6;

template <typename Scalar>
struct Tol;
template <>
struct Tol<double> {
  static constexpr double fd_step = 1e-6;   // central differences: O(h^2) + O(eps/h)
  static constexpr double jacobian = 1e-6;  // relative to max(1, |J|_max)
  static constexpr double tight = 1e-12;
};
template <>
struct Tol<float> {
  static constexpr float fd_step = 2e-3f;
  static constexpr float jacobian = 5e-3f;
  static constexpr float tight = 2e-6f;
};

/// Central-difference Jacobian of f: R^N -> R^M at x.
template <int M, int N, typename Scalar, typename F>
Eigen::Matrix<Scalar, M, N> numeric_jacobian(F&& f, const Eigen::Matrix<Scalar, N, 1>& x, Scalar h = Tol<Scalar>::fd_step) {
  Eigen::Matrix<Scalar, M, N> J;
  for (int j = 0; j < N; ++j) {
    Eigen::Matrix<Scalar, N, 1> xp = x, xm = x;
    xp(j) += h;
    xm(j) -= h;
    J.col(j) = (f(xp) - f(xm)) / (Scalar(2) * h);
  }
  return J;
}

/// Central-difference Jacobian of g(exp(delta) * T) w.r.t. the left increment delta at 0.
template <int M, typename Scalar, typename G>
Eigen::Matrix<Scalar, M, 6> numeric_pose_jacobian(G&& g, const Isometry3<Scalar>& T, Scalar h = Tol<Scalar>::fd_step) {
  return numeric_jacobian<M, 6, Scalar>([&](const Vector6<Scalar>& d) { return g(Isometry3<Scalar>(posekit::se3::exp(d) * T)); },
                                        Vector6<Scalar>::Zero().eval(), h);
}

/// max |A - B| / max(1, max |A|): a scale-aware comparison for Jacobians.
template <typename DA, typename DB>
double relative_error(const Eigen::MatrixBase<DA>& A, const Eigen::MatrixBase<DB>& B) {
  const double scale = std::max(1.0, static_cast<double>(A.cwiseAbs().maxCoeff()));
  return static_cast<double>((A - B).cwiseAbs().maxCoeff()) / scale;
}

/// Three draws of `dist`, in the order x, y, z. The scenes are written with this (or with one
/// draw a statement) because function arguments are evaluated in an unspecified order: on GCC
/// `Vector3(d(rng), d(rng), d(rng))` draws z first, on Clang x first, so the scene, and whether
/// a test near its threshold passes, would depend on the compiler.
template <typename Scalar, typename Dist>
Vector3<Scalar> draw3(Dist& dist, std::mt19937& rng) {
  const double x = dist(rng);
  const double y = dist(rng);
  const double z = dist(rng);
  return Vector3<Scalar>(Scalar(x), Scalar(y), Scalar(z));
}

template <typename Scalar>
Vector3<Scalar> random_unit(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  return draw3<double>(n, rng).normalized().cast<Scalar>();
}

/// A rotation vector of exactly `angle` radians about a random axis.
template <typename Scalar>
Vector3<Scalar> random_rotation_vector(std::mt19937& rng, double angle) {
  return random_unit<Scalar>(rng) * Scalar(angle);
}

/// A random pose: rotation angle uniform in [0, max_angle], translation in a cube of half-side max_t.
template <typename Scalar>
Isometry3<Scalar> random_pose(std::mt19937& rng, double max_angle = 3.0, double max_t = 1.0) {
  std::uniform_real_distribution<double> a(0.0, max_angle), t(-max_t, max_t);
  Vector6<Scalar> xi;
  xi.template head<3>() = draw3<Scalar>(t, rng);
  xi.template tail<3>() = random_rotation_vector<Scalar>(rng, a(rng));
  return posekit::se3::exp(xi);
}

/// A rotation taking the z axis to the unit vector n (about z x n; Eigen's FromTwoVectors
/// would instantiate an SVD for the antiparallel case, seconds of compile time per Scalar).
template <typename Scalar>
posekit::Matrix3<Scalar> rotation_from_z(const Vector3<Scalar>& n) {
  const Vector3<Scalar> axis = Vector3<Scalar>::UnitZ().cross(n);
  const Scalar s = axis.norm(), c = n.z();
  if (!(s > Scalar(1e-12)))
    return c > 0 ? posekit::Matrix3<Scalar>::Identity() : posekit::Matrix3<Scalar>(Vector3<Scalar>(1, -1, -1).asDiagonal());
  return posekit::so3::exp(Vector3<Scalar>(axis / s * std::atan2(s, c)));
}

}  // namespace posekit_test
