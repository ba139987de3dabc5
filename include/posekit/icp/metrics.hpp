#pragma once
/// \file
/// ICP error metrics: the residual of one (source i, target j) pair and its analytic Jacobian.
///
/// All Jacobians are taken w.r.t. a LEFT increment delta = (rho, phi) applied about a pivot
/// point c of the target frame (the ICP driver uses the source centroid, so the rotation and
/// translation parts are decoupled and well scaled far from the origin):
///
///     T' = Tr(c) exp(delta) Tr(-c) T,      d(T'p)/d delta = [ I | -hat(Tp - c) ],
///     d(R'n)/d phi = -hat(R n)
///
/// With c = 0 this is core/se3.hpp's convention. Residual signs: r = (Tp - q) projected.
///
/// **Metric contract** (checked by `is_metric_v`; static_assert in icp::Icp):
///
///     struct MyMetric {
///       using Scalar = float;
///       static constexpr int kResidualDim = 1;                  // M
///       static constexpr bool kNeedsSourceNormals = false;
///       static constexpr bool kNeedsTargetNormals = true;
///       static constexpr bool kNeedsCovariances = false;        // both clouds' covariances
///       // r (M x 1) and, when J is not null, J_residual_pose (M x 6) about c.pivot for source
///       // point i, moved into the target frame (p = c.R p_i + c.t, given), and target point
///       // j; false skips the pair (e.g. a NaN normal). Must not allocate; const (called
///       // from threads).
///       bool evaluate(const posekit::icp::PairContext<Scalar>& c, std::size_t i, const posekit::Vector3<Scalar>& p,
///                     std::size_t j, Eigen::Matrix<Scalar, M, 1>& r, Eigen::Matrix<Scalar, M, 6>* J) const;
///     };
///
/// `point_jacobian(p - c)` gives the 3x6 block [I | -hat(p - c)] for users' own metrics.

#include <posekit/core/se3.hpp>
#include <posekit/core/so3.hpp>
#include <posekit/core/traits.hpp>
#include <posekit/icp/pairs.hpp>

#include <Eigen/Cholesky>

namespace posekit {
namespace icp {

/// d(T'p)/d delta = [I | -hat(x)] with x = Tp - pivot.
template <typename Scalar>
Matrix36<Scalar> point_jacobian(const Vector3<Scalar>& x) {
  Matrix36<Scalar> J;
  J.template leftCols<3>().setIdentity();
  J.template rightCols<3>() = -so3::hat(x);
  return J;
}

/// Point-to-point (Besl & McKay, PAMI 1992): r = Tp - q (3 x 1). Its Gauss-Newton step about
/// the pivot is, for the current pairs, the small-angle form of the closed-form (Umeyama /
/// Horn) alignment of geometry/alignment.hpp.
template <typename Scalar_>
struct PointToPoint {
  using Scalar = Scalar_;
  static constexpr int kResidualDim = 3;
  static constexpr bool kNeedsSourceNormals = false;
  static constexpr bool kNeedsTargetNormals = false;
  static constexpr bool kNeedsCovariances = false;

  POSEKIT_ALWAYS_INLINE bool evaluate(const PairContext<Scalar>& c, std::size_t, const Vector3<Scalar>& p, std::size_t j,
                                      Vector3<Scalar>& r, Matrix36<Scalar>* J) const {
    r = p - c.target.points[j];
    if (J) *J = point_jacobian<Scalar>(p - c.pivot);
    return true;
  }
};

/// Point-to-plane (Chen & Medioni, IVC 1992): r = n_q . (Tp - q) (1 x 1), with
/// J = [ n_q^T | ((Tp - c) x n_q)^T ].
template <typename Scalar_>
struct PointToPlane {
  using Scalar = Scalar_;
  static constexpr int kResidualDim = 1;
  static constexpr bool kNeedsSourceNormals = false;
  static constexpr bool kNeedsTargetNormals = true;
  static constexpr bool kNeedsCovariances = false;

  POSEKIT_ALWAYS_INLINE bool evaluate(const PairContext<Scalar>& c, std::size_t, const Vector3<Scalar>& p, std::size_t j,
                                      Eigen::Matrix<Scalar, 1, 1>& r, Eigen::Matrix<Scalar, 1, 6>* J) const {
    const Vector3<Scalar> n = c.target.normals[j];
    if (!all_finite(n)) return false;
    r(0) = n.dot(p - c.target.points[j]);
    if (J) {
      J->template leftCols<3>() = n.transpose();
      J->template rightCols<3>() = (p - c.pivot).cross(n).transpose();
    }
    return true;
  }
};

/// Symmetric point-to-plane (Rusinkiewicz, "A symmetric objective function for ICP",
/// ACM TOG 38(4) / SIGGRAPH 2019): r = (Tp - q) . (R n_p + n_q), both normals' plane at once, which
/// widens the basin of convergence over point-to-plane. The normal sum uses -R n_p when the
/// two normals face opposite ways (inconsistently oriented scans). Exact Jacobian (the normal
/// rotates with the pose):
///
///     J = [ n_s^T | ((Tp - c) x n_s + (R n_p) x (Tp - q))^T ],  n_s = R n_p + n_q.
template <typename Scalar_>
struct Symmetric {
  using Scalar = Scalar_;
  static constexpr int kResidualDim = 1;
  static constexpr bool kNeedsSourceNormals = true;
  static constexpr bool kNeedsTargetNormals = true;
  static constexpr bool kNeedsCovariances = false;

  POSEKIT_ALWAYS_INLINE bool evaluate(const PairContext<Scalar>& c, std::size_t i, const Vector3<Scalar>& p, std::size_t j,
                                      Eigen::Matrix<Scalar, 1, 1>& r, Eigen::Matrix<Scalar, 1, 6>* J) const {
    const Vector3<Scalar> nq = c.target.normals[j];
    const Vector3<Scalar> np_source = c.source.normals[i];
    if (!all_finite(nq) || !all_finite(np_source)) return false;
    Vector3<Scalar> np = c.R * np_source;
    if (np.dot(nq) < Scalar(0)) np = -np;
    const Vector3<Scalar> ns = np + nq;
    const Vector3<Scalar> e = p - c.target.points[j];
    r(0) = e.dot(ns);
    if (J) {
      J->template leftCols<3>() = ns.transpose();
      J->template rightCols<3>() = ((p - c.pivot).cross(ns) + np.cross(e)).transpose();
    }
    return true;
  }
};

/// Generalized-ICP / plane-to-plane (Segal, Haehnel & Thrun, RSS 2009, sec. III):
/// d = q - Tp is weighted by M = (C_q + R C_p R^T)^{-1}. With C = L L^T (Cholesky), the
/// whitened residual r = L^{-1} (Tp - q) has |r|^2 = d^T M d, and J = L^{-1} [I | -hat(Tp - c)]
/// (M is held fixed within a linearisation, as Segal et al. and small_gicp do).
template <typename Scalar_>
struct Gicp {
  using Scalar = Scalar_;
  static constexpr int kResidualDim = 3;
  static constexpr bool kNeedsSourceNormals = false;
  static constexpr bool kNeedsTargetNormals = false;
  static constexpr bool kNeedsCovariances = true;

  POSEKIT_ALWAYS_INLINE bool evaluate(const PairContext<Scalar>& c, std::size_t i, const Vector3<Scalar>& p, std::size_t j,
                                      Vector3<Scalar>& r, Matrix36<Scalar>* J) const {
    const Matrix3<Scalar>& Cp = c.source.covariances[i];
    const Matrix3<Scalar>& Cq = c.target.covariances[j];
    if (!Cp.allFinite() || !Cq.allFinite()) return false;
    const Matrix3<Scalar> C = Cq + c.R * Cp * c.R.transpose();
    const Eigen::LLT<Matrix3<Scalar>> llt(C);
    if (llt.info() != Eigen::Success) return false;
    r = llt.matrixL().solve(Vector3<Scalar>(p - c.target.points[j]));
    if (J) *J = llt.matrixL().solve(point_jacobian<Scalar>(p - c.pivot));
    return true;
  }
};

namespace detail {
template <typename M>
using metric_ops =
    decltype(M::kResidualDim, bool(M::kNeedsSourceNormals), bool(M::kNeedsTargetNormals), bool(M::kNeedsCovariances),
             bool(std::declval<const M&>().evaluate(
                 std::declval<const PairContext<typename M::Scalar>&>(), std::size_t{},
                 std::declval<const Vector3<typename M::Scalar>&>(), std::size_t{},
                 std::declval<Eigen::Matrix<typename M::Scalar, M::kResidualDim, 1>&>(),
                 static_cast<Eigen::Matrix<typename M::Scalar, M::kResidualDim, 6>*>(nullptr))));
}  // namespace detail

/// True when M meets the metric contract above.
template <typename M>
inline constexpr bool is_metric_v = traits::is_detected_v<detail::metric_ops, M>;

/// Ok, or InvalidArgument naming what the metric needs and the clouds lack.
template <typename Metric, typename Scalar>
Status check_metric_inputs(const CloudView<Scalar>& source, const CloudView<Scalar>& target) {
  if (Metric::kNeedsTargetNormals && !target.has_normals())
    return Status(StatusCode::InvalidArgument, "this ICP metric needs target normals (icp::prepare_cloud)");
  if (Metric::kNeedsSourceNormals && !source.has_normals())
    return Status(StatusCode::InvalidArgument, "this ICP metric needs source normals (icp::prepare_cloud)");
  if (Metric::kNeedsCovariances && (!source.has_covariances() || !target.has_covariances()))
    return Status(StatusCode::InvalidArgument, "this ICP metric needs source and target covariances (icp::prepare_cloud)");
  return Status::ok();
}

}  // namespace icp
}  // namespace posekit
