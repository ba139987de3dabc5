#pragma once
/// \file
/// `PointCloudView<Scalar>`: a non-owning view of n 3D points in user memory, so registering a
/// user's data needs no copy. Point i's x, y, z are `data[i * stride + 0..2]` (stride in
/// elements of Scalar), which fits
///
///     std::vector<Vector3<S>>               make_view(points)                 stride 3
///     Eigen::Matrix<S, 3, Eigen::Dynamic>   make_view(matrix)                 stride 3
///     struct P { float x, y, z, intensity; }  PointCloudView<float>(&ps[0].x, n, 4)
///
/// A point with a NaN/Inf coordinate is *invalid*; algorithms skip invalid points (organised
/// clouds and depth maps mark missing pixels that way).

#include <posekit/core/prefetch.hpp>
#include <posekit/core/status.hpp>
#include <posekit/core/types.hpp>

#include <cassert>
#include <cstddef>
#include <vector>

namespace posekit {
namespace geometry {

template <typename Scalar_>
class PointCloudView {
 public:
  using Scalar = Scalar_;
  static_assert(is_supported_scalar_v<Scalar>, "posekit::geometry::PointCloudView<Scalar>: Scalar must be float or double");

  constexpr PointCloudView() noexcept = default;
  constexpr PointCloudView(const Scalar* xyz, std::size_t size, std::ptrdiff_t stride = 3) noexcept
      : data_(xyz), size_(size), stride_(stride) {}

  constexpr std::size_t size() const noexcept { return size_; }
  constexpr bool empty() const noexcept { return size_ == 0 || data_ == nullptr; }
  constexpr std::ptrdiff_t stride() const noexcept { return stride_; }
  constexpr const Scalar* data() const noexcept { return data_; }

  /// Point i (a view into the user's memory); precondition i < size().
  Eigen::Map<const Vector3<Scalar>> operator[](std::size_t i) const noexcept {
    assert(i < size_);
    return Eigen::Map<const Vector3<Scalar>>(data_ + static_cast<std::ptrdiff_t>(i) * stride_);
  }
  bool valid(std::size_t i) const noexcept { return all_finite((*this)[i]); }

  /// A hint to bring point i into cache ahead of use (core/prefetch.hpp); any i is safe.
  void prefetch(std::size_t i) const noexcept {
    posekit::prefetch(element_address(data_, i, static_cast<std::size_t>(stride_) * sizeof(Scalar)));
  }

  /// Number of valid (finite) points.
  std::size_t count_valid() const noexcept {
    std::size_t n = 0;
    for (std::size_t i = 0; i < size_; ++i) n += valid(i) ? 1 : 0;
    return n;
  }

  /// True when some point is valid (stops at the first).
  bool any_valid() const noexcept {
    for (std::size_t i = 0; i < size_; ++i)
      if (valid(i)) return true;
    return false;
  }

  /// Ok; EmptyInput for no points or no valid point; InvalidArgument for a stride below 3.
  /// Stops at the first valid point, so a mostly valid cloud costs O(1).
  Status validate() const noexcept {
    if (empty()) return Status(StatusCode::EmptyInput, "point cloud is empty");
    if (stride_ < 3) return Status(StatusCode::InvalidArgument, "point cloud stride is below 3 elements");
    if (!any_valid()) return Status(StatusCode::EmptyInput, "point cloud has no finite point");
    return Status::ok();
  }

 private:
  const Scalar* data_ = nullptr;
  std::size_t size_ = 0;
  std::ptrdiff_t stride_ = 3;
};

/// A view of a std::vector of Eigen 3-vectors (contiguous, stride 3).
template <typename Scalar>
PointCloudView<Scalar> make_view(const std::vector<Vector3<Scalar>>& points) {
  return PointCloudView<Scalar>(points.empty() ? nullptr : points.front().data(), points.size(), 3);
}

/// A view of a column-major 3 x n Eigen matrix.
template <typename Scalar>
PointCloudView<Scalar> make_view(const Eigen::Matrix<Scalar, 3, Eigen::Dynamic>& points) {
  return PointCloudView<Scalar>(points.data(), static_cast<std::size_t>(points.cols()), 3);
}

}  // namespace geometry
}  // namespace posekit
