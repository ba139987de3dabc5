#pragma once
/// \file
/// `KdTree<Scalar>`: nanoflann's KDTreeSingleIndexAdaptor (Debian's 1.4.3 API) over a
/// PointCloudView, with a **radius-bounded** nearest-neighbour query: the search starts with
/// its worst distance at the bound, so branches beyond it are never visited (an unbounded
/// search followed by rejection is a known slowness). Queries allocate nothing.
///
///     geometry::KdTree<float> tree(target);            // builds once (allocates)
///     geometry::Neighbor<float> nn;
///     if (tree.nearest(q, 0.05f, nn)) { /* nn.index, nn.squared_distance <= 0.05^2 */ }
///
/// Invalid (non-finite) points of the cloud are left out of the tree.

#include <posekit/core/status.hpp>
#include <posekit/geometry/point_cloud.hpp>

#include <nanoflann.hpp>

#include <cmath>
#include <cstddef>
#include <limits>
#include <memory>
#include <vector>

namespace posekit {
namespace geometry {

template <typename Scalar>
struct Neighbor {
  std::size_t index = 0;  ///< index in the cloud the tree was built on
  Scalar squared_distance = Scalar(0);
};

namespace detail {
/// nanoflann's dataset adaptor: the valid points of a view, through an index table.
template <typename Scalar>
struct KdTreeDataset {
  PointCloudView<Scalar> cloud;
  std::vector<std::size_t> valid;  ///< tree slot -> cloud index
  std::size_t kdtree_get_point_count() const { return valid.size(); }
  Scalar kdtree_get_pt(std::size_t slot, std::size_t dim) const { return cloud[valid[slot]](static_cast<int>(dim)); }
  template <class BBox>
  bool kdtree_get_bbox(BBox&) const {
    return false;
  }
};

/// A 1-NN result set whose worst distance starts at the bound (nanoflann ResultSet concept:
/// worstDist(), addPoint(dist, index) -> keep searching, full()).
template <typename Scalar>
struct BoundedNearest {
  std::size_t slot = std::numeric_limits<std::size_t>::max();
  Scalar best;
  explicit BoundedNearest(Scalar bound2) : best(bound2) {}
  Scalar worstDist() const { return best; }
  bool full() const { return true; }
  bool addPoint(Scalar dist, std::size_t index) {
    // nanoflann reads worstDist() once per leaf, so a farther point can still arrive here.
    if (dist < best) {
      best = dist;
      slot = index;
    }
    return true;
  }
  bool found() const { return slot != std::numeric_limits<std::size_t>::max(); }
};
}  // namespace detail

template <typename Scalar_>
class KdTree {
 public:
  using Scalar = Scalar_;

  KdTree() = default;
  /// Builds over the valid points of `cloud` (which must outlive the tree). status() says
  /// EmptyInput / InvalidArgument when the cloud cannot be indexed; queries then find nothing.
  explicit KdTree(const PointCloudView<Scalar>& cloud, int leaf_max_size = 10) { build(cloud, leaf_max_size); }

  Status build(const PointCloudView<Scalar>& cloud, int leaf_max_size = 10) {
    index_.reset();
    dataset_ = std::make_unique<detail::KdTreeDataset<Scalar>>();
    dataset_->cloud = cloud;
    status_ = cloud.validate();
    if (!status_) return status_;
    dataset_->valid.reserve(cloud.size());
    for (std::size_t i = 0; i < cloud.size(); ++i)
      if (cloud.valid(i)) dataset_->valid.push_back(i);
    index_ =
        std::make_unique<Index>(3, *dataset_, nanoflann::KDTreeSingleIndexAdaptorParams(static_cast<std::size_t>(leaf_max_size)));
    index_->buildIndex();
    return status_;
  }

  const Status& status() const { return status_; }
  /// True when the tree is built over exactly this view (same memory, size and stride).
  bool indexes(const PointCloudView<Scalar>& cloud) const {
    return index_ && dataset_ && dataset_->cloud.data() == cloud.data() && dataset_->cloud.size() == cloud.size() &&
           dataset_->cloud.stride() == cloud.stride();
  }
  /// Number of indexed (valid) points.
  std::size_t size() const { return dataset_ ? dataset_->valid.size() : 0; }

  /// The nearest indexed point strictly within `max_distance` of `query`. False when there
  /// is none, the tree is empty, the query is not finite or max_distance is not positive.
  bool nearest(const Vector3<Scalar>& query, Scalar max_distance, Neighbor<Scalar>& out) const {
    if (!index_ || !query.allFinite() || !(max_distance > Scalar(0))) return false;
    const Scalar bound2 = std::isfinite(max_distance) ? max_distance * max_distance : std::numeric_limits<Scalar>::max();
    detail::BoundedNearest<Scalar> result(bound2);
    index_->findNeighbors(result, query.data(), nanoflann::SearchParams());
    if (!result.found()) return false;
    out.index = dataset_->valid[result.slot];
    out.squared_distance = result.best;
    return true;
  }

  /// Up to k nearest indexed points, closest first, into `indices` / `squared_distances`
  /// (each with room for k); returns how many were found (for normal and covariance estimation).
  std::size_t k_nearest(const Vector3<Scalar>& query, std::size_t k, std::size_t* indices, Scalar* squared_distances) const {
    if (!index_ || k == 0 || !query.allFinite()) return 0;
    nanoflann::KNNResultSet<Scalar, std::size_t, std::size_t> result(k);
    result.init(indices, squared_distances);
    index_->findNeighbors(result, query.data(), nanoflann::SearchParams());
    const std::size_t n = result.size();
    for (std::size_t j = 0; j < n; ++j) indices[j] = dataset_->valid[indices[j]];
    return n;
  }

 private:
  using Index = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<Scalar, detail::KdTreeDataset<Scalar>, Scalar>,
                                                    detail::KdTreeDataset<Scalar>, 3, std::size_t>;
  std::unique_ptr<detail::KdTreeDataset<Scalar>> dataset_;  // stable address for the index
  std::unique_ptr<Index> index_;
  Status status_ = Status(StatusCode::EmptyInput, "kd-tree not built");
};

}  // namespace geometry
}  // namespace posekit
