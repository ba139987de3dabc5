#pragma once
/// \file
/// SQPnP ("Terzakis & Lourakis 2020" in docs/references.md): T_camera_object from n >= 4
/// bearings y_i and object points X_i as the global minimum of the object-space error, the
/// squared distance of each camera point R X_i + t from its ray (Lu, Hager & Mjolsness 2000),
///
///     E(R, t) = sum_i |Q_i (R X_i + t)|^2,   Q_i = I - y_i y_i^T / |y_i|^2
///
/// With r = vec(R) (row-major, |r|^2 = 3) and R X_i = A_i r, the optimal translation is linear
/// in r, t(r) = P r with P = -(sum Q_i)^-1 sum Q_i A_i, so E = r^T Omega r with the 9x9
///
///     Omega = sum A_i^T Q_i A_i + (sum Q_i A_i)^T P
///
/// accumulated in O(n) (A_i^T Q_i A_i = Q_i (x) X_i X_i^T). The rotation is sought by SQP on
/// the six orthonormality constraints h(r) = 0 (unit rows, orthogonal rows; Jacobian H): each
/// step solves the quadratic model of the Lagrangian L = r^T Omega r - lambda^T h,
///
///     min_d  (Omega r)^T d + 1/2 d^T W d   s.t.  h + H d = 0,   W = Omega - 1/2 sum_k lambda_k d2h_k
///
/// with lambda from H^T lambda = 2 Omega r, by the null-space method (Nocedal & Wright 2006,
/// sec. 16.2 and 18.1): d = d0 + N xi, d0 the least-norm solution of H d0 = -h and N an
/// orthonormal basis of null(H), both from a QR of H^T, xi = -(N^T W N)^-1 N^T (Omega r + W d0).
/// Where N^T W N is not positive definite the step uses W = Omega, the paper's model;
/// the Lagrangian's curvature makes the steps converge quadratically. The starts are
/// the nearest rotations to +-sqrt(3) e_k for the eigenvectors e_k of Omega's smallest
/// eigenvalues, as in the paper: every one in its numerical null space, then further ones while 3
/// sigma_k, a lower bound of the cost of a rotation built from e_k and beyond, stays below the
/// best cost found. Among the converged rotations the one with the most points in front of the
/// camera (y_i . (R X_i + t) > 0) and then the least cost wins. Bearings may point anywhere
/// (wide-angle rays beyond 90 deg included). Computed in double for either Scalar; no
/// allocation. At n = 4 or 5 the error may have several minima of similar cost; the least found
/// is returned.

#include <posekit/core/se3.hpp>
#include <posekit/core/status.hpp>
#include <posekit/core/types.hpp>
#include <posekit/geometry/alignment.hpp>

#include <Eigen/Eigenvalues>
#include <Eigen/QR>

#include <cmath>
#include <cstddef>
#include <limits>

namespace posekit::pose {

struct SqpnpOptions {
  int max_iterations = 15;              ///< SQP steps per start
  double step_tolerance = 1e-11;        ///< a start has converged when |d| falls below this
  double null_space_tolerance = 1e-10;  ///< eigenvalues below this times the largest count as zero
  /// An eigenvector e whose sqrt(3) e has every singular value within this of 1 is nearly a
  /// rotation up to sign: one start (the proper sign) instead of two.
  double orthogonal_tolerance = 0.3;
};

struct SqpnpSummary {
  double cost = 0;           ///< E at the returned pose, m^2 (object-space error)
  int starts = 0;            ///< SQP runs
  int iterations = 0;        ///< SQP steps over all runs
  std::size_t in_front = 0;  ///< points in front of the camera at the returned pose
};

namespace detail {

using Vector9d = Eigen::Matrix<double, 9, 1>;
using Matrix9d = Eigen::Matrix<double, 9, 9>;

inline Eigen::Matrix3d unvec_rows(const Vector9d& r) {
  return Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(r.data());
}

inline Vector9d vec_rows(const Eigen::Matrix3d& R) {
  Vector9d r;
  Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(r.data()) = R;
  return r;
}

/// h(r): three unit-row and three orthogonal-row constraints, and their Jacobian H = dh/dr.
inline void orthonormality(const Vector9d& r, Eigen::Matrix<double, 6, 1>& h, Eigen::Matrix<double, 6, 9>& H) {
  const auto row = [&r](int k) { return r.segment<3>(3 * k); };
  H.setZero();
  for (int k = 0; k < 3; ++k) {
    h[k] = row(k).squaredNorm() - 1;
    H.block<1, 3>(k, 3 * k) = 2 * row(k).transpose();
  }
  const int pairs[3][2] = {{0, 1}, {0, 2}, {1, 2}};
  for (int p = 0; p < 3; ++p) {
    const int a = pairs[p][0], b = pairs[p][1];
    h[3 + p] = row(a).dot(row(b));
    H.block<1, 3>(3 + p, 3 * a) = row(b).transpose();
    H.block<1, 3>(3 + p, 3 * b) = row(a).transpose();
  }
}

class SqpnpSolver {
 public:
  explicit SqpnpSolver(const SqpnpOptions& options) : options_(options) {}

  /// Accumulates Omega and P from the centred object points; false when the rays are all
  /// parallel (sum Q_i singular: the translation along them is free).
  template <typename Scalar>
  bool build(const Vector3<Scalar>* y, const Vector3<Scalar>* X, std::size_t n, const Eigen::Vector3d& centroid) {
    Matrix9d AQA = Matrix9d::Zero();
    Eigen::Matrix<double, 3, 9> QA = Eigen::Matrix<double, 3, 9>::Zero();
    Eigen::Matrix3d sumQ = Eigen::Matrix3d::Zero();
    for (std::size_t i = 0; i < n; ++i) {
      const Eigen::Vector3d u = y[i].template cast<double>().normalized();
      const Eigen::Matrix3d Q = Eigen::Matrix3d::Identity() - u * u.transpose();
      const Eigen::Vector3d d = X[i].template cast<double>() - centroid;
      const Eigen::Matrix3d dd = d * d.transpose();
      for (int a = 0; a < 3; ++a)
        for (int b = a; b < 3; ++b) AQA.block<3, 3>(3 * a, 3 * b) += Q(a, b) * dd;
      for (int b = 0; b < 3; ++b) QA.block<3, 3>(0, 3 * b) += Q.col(b) * d.transpose();
      sumQ += Q;
    }
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < a; ++b) AQA.block<3, 3>(3 * a, 3 * b) = AQA.block<3, 3>(3 * b, 3 * a).transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> q(sumQ);
    if (q.info() != Eigen::Success || !(q.eigenvalues()[0] > 1e-12 * double(n))) return false;
    P_ = -(q.eigenvectors() * q.eigenvalues().cwiseInverse().asDiagonal() * q.eigenvectors().transpose()) * QA;
    Omega_ = AQA + QA.transpose() * P_;
    Omega_ = 0.5 * (Omega_ + Omega_.transpose());
    return Omega_.allFinite();
  }

  /// Runs SQP from the starts; false when no start converged to a finite rotation.
  template <typename Scalar>
  bool solve(const Vector3<Scalar>* y, const Vector3<Scalar>* X, std::size_t n, const Eigen::Vector3d& centroid,
             Eigen::Matrix3d& R_best, Eigen::Vector3d& t_best, SqpnpSummary& summary) {
    const Eigen::SelfAdjointEigenSolver<Matrix9d> eig(Omega_);
    if (eig.info() != Eigen::Success) return false;
    const Vector9d& sigma = eig.eigenvalues();  // ascending
    const double zero = options_.null_space_tolerance * std::max(sigma[8], 0.0);
    bool found = false;
    for (int k = 0; k < 9; ++k) {
      const bool in_null_space = sigma[k] <= zero;
      if (!in_null_space && k > 0 && found && !(3 * sigma[k] < summary.cost)) break;
      const Eigen::Matrix3d E = unvec_rows(eig.eigenvectors().col(k));
      Eigen::Vector3d singular_values;
      const Eigen::Matrix3d R_plus = geometry::nearest_rotation(E, nullptr, &singular_values);
      const bool near_orthogonal =
          (std::sqrt(3.0) * singular_values.array() - 1).abs().maxCoeff() < options_.orthogonal_tolerance;
      const int signs = near_orthogonal ? 1 : 2;
      for (int s = 0; s < signs; ++s) {
        const Eigen::Matrix3d R0 =
            (s == 0 && (!near_orthogonal || E.determinant() > 0)) ? R_plus : geometry::nearest_rotation(-E);
        Eigen::Matrix3d R;
        if (!run(vec_rows(R0), R, summary)) continue;
        const Eigen::Vector3d t = P_ * vec_rows(R);
        const double cost = vec_rows(R).dot(Omega_ * vec_rows(R));
        std::size_t in_front = 0;
        for (std::size_t i = 0; i < n; ++i)
          if ((R * (X[i].template cast<double>() - centroid) + t).dot(y[i].template cast<double>()) > 0) ++in_front;
        if (!found || in_front > summary.in_front || (in_front == summary.in_front && cost < summary.cost)) {
          found = true;
          summary.cost = cost;
          summary.in_front = in_front;
          R_best = R;
          t_best = t - R * centroid;
        }
      }
    }
    return found;
  }

 private:
  /// SQP from r0 until the step is below the tolerance (or the cap); the nearest rotation to
  /// the last iterate in R. False when a step is not finite.
  bool run(Vector9d r, Eigen::Matrix3d& R, SqpnpSummary& summary) const {
    ++summary.starts;
    Eigen::Matrix<double, 6, 1> h;
    Eigen::Matrix<double, 6, 9> H;
    for (int it = 0; it < options_.max_iterations; ++it) {
      ++summary.iterations;
      orthonormality(r, h, H);
      const Eigen::HouseholderQR<Eigen::Matrix<double, 9, 6>> qr(H.transpose());
      const Matrix9d Qfull = qr.householderQ();
      // H^T = Q1 R1, so H d0 = -h with d0 = Q1 z is R1^T z = -h: the least-norm solution.
      const Eigen::Matrix<double, 6, 1> z =
          qr.matrixQR().topLeftCorner<6, 6>().triangularView<Eigen::Upper>().transpose().solve(-h);
      const Vector9d d0 = Qfull.leftCols<6>() * z;
      const Eigen::Matrix<double, 9, 3> N = Qfull.rightCols<3>();
      // The Lagrangian's curvature: multipliers from H^T lambda = 2 Omega r (least squares), and
      // sum_k lambda_k d2h_k = Lambda (x) I_3 for the constant Hessians of the quadratic h_k.
      const Vector9d Or = Omega_ * r;
      const Eigen::Matrix<double, 6, 1> lambda =
          qr.matrixQR().topLeftCorner<6, 6>().triangularView<Eigen::Upper>().solve(Qfull.leftCols<6>().transpose() * (2 * Or));
      Eigen::Matrix3d Lambda;
      Lambda << 2 * lambda[0], lambda[3], lambda[4], lambda[3], 2 * lambda[1], lambda[5], lambda[4], lambda[5], 2 * lambda[2];
      Matrix9d W = Omega_;
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) W.block<3, 3>(3 * a, 3 * b).diagonal().array() -= 0.5 * Lambda(a, b);
      // Newton's model where it is convex on the constraints' tangent, Omega's elsewhere.
      Eigen::LDLT<Eigen::Matrix3d> reduced(N.transpose() * W * N);
      const bool convex = reduced.info() == Eigen::Success && (reduced.vectorD().array() > 0).all();
      if (!convex) {
        W = Omega_;
        reduced.compute(N.transpose() * W * N);
      }
      const Eigen::Vector3d xi = reduced.solve(-N.transpose() * (Or + W * d0));
      const Vector9d d = d0 + N * xi;
      if (!d.allFinite()) return false;
      r += d;
      if (d.norm() < options_.step_tolerance) break;
    }
    R = geometry::nearest_rotation(unvec_rows(r));
    return R.allFinite();
  }

  SqpnpOptions options_;
  Matrix9d Omega_;
  Eigen::Matrix<double, 3, 9> P_;
};

}  // namespace detail

/// T_camera_object from n >= 4 bearings (camera frame, any non-zero length and direction) and
/// their object points, as the global minimum of the object-space error found by SQPnP. Ok with
/// T written (and `summary`, when given); TooFewCorrespondences (n < 4), NonFinite,
/// InvalidArgument (a zero bearing), Degenerate (points coincident or collinear, or every ray
/// parallel), NumericalFailure (no finite pose, or fewer than half the points in front at the
/// best one); T unchanged unless Ok.
template <typename Scalar>
Status sqpnp(const Vector3<Scalar>* bearings_camera, const Vector3<Scalar>* points_object, std::size_t n,
             Isometry3<Scalar>& T_camera_object, SqpnpSummary* summary = nullptr, const SqpnpOptions& options = SqpnpOptions{}) {
  if (n < 4 || bearings_camera == nullptr || points_object == nullptr)
    return Status(StatusCode::TooFewCorrespondences, "pose::sqpnp needs at least 4 points");
  for (std::size_t i = 0; i < n; ++i) {
    if (!bearings_camera[i].allFinite() || !points_object[i].allFinite())
      return Status(StatusCode::NonFinite, "pose::sqpnp: a bearing or point is not finite");
    if (!(bearings_camera[i].template cast<double>().squaredNorm() > 0))
      return Status(StatusCode::InvalidArgument, "pose::sqpnp: a bearing is zero");
  }
  Eigen::Vector3d centroid;
  const Eigen::Matrix3d A = geometry::centred_scatter(points_object, n, centroid);
  const Eigen::Vector3d spread = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(A, Eigen::EigenvaluesOnly).eigenvalues();
  if (!(spread[1] > 1e-12 * spread[2]) || !(spread[2] > 0))
    return Status(StatusCode::Degenerate, "pose::sqpnp: the object points are coincident or collinear");
  detail::SqpnpSolver solver(options);
  if (!solver.build(bearings_camera, points_object, n, centroid))
    return Status(StatusCode::Degenerate, "pose::sqpnp: every ray is parallel");
  SqpnpSummary s;
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  if (!solver.solve(bearings_camera, points_object, n, centroid, R, t, s) || !R.allFinite() || !t.allFinite())
    return Status(StatusCode::NumericalFailure, "pose::sqpnp: no finite pose");
  if (2 * s.in_front <= n)
    return Status(StatusCode::NumericalFailure, "pose::sqpnp: the best pose puts half the points or more behind the camera");
  T_camera_object = Isometry3<Scalar>::Identity();
  T_camera_object.linear() = R.cast<Scalar>();
  T_camera_object.translation() = t.cast<Scalar>();
  if (summary) *summary = s;
  return Status::ok();
}

}  // namespace posekit::pose
