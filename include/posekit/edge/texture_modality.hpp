#pragma once
/// \file
/// `TextureModality`: the texture cue (texture.hpp) as a modality of the tracker skeleton
/// (track/tracker.hpp). After a Tracking frame the visible faces are sampled where the image
/// has texture (a keyframe: object points and the grey levels they showed, `sample_texture`);
/// the following frames align those points photometrically,
///
///     r_j(T) = I(pi(T X_j)) - c_j - b_f(j),
///
/// each at its MAD scale sigma_p in grey levels (floored at texture.min_scale), the per-face
/// offsets b_f as `TextureTerm` says. The keyframe is kept until the object has turned by
/// texture.refresh_angle since it was taken or fewer than texture.min_kept of its points still
/// project usably; a Lost frame drops it (the next Tracking frame takes a new one). Its
/// evidence: points with a positive kernel weight / keyframe points, and their RMS residual in
/// grey levels. reset(T) takes the next frame's keyframe at T (the caller's pose), so the
/// first frame after a restart aligns to itself and the cue constrains from the second.
/// Nothing is allocated once the buffers have grown to texture.max_points.

#include <posekit/camera/camera.hpp>
#include <posekit/core/image.hpp>
#include <posekit/core/so3.hpp>
#include <posekit/core/status.hpp>
#include <posekit/core/tracking_state.hpp>
#include <posekit/edge/search.hpp>
#include <posekit/edge/texture.hpp>
#include <posekit/render/renderer.hpp>
#include <posekit/robust/kernels.hpp>
#include <posekit/track/gate.hpp>

#include <algorithm>
#include <cmath>
#include <vector>

namespace posekit::edge {

/// The texture cue's thresholds: Tracking with at least half the keyframe's points inliers at
/// an RMS of at most 12 grey levels; Lost below 20% or for a correction beyond 0.35 rad / 0.08
/// model units at the model's origin.
template <typename Scalar>
track::GateOptions<Scalar> default_texture_gate() {
  track::GateOptions<Scalar> g;
  g.min_fitness_tracking = Scalar(0.5);
  g.max_residual_tracking = Scalar(12);
  g.min_fitness_uncertain = Scalar(0.2);
  g.max_step_rotation = Scalar(0.35);
  g.max_step_translation = Scalar(0.08);
  return g;
}

template <typename Scalar>
struct TextureModalityOptions {
  /// Sampling, keyframe refresh, blur, per-face offsets, the scale's floor and the weight
  /// (lambda against a cue of weight 1; texture.enabled is not read: the modality is the switch).
  TextureOptions<Scalar> texture;
  Scalar max_scale = Scalar(64);  ///< grey levels: cap of sigma_p
  /// Grey levels: > 0, the residuals' fixed standard deviation, which weighs the cue in a joint
  /// solve in place of its robust scale (track/tracker.hpp); 0: the robust scale.
  Scalar noise = Scalar(0);
  Scalar near_plane = Scalar(0.01);
  std::size_t min_points = 12;  ///< fewer keyframe points: no data this frame
  /// Pixels of image motion between frames the cue allows for (its box around the keyframe).
  int reach = 32;
  track::GateOptions<Scalar> gate = default_texture_gate<Scalar>();
};

template <typename Scalar>
Status validate(const TextureModalityOptions<Scalar>& o) {
  if (const Status s = validate(o.texture); !s) return s;
  if (!(o.max_scale >= o.texture.min_scale) || !(o.noise >= 0 && std::isfinite(o.noise)) || !(o.near_plane > 0) ||
      o.min_points < 6 || o.reach < 1 || o.reach > 256)
    return Status(StatusCode::InvalidArgument,
                  "TextureModalityOptions: need max_scale >= texture.min_scale, finite noise >= 0, near_plane > 0, min_points >= "
                  "6, reach in "
                  "[1, 256]");
  return track::validate(o.gate);
}

template <typename Camera_, typename Kernel_ = robust::Tukey<typename Camera_::Scalar>>
class TextureModality {
 public:
  using Camera = Camera_;
  using Scalar = typename Camera::Scalar;
  using Kernel = Kernel_;
  using Options = TextureModalityOptions<Scalar>;
  static_assert(
      robust::is_kernel_v<Kernel>,
      "posekit::edge::TextureModality: Kernel must provide Scalar, rho(s), weight(s) and d2rho(s) (see robust/kernels.hpp)");

  explicit TextureModality(const Camera& camera, const Options& options = Options(), const Kernel& kernel = Kernel())
      : camera_(camera), options_(options), term_(camera, kernel, options.texture.compensate_bias) {
    status_ = camera_.validate();
    if (status_) status_ = validate(options_);
    points_.reserve(options_.texture.max_points);
    term_.reserve(options_.texture.max_points);
  }

  const Status& status() const { return status_; }
  const Options& options() const { return options_; }

  /// Keeps a copy of the mesh (rendered at each keyframe). Its validate() Status; on failure
  /// the previous model is kept. The keyframe is dropped.
  Status set_model(const render::MeshView<Scalar>& mesh) {
    if (!status_) return status_;
    if (const Status s = mesh.validate(); !s) return s;
    mesh_.vertices.assign(mesh.vertices, mesh.vertices + mesh.vertex_count);
    mesh_.triangles.assign(mesh.triangles, mesh.triangles + mesh.triangle_count);
    points_.clear();
    has_model_ = true;
    return Status::ok();
  }

  /// A restart at T (Tracker::reset): the keyframe is dropped and the next frame's taken at T,
  /// the pose the caller vouches for.
  void reset(const Isometry3<Scalar>& T_camera_object) {
    points_.clear();
    term_.clear();
    restart_pose_ = T_camera_object;
    restart_ = true;
  }

  /// Round 0 (a new frame): the frame is blurred and its gradient computed around the
  /// keyframe's box, and the term set on it (later rounds reuse it: the term reads the image
  /// at whatever pose it is linearised). SizeMismatch / EmptyInput for a bad image,
  /// InvalidArgument without a model; no keyframe is Ok with no data.
  template <typename Frame>
  Status prepare(const Frame& frame, const Isometry3<Scalar>& /*T_camera_object*/, int round) {
    if (!status_) return status_;
    if (!has_model_) return Status(StatusCode::InvalidArgument, "TextureModality: no model (call set_model)");
    if (round > 0) return Status::ok();
    term_.clear();
    const auto& grey = frame.grey;
    if (const Status s = grey.validate(); !s) return s;
    const auto& pinhole = detail::pinhole_of(camera_);
    if (grey.width() != pinhole.width || grey.height() != pinhole.height)
      return Status(StatusCode::SizeMismatch, "TextureModality: the grey image is not the camera's size");
    if (restart_) {
      restart_ = false;
      take_keyframe(grey, restart_pose_);
    }
    if (points_.size() < options_.min_points) return Status::ok();
    const PixelBox valid = smooth(grey, box_.dilated(options_.reach, grey.width(), grey.height()));
    term_.set(points_, ImageView<const Scalar>(grey_.view()), gradient_, valid);
    return Status::ok();
  }

  bool active() const { return term_.active() && points_.size() >= options_.min_points; }

  /// The robust scale at T: 1.4826 median |r - b_f| (grey levels), clamped to
  /// [texture.min_scale, max_scale].
  Result<Scalar> update_scale(const Isometry3<Scalar>& T_camera_object) {
    const Result<Scalar> mad = term_.estimate_scale(T_camera_object);
    if (!mad) return mad;
    const Scalar sigma = std::min(std::max(*mad, options_.texture.min_scale), options_.max_scale);
    term_.set_scale(sigma);
    return sigma;
  }

  /// Every usable point's robust photometric row at T. TooFewCorrespondences under 6.
  template <typename Accumulator>
  Status linearize(const Isometry3<Scalar>& T_camera_object, Accumulator& ne) {
    if (term_.linearize(T_camera_object, ne, Scalar(1)) < 6)
      return Status(StatusCode::TooFewCorrespondences, "TextureModality: fewer than 6 usable texture points");
    return Status::ok();
  }

  track::Evidence<Scalar> evidence(const Isometry3<Scalar>& T_camera_object) {
    track::Evidence<Scalar> e;
    e.solved = active();
    if (!e.solved) return e;
    const std::size_t inliers = term_.count_inliers(T_camera_object, &e.residual);
    e.fitness = Scalar(inliers) / Scalar(points_.size());
    return e;
  }

  Scalar weight() const { return options_.texture.weight; }
  Scalar noise() const { return options_.noise; }
  const track::GateOptions<Scalar>& gate() const { return options_.gate; }

  /// After the frame: a Lost frame drops the keyframe; a Tracking frame takes a new one when
  /// it is due (none yet, turned by refresh_angle, or too few points still usable).
  template <typename Frame>
  void learn(TrackingState state, const Frame& frame, const Isometry3<Scalar>& T_camera_object) {
    if (state == TrackingState::Lost) {
      points_.clear();
      return;
    }
    if (state != TrackingState::Tracking || !due(T_camera_object)) return;
    take_keyframe(frame.grey, T_camera_object);
  }

  /// The keyframe's points (object frame) and the pose it was taken at (for overlays).
  const std::vector<TexturePoint<Scalar>>& keyframe_points() const { return points_; }
  const Isometry3<Scalar>& keyframe_pose() const { return keyframe_pose_; }

 private:
  bool due(const Isometry3<Scalar>& T) {
    if (points_.size() < options_.min_points || options_.texture.refresh_angle <= 0 || !term_.active()) return true;
    const Scalar turned = so3::angle(so3::log(Matrix3<Scalar>(T.linear() * keyframe_pose_.linear().transpose())));
    return turned > options_.texture.refresh_angle ||
           Scalar(term_.usable(T)) < options_.texture.min_kept * Scalar(points_.size());
  }

  template <typename Pixel>
  void take_keyframe(const ImageView<const Pixel>& grey, const Isometry3<Scalar>& T) {
    points_.clear();
    if (points_.capacity() < options_.texture.max_points) points_.reserve(options_.texture.max_points);
    term_.clear();  // it viewed the last frame's points
    render::RenderOptions<Scalar> ro;
    ro.near_plane = options_.near_plane;
    const auto& pinhole = detail::pinhole_of(camera_);
    if (!renderer_.render(mesh_.view(), pinhole, T, maps_, ro)) return;
    box_ = maps_.bounds;
    keyframe_pose_ = T;
    smooth(grey, box_.dilated(2, grey.width(), grey.height()));
    if (!sample_texture(maps_, camera_, T, ImageView<const Scalar>(grey_.view()), gradient_, options_.texture, points_))
      points_.clear();
  }

  /// grey_ and gradient_ from the frame inside `box` (blur_for_texture); the box where both hold.
  template <typename Pixel>
  PixelBox smooth(const ImageView<const Pixel>& grey, const PixelBox& box) {
    return blur_for_texture(grey, box, options_.texture.blur, grey_, scratch_, gradient_);
  }

  Camera camera_;
  Options options_;
  Status status_ = Status::ok();
  TextureTerm<Camera, Kernel> term_;
  render::Mesh<Scalar> mesh_;
  render::Renderer<Scalar> renderer_;
  render::RenderMaps<Scalar> maps_;
  Image<Scalar> grey_, scratch_;
  GradientImage<Scalar> gradient_;
  std::vector<TexturePoint<Scalar>> points_;
  PixelBox box_;
  Isometry3<Scalar> keyframe_pose_ = Isometry3<Scalar>::Identity();
  Isometry3<Scalar> restart_pose_ = Isometry3<Scalar>::Identity();  ///< reset()'s, for the next frame's keyframe
  bool restart_ = false;
  bool has_model_ = false;
};

}  // namespace posekit::edge
