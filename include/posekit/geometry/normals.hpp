#pragma once
/// \file
/// Surface normals by PCA over the k nearest neighbours (Hoppe et al., "Surface reconstruction
/// from unorganized points", SIGGRAPH 1992): the normal of point p is the eigenvector of the
/// smallest eigenvalue of the neighbourhood covariance C = (1/k) sum (q - mu)(q - mu)^T, oriented
/// toward a viewpoint (n . (v - p) >= 0). The surface variation lambda_0 / (lambda_0 + lambda_1 +
/// lambda_2) (Pauly et al. 2002) is returned as `curvature` when asked.
///
/// Accumulated in double about the neighbourhood mean. Points that are invalid, or have fewer
/// than 3 neighbours, get a NaN normal (the ICP metrics skip them).

#include <posekit/core/status.hpp>
#include <posekit/geometry/kdtree.hpp>

#include <Eigen/Eigenvalues>

#include <array>
#include <limits>
#include <type_traits>
#include <vector>

namespace posekit {
namespace geometry {

/// The largest k estimate_normals accepts (its neighbour buffers are on the stack).
inline constexpr int kMaxNormalNeighbors = 64;

namespace detail {
/// Eigen-decomposition of the covariance of the k nearest neighbours of p (accumulated in
/// double about their mean; closed-form 3x3 solver). False with fewer than 3 neighbours or a
/// failed decomposition. Eigenvalues ascending, of C = (1/n) sum (q - mu)(q - mu)^T.
template <typename Scalar>
bool neighbourhood_eigen(const PointCloudView<Scalar>& cloud, const KdTree<Scalar>& tree, const Vector3<Scalar>& p, int k,
                         std::size_t* idx, Scalar* d2, Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>& eig) {
  const std::size_t n = tree.k_nearest(p, static_cast<std::size_t>(k), idx, d2);
  if (n < 3) return false;
  Eigen::Vector3d mu = Eigen::Vector3d::Zero();
  for (std::size_t j = 0; j < n; ++j) mu += cloud[idx[j]].template cast<double>();
  mu /= double(n);
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (std::size_t j = 0; j < n; ++j) {
    const Eigen::Vector3d d = cloud[idx[j]].template cast<double>() - mu;
    C.noalias() += d * d.transpose();
  }
  C /= double(n);
  eig.computeDirect(C);
  return eig.info() == Eigen::Success && eig.eigenvalues().allFinite();
}
}  // namespace detail

/// Fills `normals` (resized to cloud.size()) and optionally `curvature`. `tree` must index
/// `cloud`. InvalidArgument for k outside [3, kMaxNormalNeighbors] or a non-finite viewpoint;
/// the tree's status when it is not built.
template <typename Scalar>
Status estimate_normals(const PointCloudView<Scalar>& cloud, const KdTree<Scalar>& tree, int k,
                        const std::common_type_t<Vector3<Scalar>>& viewpoint,  // not deduced: any 3-vector expression
                        std::vector<Vector3<Scalar>>& normals, std::vector<Scalar>* curvature = nullptr) {
  if (!tree.status()) return tree.status();
  if (k < 3 || k > kMaxNormalNeighbors)
    return Status(StatusCode::InvalidArgument, "normal estimation needs k in [3, kMaxNormalNeighbors]");
  if (!viewpoint.allFinite()) return Status(StatusCode::InvalidArgument, "normal viewpoint is not finite");
  const Scalar nan = std::numeric_limits<Scalar>::quiet_NaN();
  normals.assign(cloud.size(), Vector3<Scalar>::Constant(nan));
  if (curvature) curvature->assign(cloud.size(), nan);
  std::array<std::size_t, kMaxNormalNeighbors> idx{};
  std::array<Scalar, kMaxNormalNeighbors> d2{};
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (!cloud.valid(i)) continue;
    const Vector3<Scalar> p = cloud[i];
    if (!detail::neighbourhood_eigen(cloud, tree, p, k, idx.data(), d2.data(), eig)) continue;
    Eigen::Vector3d normal = eig.eigenvectors().col(0);
    if (normal.dot((viewpoint - p).template cast<double>()) < 0) normal = -normal;
    normals[i] = normal.cast<Scalar>();
    if (curvature) {
      const double total = eig.eigenvalues().sum();
      (*curvature)[i] = total > 0 ? Scalar(eig.eigenvalues()(0) / total) : Scalar(0);
    }
  }
  return Status::ok();
}

}  // namespace geometry
}  // namespace posekit
