#pragma once
/// \file
/// Associations: how a source point, already moved into the target frame by the current
/// T_target_source, finds its target point.
///
/// **Association contract** (checked by `is_association_v`, with a readable static_assert in
/// icp::Icp):
///
///     struct MyAssociation {
///       using Scalar = float;                                    // float or double
///       // Index the target once (may allocate). A non-Ok Status stops the registration.
///       posekit::Status set_target(const posekit::icp::CloudView<Scalar>& target);
///       // The target point for `p_target` (a source point expressed in the target frame)
///       // strictly within `max_distance` of it; false when there is none. Must not allocate;
///       // called concurrently from several threads when OpenMP is on, so keep it const.
///       bool find(const posekit::Vector3<Scalar>& p_target, Scalar max_distance,
///                 posekit::geometry::Neighbor<Scalar>& out) const;
///       // Optional, for an association that reads the target at a computed address: find()
///       // split into locating the target index it reads first (no memory read; kNoSlot when
///       // there is none) and the read itself. ICP then locates a block of points, prefetches
///       // their slots, and reads them, so the gathers' memory latency overlaps.
///       std::size_t locate(const posekit::Vector3<Scalar>& p_target) const;
///       bool find_located(std::size_t slot, const posekit::Vector3<Scalar>& p_target, Scalar max_distance,
///                         posekit::geometry::Neighbor<Scalar>& out) const;   // == find() for slot = locate(p_target)
///       // Optional too: locate() for n points given as coordinate arrays (a point with a
///       // NaN or Inf coordinate gets kNoSlot), so the arithmetic can run on vectors across points.
///       void locate_block(const Scalar* x, const Scalar* y, const Scalar* z, std::size_t n,
///                         std::size_t* slots) const;
///     };
///
/// Two are provided:
/// - `KdTreeAssociation<Scalar>`: nearest neighbour, radius-bounded (geometry/kdtree.hpp).
/// - `ProjectiveAssociation<Camera>`: KinectFusion's projective data association (Newcombe et
///   al., ISMAR 2011, sec. 3.5; Blais & Levine 1995): project the point through the target's
///   camera and take the target point at that pixel (or the nearest in a small window). O(1)
///   per point; needs an organised target whose layout matches the camera.

#include <posekit/camera/camera.hpp>
#include <posekit/core/traits.hpp>
#include <posekit/geometry/kdtree.hpp>
#include <posekit/icp/cloud.hpp>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <type_traits>
#include <utility>

namespace posekit {
namespace icp {

/// What an association's optional locate() returns when a point has no target candidate.
inline constexpr std::size_t kNoSlot = std::numeric_limits<std::size_t>::max();

namespace detail {
/// locate_block() from an association's locate(), a point at a time (kNoSlot for a point with
/// a NaN or Inf coordinate).
template <typename Association, typename Scalar>
void locate_each(const Association& association, const Scalar* x, const Scalar* y, const Scalar* z, std::size_t n,
                 std::size_t* slots) {
  for (std::size_t k = 0; k < n; ++k) {
    const Vector3<Scalar> p(x[k], y[k], z[k]);
    slots[k] = all_finite(p) ? association.locate(p) : kNoSlot;
  }
}
}  // namespace detail

template <typename Scalar_>
class KdTreeAssociation {
 public:
  using Scalar = Scalar_;
  struct Options {
    int leaf_max_size = 10;  ///< nanoflann leaf size
  };

  KdTreeAssociation() = default;
  explicit KdTreeAssociation(const Options& options) : options_(options) {}
  /// Adopts a tree already built over the target's points (e.g. for its normals), so
  /// set_target on those same points does not build a second one.
  explicit KdTreeAssociation(geometry::KdTree<Scalar>&& tree, const Options& options = {})
      : options_(options), tree_(std::move(tree)) {}

  /// Builds the kd-tree over the target's valid points (unless it already indexes exactly
  /// these points). The target must outlive the association.
  Status set_target(const CloudView<Scalar>& target) {
    if (tree_.indexes(target.points)) return tree_.status();
    return tree_.build(target.points, options_.leaf_max_size);
  }

  bool find(const Vector3<Scalar>& p_target, Scalar max_distance, geometry::Neighbor<Scalar>& out) const {
    return tree_.nearest(p_target, max_distance, out);
  }

  /// The tree (for normal estimation on the same target without building a second one).
  const geometry::KdTree<Scalar>& tree() const { return tree_; }
  /// Gives the tree back (e.g. to reuse it for another run on the same target); the
  /// association is then empty until the next set_target.
  geometry::KdTree<Scalar> release_tree() { return std::move(tree_); }

 private:
  Options options_;
  geometry::KdTree<Scalar> tree_;
};

template <typename Camera_>
class ProjectiveAssociation {
 public:
  using Camera = Camera_;
  using Scalar = typename Camera::Scalar;
  struct Options {
    /// Also search a (2r+1)^2 pixel window around the projection for the nearest valid target
    /// point (0: the projected pixel only, as KinectFusion).
    int window_radius = 0;
  };

  explicit ProjectiveAssociation(const Camera& camera, const Options& options = {})
      : camera_(camera), options_(options) {}

  /// The target must be organised (width x height equal to the camera's image, below 2^32
  /// pixels) with points in the camera's frame; SizeMismatch otherwise, InvalidArgument for a
  /// bad camera, window or size.
  Status set_target(const CloudView<Scalar>& target) {
    target_ = CloudView<Scalar>{};
    Status s = camera_.validate();
    if (!s) return s;
    if (options_.window_radius < 0 || options_.window_radius > 16)
      return Status(StatusCode::InvalidArgument, "ProjectiveAssociation: window_radius must be in [0, 16]");
    s = target.validate();
    if (!s) return s;
    if (!target.organised() || target.width != camera_.width() || target.height != camera_.height())
      return Status(StatusCode::SizeMismatch, "ProjectiveAssociation: the target is not organised like the camera image");
    if (target.size() >= std::size_t(std::numeric_limits<std::uint32_t>::max()))
      return Status(StatusCode::InvalidArgument, "ProjectiveAssociation: the target has 2^32 pixels or more");
    target_ = target;
    return Status::ok();
  }

  POSEKIT_ALWAYS_INLINE bool find(const Vector3<Scalar>& p_target, Scalar max_distance, geometry::Neighbor<Scalar>& out) const {
    return find_located(locate(p_target), p_target, max_distance, out);
  }

  /// The target index of the pixel p_target projects to (kNoSlot outside the image or with
  /// no target); reads no target memory.
  POSEKIT_ALWAYS_INLINE std::size_t locate(const Vector3<Scalar>& p_target) const {
    if constexpr (kPlainPinhole) {  // the arithmetic of locate_block, for one point
      std::size_t slot = kNoSlot;
      locate_block(&p_target.x(), &p_target.y(), &p_target.z(), 1, &slot);
      return slot;
    }
    int u = 0, v = 0;
    if (target_.points.empty() || !pixel_of(p_target, u, v)) return kNoSlot;
    return static_cast<std::size_t>(v) * static_cast<std::size_t>(target_.width) + static_cast<std::size_t>(u);
  }

  /// locate() for points (x[k], y[k], z[k]), k < n; kNoSlot for a point with a NaN or
  /// Inf coordinate. With a distortion-free pinhole it is branch-free arithmetic, which the
  /// compiler runs on vectors across the points.
  void locate_block(const Scalar* x, const Scalar* y, const Scalar* z, std::size_t n, std::size_t* slots) const {
    if constexpr (kPlainPinhole) {
      const auto& pin = camera_.projection();
      const bool empty = target_.points.empty();
      const Scalar fx = pin.fx, fy = pin.fy, cx = pin.cx, cy = pin.cy, min_depth = pin.min_depth;
      const Scalar width = Scalar(pin.width), height = Scalar(pin.height);
      const int u_max = target_.width - 1, v_max = target_.height - 1;
      const auto stride = static_cast<std::uint32_t>(target_.width);
      constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();
      constexpr Scalar kInf = std::numeric_limits<Scalar>::infinity();
      if (n > 64) {  // in blocks of 64 (the loop below then has no outer loop, and vectorises)
        for (std::size_t b = 0; b < n; b += 64) locate_block(x + b, y + b, z + b, std::min<std::size_t>(n - b, 64), slots + b);
        return;
      }
      std::uint32_t slot32[64];  // 32-bit indices: set_target keeps the image below 2^32 pixels
      for (std::size_t k = 0; k < n; ++k) {
        const Scalar xk = x[k], yk = y[k], zk = z[k];
        const Scalar inv_z = Scalar(1) / zk;
        // Camera::project and Pinhole::in_image as straight-line arithmetic: pixel + 0.5 in
        // [0, size), whose floor is the nearest pixel. No branches (& not &&), so the loop
        // vectorises. A NaN coordinate fails the tests, an infinite x or y too (u or v is
        // then infinite or NaN), and an infinite z the test z < inf.
        const Scalar u = fx * (xk * inv_z) + cx + Scalar(0.5), v = fy * (yk * inv_z) + cy + Scalar(0.5);
        const bool inside =
            !empty & (zk > min_depth) & (zk < kInf) & (u >= Scalar(0)) & (v >= Scalar(0)) & (u < width) & (v < height);
        const int ui = std::min(static_cast<int>(inside ? u : Scalar(0)), u_max);
        const int vi = std::min(static_cast<int>(inside ? v : Scalar(0)), v_max);
        slot32[k] = inside ? static_cast<std::uint32_t>(vi) * stride + static_cast<std::uint32_t>(ui) : kNone;
      }
      for (std::size_t k = 0; k < n; ++k) slots[k] = slot32[k] == kNone ? kNoSlot : std::size_t(slot32[k]);
    } else {
      detail::locate_each(*this, x, y, z, n, slots);
    }
  }

  /// find() from the pixel `slot` = locate(p_target).
  POSEKIT_ALWAYS_INLINE bool find_located(std::size_t slot, const Vector3<Scalar>& p_target, Scalar max_distance,
                                          geometry::Neighbor<Scalar>& out) const {
    if (slot == kNoSlot || !(max_distance > Scalar(0))) return false;
    const int r = options_.window_radius;
    const Scalar bound2 = max_distance * max_distance;
    if (r == 0) {  // KinectFusion's case: the projected pixel only
      const Scalar d2 = (target_.points[slot] - p_target).squaredNorm();
      if (!(d2 < bound2)) return false;  // also rejects an invalid (NaN) target pixel
      out.index = slot;
      out.squared_distance = d2;
      return true;
    }
    const int width = target_.width;
    const int u0 = static_cast<int>(slot % static_cast<std::size_t>(width)), v0 = static_cast<int>(slot / static_cast<std::size_t>(width));
    Scalar best = bound2;
    bool found = false;
    for (int v = std::max(0, v0 - r); v <= std::min(target_.height - 1, v0 + r); ++v) {
      for (int u = std::max(0, u0 - r); u <= std::min(width - 1, u0 + r); ++u) {
        const std::size_t j = static_cast<std::size_t>(v) * static_cast<std::size_t>(width) + static_cast<std::size_t>(u);
        const auto q = target_.points[j];
        if (!all_finite(q)) continue;
        const Scalar d2 = (q - p_target).squaredNorm();
        if (d2 < best) {
          best = d2;
          out.index = j;
          out.squared_distance = d2;
          found = true;
        }
      }
    }
    return found;
  }

  const Camera& camera() const { return camera_; }

 private:
  /// A distortion-free pinhole: locate() and locate_block() are straight-line arithmetic.
  static constexpr bool kPlainPinhole =
      std::is_same_v<Camera, camera::Camera<camera::Pinhole<Scalar>, camera::NoDistortion<Scalar>>>;

  /// The pixel (u, v) nearest to the projection of p_target, false outside the image.
  POSEKIT_ALWAYS_INLINE bool pixel_of(const Vector3<Scalar>& p_target, int& u, int& v) const {
    Vector2<Scalar> pixel;
    if (!camera_.project(p_target, pixel)) return false;
    // In the image, so pixel >= -0.5 and the truncation of pixel + 0.5 is its floor.
    u = std::min(static_cast<int>(pixel.x() + Scalar(0.5)), target_.width - 1);
    v = std::min(static_cast<int>(pixel.y() + Scalar(0.5)), target_.height - 1);
    return true;
  }

  Camera camera_;
  Options options_;
  CloudView<Scalar> target_;
};

namespace detail {
template <typename A>
using association_ops = decltype(Status(std::declval<A&>().set_target(std::declval<const CloudView<typename A::Scalar>&>())),
                                 bool(std::declval<const A&>().find(std::declval<const Vector3<typename A::Scalar>&>(),
                                                                    typename A::Scalar{},
                                                                    std::declval<geometry::Neighbor<typename A::Scalar>&>())));
}  // namespace detail

/// True when A meets the association contract above.
template <typename A>
inline constexpr bool is_association_v = traits::is_detected_v<detail::association_ops, A>;

namespace detail {
template <typename A>
using association_locate_ops = decltype(
    std::size_t(std::declval<const A&>().locate(std::declval<const Vector3<typename A::Scalar>&>())),
    bool(std::declval<const A&>().find_located(std::size_t{}, std::declval<const Vector3<typename A::Scalar>&>(),
                                               typename A::Scalar{}, std::declval<geometry::Neighbor<typename A::Scalar>&>())));
}  // namespace detail

/// True when A has the optional `locate(p_target)` / `find_located(slot, ...)` pair.
template <typename A>
inline constexpr bool has_association_locate_v = traits::is_detected_v<detail::association_locate_ops, A>;

namespace detail {
template <typename A>
using association_locate_block_ops = decltype(std::declval<const A&>().locate_block(
    std::declval<const typename A::Scalar*>(), std::declval<const typename A::Scalar*>(),
    std::declval<const typename A::Scalar*>(), std::size_t{}, std::declval<std::size_t*>()));
}  // namespace detail

/// True when A has locate() / find_located() and the optional locate_block().
template <typename A>
inline constexpr bool has_association_locate_block_v =
    has_association_locate_v<A> && traits::is_detected_v<detail::association_locate_block_ops, A>;

}  // namespace icp
}  // namespace posekit
