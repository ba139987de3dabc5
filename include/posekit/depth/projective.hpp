#pragma once
/// \file
/// `ProjectiveDepth`: the depth modality of the tracker skeleton (track/tracker.hpp) that
/// DepthTracker's frame-to-model ICP is made of (S0; KinectFusion's front end, Newcombe et al.
/// 2011): the model's rendered surface points associated projectively with the live vertex
/// map, re-associated at every linearisation, coarse to fine over the tracker's rounds.
///
/// Per frame (round 0) the live depth is bilateral-filtered and reduced to a pyramid of vertex
/// and normal maps (pyramid.hpp, S0 eq. 1-3) within the model's predicted box. Round r works on
/// level l = max(0, levels - 1 - r): the model is rendered in the depth camera at l's
/// resolution at M T (M = T_depth_camera) and at most max_points of its visible pixels, on a
/// grid, give model points X_i and normals n_i (object frame). Each linearisation at T:
///
///     p = M T X_i (depth frame), its pixel u = pi_l(p) (the full camera model), q = V_l(u),
///     r = (p - q) . (R_MT n_i + N_l(u)) / 2      (symmetric, Rusinkiewicz 2019; metres)
///
/// or (p - q) . N_l(u) (point-to-plane), with the Jacobian of `projective_residual` (the
/// model's normal turns with T; left increment of T = T_camera_object, core/se3.hpp),
/// kept when q is valid, |p - q| <= max_distance 2^l, the normals agree within
/// max_normal_angle and u is within max_pixel_shift / 2^l of the pixel X_i was rendered at
/// (S0 eq. 8-10); a Tukey kernel at the MAD scale (floored at min_scale). Its evidence: inliers
/// / model points, their RMS (metres), and the see-through fraction (model points whose live
/// depth lies beyond the model by see_through_gap, S0's free-space check).
/// Nothing is allocated after the first frame.

#include <posekit/camera/camera.hpp>
#include <posekit/core/image.hpp>
#include <posekit/core/se3.hpp>
#include <posekit/core/status.hpp>
#include <posekit/depth/pyramid.hpp>
#include <posekit/depth/tracker.hpp>
#include <posekit/render/renderer.hpp>
#include <posekit/robust/kernels.hpp>
#include <posekit/robust/scale.hpp>
#include <posekit/track/gate.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

namespace posekit::depth {

/// The residual (metres) of model point X with outward normal n_X (object frame) at T =
/// T_camera_object, seen by the depth camera at M = T_depth_camera, against the live point q
/// with normal n_q (both depth frame): with e = M T X - q,
///
///     symmetric:  r = e . (R_MT n_X + n_q) / 2   (Rusinkiewicz 2019; the model's normal turns with T)
///     plane:      r = e . n_q                    (point-to-plane on the live surface)
///
/// and J_residual_pose w.r.t. the left increment of T when asked: with p = T X, n = R_T n_X
/// and h the normal the residual uses (depth frame), m = R_M^T h and e_c = R_M^T e,
///
///     J = [ m^T | (p x m + s n x e_c)^T ],   s = 1/2 (symmetric) or 0 (plane).
template <typename Scalar>
Scalar projective_residual(const Vector3<Scalar>& X_object, const Vector3<Scalar>& n_object, const Vector3<Scalar>& q_depth,
                           const Vector3<Scalar>& n_depth, const Isometry3<Scalar>& T_depth_camera,
                           const Isometry3<Scalar>& T_camera_object, bool symmetric,
                           Eigen::Matrix<Scalar, 1, 6>* J_residual_pose = nullptr) {
  const Vector3<Scalar> p_camera = T_camera_object * X_object;
  const Vector3<Scalar> e = T_depth_camera * p_camera - q_depth;
  const Vector3<Scalar> n_camera = T_camera_object.linear() * n_object;
  const Vector3<Scalar> h = symmetric ? Vector3<Scalar>((T_depth_camera.linear() * n_camera + n_depth) * Scalar(0.5)) : n_depth;
  if (J_residual_pose) {
    const Vector3<Scalar> m = T_depth_camera.linear().transpose() * h;
    Vector3<Scalar> rot = p_camera.cross(m);
    if (symmetric) rot += Scalar(0.5) * n_camera.cross(Vector3<Scalar>(T_depth_camera.linear().transpose() * e));
    J_residual_pose->template head<3>() = m.transpose();
    J_residual_pose->template tail<3>() = rot.transpose();
  }
  return e.dot(h);
}

template <typename Scalar>
struct ProjectiveDepthOptions {
  /// The live side: levels (round r uses level levels - 1 - r, then 0), the bilateral filter,
  /// normals.
  PyramidOptions<Scalar> pyramid = [] {
    PyramidOptions<Scalar> p;
    p.levels = 3;
    return p;
  }();
  std::size_t max_points = 4000;             ///< model points per round (a pixel grid; at most twice this)
  Scalar max_distance = Scalar(0.02);        ///< pair gate at level 0, metres (x2 per coarser level)
  Scalar max_normal_angle = Scalar(0.7854);  ///< radians (45 degrees)
  Scalar max_pixel_shift = Scalar(24);       ///< S0's reprojection check, level-0 pixels (halved per level)
  bool symmetric = true;                     ///< the symmetric residual; false: point-to-plane on the live normal
  Scalar kernel_threshold = Scalar(4.6851);  ///< Tukey's c, in units of the scale
  Scalar min_scale = Scalar(0.001);          ///< metres: the MAD scale's floor (the sensor's noise)
  Scalar max_scale = Scalar(0.02);           ///< metres: and its cap
  Scalar see_through_gap = Scalar(0.02);     ///< metres behind the model: the sensor saw through it
  int roi_margin = 40;                       ///< level-0 pixels around the model's predicted box for the live maps
  Scalar weight = Scalar(1);                 ///< relative weight in a joint solve
  /// Metres: > 0, the residuals' fixed standard deviation, which weighs the cue in a joint
  /// solve in place of its robust scale (track/tracker.hpp); 0: the robust scale.
  Scalar noise = Scalar(0);
  Scalar near_plane = Scalar(0.01);  ///< of the render, metres
  /// Tracking / Uncertain / Lost (fitness: inliers / model points; residual: inlier RMS,
  /// metres; see-through): DepthTracker's thresholds.
  track::GateOptions<Scalar> gate = default_gate<Scalar>();
};

template <typename Scalar>
Status validate(const ProjectiveDepthOptions<Scalar>& o) {
  if (o.pyramid.levels < 1 || o.pyramid.levels > PyramidOptions<Scalar>::kMaxLevels || o.max_points < 6)
    return Status(StatusCode::InvalidArgument, "ProjectiveDepthOptions: need pyramid.levels in [1, 4] and max_points >= 6");
  if (!(o.max_distance > 0) || !(o.max_normal_angle > 0) || !(o.max_pixel_shift > 0) || !(o.kernel_threshold > 0) ||
      !(o.min_scale > 0) || !(o.max_scale >= o.min_scale) || !(o.see_through_gap > 0) || !(o.weight >= 0) ||
      !(o.noise >= 0 && std::isfinite(o.noise)) || !(o.near_plane > 0) || o.roi_margin < 0)
    return Status(StatusCode::InvalidArgument,
                  "ProjectiveDepthOptions: need positive gates, kernel and see-through gap, 0 < min_scale <= max_scale, "
                  "weight >= 0, finite noise >= 0, roi_margin >= 0");
  return track::validate(o.gate);
}

template <typename DepthCamera_>
class ProjectiveDepth {
 public:
  using DepthCamera = DepthCamera_;
  using Scalar = typename DepthCamera::Scalar;
  using Options = ProjectiveDepthOptions<Scalar>;
  using Kernel = robust::Tukey<Scalar>;

  /// The depth camera and its pose in the tracker's camera frame, T_depth_camera (X_depth =
  /// M X_camera; the identity when depth and tracking camera are one).
  ProjectiveDepth(const DepthCamera& camera, const Isometry3<Scalar>& T_depth_camera = Isometry3<Scalar>::Identity(),
                  const Options& options = Options())
      : options_(options), kernel_(options.kernel_threshold) {
    status_ = validate(options_);
    if (status_ && !T_depth_camera.matrix().allFinite())
      status_ = Status(StatusCode::NonFinite, "ProjectiveDepth: T_depth_camera is not finite");
    if (status_) status_ = live_.configure(camera, options_.pyramid);
    if (!status_) return;
    T_depth_camera_ = se3::normalized(T_depth_camera);
    reserve();
  }

  const Status& status() const { return status_; }
  const Options& options() const { return options_; }

  /// The model (metres; the mesh must outlive the modality). Its validate() Status.
  Status set_model(const render::MeshView<Scalar>& mesh) {
    if (!status_) return status_;
    if (Status s = mesh.validate(); !s) return s;
    mesh_ = mesh;
    return Status::ok();
  }

  /// The tracker's rounds this cue needs: one per pyramid level, coarse to fine, before the
  /// round tolerances (track::TrackerOptions) may end a frame.
  int min_rounds() const { return std::max(1, options_.pyramid.levels); }

  /// Round 0 (a new frame): the live pyramid within the model's predicted box. Every round:
  /// the model points of level max(0, levels - 1 - round) at T. SizeMismatch / EmptyInput for
  /// a bad depth image, InvalidArgument without a model; a model out of view is Ok with no data.
  template <typename Frame>
  Status prepare(const Frame& frame, const Isometry3<Scalar>& T_camera_object, int round) {
    reserve();
    points_.clear();
    normals_.clear();
    pixels_.clear();
    if (!status_) return status_;
    if (mesh_.triangle_count == 0) return Status(StatusCode::InvalidArgument, "ProjectiveDepth: no model (call set_model)");
    level_ = std::max(0, live_.levels() - 1 - round);
    const Isometry3<Scalar> T_depth_object = T_depth_camera_ * T_camera_object;
    if (round == 0) {
      const ImageView<const Scalar>& depth = frame.depth;
      if (Status s = depth.validate(); !s) return s;
      const auto& camera = live_.camera(0);
      if (depth.width() != camera.width() || depth.height() != camera.height())
        return Status(StatusCode::SizeMismatch, "ProjectiveDepth: the depth image is not the depth camera's size");
      if (!(T_depth_object.translation().z() > options_.near_plane)) return Status::ok();  // behind the depth camera
      if (Status s = render_level(T_depth_object); !s) return s;
      const PixelBox& b = render_.bounds;
      if (b.empty()) return Status::ok();  // out of view: no data
      const int f = 1 << level_;
      const PixelBox roi = PixelBox{b.x0 * f, b.y0 * f, b.x1 * f + f - 1, b.y1 * f + f - 1}.dilated(
          options_.roi_margin, camera.width(), camera.height());
      if (Status s = live_.compute(depth, &roi); !s) return s;
    } else {
      if (!(T_depth_object.translation().z() > options_.near_plane)) return Status::ok();
      if (Status s = render_level(T_depth_object); !s) return s;
    }
    gather(T_depth_object);
    return Status::ok();
  }

  bool active() const { return points_.size() >= 6; }
  std::size_t model_points() const { return points_.size(); }
  int level() const { return level_; }

  /// The robust scale at T: 1.4826 median |r| of the associated points, clamped to
  /// [min_scale, max_scale] metres. TooFewCorrespondences under 6 pairs.
  Result<Scalar> update_scale(const Isometry3<Scalar>& T_camera_object) {
    std::size_t n = 0;
    for_each_pair(T_camera_object, [&](std::size_t i, const Vector3<Scalar>& q, const Vector3<Scalar>& n_q) {
      residuals_[n++] = std::abs(residual(i, q, n_q, T_camera_object));
    });
    if (n < 6) return Status(StatusCode::TooFewCorrespondences, "ProjectiveDepth: fewer than 6 associated points");
    const Result<Scalar> mad = robust::mad_scale(residuals_.data(), n, scratch_, robust::Center::Zero);
    if (!mad) return mad;
    kernel_.scale = std::min(std::max(*mad, options_.min_scale), options_.max_scale);
    return kernel_.scale;
  }
  Scalar scale() const { return kernel_.scale; }

  /// Every associated point's robust row at T. TooFewCorrespondences under 6 pairs.
  template <typename Accumulator>
  Status linearize(const Isometry3<Scalar>& T_camera_object, Accumulator& ne) {
    std::size_t n = 0;
    Eigen::Matrix<Scalar, 1, 6> J;
    for_each_pair(T_camera_object, [&](std::size_t i, const Vector3<Scalar>& q, const Vector3<Scalar>& n_q) {
      const Scalar r = residual(i, q, n_q, T_camera_object, &J);
      ne.add_robust(kernel_, J, Eigen::Matrix<Scalar, 1, 1>(r));
      ++n;
    });
    if (n < 6) return Status(StatusCode::TooFewCorrespondences, "ProjectiveDepth: fewer than 6 associated points");
    return Status::ok();
  }

  /// fitness = associated points with a positive kernel weight / model points, residual =
  /// their RMS (metres), see-through = model points whose filtered live depth lies beyond the
  /// model by see_through_gap / model points with a measurement.
  track::Evidence<Scalar> evidence(const Isometry3<Scalar>& T_camera_object) {
    track::Evidence<Scalar> e;
    e.solved = active();
    if (!e.solved) return e;
    std::size_t inliers = 0;
    Scalar sum = 0;
    for_each_pair(T_camera_object, [&](std::size_t i, const Vector3<Scalar>& q, const Vector3<Scalar>& n_q) {
      const Scalar r = residual(i, q, n_q, T_camera_object);
      if (!(kernel_.weight(r * r) > 0)) return;
      ++inliers;
      sum += r * r;
    });
    e.fitness = Scalar(inliers) / Scalar(points_.size());
    e.residual = inliers ? std::sqrt(sum / Scalar(inliers)) : Scalar(0);
    e.see_through = see_through(T_camera_object);
    return e;
  }

  Scalar weight() const { return options_.weight; }
  Scalar noise() const { return options_.noise; }
  const track::GateOptions<Scalar>& gate() const { return options_.gate; }

  /// This round's model points (object frame), for overlays.
  const std::vector<Vector3<Scalar>>& points_object() const { return points_; }
  const LivePyramid<DepthCamera>& live() const { return live_; }

 private:
  void reserve() {
    // (A copy of the modality, e.g. the one a Tracker holds, has lost the reserved capacity.)
    const std::size_t n = 2 * options_.max_points;
    if (points_.capacity() >= n) return;
    points_.reserve(n);
    normals_.reserve(n);
    pixels_.reserve(n);
    residuals_.resize(n);
    scratch_.resize(n);
  }

  Status render_level(const Isometry3<Scalar>& T_depth_object) {
    render::RenderOptions<Scalar> ro;
    ro.near_plane = options_.near_plane;
    return renderer_.render(mesh_, live_.camera(level_).projection(), T_depth_object, render_, ro);
  }

  /// The render's visible pixels on the coarsest grid that keeps at most max_points of them
  /// (about; at most twice), as object-frame points and normals with their pixels.
  void gather(const Isometry3<Scalar>& T_depth_object) {
    const PixelBox& b = render_.bounds;
    if (b.empty()) return;
    std::size_t visible = 0;
    for (int y = b.y0; y <= b.y1; ++y)
      for (int x = b.x0; x <= b.x1; ++x) visible += render_.face(x, y) >= 0;
    int stride = 1;
    while (visible > options_.max_points * std::size_t(stride * stride)) ++stride;
    const Isometry3<Scalar> T_object_depth = T_depth_object.inverse();
    const Matrix3<Scalar> R_object_depth = T_object_depth.linear();
    for (int y = b.y0 - b.y0 % stride; y <= b.y1; y += stride) {
      if (y < b.y0) continue;
      for (int x = b.x0 - b.x0 % stride; x <= b.x1; x += stride) {
        if (x < b.x0 || render_.face(x, y) < 0) continue;
        if (points_.size() == 2 * options_.max_points) return;  // the buffers' size (reserve())
        points_.push_back(T_object_depth * render_.vertex(x, y));
        normals_.push_back(R_object_depth * render_.normal(x, y));
        pixels_.push_back(Vector2<Scalar>(Scalar(x), Scalar(y)));
      }
    }
  }

  /// f(i, q, n_q) for every model point i with a live partner q (normal n_q, depth frame) at T,
  /// by the gates of the file comment.
  template <typename F>
  void for_each_pair(const Isometry3<Scalar>& T_camera_object, F&& f) const {
    const Isometry3<Scalar> T_depth_object = T_depth_camera_ * T_camera_object;
    const Matrix3<Scalar>& R = T_depth_object.linear();
    const auto& camera = live_.camera(level_);
    const Image<Vector3<Scalar>>& V = live_.vertices(level_);
    const Image<Vector3<Scalar>>& N = live_.normals(level_);
    const Scalar factor = Scalar(1 << level_);
    const Scalar max_d2 = (options_.max_distance * factor) * (options_.max_distance * factor);
    const Scalar max_shift2 = (options_.max_pixel_shift / factor) * (options_.max_pixel_shift / factor);
    const Scalar min_cos = std::cos(options_.max_normal_angle);
    for (std::size_t i = 0; i < points_.size(); ++i) {
      const Vector3<Scalar> p = T_depth_object * points_[i];
      Vector2<Scalar> u;
      if (!camera.project(p, u)) continue;
      if ((u - pixels_[i]).squaredNorm() > max_shift2) continue;
      const int x = static_cast<int>(u.x() + Scalar(0.5)), y = static_cast<int>(u.y() + Scalar(0.5));
      if (x < 0 || y < 0 || x >= V.width() || y >= V.height()) continue;
      const Vector3<Scalar>& q = V(x, y);
      const Vector3<Scalar>& n_live = N(x, y);
      if (!q.allFinite() || !n_live.allFinite() || (p - q).squaredNorm() > max_d2) continue;
      const Vector3<Scalar> n_model = R * normals_[i];
      if (n_model.dot(n_live) < min_cos) continue;
      f(i, q, n_live);
    }
  }

  Scalar residual(std::size_t i, const Vector3<Scalar>& q, const Vector3<Scalar>& n_q, const Isometry3<Scalar>& T,
                  Eigen::Matrix<Scalar, 1, 6>* J = nullptr) const {
    return projective_residual(points_[i], normals_[i], q, n_q, T_depth_camera_, T, options_.symmetric, J);
  }

  Scalar see_through(const Isometry3<Scalar>& T_camera_object) const {
    const Isometry3<Scalar> T_depth_object = T_depth_camera_ * T_camera_object;
    const auto& camera = live_.camera(0);
    const Image<Scalar>& depth = live_.depth(0);
    std::size_t measured = 0, behind = 0;
    for (const Vector3<Scalar>& X : points_) {
      const Vector3<Scalar> p = T_depth_object * X;
      Vector2<Scalar> u;
      if (!camera.project(p, u)) continue;
      const int x = std::min(static_cast<int>(u.x() + Scalar(0.5)), depth.width() - 1);
      const int y = std::min(static_cast<int>(u.y() + Scalar(0.5)), depth.height() - 1);
      const Scalar z = depth(x, y);
      if (!valid_depth(z)) continue;
      ++measured;
      behind += z > p.z() + options_.see_through_gap;
    }
    return measured ? Scalar(behind) / Scalar(measured) : Scalar(0);
  }

  Options options_;
  Status status_ = Status::ok();
  Kernel kernel_;
  Isometry3<Scalar> T_depth_camera_ = Isometry3<Scalar>::Identity();
  LivePyramid<DepthCamera> live_;
  render::Renderer<Scalar> renderer_;
  render::RenderMaps<Scalar> render_;
  render::MeshView<Scalar> mesh_{};
  std::vector<Vector3<Scalar>> points_, normals_;  ///< this round's model points and normals, object frame
  std::vector<Vector2<Scalar>> pixels_;            ///< and the pixels they were rendered at (level `level_`)
  std::vector<Scalar> residuals_, scratch_;
  int level_ = 0;
};

}  // namespace posekit::depth
