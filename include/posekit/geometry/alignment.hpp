#pragma once
/// \file
/// Closed-form point-to-point alignment (Umeyama, "Least-squares estimation of transformation
/// parameters between two point patterns", IEEE PAMI 13(4), 1991; Horn 1987 for the rotation):
/// the T (and optionally scale c) minimising sum_i w_i |q_i - (c R p_i + t)|^2.
///
///     mu_p, mu_q = weighted centroids;  Sigma = sum_i w_i (q_i - mu_q)(p_i - mu_p)^T / W
///     Sigma = U D V^T,  S = diag(1, 1, det(U) det(V)),  R = U S V^T
///     c = trace(D S) / sigma_p^2 (or 1),  t = mu_q - c R mu_p
///
/// Pairs (p_i, q_i) with a non-finite coordinate (or weight) are skipped. Accumulated in double
/// about the centroids (two passes), so float clouds far from the origin keep their precision.
/// No allocation.

#include <posekit/core/status.hpp>
#include <posekit/geometry/point_cloud.hpp>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include <cmath>
#include <cstddef>

namespace posekit {
namespace geometry {

/// The rotation nearest a cross-covariance Sigma = sum_i (q_i - mu_q)(p_i - mu_p)^T, the one
/// maximising trace(R^T Sigma): Sigma = U D V^T, R = U S V^T with S = diag(1, 1, det(U) det(V))
/// (the SVD step of Umeyama's and Kabsch's solutions). `s` and `singular_values`, when given,
/// receive S's diagonal and D's.
inline Eigen::Matrix3d nearest_rotation(const Eigen::Matrix3d& Sigma, Eigen::Vector3d* s = nullptr,
                                        Eigen::Vector3d* singular_values = nullptr) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(Sigma, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Vector3d d(1, 1, 1);
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0) d(2) = -1;
  if (s) *s = d;
  if (singular_values) *singular_values = svd.singularValues();
  return svd.matrixU() * d.asDiagonal() * svd.matrixV().transpose();
}

/// The centroid c of n points (written to `centroid`) and their scatter
/// sum_i (X_i - c)(X_i - c)^T, in double for either Scalar. Precondition: n > 0, points finite.
template <typename Scalar>
Eigen::Matrix3d centred_scatter(const Vector3<Scalar>* points, std::size_t n, Eigen::Vector3d& centroid) {
  centroid.setZero();
  for (std::size_t i = 0; i < n; ++i) centroid += points[i].template cast<double>();
  centroid /= double(n);
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d d = points[i].template cast<double>() - centroid;
    A += d * d.transpose();
  }
  return A;
}

template <typename Scalar>
struct AlignmentResult {
  Isometry3<Scalar> T_target_source = Isometry3<Scalar>::Identity();
  Scalar scale = Scalar(1);  ///< c (1 unless with_scale)
  std::size_t pairs = 0;     ///< pairs used
  Scalar rmse = Scalar(0);   ///< sqrt(weighted mean |q - (c R p + t)|^2)
};

/// Aligns source[i] to target[i]. SizeMismatch for clouds of different sizes; EmptyInput;
/// TooFewCorrespondences for fewer than 3 valid pairs; Degenerate when the source points are
/// collinear or coincident (the rotation about their line is undetermined). `weights` may be
/// null (all 1) or hold source.size() non-negative weights. Writes `out` only on Ok.
template <typename Scalar>
Status align_points(const PointCloudView<Scalar>& source, const PointCloudView<Scalar>& target, AlignmentResult<Scalar>& out,
                    bool with_scale = false, const Scalar* weights = nullptr) {
  if (source.size() != target.size()) return Status(StatusCode::SizeMismatch, "source and target have different sizes");
  if (source.empty()) return Status(StatusCode::EmptyInput, "no point pairs");
  auto usable = [&](std::size_t i) {
    return source.valid(i) && target.valid(i) && (!weights || (std::isfinite(weights[i]) && weights[i] > Scalar(0)));
  };
  auto weight = [&](std::size_t i) { return weights ? static_cast<double>(weights[i]) : 1.0; };
  double W = 0;
  std::size_t pairs = 0;
  Eigen::Vector3d mu_p = Eigen::Vector3d::Zero(), mu_q = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < source.size(); ++i) {
    if (!usable(i)) continue;
    const double w = weight(i);
    mu_p += w * source[i].template cast<double>();
    mu_q += w * target[i].template cast<double>();
    W += w;
    ++pairs;
  }
  if (pairs < 3) return Status(StatusCode::TooFewCorrespondences, "closed-form alignment needs at least 3 valid pairs");
  mu_p /= W;
  mu_q /= W;
  Eigen::Matrix3d Sigma = Eigen::Matrix3d::Zero(), Cp = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < source.size(); ++i) {
    if (!usable(i)) continue;
    const double w = weight(i);
    const Eigen::Vector3d dp = source[i].template cast<double>() - mu_p, dq = target[i].template cast<double>() - mu_q;
    Sigma.noalias() += w * dq * dp.transpose();
    Cp.noalias() += w * dp * dp.transpose();
  }
  Sigma /= W;
  Cp /= W;
  const double sigma_p2 = Cp.trace();
  // Collinear or coincident source points: the spread has fewer than two directions.
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> spread(Cp, Eigen::EigenvaluesOnly);
  if (!(sigma_p2 > 0) || spread.eigenvalues()(1) <= 1e-12 * sigma_p2)
    return Status(StatusCode::Degenerate, "source points are collinear or coincident");
  Eigen::Vector3d s, singular_values;
  const Eigen::Matrix3d R = nearest_rotation(Sigma, &s, &singular_values);
  const double c = with_scale ? singular_values.dot(s) / sigma_p2 : 1.0;
  const Eigen::Vector3d t = mu_q - c * R * mu_p;
  if (!R.allFinite() || !t.allFinite() || !std::isfinite(c))
    return Status(StatusCode::NumericalFailure, "alignment is not finite");

  double sq = 0;
  for (std::size_t i = 0; i < source.size(); ++i) {
    if (!usable(i)) continue;
    sq += weight(i) * (target[i].template cast<double>() - (c * R * source[i].template cast<double>() + t)).squaredNorm();
  }
  out.T_target_source = Isometry3<Scalar>::Identity();
  out.T_target_source.linear() = R.cast<Scalar>();
  out.T_target_source.translation() = t.cast<Scalar>();
  out.scale = static_cast<Scalar>(c);
  out.pairs = pairs;
  out.rmse = static_cast<Scalar>(std::sqrt(sq / W));
  return Status::ok();
}

}  // namespace geometry
}  // namespace posekit
