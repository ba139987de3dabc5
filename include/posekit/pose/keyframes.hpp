#pragma once
/// \file
/// Re-detection from keyframes: the pose of a known object in a frame with no guess, from local
/// image features matched to views of the object whose pose was known (keyframes, as in
/// Vacchetti, Lepetit & Fua 2004 (PAMI)), for starting a tracker and for restarting it once Lost.
///
/// **Learning** (`add_keyframe`): the object's mesh is rendered at the keyframe's pose
/// T_camera_object (render/), and each feature whose pixel lies on the rendered surface, at
/// least `border` pixels inside its silhouette and from depth steps (a neighbour whose depth is
/// off the face's plane by more than max_depth_step), is lifted to the object frame by
/// intersecting its ray with the rendered face's plane:
///
///     X_camera = ray(u) (n . v) / (n . ray(u)),        X_object = T_camera_object^-1 X_camera
///
/// (ray(u): the camera model's unit-depth ray through pixel u, distortion undone; n and v: the
/// face's normal and surface point rendered at u's pixel).
///
/// **Detection** (`detect`): each feature of the frame is matched, in every keyframe, to its
/// nearest descriptor, kept when it passes Lowe's ratio test d_1 < ratio d_2 against the
/// second nearest of the same keyframe (Lowe 2004, sec. 7.1) and d_1 <= max_distance; of a
/// feature's matches in several keyframes the nearest is kept, so each feature gives at most one
/// 2D-3D correspondence. pose::solve_pnp_ransac (P3P, MSAC, LO by refine_pnp) turns them into
/// T_camera_object, accepted with at least `min_inliers` inliers at the returned pose.
///
/// **Descriptor contract** (`is_descriptor_v<D>`): a copyable value type with
///
///     distance(const D&, const D&)   // found by argument-dependent lookup; arithmetic, smaller = more alike
///
/// posekit ships `BinaryDescriptor<Bytes>` with the Hamming distance (ORB and BRIEF: 32 bytes).
/// The features themselves come from the caller (OpenCV's ORB in examples/, or a user's own):
/// pixels in the camera model's image, one descriptor each.
///
/// Storage is sized at construction (max_keyframes x max_features); add_keyframe allocates
/// nothing after that. detect sizes RANSAC's buffers to its matches: it runs on the frames a
/// tracker has lost, not in the tracking loop.

#include <posekit/camera/camera.hpp>
#include <posekit/core/so3.hpp>
#include <posekit/core/status.hpp>
#include <posekit/core/traits.hpp>
#include <posekit/pose/pnp_ransac.hpp>
#include <posekit/render/renderer.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <type_traits>
#include <utility>
#include <vector>

namespace posekit::pose {

/// A binary descriptor of `Bytes` bytes, compared by the Hamming distance.
template <std::size_t Bytes>
struct BinaryDescriptor {
  std::array<std::uint8_t, Bytes> bits{};
};

namespace detail {
inline int popcount64(std::uint64_t x) noexcept {
#if defined(__GNUC__) || defined(__clang__)
  return __builtin_popcountll(x);
#else
  x = x - ((x >> 1) & 0x5555555555555555ULL);
  x = (x & 0x3333333333333333ULL) + ((x >> 2) & 0x3333333333333333ULL);
  x = (x + (x >> 4)) & 0x0F0F0F0F0F0F0F0FULL;
  return static_cast<int>((x * 0x0101010101010101ULL) >> 56);
#endif
}
}  // namespace detail

/// The Hamming distance: the number of bits in which a and b differ.
template <std::size_t Bytes>
int distance(const BinaryDescriptor<Bytes>& a, const BinaryDescriptor<Bytes>& b) noexcept {
  int d = 0;
  std::size_t i = 0;
  for (; i + 8 <= Bytes; i += 8) {
    std::uint64_t x = 0, y = 0;
    std::memcpy(&x, a.bits.data() + i, 8);
    std::memcpy(&y, b.bits.data() + i, 8);
    d += detail::popcount64(x ^ y);
  }
  for (; i < Bytes; ++i) d += detail::popcount64(std::uint64_t(a.bits[i] ^ b.bits[i]));
  return d;
}

namespace detail {
template <typename D>
using descriptor_distance_op = decltype(distance(std::declval<const D&>(), std::declval<const D&>()));
}  // namespace detail

/// True when D meets the descriptor contract (see the file comment).
template <typename D>
inline constexpr bool is_descriptor_v =
    std::is_copy_assignable_v<D>&& std::is_arithmetic_v<traits::detected_t<detail::descriptor_distance_op, D>>;

template <typename Scalar>
struct KeyframeOptions {
  std::size_t max_keyframes = 8;         ///< views kept; when full, the first is kept and the others are replaced oldest first
  std::size_t max_features = 1000;       ///< features lifted per keyframe at most (the first given)
  std::size_t min_keyframe_points = 20;  ///< a view that lifts fewer features is not kept
  Scalar min_keyframe_angle = Scalar(0.26);  ///< radians: a new keyframe's rotation differs this much from every kept one's
  int border = 2;                            ///< pixels a lifted feature keeps from the silhouette and from depth steps
  Scalar max_depth_step = Scalar(0.01);      ///< mesh units: a neighbour's depth this far off the face's plane is a step
  Scalar ratio = Scalar(0.8);                ///< Lowe's ratio test, d_1 < ratio d_2; in (0, 1]
  double max_distance = 64;                  ///< descriptor distance of a match at most (bits for ORB)
  std::size_t min_inliers = 15;              ///< RANSAC inliers a detection needs (>= 4)
  solve::RansacOptions<Scalar> ransac{};     ///< threshold in pixels (default 4), confidence, iterations, seed
};

template <typename Scalar>
Status validate(const KeyframeOptions<Scalar>& o) {
  if (o.max_keyframes == 0 || o.max_features == 0)
    return Status(StatusCode::InvalidArgument, "pose::KeyframeOptions: max_keyframes and max_features must be > 0");
  if (o.min_inliers < 4) return Status(StatusCode::InvalidArgument, "pose::KeyframeOptions: min_inliers must be >= 4");
  if (!(o.ratio > 0 && o.ratio <= 1))
    return Status(StatusCode::InvalidArgument, "pose::KeyframeOptions: ratio must be in (0, 1]");
  if (!(o.min_keyframe_angle >= 0) || !std::isfinite(o.min_keyframe_angle) || !(o.max_depth_step > 0) || o.border < 0 ||
      !(o.max_distance >= 0))
    return Status(StatusCode::InvalidArgument,
                  "pose::KeyframeOptions: need min_keyframe_angle >= 0, max_depth_step > 0, border >= 0, max_distance >= 0");
  return solve::validate(o.ransac);
}

/// One view of the object: its pose, and its features lifted to the object frame.
template <typename Scalar, typename Descriptor>
struct Keyframe {
  Isometry3<Scalar> T_camera_object = Isometry3<Scalar>::Identity();
  std::vector<Vector3<Scalar>> points_object;
  std::vector<Descriptor> descriptors;
};

/// What detect() found: a pose with its support, or the Status that says why there is none.
template <typename Scalar>
struct Redetection {
  Status status = Status(StatusCode::EmptyInput, "not run");
  Isometry3<Scalar> T_camera_object = Isometry3<Scalar>::Identity();  ///< meaningful only on Ok
  std::size_t features = 0;                                           ///< the frame's features
  std::size_t matches = 0;  ///< features passing the ratio test (one correspondence each)
  std::size_t inliers = 0;  ///< matches within RANSAC's threshold at the returned pose
  Scalar inlier_ratio = 0;  ///< inliers / matches
  Scalar rms_error = 0;     ///< pixels: the inliers' RMS reprojection error at the returned pose
  int iterations = 0;       ///< RANSAC's samples
  int keyframe = -1;        ///< the keyframe most inliers were matched in
};

template <typename CameraModel, typename Descriptor>
class KeyframeDetector {
  static_assert(is_descriptor_v<Descriptor>,
                "posekit::pose::KeyframeDetector: the Descriptor must be copyable, with an arithmetic "
                "distance(const D&, const D&) found by argument-dependent lookup (see pose/keyframes.hpp)");

 public:
  using Scalar = typename CameraModel::Scalar;
  using Options = KeyframeOptions<Scalar>;
  using Frame = Keyframe<Scalar, Descriptor>;

  explicit KeyframeDetector(const CameraModel& camera, const Options& options = Options()) : camera_(camera), options_(options) {
    status_ = validate(options_);
    if (status_) status_ = camera_.validate();
    if (!status_) return;
    keyframes_.resize(options_.max_keyframes + 1);
    for (Frame& k : keyframes_) {
      k.points_object.reserve(options_.max_features);
      k.descriptors.reserve(options_.max_features);
    }
    scratch_ = std::move(keyframes_.back());
    keyframes_.pop_back();
  }

  /// Ok, or why the options or the camera are unusable (then every call returns it).
  Status status() const { return status_; }
  const Options& options() const { return options_; }

  /// Takes a copy of the mesh the keyframes are rendered from; forgets every keyframe. The
  /// mesh's validate() Status on failure, with the previous model kept.
  Status set_model(const render::MeshView<Scalar>& mesh) {
    if (!status_) return status_;
    if (Status s = mesh.validate(); !s) return s;
    mesh_.vertices.assign(mesh.vertices, mesh.vertices + mesh.vertex_count);
    mesh_.triangles.assign(mesh.triangles, mesh.triangles + mesh.triangle_count);
    clear();
    return Status::ok();
  }

  /// Forgets every keyframe (the model is kept).
  void clear() {
    count_ = 0;
    added_ = 0;
  }

  std::size_t size() const { return count_; }
  const Frame& keyframe(std::size_t i) const { return keyframes_[i]; }

  /// True when a view at T_camera_object would be kept: no keyframe yet, or its rotation
  /// differs from every keyframe's by at least min_keyframe_angle.
  bool wants_keyframe(const Isometry3<Scalar>& T_camera_object) const {
    for (std::size_t i = 0; i < count_; ++i) {
      if (so3::angular_distance(keyframes_[i].T_camera_object.linear(), T_camera_object.linear()) < options_.min_keyframe_angle)
        return false;
    }
    return true;
  }

  /// Learns the view: the features at `pixels` (n, in the camera's image) with their
  /// descriptors, the object at T_camera_object. Ok (with `lifted`, when given, the features
  /// kept); InvalidArgument before set_model; NonFinite for a non-finite pose;
  /// TooFewCorrespondences when fewer than min_keyframe_points lie on the object (the view is
  /// not kept); the renderer's Status. The keyframes are unchanged on failure.
  Status add_keyframe(const Isometry3<Scalar>& T_camera_object, const Vector2<Scalar>* pixels, const Descriptor* descriptors,
                      std::size_t n, std::size_t* lifted = nullptr) {
    if (!status_) return status_;
    if (mesh_.triangles.empty()) return Status(StatusCode::InvalidArgument, "KeyframeDetector: set_model first");
    if (n > 0 && (pixels == nullptr || descriptors == nullptr))
      return Status(StatusCode::EmptyInput, "KeyframeDetector: no features");
    render::RenderOptions<Scalar> ro;
    if (Status s = renderer_.render(mesh_.view(), camera::pinhole_of(camera_), T_camera_object, maps_, ro); !s) return s;
    Frame& k = scratch_;
    k.points_object.clear();
    k.descriptors.clear();
    const Isometry3<Scalar> T_object_camera = T_camera_object.inverse();
    for (std::size_t i = 0; i < n && k.points_object.size() < options_.max_features; ++i) {
      Vector3<Scalar> X_camera;
      if (!lift(pixels[i], X_camera)) continue;
      k.points_object.push_back(T_object_camera * X_camera);
      k.descriptors.push_back(descriptors[i]);
    }
    if (lifted) *lifted = k.points_object.size();
    if (k.points_object.size() < options_.min_keyframe_points)
      return Status(StatusCode::TooFewCorrespondences, "KeyframeDetector: too few features on the object to keep the view");
    k.T_camera_object = T_camera_object;
    keep_scratch();
    return Status::ok();
  }

  /// Keeps a view whose features are already in the object frame (a keyframe saved by an
  /// earlier run, or made offline): its pose, n object points and their descriptors, the first
  /// max_features kept. Ok; NonFinite for a non-finite pose or point; TooFewCorrespondences
  /// for fewer than min_keyframe_points (the keyframes are unchanged on failure).
  Status add_keyframe_points(const Isometry3<Scalar>& T_camera_object, const Vector3<Scalar>* points_object,
                             const Descriptor* descriptors, std::size_t n) {
    if (!status_) return status_;
    if (!T_camera_object.matrix().allFinite()) return Status(StatusCode::NonFinite, "KeyframeDetector: the pose is not finite");
    if (n > 0 && (points_object == nullptr || descriptors == nullptr))
      return Status(StatusCode::EmptyInput, "KeyframeDetector: no points");
    n = std::min(n, options_.max_features);
    if (n < options_.min_keyframe_points)
      return Status(StatusCode::TooFewCorrespondences, "KeyframeDetector: too few points to keep the view");
    for (std::size_t i = 0; i < n; ++i)
      if (!points_object[i].allFinite()) return Status(StatusCode::NonFinite, "KeyframeDetector: a point is not finite");
    scratch_.points_object.assign(points_object, points_object + n);
    scratch_.descriptors.assign(descriptors, descriptors + n);
    scratch_.T_camera_object = T_camera_object;
    keep_scratch();
    return Status::ok();
  }

  /// The object's pose in a frame from its features (see the file comment). The Redetection's
  /// status: Ok; InvalidArgument with no keyframe; EmptyInput with no feature; NonFinite for a
  /// non-finite pixel; TooFewCorrespondences when fewer than min_inliers features match or
  /// agree; RANSAC's NotConverged (its iteration cap came before its confidence) or Degenerate.
  Redetection<Scalar> detect(const Vector2<Scalar>* pixels, const Descriptor* descriptors, std::size_t n) {
    Redetection<Scalar> out;
    out.features = n;
    if (!status_) return fail(out, status_);
    if (count_ == 0) return fail(out, Status(StatusCode::InvalidArgument, "KeyframeDetector: no keyframe to match"));
    if (n == 0 || pixels == nullptr || descriptors == nullptr)
      return fail(out, Status(StatusCode::EmptyInput, "KeyframeDetector: the frame has no features"));
    for (std::size_t i = 0; i < n; ++i)
      if (!pixels[i].allFinite())
        return fail(out, Status(StatusCode::NonFinite, "KeyframeDetector: a feature pixel is not finite"));
    match(descriptors, n);
    out.matches = match_points_.size();
    if (out.matches < options_.min_inliers)
      return fail(out, Status(StatusCode::TooFewCorrespondences, "KeyframeDetector: too few features match the keyframes"));
    for (std::size_t j = 0; j < out.matches; ++j) match_pixels_[j] = pixels[match_query_[j]];
    solve::RansacSummary<Scalar> summary;
    Isometry3<Scalar> T = Isometry3<Scalar>::Identity();
    const Status s = solve_pnp_ransac(camera_, match_points_.data(), match_pixels_.data(), out.matches, T, summary,
                                      options_.ransac, &inlier_flags_);
    out.iterations = summary.iterations;
    if (!s) return fail(out, s);
    summarise(T, out);
    if (out.inliers < options_.min_inliers)
      return fail(out, Status(StatusCode::TooFewCorrespondences, "KeyframeDetector: too few matches agree on one pose"));
    out.T_camera_object = T;
    out.status = Status::ok();
    return out;
  }

 private:
  static Redetection<Scalar>& fail(Redetection<Scalar>& out, Status s) {
    out.status = s;
    return out;
  }

  /// Moves the view in scratch_ into its slot (the vectors' storage is swapped, not reallocated).
  void keep_scratch() {
    const std::size_t slot = next_slot();
    std::swap(keyframes_[slot], scratch_);
    if (slot == count_) ++count_;
    ++added_;
  }

  /// The slot the next keyframe goes to: the next free one, else (the first kept) the oldest.
  std::size_t next_slot() const {
    if (count_ < keyframes_.size()) return count_;
    if (keyframes_.size() == 1) return 0;
    return 1 + (added_ - keyframes_.size()) % (keyframes_.size() - 1);
  }

  /// X_camera on the rendered surface through `pixel`, or false (off the object, near its
  /// silhouette or a depth step, or a ray parallel to the face).
  bool lift(const Vector2<Scalar>& pixel, Vector3<Scalar>& X_camera) const {
    Vector3<Scalar> ray;
    if (!pixel.allFinite() || !camera_.ray(pixel, ray)) return false;
    const camera::Pinhole<Scalar>& pinhole = camera::pinhole_of(camera_);
    const Vector2<Scalar> q = pinhole.normalized_to_pixel(Vector2<Scalar>(ray.x(), ray.y()));
    const int x = static_cast<int>(std::lround(q.x())), y = static_cast<int>(std::lround(q.y()));
    const int b = options_.border;
    if (x - b < 0 || y - b < 0 || x + b >= maps_.depth.width() || y + b >= maps_.depth.height()) return false;
    if (!std::isfinite(maps_.depth(x, y))) return false;
    // The face's plane n . X = c; each neighbour's depth must lie on it within max_depth_step
    // (a crease bends away slowly, an occluding contour jumps).
    const Vector3<Scalar>& normal = maps_.normal(x, y);
    const Scalar c = normal.dot(maps_.vertex(x, y));
    const Scalar along = normal.dot(ray);
    if (!(std::abs(along) > Scalar(1e-6))) return false;
    for (int dy = -b; dy <= b; ++dy)
      for (int dx = -b; dx <= b; ++dx) {
        const Scalar zn = maps_.depth(x + dx, y + dy);
        const Vector2<Scalar> mn = pinhole.pixel_to_normalized(Vector2<Scalar>(Scalar(x + dx), Scalar(y + dy)));
        const Scalar on_plane = normal.dot(Vector3<Scalar>(mn.x(), mn.y(), Scalar(1)));
        if (!std::isfinite(zn) || !(std::abs(zn * on_plane - c) <= options_.max_depth_step * std::abs(on_plane))) return false;
      }
    X_camera = ray * (c / along);
    return X_camera.allFinite() && X_camera.z() > 0;
  }

  /// Fills match_points_ / match_query_ / match_keyframe_: per query feature, its nearest
  /// ratio-test match over the keyframes.
  void match(const Descriptor* descriptors, std::size_t n) {
    match_points_.clear();
    match_query_.clear();
    match_keyframe_.clear();
    for (std::size_t q = 0; q < n; ++q) {
      double best = std::numeric_limits<double>::infinity();
      const Vector3<Scalar>* best_point = nullptr;
      int best_keyframe = -1;
      for (std::size_t f = 0; f < count_; ++f) {
        const Frame& k = keyframes_[f];
        double d1 = std::numeric_limits<double>::infinity(), d2 = d1;
        std::size_t i1 = 0;
        for (std::size_t i = 0; i < k.descriptors.size(); ++i) {
          const double d = static_cast<double>(distance(descriptors[q], k.descriptors[i]));
          if (d < d1) {
            d2 = d1;
            d1 = d;
            i1 = i;
          } else if (d < d2) {
            d2 = d;
          }
        }
        if (d1 <= options_.max_distance && d1 < double(options_.ratio) * d2 && d1 < best) {
          best = d1;
          best_point = &k.points_object[i1];
          best_keyframe = static_cast<int>(f);
        }
      }
      if (best_point == nullptr) continue;
      match_points_.push_back(*best_point);
      match_query_.push_back(q);
      match_keyframe_.push_back(best_keyframe);
    }
    match_pixels_.resize(match_points_.size());
  }

  /// Inlier count, ratio, RMS error and the keyframe most inliers came from, at T.
  void summarise(const Isometry3<Scalar>& T, Redetection<Scalar>& out) {
    votes_.assign(keyframes_.size(), 0);
    double sum = 0;
    for (std::size_t j = 0; j < inlier_flags_.size(); ++j) {
      if (!inlier_flags_[j]) continue;
      ++out.inliers;
      ++votes_[static_cast<std::size_t>(match_keyframe_[j])];
      Vector2<Scalar> u;
      if (camera_.project_unbounded(T * match_points_[j], u)) sum += double((u - match_pixels_[j]).squaredNorm());
    }
    out.inlier_ratio = out.matches ? Scalar(out.inliers) / Scalar(out.matches) : Scalar(0);
    out.rms_error = out.inliers ? Scalar(std::sqrt(sum / double(out.inliers))) : Scalar(0);
    std::size_t most = 0;
    for (std::size_t f = 0; f < votes_.size(); ++f)
      if (votes_[f] > most) {
        most = votes_[f];
        out.keyframe = static_cast<int>(f);
      }
  }

  CameraModel camera_;
  Options options_;
  Status status_;
  render::Mesh<Scalar> mesh_;
  render::Renderer<Scalar> renderer_;
  render::RenderMaps<Scalar> maps_;
  std::vector<Frame> keyframes_;
  Frame scratch_;          ///< the view being lifted; swapped into its slot when kept
  std::size_t count_ = 0;  ///< keyframes held
  std::size_t added_ = 0;  ///< keyframes ever added since clear()
  std::vector<Vector3<Scalar>> match_points_;
  std::vector<Vector2<Scalar>> match_pixels_;
  std::vector<std::size_t> match_query_;
  std::vector<int> match_keyframe_;
  std::vector<std::uint8_t> inlier_flags_;
  std::vector<std::size_t> votes_;
};

}  // namespace posekit::pose
