#pragma once
/// \file
/// Associations: how source points, already moved into the target frame by the current
/// T_target_source, find their target points.
///
/// **Association contract** (checked by `is_association_v`, with a readable static_assert in
/// icp::Icp):
///
///     struct MyAssociation {
///       using Scalar = float;                                    // float or double
///       // Index the target once (may allocate). A non-Ok Status stops the registration.
///       posekit::Status set_target(const posekit::icp::CloudView<Scalar>& target);
///       // For the n <= icp::kBlock points p[k] (in the target frame; NaN or Inf possible), a
///       // slot each without reading the target (the target index that will be read, say;
///       // icp::kNoMatch: no match is possible), with what will be read prefetched.
///       void locate_block(const posekit::Vector3<Scalar>* p, std::size_t n, std::size_t* slots) const;
///       // out[k] = the target point strictly within the association's own max distance of
///       // p[k], found from slots[k], or out[k].index = icp::kNoMatch.
///       void find_block(const posekit::Vector3<Scalar>* p, const std::size_t* slots, std::size_t n,
///                       posekit::geometry::Neighbor<Scalar>* out) const;
///     };
///
/// Both must not allocate and are called concurrently from several threads when OpenMP is on
/// (keep them const). ICP locates block b + 1 before it finds block b, so the target reads of
/// one block overlap the work on the other. An association that finds one point at a time
/// derives from `PointwiseAssociation<Self>`, which writes both from its
/// `bool find(p, out) const`.
///
/// Two are provided, each with its `Options` (the max distance among them):
/// - `KdTreeAssociation<Scalar>`: nearest neighbour, radius-bounded (geometry/kdtree.hpp).
/// - `ProjectiveAssociation<Camera>`: KinectFusion's projective data association (Newcombe et
///   al., ISMAR 2011, sec. 3.5; Blais & Levine 1995): project the point through the target's
///   camera and take the target point at that pixel (or the nearest in a small window). O(1)
///   per point; needs an organised target whose layout matches the camera.

#include <posekit/camera/camera.hpp>
#include <posekit/core/traits.hpp>
#include <posekit/geometry/kdtree.hpp>
#include <posekit/icp/pairs.hpp>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <type_traits>
#include <utility>

namespace posekit {
namespace icp {

/// Mixin: locate_block() and find_block() of the association contract from the derived
/// class's `bool find(const Vector3<Scalar>& p, geometry::Neighbor<Scalar>& out) const` (false:
/// no match); it locates nothing ahead.
template <typename Derived>
struct PointwiseAssociation {
  template <typename Scalar>
  void locate_block(const Vector3<Scalar>*, std::size_t n, std::size_t* slots) const {
    for (std::size_t k = 0; k < n; ++k) slots[k] = 0;
  }
  template <typename Scalar>
  void find_block(const Vector3<Scalar>* p, const std::size_t*, std::size_t n, geometry::Neighbor<Scalar>* out) const {
    for (std::size_t k = 0; k < n; ++k)
      if (!all_finite(p[k]) || !static_cast<const Derived&>(*this).find(p[k], out[k])) out[k].index = kNoMatch;
  }
};

namespace detail {
template <typename Scalar>
Status check_max_distance(Scalar d) {
  return d > Scalar(0) ? Status::ok() : Status(StatusCode::InvalidArgument, "association Options::max_distance must be > 0");
}
}  // namespace detail

template <typename Scalar_>
class KdTreeAssociation : public PointwiseAssociation<KdTreeAssociation<Scalar_>> {
 public:
  using Scalar = Scalar_;
  struct Options {
    /// Pairs are strictly closer than this (the clouds' unit); > 0, infinity: unbounded.
    Scalar max_distance = std::numeric_limits<Scalar>::infinity();
    int leaf_max_size = 10;  ///< nanoflann leaf size
  };

  KdTreeAssociation() = default;
  explicit KdTreeAssociation(const Options& options) : options_(options) {}
  /// Adopts a tree already built over the target's points (e.g. for its normals), so
  /// set_target on those same points does not build a second one.
  explicit KdTreeAssociation(geometry::KdTree<Scalar>&& tree, const Options& options = {})
      : options_(options), tree_(std::move(tree)) {}

  Options& options() { return options_; }
  const Options& options() const { return options_; }

  /// Builds the kd-tree over the target's valid points (unless it already indexes exactly
  /// these points). The target must outlive the association. InvalidArgument for max_distance <= 0.
  Status set_target(const CloudView<Scalar>& target) {
    if (Status s = detail::check_max_distance(options_.max_distance); !s) return s;
    target_ = target;
    if (tree_.indexes(target.points)) return tree_.status();
    return tree_.build(target.points, options_.leaf_max_size);
  }

  /// The nearest target point strictly within max_distance; prefetches what the metric reads of it.
  bool find(const Vector3<Scalar>& p_target, geometry::Neighbor<Scalar>& out) const {
    if (!tree_.nearest(p_target, options_.max_distance, out)) return false;
    target_.prefetch(out.index);
    return true;
  }

  /// The tree (for normal estimation on the same target without building a second one).
  const geometry::KdTree<Scalar>& tree() const { return tree_; }
  /// Gives the tree back (e.g. to reuse it for another run on the same target); the
  /// association is then empty until the next set_target.
  geometry::KdTree<Scalar> release_tree() { return std::move(tree_); }

 private:
  Options options_;
  CloudView<Scalar> target_;
  geometry::KdTree<Scalar> tree_;
};

template <typename Camera_>
class ProjectiveAssociation {
 public:
  using Camera = Camera_;
  using Scalar = typename Camera::Scalar;
  struct Options {
    /// Pairs are strictly closer than this (the clouds' unit); > 0, infinity: unbounded.
    Scalar max_distance = std::numeric_limits<Scalar>::infinity();
    /// Also search a (2r+1)^2 pixel window around the projection for the nearest valid target
    /// point; in [0, 16] (0: the projected pixel only, as KinectFusion).
    int window_radius = 0;
  };

  explicit ProjectiveAssociation(const Camera& camera, const Options& options = {}) : camera_(camera), options_(options) {}

  Options& options() { return options_; }
  const Options& options() const { return options_; }
  const Camera& camera() const { return camera_; }

  /// The target must be organised (width x height equal to the camera's image, below 2^32
  /// pixels) with points in the camera's frame; SizeMismatch otherwise, InvalidArgument for a
  /// bad camera, window, distance or size.
  Status set_target(const CloudView<Scalar>& target) {
    target_ = CloudView<Scalar>{};
    if (Status s = camera_.validate(); !s) return s;
    if (Status s = detail::check_max_distance(options_.max_distance); !s) return s;
    if (options_.window_radius < 0 || options_.window_radius > 16)
      return Status(StatusCode::InvalidArgument, "ProjectiveAssociation: window_radius must be in [0, 16]");
    if (Status s = target.validate(); !s) return s;
    if (!target.organised() || target.width != camera_.width() || target.height != camera_.height())
      return Status(StatusCode::SizeMismatch, "ProjectiveAssociation: the target is not organised like the camera image");
    if (target.size() >= std::size_t(std::numeric_limits<std::uint32_t>::max()))
      return Status(StatusCode::InvalidArgument, "ProjectiveAssociation: the target has 2^32 pixels or more");
    target_ = target;
    return Status::ok();
  }

  /// One point located and found.
  bool find(const Vector3<Scalar>& p_target, geometry::Neighbor<Scalar>& out) const {
    std::size_t slot;
    locate_block(&p_target, 1, &slot);
    find_block(&p_target, &slot, 1, &out);
    return out.index != kNoMatch;
  }

  /// The pixel index each point projects to (kNoMatch outside the image, behind the camera,
  /// for a NaN or Inf coordinate), its target point and normal prefetched: for a
  /// distortion-free pinhole, straight-line arithmetic on vectors across the block.
  void locate_block(const Vector3<Scalar>* p, std::size_t n, std::size_t* slots) const {
    std::uint32_t pixels[kBlock];
    for (std::size_t b = 0; b < n; b += kBlock) {
      const std::size_t m = std::min(n - b, kBlock);
      locate(p + b, m, pixels);
      for (std::size_t k = 0; k < m; ++k) {
        slots[b + k] = pixels[k] == kNone ? kNoMatch : std::size_t(pixels[k]);
        if (pixels[k] != kNone) target_.prefetch(pixels[k]);
      }
    }
  }

  /// The target point at each located pixel if within max_distance (or the nearest valid one
  /// in the window around it).
  void find_block(const Vector3<Scalar>* p, const std::size_t* slots, std::size_t n, geometry::Neighbor<Scalar>* out) const {
    for (std::size_t k = 0; k < n; ++k) read(slots[k], p[k], out[k]);
  }

 private:
  static constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();
  /// A distortion-free pinhole: locate() is straight-line arithmetic.
  static constexpr bool kPlainPinhole =
      std::is_same_v<Camera, camera::Camera<camera::Pinhole<Scalar>, camera::NoDistortion<Scalar>>>;

  /// slots[k]: the target index of the pixel nearest to p[k]'s projection (set_target keeps
  /// it below 2^32), kNone outside the image, behind the camera, for a NaN or Inf coordinate
  /// or without a target. Reads no target memory.
  void locate(const Vector3<Scalar>* p, std::size_t n, std::uint32_t* slots) const {
    const bool empty = target_.points.empty();
    if constexpr (kPlainPinhole) {
      Scalar x[kBlock], y[kBlock], z[kBlock];
      for (std::size_t k = 0; k < n; ++k) x[k] = p[k].x(), y[k] = p[k].y(), z[k] = p[k].z();
      const auto& pin = camera_.projection();
      const Scalar fx = pin.fx, fy = pin.fy, cx = pin.cx, cy = pin.cy, min_depth = pin.min_depth;
      const Scalar width = Scalar(pin.width), height = Scalar(pin.height);
      const int u_max = target_.width - 1, v_max = target_.height - 1;
      const auto stride = static_cast<std::uint32_t>(target_.width);
      constexpr Scalar kInf = std::numeric_limits<Scalar>::infinity();
      for (std::size_t k = 0; k < n; ++k) {
        // Camera::project and Pinhole::in_image as branch-free arithmetic (& not &&), so the
        // loop vectorises: pixel + 0.5 in [0, size), whose floor is the nearest pixel. A NaN
        // coordinate fails the tests, an infinite x or y too (u or v is then infinite or NaN),
        // and an infinite z the test z < inf.
        const Scalar inv_z = Scalar(1) / z[k];
        const Scalar u = fx * (x[k] * inv_z) + cx + Scalar(0.5), v = fy * (y[k] * inv_z) + cy + Scalar(0.5);
        const bool inside =
            !empty & (z[k] > min_depth) & (z[k] < kInf) & (u >= Scalar(0)) & (v >= Scalar(0)) & (u < width) & (v < height);
        const int ui = std::min(static_cast<int>(inside ? u : Scalar(0)), u_max);
        const int vi = std::min(static_cast<int>(inside ? v : Scalar(0)), v_max);
        slots[k] = inside ? static_cast<std::uint32_t>(vi) * stride + static_cast<std::uint32_t>(ui) : kNone;
      }
    } else {
      for (std::size_t k = 0; k < n; ++k) {
        Vector2<Scalar> pixel;
        if (empty || !all_finite(p[k]) || !camera_.project(p[k], pixel)) {
          slots[k] = kNone;
          continue;
        }
        // In the image, so pixel >= -0.5 and the truncation of pixel + 0.5 is its floor.
        const int u = std::min(static_cast<int>(pixel.x() + Scalar(0.5)), target_.width - 1);
        const int v = std::min(static_cast<int>(pixel.y() + Scalar(0.5)), target_.height - 1);
        slots[k] = static_cast<std::uint32_t>(v) * static_cast<std::uint32_t>(target_.width) + static_cast<std::uint32_t>(u);
      }
    }
  }

  /// The match of p_target at pixel `slot` (or the nearest valid one in the window around it).
  POSEKIT_ALWAYS_INLINE void read(std::size_t slot, const Vector3<Scalar>& p_target, geometry::Neighbor<Scalar>& out) const {
    out.index = kNoMatch;
    if (slot == kNoMatch) return;
    const Scalar bound2 = options_.max_distance * options_.max_distance;
    if (options_.window_radius == 0) {  // KinectFusion's case: the projected pixel only
      const Scalar d2 = (target_.points[slot] - p_target).squaredNorm();
      if (!(d2 < bound2)) return;  // also rejects an invalid (NaN) target pixel
      out.index = slot;
      out.squared_distance = d2;
      return;
    }
    search_window(slot, p_target, bound2, out);
  }

  void search_window(std::size_t slot, const Vector3<Scalar>& p_target, Scalar bound2, geometry::Neighbor<Scalar>& out) const {
    const int r = options_.window_radius, width = target_.width;
    const int u0 = static_cast<int>(slot % static_cast<std::size_t>(width)),
              v0 = static_cast<int>(slot / static_cast<std::size_t>(width));
    Scalar best = bound2;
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
        }
      }
    }
  }

  Camera camera_;
  Options options_;
  CloudView<Scalar> target_;
};

namespace detail {
template <typename A>
using association_ops =
    decltype(Status(std::declval<A&>().set_target(std::declval<const CloudView<typename A::Scalar>&>())),
             std::declval<const A&>().locate_block(static_cast<const Vector3<typename A::Scalar>*>(nullptr), std::size_t{},
                                                   static_cast<std::size_t*>(nullptr)),
             std::declval<const A&>().find_block(static_cast<const Vector3<typename A::Scalar>*>(nullptr),
                                                 static_cast<const std::size_t*>(nullptr), std::size_t{},
                                                 static_cast<geometry::Neighbor<typename A::Scalar>*>(nullptr)));
}  // namespace detail

/// True when A meets the association contract above.
template <typename A>
inline constexpr bool is_association_v = traits::is_detected_v<detail::association_ops, A>;

}  // namespace icp
}  // namespace posekit
