#pragma once
/// \file
/// `EdgeModality`: the edge cue of the tracker skeleton (track/tracker.hpp), from the parts of
/// edge/. Each round at its start pose T (T_camera_object of the grey image's camera):
///   - candidate edges at T (model.hpp) and, unless the model is convex, its z-buffer for
///     hidden-edge removal (render/), drawn at the first round's pose;
///   - control points every `points.step` pixels on the visible edges (control_points.hpp);
///   - a 1D search along each normal on the Sobel gradient for up to K hypotheses of the
///     contrast each site last showed (search.hpp, EdgeAppearance).
/// Each linearisation is the multi-hypothesis robust edge problem (problem.hpp, S1 eq. 2-12) at
/// its MAD scale in pixels, floored at min_scale. Its evidence: matched control points (chosen
/// hypothesis within match_distance) / control points, and their RMS distance in pixels. After
/// a Tracking frame each site's contrast is learnt; after a Lost one it is forgotten.
/// Full resolution only (EdgeTracker's coarse levels and shift search are not part of it).
/// Nothing is allocated after the first frame.

#include <posekit/camera/camera.hpp>
#include <posekit/core/image.hpp>
#include <posekit/core/status.hpp>
#include <posekit/core/tracking_state.hpp>
#include <posekit/edge/control_points.hpp>
#include <posekit/edge/model.hpp>
#include <posekit/edge/problem.hpp>
#include <posekit/edge/search.hpp>
#include <posekit/render/renderer.hpp>
#include <posekit/robust/kernels.hpp>
#include <posekit/track/gate.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace posekit::edge {

/// The edge cue's thresholds (EdgeTracker's and EdgeModality's): Tracking with at least 60% of the control points matched at an
/// RMS distance of at most 0.8 px; Lost below 25% or for a correction beyond 0.35 rad / 0.08
/// model units at the model's origin.
template <typename Scalar>
track::GateOptions<Scalar> default_gate() {
  track::GateOptions<Scalar> g;
  g.min_fitness_tracking = Scalar(0.6);
  g.max_residual_tracking = Scalar(0.8);
  g.min_fitness_uncertain = Scalar(0.25);
  g.max_step_rotation = Scalar(0.35);
  g.max_step_translation = Scalar(0.08);
  return g;
}

template <typename Scalar>
struct EdgeModalityOptions {
  EdgeModelOptions<Scalar> model;
  ControlPointOptions<Scalar> points;
  SearchOptions<Scalar> search;
  bool use_appearance = true;                                  ///< search only for edges of the contrast each site last showed
  Scalar match_distance = Scalar(2);                           ///< pixels: a control point is matched within this
  std::size_t min_points = 12;                                 ///< fewer visible control points: no data this round
  Scalar min_scale = Scalar(0.5);                              ///< pixels: the MAD scale's floor
  Scalar max_scale = std::numeric_limits<Scalar>::infinity();  ///< pixels: and its cap
  Scalar weight = Scalar(1);                                   ///< relative weight in a joint solve
  /// Pixels: > 0, the residuals' fixed standard deviation, which weighs the cue in a joint
  /// solve in place of its robust scale (track/tracker.hpp); 0: the robust scale.
  Scalar noise = Scalar(0);
  /// The z-buffer for hidden-edge removal (non-convex models) is drawn once per frame, at the
  /// first round's pose (later rounds reuse it: the hidden-edge test tolerates a few pixels),
  /// at 1 / visibility_scale of the image's resolution (1 or 2).
  int visibility_scale = 2;
  /// Tracking / Uncertain / Lost of this cue (fitness: matched / control points; residual: their
  /// RMS distance, pixels).
  track::GateOptions<Scalar> gate = default_gate<Scalar>();
};

template <typename Scalar>
Status validate(const EdgeModalityOptions<Scalar>& o) {
  if (const Status s = validate(o.points); !s) return s;
  if (const Status s = validate(o.search); !s) return s;
  if (!(o.match_distance > 0) || o.min_points < 6 || !(o.min_scale > 0) || !(o.max_scale >= o.min_scale) || !(o.weight >= 0) ||
      !(o.noise >= 0 && std::isfinite(o.noise)) || (o.visibility_scale != 1 && o.visibility_scale != 2))
    return Status(StatusCode::InvalidArgument,
                  "EdgeModalityOptions: need match_distance > 0, min_points >= 6, 0 < min_scale <= max_scale, weight >= 0, "
                  "finite noise >= 0, visibility_scale 1 or 2");
  return track::validate(o.gate);
}

template <typename Camera_, typename Kernel_ = robust::Tukey<typename Camera_::Scalar>>
class EdgeModality {
 public:
  using Camera = Camera_;
  using Scalar = typename Camera::Scalar;
  using Kernel = Kernel_;
  using Options = EdgeModalityOptions<Scalar>;
  static_assert(
      robust::is_kernel_v<Kernel>,
      "posekit::edge::EdgeModality: Kernel must provide Scalar, rho(s), weight(s) and d2rho(s) (see robust/kernels.hpp)");

  explicit EdgeModality(const Camera& camera, const Options& options = Options(), const Kernel& kernel = Kernel())
      : camera_(camera), options_(options), problem_(camera, kernel) {
    status_ = camera_.validate();
    if (status_) status_ = validate(options_);
    points_.reserve(options_.points.max_points);
    measurements_.reserve(options_.points.max_points);
    problem_.reserve(options_.points.max_points);
  }

  const Status& status() const { return status_; }
  const Options& options() const { return options_; }

  /// Builds the edge model (and keeps a copy of the mesh for the z-buffer); `lines` are free
  /// segments tracked like face edges. The mesh's or the edge model's Status; on failure the
  /// previous model is kept.
  Status set_model(const render::MeshView<Scalar>& mesh, const std::vector<ModelLine<Scalar>>& lines = {}) {
    if (!status_) return status_;
    EdgeModel<Scalar> model;
    if (const Status s = model.build(mesh, options_.model, lines); !s) return s;
    model_ = std::move(model);
    appearance_.reset(model_.edges().size());
    mesh_.vertices.assign(mesh.vertices, mesh.vertices + mesh.vertex_count);
    mesh_.triangles.assign(mesh.triangles, mesh.triangles + mesh.triangle_count);
    has_model_ = true;
    return Status::ok();
  }

  /// Round `round` of a frame at pose T: (round 0: a new frame) the grey image's gradient is
  /// reset; the control points and their edge hypotheses at T. SizeMismatch / EmptyInput for a
  /// bad image, InvalidArgument without a model; too few visible points is Ok with no data.
  template <typename Frame>
  Status prepare(const Frame& frame, const Isometry3<Scalar>& T_camera_object, int round) {
    points_.clear();
    measurements_.clear();
    // (A copy of the modality, e.g. the one a Tracker holds, has lost the reserved capacity and
    // its problem still views the original's points.)
    if (points_.capacity() < options_.points.max_points) points_.reserve(options_.points.max_points);
    if (measurements_.capacity() < options_.points.max_points) measurements_.reserve(options_.points.max_points);
    problem_.set(points_, measurements_);
    if (!status_) return status_;
    if (!has_model_) return Status(StatusCode::InvalidArgument, "EdgeModality: no model (call set_model)");
    const auto& grey = frame.grey;
    if (round == 0) {
      if (const Status s = grey.validate(); !s) return s;
      const auto& pinhole = detail::pinhole_of(camera_);
      if (grey.width() != pinhole.width || grey.height() != pinhole.height)
        return Status(StatusCode::SizeMismatch, "EdgeModality: the grey image is not the camera's size");
      if (const Status s = gradient_.reset(grey, /*by_tiles=*/true); !s) return s;
      model_.reset_visibility();
    }
    if (!(T_camera_object.translation().z() > options_.points.near_plane)) return Status::ok();
    if (!sample(T_camera_object, round)) return Status::ok();  // nothing visible: no data this round
    const auto& pinhole = detail::pinhole_of(camera_);
    gradient_.ensure(grey, search_box(points_, options_.search.range, pinhole.width, pinhole.height));
    // The tiles each search's segment reads, computed just before it (still in cache).
    const auto tiles = [&](const ControlPoint<Scalar>& cp) {
      if (const PixelBox box = search_segment_box(cp, options_.search.range); !box.empty()) gradient_.ensure_tiles(grey, box);
    };
    if (const Status s = search_edges(gradient_, points_, options_.search, measurements_,
                                      options_.use_appearance ? &appearance_ : nullptr, tiles);
        !s)
      return s;
    return Status::ok();
  }

  bool active() const { return points_.size() >= options_.min_points && measurements_.size() >= 6; }

  /// The robust scale at T: 1.4826 median |l| (pixels), clamped to [min_scale, max_scale].
  Result<Scalar> update_scale(const Isometry3<Scalar>& T_camera_object) {
    const Result<Scalar> mad = problem_.estimate_scale(T_camera_object);
    if (!mad) return mad;
    const Scalar sigma = std::min(std::max(*mad, options_.min_scale), options_.max_scale);
    problem_.set_scale(sigma);
    return sigma;
  }

  template <typename Accumulator>
  Status linearize(const Isometry3<Scalar>& T_camera_object, Accumulator& ne) {
    return problem_.linearize(T_camera_object, ne);
  }

  track::Evidence<Scalar> evidence(const Isometry3<Scalar>& T_camera_object) {
    track::Evidence<Scalar> e;
    e.solved = active();
    if (!e.solved) return e;
    const std::size_t matched = problem_.count_matched(T_camera_object, options_.match_distance, &e.residual);
    e.fitness = Scalar(matched) / Scalar(points_.size());
    return e;
  }

  Scalar weight() const { return options_.weight; }
  Scalar noise() const { return options_.noise; }
  const track::GateOptions<Scalar>& gate() const { return options_.gate; }

  /// A restart (Tracker::reset): the sites' contrasts and the faces' visibility are forgotten.
  void reset(const Isometry3<Scalar>& /*T_camera_object*/) {
    appearance_.forget();
    model_.reset_visibility();
  }

  /// After the frame: a Tracking frame teaches each site its contrast, a Lost one forgets all.
  template <typename Frame>
  void learn(TrackingState state, const Frame&, const Isometry3<Scalar>& T_camera_object) {
    if (state == TrackingState::Lost) appearance_.forget();
    if (state != TrackingState::Tracking || !options_.use_appearance) return;
    learn_appearance(camera_, points_, measurements_, T_camera_object, options_.match_distance, appearance_);
  }

  /// The last round's control points and measurements (for overlays).
  const std::vector<ControlPoint<Scalar>>& control_points() const { return points_; }
  const std::vector<EdgeMeasurement<Scalar>>& measurements() const { return measurements_; }
  const EdgeModel<Scalar>& model() const { return model_; }

 private:
  /// The visible control points at T into points_ (the z-buffer drawn in round 0): false
  /// when too few.
  bool sample(const Isometry3<Scalar>& T, int round) {
    model_.classify(T);
    Status sampled = Status::ok();
    if (model_.convex()) {
      sampled = sample_control_points(model_, camera_, T, options_.points, points_);
    } else {
      if (round == 0 || !has_maps_) {
        render::RenderOptions<Scalar> ro;
        ro.near_plane = options_.points.near_plane;
        ro.depth_only = true;  // the hidden-edge test reads depth only
        maps_camera_ = detail::pinhole_of(camera_);
        if (options_.visibility_scale == 2) maps_camera_ = camera::pyramid_camera(maps_camera_, 1);
        sampled = renderer_.render(mesh_.view(), maps_camera_, T, maps_, ro);
        has_maps_ = sampled.is_ok();
      }
      if (sampled) sampled = sample_control_points(model_, camera_, T, maps_, options_.points, points_, &maps_camera_);
    }
    if (!sampled || points_.size() < options_.min_points) {
      points_.clear();
      return false;
    }
    return true;
  }

  Camera camera_;
  Options options_;
  Status status_ = Status::ok();
  EdgeProblem<Camera, Kernel> problem_;
  EdgeModel<Scalar> model_;
  render::Mesh<Scalar> mesh_;
  render::Renderer<Scalar> renderer_;
  render::RenderMaps<Scalar> maps_;      ///< the z-buffer of this frame (round 0) ...
  camera::Pinhole<Scalar> maps_camera_;  ///< ... through this camera
  bool has_maps_ = false;
  GradientImage<Scalar> gradient_;
  EdgeAppearance<Scalar> appearance_;
  std::vector<ControlPoint<Scalar>> points_;
  std::vector<EdgeMeasurement<Scalar>> measurements_;
  bool has_model_ = false;
};

}  // namespace posekit::edge
