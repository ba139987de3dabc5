#pragma once
/// \file
/// Per-point covariances for Generalized-ICP (Segal, Haehnel & Thrun, "Generalized-ICP",
/// RSS 2009, sec. III-B, "plane-to-plane"): the covariance of the k nearest neighbours,
/// C = U diag(l0, l1, l2) U^T with ascending eigenvalues, is replaced by the covariance of a
/// locally planar surface with unit in-plane spread,
///
///     C_i = U diag(epsilon, 1, 1) U^T,
///
/// so the normal direction (the smallest eigenvector) is trusted epsilon^-1 times more than
/// the in-plane ones. Points that are invalid or have fewer than 3 neighbours get a NaN
/// covariance (the GICP metric skips them). Optionally the oriented normals come out of the
/// same pass (one kd-tree query per point for both).

#include <posekit/geometry/normals.hpp>

namespace posekit {
namespace geometry {

/// Fills `covariances` (resized to cloud.size()) and, when `normals` is given, the normals
/// oriented toward `viewpoint`. `tree` must index `cloud`. InvalidArgument for k outside
/// [3, kMaxNormalNeighbors], epsilon outside (0, 1] or a non-finite viewpoint.
template <typename Scalar>
Status estimate_covariances(const PointCloudView<Scalar>& cloud, const KdTree<Scalar>& tree, int k,
                            std::vector<Matrix3<Scalar>>& covariances, Scalar epsilon = Scalar(1e-3),
                            std::vector<Vector3<Scalar>>* normals = nullptr,
                            const std::common_type_t<Vector3<Scalar>>& viewpoint = Vector3<Scalar>::Zero()) {
  if (!tree.status()) return tree.status();
  if (k < 3 || k > kMaxNormalNeighbors)
    return Status(StatusCode::InvalidArgument, "covariance estimation needs k in [3, kMaxNormalNeighbors]");
  if (!(epsilon > 0 && epsilon <= 1)) return Status(StatusCode::InvalidArgument, "GICP epsilon must be in (0, 1]");
  if (!viewpoint.allFinite()) return Status(StatusCode::InvalidArgument, "normal viewpoint is not finite");
  const Scalar nan = std::numeric_limits<Scalar>::quiet_NaN();
  covariances.assign(cloud.size(), Matrix3<Scalar>::Constant(nan));
  if (normals) normals->assign(cloud.size(), Vector3<Scalar>::Constant(nan));
  std::array<std::size_t, kMaxNormalNeighbors> idx{};
  std::array<Scalar, kMaxNormalNeighbors> d2{};
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
  const Eigen::Vector3d planar(double(epsilon), 1.0, 1.0);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (!cloud.valid(i)) continue;
    const Vector3<Scalar> p = cloud[i];
    if (!detail::neighbourhood_eigen(cloud, tree, p, k, idx.data(), d2.data(), eig)) continue;
    const Eigen::Matrix3d& U = eig.eigenvectors();
    covariances[i] = (U * planar.asDiagonal() * U.transpose()).cast<Scalar>();
    if (normals) {
      Eigen::Vector3d normal = U.col(0);
      if (normal.dot((viewpoint - p).template cast<double>()) < 0) normal = -normal;
      (*normals)[i] = normal.cast<Scalar>();
    }
  }
  return Status::ok();
}

}  // namespace geometry
}  // namespace posekit
