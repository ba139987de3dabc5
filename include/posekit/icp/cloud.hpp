#pragma once
/// \file
/// What ICP reads of a cloud: `CloudView<Scalar>`, non-owning views of the points and,
/// optionally, their normals, their GICP covariances and an organised (width x height) layout.
/// Everything stays in the user's memory: a user's own point struct fits through the stride of
/// geometry::PointCloudView, e.g.
///
///     struct MyPoint { float x, y, z, pad, nx, ny, nz, curvature; };     // 8 floats
///     icp::CloudView<float> view;
///     view.points  = geometry::PointCloudView<float>(&pts[0].x,  pts.size(), 8);
///     view.normals = geometry::PointCloudView<float>(&pts[0].nx, pts.size(), 8);
///
/// `Cloud<Scalar>` is the owning convenience (std::vectors) with `view()`; `prepare_cloud`
/// fills its normals and covariances for the metrics that need them.

#include <posekit/core/status.hpp>
#include <posekit/geometry/covariances.hpp>
#include <posekit/geometry/point_cloud.hpp>

#include <cstddef>
#include <vector>

namespace posekit {
namespace icp {

template <typename Scalar_>
struct CloudView {
  using Scalar = Scalar_;
  geometry::PointCloudView<Scalar> points;
  geometry::PointCloudView<Scalar> normals;      ///< empty, or one (unit or NaN) normal per point
  const Matrix3<Scalar>* covariances = nullptr;  ///< nullptr, or one covariance per point (GICP)
  int width = 0;                                 ///< organised clouds (depth maps): point index = v * width + u
  int height = 0;

  std::size_t size() const noexcept { return points.size(); }
  /// Prefetches what the metrics read of point i (its point, normal and covariance).
  void prefetch(std::size_t i) const noexcept {
    points.prefetch(i);
    if (has_normals()) normals.prefetch(i);
    if (has_covariances()) posekit::prefetch(element_address(covariances, i, sizeof(Matrix3<Scalar>)));
  }

  bool has_normals() const noexcept { return !normals.empty(); }
  bool has_covariances() const noexcept { return covariances != nullptr; }
  bool organised() const noexcept {
    return width > 0 && height > 0 && static_cast<std::size_t>(width) * static_cast<std::size_t>(height) == size();
  }

  /// The point cloud's own validation (EmptyInput, InvalidArgument), then SizeMismatch when
  /// normals do not match the points or the organised size is inconsistent.
  Status validate() const {
    const Status s = points.validate();
    if (!s) return s;
    if (has_normals() && (normals.size() != points.size() || normals.stride() < 3))
      return Status(StatusCode::SizeMismatch, "cloud normals do not match its points");
    if ((width != 0 || height != 0) && !organised())
      return Status(StatusCode::SizeMismatch, "organised cloud: width * height differs from the point count");
    return Status::ok();
  }
};

/// An owning cloud; `view()` is valid while it lives and is not resized.
template <typename Scalar_>
struct Cloud {
  using Scalar = Scalar_;
  std::vector<Vector3<Scalar>> points;
  std::vector<Vector3<Scalar>> normals;
  std::vector<Matrix3<Scalar>> covariances;
  int width = 0;
  int height = 0;

  CloudView<Scalar> view() const {
    CloudView<Scalar> v;
    v.points = geometry::make_view(points);
    if (!normals.empty()) v.normals = geometry::make_view(normals);
    if (!covariances.empty()) v.covariances = covariances.data();
    v.width = width;
    v.height = height;
    return v;
  }
};

/// What prepare_cloud computes.
struct PrepareOptions {
  int k = 10;  ///< neighbours for normals / covariances (PCL and Open3D GICP use 10-20)
  bool normals = true;
  bool covariances = false;
  double gicp_epsilon = 1e-3;  ///< Segal et al.'s planar regularisation
};

/// Normals (oriented toward `viewpoint`) and/or GICP covariances of `cloud.points` in one
/// kd-tree pass. `tree` must index cloud.points.
template <typename Scalar>
Status prepare_cloud(Cloud<Scalar>& cloud, const geometry::KdTree<Scalar>& tree, const PrepareOptions& options = {},
                     const std::common_type_t<Vector3<Scalar>>& viewpoint = Vector3<Scalar>::Zero()) {
  const auto points = geometry::make_view(cloud.points);
  if (options.covariances)
    return geometry::estimate_covariances(points, tree, options.k, cloud.covariances, Scalar(options.gicp_epsilon),
                                          options.normals ? &cloud.normals : nullptr, viewpoint);
  if (options.normals) return geometry::estimate_normals(points, tree, options.k, viewpoint, cloud.normals);
  return Status::ok();
}

}  // namespace icp
}  // namespace posekit
