#pragma once
/// \file
/// `EdgeTracker`: model-based edge tracking of a rigid object in grey images, the RAPiD family
/// (S1; Harris & Stennett 1990; Drummond & Cipolla 2002; Vacchetti et al. 2004), composed from
/// the parts of edge/:
///
///     edge::EdgeTracker<camera::Pinhole<double>> tracker(camera);
///     tracker.set_model(mesh.view());                 // edges + creases, once
///     tracker.reset(T_camera_object);                 // the first frame's pose
///     edge::EdgeFrameReport<double> report;
///     tracker.track(grey_view, report);               // every frame; report.state says how it went
///
/// Per frame:
/// 1. predict T (constant velocity V T_last, or the caller's prior);
/// 2. `searches` search-and-solve rounds at full resolution (S1's "alternate search and
///    solve"). When they matched fewer than `coarse_below_fitness` of the control points (and
///    always on the first frame after reset() or a loss), a coarse-to-fine pass from the same
///    prediction: one round on each coarser pyramid level (2x2 means; `levels` = 3), then
///    `searches` at full resolution; the pass with the larger soft matched count is kept.
///    Coarse levels reach 2^l times further, and so reach more texture edges too: on ordinary
///    frames they only cost time and risk. Each round:
///    a. candidate edges at T (model.hpp) and, unless the model is convex (then facing alone
///       decides), the model's z-buffer (render/, depth only, drawn at the prediction and again
///       before the first full-resolution round), for hidden-edge removal;
///    b. control points every `points.step` pixels on the visible edges (control_points.hpp);
///    c. 1D search along each normal on the Sobel gradient, keeping up to K hypotheses of the
///       contrast each site of the model edge last showed (search.hpp, EdgeAppearance), then
///       optionally edge primitives: per model edge, RANSAC keeps the hypotheses on one image
///       line and drops edges no line explains (primitives.hpp);
///    d. robust IRLS on the edge distances (problem.hpp): `Solver` (Gauss-Newton by default)
///       with `Kernel` (Tukey by default) at the MAD scale, the multi-hypothesis estimator
///       choosing each point's hypothesis at every iteration; the increments turn about the
///       model's bounding-box centre (solve/pivot.hpp);
/// 3. confidence: the fraction of control points matched (chosen hypothesis within
///    `match_distance` pixels) and their RMS residual, giving Tracking / Uncertain / Lost. When
///    Lost the tracker keeps its last good pose and says so.
///
/// RAPiD itself is `EdgeTracker<Camera, robust::L2<S>>` with `search.max_hypotheses = 1`,
/// `searches = 1` and one Gauss-Newton iteration (rapid_options()).
/// The tracker owns its buffers: after the first frame, tracking allocates nothing.

#include <posekit/camera/camera.hpp>
#include <posekit/core/image.hpp>
#include <posekit/core/se3.hpp>
#include <posekit/core/status.hpp>
#include <posekit/core/tracking_state.hpp>
#include <posekit/edge/control_points.hpp>
#include <posekit/edge/modality.hpp>
#include <posekit/edge/model.hpp>
#include <posekit/edge/primitives.hpp>
#include <posekit/edge/problem.hpp>
#include <posekit/edge/search.hpp>
#include <posekit/edge/texture.hpp>
#include <posekit/render/renderer.hpp>
#include <posekit/robust/kernels.hpp>
#include <posekit/solve/gauss_newton.hpp>
#include <posekit/solve/irls.hpp>
#include <posekit/solve/pivot.hpp>
#include <posekit/track/frame_loop.hpp>
#include <posekit/track/gate.hpp>
#include <posekit/track/motion.hpp>

#include <algorithm>
#include <array>
#include <cstdint>
#include <vector>

namespace posekit {
namespace edge {

/// Pyramid levels the tracker can use.
inline constexpr int kMaxLevels = 3;

template <typename Scalar>
struct EdgeTrackerOptions {
  EdgeModelOptions<Scalar> model;
  ControlPointOptions<Scalar> points;
  SearchOptions<Scalar> search;
  /// Edge primitives (RANSAC line per model edge). Off by default (docs/edge.md, "Measured").
  PrimitiveOptions<Scalar> primitives = [] {
    PrimitiveOptions<Scalar> p;
    p.enabled = false;
    return p;
  }();
  /// Image-pyramid levels (1 = full resolution only). Each coarser level runs one
  /// search-and-solve round first, reaching 2^l times search.range full-resolution pixels.
  int levels = 3;
  int searches = 2;  ///< search-and-solve rounds at full resolution
  /// Coarse levels on demand: the frame is first tracked at full resolution only, and the
  /// coarse-to-fine pass runs (from the same prediction) only when that matched fewer than
  /// this fraction of the control points; the pass that matched more is kept. <= 0 always
  /// runs coarse-to-fine.
  Scalar coarse_below_fitness = Scalar(0.6);
  /// Each round's solve: IRLS rounds (scale re-estimated by MAD, floor min_scale pixels) of a
  /// few solver iterations.
  solve::Options<Scalar> solver = [] {
    solve::Options<Scalar> o;
    o.max_iterations = 3;
    o.record_cost_history = false;  // keeps the frame allocation-free
    return o;
  }();
  solve::IrlsOptions<Scalar> irls{3, Scalar(0.5), Scalar(0.05)};
  typename track::ConstantVelocity<Scalar>::Options motion;  ///< the prediction: V T_last (else T_last)
  /// Remember each model edge's contrast (sign along its normal and typical strength) from the
  /// last Tracking frame and search only for edges like it (search.contrast_tolerance; ViSP's
  /// moving-edge contrast test): texture edges inside the faces pull the outline in less.
  bool use_appearance = true;
  Scalar match_distance = Scalar(2);  ///< pixels: a control point is matched within this
  std::size_t min_points = 12;        ///< fewer visible control points: Lost
  /// Tracking / Uncertain / Lost from the matched fraction of the control points, their RMS
  /// distance (pixels) and the correction of the prediction (track/gate.hpp).
  track::GateOptions<Scalar> gate = default_gate<Scalar>();
  /// Pyramid level of the z-buffer for hidden edges: 0 draws it at full resolution, 1 at half
  /// (a quarter of the pixels, the hidden-edge boundaries within a pixel). Convex models draw
  /// no z-buffer at all. The z-buffer's near plane is points.near_plane.
  int visibility_level = 0;
  /// Shift search, on the first frame after reset() or a loss: before the coarsest level's
  /// round, the model's control points are tried at every image shift within +- this many
  /// coarsest-level pixels, scored by the edge strength |g . n| under them (each point's
  /// contribution capped at 4 x search.threshold), and the pose is moved sideways to the best
  /// shift if it scores 30% better than none, so a lateral error beyond the coarse search's
  /// reach starts inside it. In [0, 64]; 0: off.
  int shift_search_radius = 8;
  /// The texture cue (texture.hpp): photometric residuals of surface points sampled in a
  /// keyframe, solved with the edges at full resolution. Off by default.
  TextureOptions<Scalar> texture;
};

template <typename Scalar>
Status validate(const EdgeTrackerOptions<Scalar>& o) {
  if (const Status s = validate(o.points); !s) return s;
  if (const Status s = validate(o.search); !s) return s;
  if (const Status s = validate(o.primitives); !s) return s;
  if (const Status s = validate(o.texture); !s) return s;
  if (const Status s = solve::validate(o.solver); !s) return s;
  if (!(o.coarse_below_fitness <= 1))
    return Status(StatusCode::InvalidArgument,
                  "EdgeTrackerOptions::coarse_below_fitness must be <= 1 (<= 0: always coarse-to-fine)");
  if (o.searches < 1) return Status(StatusCode::InvalidArgument, "EdgeTrackerOptions::searches must be >= 1");
  if (o.visibility_level < 0 || o.visibility_level >= kMaxLevels)
    return Status(StatusCode::InvalidArgument, "EdgeTrackerOptions::visibility_level must be in [0, 2]");
  if (o.levels < 1 || o.levels > kMaxLevels)
    return Status(StatusCode::InvalidArgument, "EdgeTrackerOptions::levels must be in [1, 3]");
  if (o.shift_search_radius < 0 || o.shift_search_radius > 64)
    return Status(StatusCode::InvalidArgument, "EdgeTrackerOptions::shift_search_radius must be in [0, 64]");
  if (o.irls.max_rounds < 1 || !(o.irls.min_scale > 0) || !(o.irls.max_scale >= o.irls.min_scale))
    return Status(StatusCode::InvalidArgument, "EdgeTrackerOptions::irls needs max_rounds >= 1 and 0 < min_scale <= max_scale");
  if (!(o.match_distance > 0)) return Status(StatusCode::InvalidArgument, "EdgeTrackerOptions::match_distance must be > 0");
  if (const Status s = track::validate(o.gate); !s) return s;
  return Status::ok();
}

/// RAPiD (Harris & Stennett 1990) as options: the nearest edge only, one search, one linear
/// least-squares step. Use with robust::L2 as the tracker's Kernel.
template <typename Scalar>
EdgeTrackerOptions<Scalar> rapid_options() {
  EdgeTrackerOptions<Scalar> o;
  o.search.max_hypotheses = 1;
  o.levels = 1;
  o.searches = 1;
  o.solver.max_iterations = 1;
  o.irls.max_rounds = 1;
  o.shift_search_radius = 0;
  return o;
}

template <typename Scalar>
struct EdgeFrameReport {
  Status status = Status(StatusCode::EmptyInput, "no frame tracked");
  TrackingState state = TrackingState::Lost;
  Isometry3<Scalar> T_camera_object = Isometry3<Scalar>::Identity();  ///< the tracker's pose after this frame
  std::size_t points = 0;                                             ///< control points of the last search
  std::size_t measured = 0;                                           ///< of which found at least one edge
  std::size_t matched = 0;      ///< of which matched within match_distance at the final pose
  Scalar fitness = 0;           ///< matched / points
  Scalar residual = 0;          ///< RMS of the matched points' distances, pixels
  Scalar scale = 0;             ///< last robust scale (MAD), pixels
  int searches = 0;             ///< search-and-solve rounds run
  int iterations = 0;           ///< solver iterations over all rounds
  Scalar step_rotation = 0;     ///< this frame's correction of the prediction, radians
  Scalar step_translation = 0;  ///< and at the model's origin, model units
  /// Why the last search-and-solve round stopped early (Ok when every round ran), e.g.
  /// TooFewCorrespondences when too little of the model was visible.
  Status reason = Status::ok();
  track::Reason state_reason = track::Reason::NotSolved;  ///< why the state (track/gate.hpp)
};

template <typename Camera_, typename Kernel_ = robust::Tukey<typename Camera_::Scalar>,
          typename Solver_ = solve::GaussNewton<typename Camera_::Scalar>>
class EdgeTracker {
 public:
  using Camera = Camera_;
  using Scalar = typename Camera::Scalar;
  using Kernel = Kernel_;
  using Solver = Solver_;
  using Options = EdgeTrackerOptions<Scalar>;
  static_assert(robust::is_kernel_v<Kernel>,
                "posekit::edge::EdgeTracker: Kernel must provide Scalar, rho(s), "
                "weight(s) and d2rho(s) (see robust/kernels.hpp)");

  explicit EdgeTracker(const Camera& camera, const Options& options = Options(), const Kernel& kernel = Kernel())
      : camera_(camera),
        options_(options),
        solver_(options.solver),
        problem_(camera, kernel),
        texture_term_(camera, kernel, options.texture.compensate_bias) {
    status_ = camera_.validate();
    if (status_) status_ = validate(options_);
    for (int l = 0; l < kMaxLevels; ++l) levels_[static_cast<std::size_t>(l)].camera = camera::pyramid_camera(camera_, l);
    for (auto* v : {&points_, &other_points_}) v->reserve(options_.points.max_points);
    for (auto* v : {&measurements_, &other_measurements_}) v->reserve(options_.points.max_points);
    problem_.reserve(options_.points.max_points);
    if (options_.texture.enabled) {
      texture_points_.reserve(options_.texture.max_points);
      texture_term_.reserve(options_.texture.max_points);
    }
  }

  /// Ok, or why the tracker cannot run (bad camera or options).
  const Status& status() const { return status_; }

  /// Takes a copy of the mesh (for the z-buffer) and builds its edge model, with `lines`
  /// as free lines (segments that bound no face, tracked like the face edges and hidden by
  /// the mesh's surfaces). The mesh's validate() Status, or the edge model's; on failure the
  /// previous model is kept.
  Status set_model(const render::MeshView<Scalar>& mesh, const std::vector<ModelLine<Scalar>>& lines = {}) {
    if (!status_) return status_;
    EdgeModel<Scalar> model;
    if (const Status s = model.build(mesh, options_.model, lines); !s) return s;
    model_ = std::move(model);
    appearance_.reset(model_.edges().size());
    mesh_.vertices.assign(mesh.vertices, mesh.vertices + mesh.vertex_count);
    mesh_.triangles.assign(mesh.triangles, mesh.triangles + mesh.triangle_count);
    maps_current_ = false;
    has_model_ = true;
    return Status::ok();
  }

  /// Starts (or restarts) tracking from T_camera_object; velocity is zeroed. NonFinite for a
  /// non-finite pose, BehindCamera when the model's origin is not in front of the camera.
  Status reset(const Isometry3<Scalar>& T_camera_object) {
    if (!status_) return status_;
    if (!T_camera_object.matrix().allFinite()) return Status(StatusCode::NonFinite, "EdgeTracker::reset: the pose is not finite");
    if (!(T_camera_object.translation().z() > Scalar(0)))
      return Status(StatusCode::BehindCamera, "EdgeTracker::reset: the model is behind the camera");
    loop_.reset(T_camera_object);
    has_pose_ = true;
    forget_appearance();
    texture_points_.clear();
    model_.reset_visibility();
    return Status::ok();
  }

  const Isometry3<Scalar>& pose() const { return loop_.pose(); }
  const EdgeModel<Scalar>& model() const { return model_; }
  /// The last search's control points and measurements (for overlays and tests).
  const std::vector<ControlPoint<Scalar>>& control_points() const { return points_; }
  const std::vector<EdgeMeasurement<Scalar>>& measurements() const { return measurements_; }
  const Options& options() const { return options_; }

  /// For a particle filter's refinement (filter/edge_likelihood.hpp, EdgeRefiner): readies
  /// `image` (kept by view: it must outlive the refine_hypothesis() calls) as track() does its
  /// frame. track()'s Statuses for a bad frame.
  template <typename Pixel>
  Status prepare_hypotheses(const ImageView<const Pixel>& image) {
    if (Status s = check_frame(image); !s) return s;
    if (Status s = levels_[0].gradient.reset(image); !s) return s;
    for (Level& L : levels_) L.frame_ready = false;
    prepare_texture(image);
    return Status::ok();
  }

  /// Refines the hypothesis T on the frame given to prepare_hypotheses(): track()'s
  /// coarse-to-fine search and IRLS over `levels` pyramid levels (1: full resolution only),
  /// without the shift search; the tracker's pose, velocity and appearance are untouched.
  /// True with T moved when the full-resolution solve succeeded (fitness, when asked: the
  /// matched fraction there); false with T unchanged otherwise.
  template <typename Pixel>
  bool refine_hypothesis(const ImageView<const Pixel>& image, Isometry3<Scalar>& T, int levels, Scalar* fitness = nullptr) {
    if (!check_frame(image) || !T.matrix().allFinite()) return false;
    const Pass pass = run_pass(image, T, std::clamp(levels, 1, options_.levels), false);
    if (!pass.solved) return false;
    T = se3::normalized(pass.T);
    if (fitness) *fitness = pass.fitness;
    return true;
  }

  /// Tracks one grey frame (the camera's size). Returns report.status: Ok when the frame was
  /// processed (whatever the state), else the reason it could not be (no model, no pose, an
  /// empty or wrongly sized image); the pose is then unchanged and report.state is Lost.
  template <typename Pixel>
  Status track(const ImageView<const Pixel>& image, EdgeFrameReport<Scalar>& report, const Isometry3<Scalar>* prior = nullptr) {
    report = EdgeFrameReport<Scalar>();
    report.T_camera_object = loop_.pose();
    report.status = check_frame(image);
    if (!report.status) return report.status;
    if (prior != nullptr && !prior->matrix().allFinite())
      return report.status = Status(StatusCode::NonFinite, "EdgeTracker::track: the prior is not finite");
    Status why = Status::ok();  // why the frame's passes could not solve, if they could not
    const auto correct = [&](const Isometry3<Scalar>& T_pred, track::Correction<Scalar>& c) {
      return correct_frame(image, T_pred, c, why, report);
    };
    const auto judge = [&](const track::Correction<Scalar>& c, const Isometry3<Scalar>& T_pred) {
      track::Evidence<Scalar> evidence{true, report.fitness, report.residual};
      track::step_at(Isometry3<Scalar>(c.T * T_pred.inverse()), Vector3<Scalar>(T_pred.translation()), evidence);
      report.step_rotation = evidence.step_rotation;
      report.step_translation = evidence.step_translation;
      return gate_.judge(evidence);
    };
    const auto learn = [&](TrackingState state, const Isometry3<Scalar>& T_new) {
      if (state == TrackingState::Lost) {
        forget_appearance();  // the next frame retries from the last good pose, with no contrast assumption
        texture_points_.clear();
        return;
      }
      if (options_.use_appearance && state == TrackingState::Tracking)
        learn_appearance(levels_[0].camera, points_, measurements_, T_new, options_.match_distance, appearance_);
      if (options_.texture.enabled && texture_due(state, T_new)) learn_texture(image, T_new);
    };
    track::Verdict verdict;
    if (Status s = loop_.run(prior, verdict, correct, judge, learn); !s) return report.status = s;
    report.state = verdict.state;
    report.state_reason = verdict.reason;
    if (verdict.state == TrackingState::Lost && !why && report.points < options_.min_points)
      report.reason = Status(StatusCode::TooFewCorrespondences, "too few visible control points");
    report.T_camera_object = loop_.pose();
    if (report.reason) report.reason = why;
    return report.status;  // Ok: the frame was processed; the state says how it went
  }

 private:
  /// The frame loop's correction (track/frame_loop.hpp): the passes from T_pred; the frame's
  /// search figures into report, why a pass could not solve into `why`.
  template <typename Pixel>
  Status correct_frame(const ImageView<const Pixel>& image, const Isometry3<Scalar>& T_pred, track::Correction<Scalar>& c,
                       Status& why, EdgeFrameReport<Scalar>& report) {
    if (Status s = levels_[0].gradient.reset(image); !s) return s;
    for (Level& L : levels_) L.frame_ready = false;
    prepare_texture(image);
    // Full resolution first; the coarse levels (wider reach, and more texture edges within it)
    // only when that matched too little, keeping whichever pass matched more.
    // The first frame after reset() or a loss always runs coarse-to-fine: its start is the
    // least certain.
    const bool on_demand = options_.levels > 1 && options_.coarse_below_fitness > 0 && loop_.motion().tracked();
    Pass pass = run_pass(image, T_pred, on_demand ? 1 : options_.levels);
    report.searches = pass.searches;  // of both passes
    report.iterations = pass.iterations;
    // (Not when no search could run: too few visible points or bad options stay so.)
    if (on_demand && (pass.solved ? pass.fitness < options_.coarse_below_fitness : pass.searches > 0)) {
      std::swap(points_, other_points_);
      std::swap(measurements_, other_measurements_);
      const Pass coarse = run_pass(image, T_pred, options_.levels);
      report.searches += coarse.searches;
      report.iterations += coarse.iterations;
      if (coarse.solved && (!pass.solved || coarse.score > pass.score)) {
        pass = coarse;
      } else {  // back to the full-resolution pass's points and problem
        std::swap(points_, other_points_);
        std::swap(measurements_, other_measurements_);
        problem_.set_camera(levels_[0].camera);
        problem_.set(points_, measurements_);
      }
    }
    c.solved = pass.solved;
    c.T = pass.T;
    why = pass.why;
    report.scale = pass.scale;
    report.points = points_.size();
    report.measured = measurements_.size();
    if (pass.solved) {
      report.matched = pass.matched;
      report.residual = pass.residual;
      report.fitness = pass.fitness;
    }
    return Status::ok();
  }

  /// One coarse-to-fine run from a start pose (see track()).
  struct Pass {
    Isometry3<Scalar> T = Isometry3<Scalar>::Identity();
    bool solved = false;  ///< the last round was a full-resolution solve
    Status why = Status::ok();
    int searches = 0, iterations = 0;
    Scalar scale = 0, residual = 0, fitness = 0;
    Scalar score = 0;  ///< soft matched count (EdgeProblem::count_matched), compares passes
    std::size_t matched = 0;
  };

  /// Step 2 from T_start with `levels` pyramid levels: one round per coarser level, then
  /// options.searches at full resolution; the full-resolution confidence when solved.
  template <typename Pixel>
  Pass run_pass(const ImageView<const Pixel>& image, const Isometry3<Scalar>& T_start, int levels, bool allow_shift = true) {
    Pass pass;
    pass.T = T_start;
    for (int l = 1; l < levels; ++l) {
      if (levels_[static_cast<std::size_t>(l)].frame_ready) continue;
      downsample(image, l);
      Level& L = levels_[static_cast<std::size_t>(l)];
      if (Status s = L.gradient.reset(ImageView<const Scalar>(L.image.view())); !s) {
        pass.why = s;
        return pass;
      }
      L.frame_ready = true;
    }
    const int rounds = levels - 1 + options_.searches;
    for (int round = 0; round < rounds && pass.why; ++round) {
      const int level = std::max(levels - 1 - round, 0);
      // The z-buffer for hidden edges: at the start pose, and again at the coarse levels'
      // result before the first full-resolution round.
      if (!model_.convex() && (round == 0 || (level == 0 && round == levels - 1))) pass.why = render(pass.T);
      if (!pass.why) break;
      Level& L = levels_[static_cast<std::size_t>(level)];
      if (round == 0 && allow_shift && !loop_.motion().tracked() && options_.shift_search_radius > 0) {
        if (level == 0)
          shift_search(L, image, pass.T);
        else
          shift_search(L, ImageView<const Scalar>(L.image.view()), pass.T);
        if (!model_.convex()) pass.why = render(pass.T);  // at the shifted pose
        if (!pass.why) break;
      }
      pass.why = level == 0 ? measure(L, image, pass.T) : measure(L, ImageView<const Scalar>(L.image.view()), pass.T);
      if (!pass.why) break;
      ++pass.searches;
      problem_.set_camera(L.camera);
      problem_.set(points_, measurements_);
      const auto summary = level == 0 && texture_term_.active() ? solve_hybrid(pass.T) : solve_about_centre(problem_, pass.T);
      pass.iterations += summary.rounds > 0 ? summary.last.iterations : 0;
      pass.scale = summary.final_scale;
      if (!summary.usable()) {
        pass.why = summary.status;
        pass.solved = false;
        break;
      }
      pass.solved = level == 0;  // the confidence below is measured at full resolution
    }
    if (pass.solved) {
      pass.matched = problem_.count_matched(pass.T, options_.match_distance, &pass.residual, &pass.score);
      pass.fitness = points_.empty() ? Scalar(0) : Scalar(pass.matched) / Scalar(points_.size());
    }
    return pass;
  }

  template <typename Pixel>
  Status check_frame(const ImageView<const Pixel>& image) const {
    if (!status_) return status_;
    if (!has_model_) return Status(StatusCode::InvalidArgument, "EdgeTracker::track: no model (call set_model)");
    if (!has_pose_) return Status(StatusCode::InvalidArgument, "EdgeTracker::track: no pose (call reset)");
    if (const Status s = image.validate(); !s) return s;
    const auto& pinhole = detail::pinhole_of(camera_);
    if (image.width() != pinhole.width || image.height() != pinhole.height)
      return Status(StatusCode::SizeMismatch, "EdgeTracker::track: the image is not the camera's size");
    return Status::ok();
  }

  struct Level {
    Camera camera;
    Image<Scalar> image;  ///< levels > 0: the 2x2-mean downsampled frame
    GradientImage<Scalar> gradient;
    bool frame_ready = false;  ///< levels > 0: image and gradient reset for this frame
  };

  /// Level l's image: 2x2 means of level l - 1 (of `full` for l = 1).
  template <typename Pixel>
  void downsample(const ImageView<const Pixel>& full, int l) {
    Level& L = levels_[static_cast<std::size_t>(l)];
    const auto& pinhole = detail::pinhole_of(L.camera);
    L.image.resize(pinhole.width, pinhole.height);
    if (l == 1)
      mean_2x2(full, L.image);
    else
      mean_2x2(ImageView<const Scalar>(levels_[static_cast<std::size_t>(l - 1)].image.view()), L.image);
  }

  /// out(x, y) = mean of in's pixels (2x, 2y) .. (2x + 1, 2y + 1); `out` is already sized.
  template <typename Pixel>
  static void mean_2x2(const ImageView<const Pixel>& in, Image<Scalar>& out) {
    for (int y = 0; y < out.height(); ++y) {
      const Pixel* r0 = in.row(2 * y);
      const Pixel* r1 = in.row(2 * y + 1);
      Scalar* o = out.view().row(y);
      for (int x = 0; x < out.width(); ++x)
        o[x] = Scalar(0.25) * (Scalar(r0[2 * x]) + Scalar(r0[2 * x + 1]) + Scalar(r1[2 * x]) + Scalar(r1[2 * x + 1]));
    }
  }

  const camera::Pinhole<Scalar>& visibility_camera() const {
    return detail::pinhole_of(levels_[static_cast<std::size_t>(options_.visibility_level)].camera);
  }

  /// The model's z-buffer at T, at pyramid level visibility_level (for hidden-edge removal at
  /// every level); not drawn again when it already is at T (the coarse pass of a frame starts
  /// from the full-resolution pass's prediction).
  Status render(const Isometry3<Scalar>& T) {
    if (!(T.translation().z() > Scalar(0))) return Status(StatusCode::BehindCamera, "the model is behind the camera");
    if (maps_current_ && maps_pose_.matrix() == T.matrix()) return Status::ok();
    render::RenderOptions<Scalar> ro;
    ro.near_plane = options_.points.near_plane;
    ro.depth_only = true;  // the hidden-edge test reads depth only
    const Status s = renderer_.render(mesh_.view(), visibility_camera(), T, maps_, ro);
    maps_current_ = s.is_ok();
    maps_pose_ = T;
    return s;
  }

  /// Steps 2a-2c at pose T on one pyramid level: visible control points and their edge
  /// hypotheses (the level's gradient is computed on first use in the frame).
  template <typename Pixel>
  Status measure(Level& L, const ImageView<const Pixel>& image, const Isometry3<Scalar>& T) {
    measurements_.clear();
    if (const Status s = sample(L, T); !s) return s;
    const auto& pinhole = detail::pinhole_of(L.camera);
    L.gradient.ensure(image, search_box(points_, options_.search.range, pinhole.width, pinhole.height));
    if (const Status s =
            search_edges(L.gradient, points_, options_.search, measurements_, options_.use_appearance ? &appearance_ : nullptr);
        !s)
      return s;
    if (!options_.primitives.enabled) return Status::ok();
    const Result<std::size_t> fitted = fit_edge_primitives(points_, measurements_, options_.primitives);
    return fitted ? Status::ok() : fitted.status();
  }

  /// Steps 2a-2b at pose T on level L: the visible control points into points_ (cleared
  /// first). BehindCamera, the sampler's Status, or TooFewCorrespondences below min_points.
  Status sample(const Level& L, const Isometry3<Scalar>& T) {
    points_.clear();
    if (!(T.translation().z() > Scalar(0))) return Status(StatusCode::BehindCamera, "the model is behind the camera");
    model_.classify(T);
    // A convex model needs no z-buffer: facing decides visibility exactly.
    const Status sampled =
        model_.convex() ? sample_control_points(model_, L.camera, T, options_.points, points_)
                        : sample_control_points(model_, L.camera, T, maps_, options_.points, points_, &visibility_camera());
    if (!sampled) return sampled;
    if (points_.size() < options_.min_points) return Status(StatusCode::TooFewCorrespondences, "too few visible control points");
    return Status::ok();
  }

  /// See EdgeTrackerOptions::shift_search_radius: moves T sideways (in the camera frame, at the
  /// model origin's depth) to the image shift under which level L's control points sit on the
  /// strongest edges. Leaves T as it is when too few points are visible or no shift scores
  /// 30% better than none.
  template <typename Pixel>
  void shift_search(Level& L, const ImageView<const Pixel>& image, Isometry3<Scalar>& T) {
    if (!sample(L, T)) return;
    const Scalar Z = T.translation().z();
    const auto& pinhole = detail::pinhole_of(L.camera);
    const int R = options_.shift_search_radius;
    L.gradient.ensure(image, search_box(points_, R + 1, pinhole.width, pinhole.height));
    const Scalar cap = Scalar(4) * options_.search.threshold;
    Scalar best = -1, at_zero = 0;
    int best_dx = 0, best_dy = 0;
    for (int dy = -R; dy <= R; ++dy) {
      for (int dx = -R; dx <= R; ++dx) {
        Scalar score = 0;
        for (const ControlPoint<Scalar>& cp : points_) {
          const Vector2<Scalar> g = L.gradient.at(cp.pixel.x() + Scalar(dx), cp.pixel.y() + Scalar(dy));
          score += std::min(std::abs(g.dot(cp.normal)), cap);
        }
        if (dx == 0 && dy == 0) at_zero = score;
        // Ties go to the smaller shift.
        if (score > best || (score == best && dx * dx + dy * dy < best_dx * best_dx + best_dy * best_dy)) {
          best = score;
          best_dx = dx;
          best_dy = dy;
        }
      }
    }
    points_.clear();
    // A start already on its edges stays as it is: only a clearly better shift (30%) moves it.
    if (!(best > Scalar(1.3) * at_zero)) return;
    T.translation() += Vector3<Scalar>(Scalar(best_dx) * Z / pinhole.fx, Scalar(best_dy) * Z / pinhole.fy, Scalar(0));
  }

  void forget_appearance() { appearance_.forget(); }

  solve::IrlsSummary<Scalar> solve_hybrid(Isometry3<Scalar>& T) {
    HybridEdgeProblem<Camera, Kernel> hybrid(problem_, texture_term_, options_.texture.weight, options_.texture.min_scale);
    return solve_about_centre(hybrid, T);
  }

  /// IRLS with the increments turning about the model's centre (solve/pivot.hpp): a turn of the
  /// object in place is then one direction of the step, not a turn about the camera and a shift.
  /// T is written when the summary is usable.
  template <typename Problem>
  solve::IrlsSummary<Scalar> solve_about_centre(Problem& problem, Isometry3<Scalar>& T) {
    solve::PivotedProblem<Problem> about_centre(problem, T * model_.centre());
    Isometry3<Scalar> T_c = about_centre.to_pivot(T);
    const solve::IrlsSummary<Scalar> summary = solve::irls(solver_, about_centre, T_c, options_.irls);
    if (summary.usable()) T = about_centre.from_pivot(T_c);
    return summary;
  }

  /// The frame's grey levels (as Scalar) and gradient around the last frame's texture points,
  /// with room for kTextureReach pixels of motion, for this frame's photometric term.
  template <typename Pixel>
  void prepare_texture(const ImageView<const Pixel>& image) {
    texture_term_.clear();
    if (!options_.texture.enabled || texture_points_.empty()) return;
    const PixelBox valid = smooth_for_texture(image, texture_box_.dilated(kTextureReach, image.width(), image.height()));
    texture_term_.set(texture_points_, ImageView<const Scalar>(texture_grey_.view()), texture_gradient_, valid);
  }

  /// texture_grey_: the frame filtered as TextureOptions::blur says inside `box`, and its
  /// gradient one pixel further in (the Sobel reads its neighbours); returns that inner box,
  /// where both are valid.
  template <typename Pixel>
  PixelBox smooth_for_texture(const ImageView<const Pixel>& image, const PixelBox& box) {
    return blur_for_texture(image, box, options_.texture.blur, texture_grey_, texture_scratch_, texture_gradient_);
  }

  /// Whether to resample the texture points after this frame (TextureOptions::refresh_angle).
  bool texture_due(TrackingState state, const Isometry3<Scalar>& T) {
    if (options_.texture.refresh_angle <= 0) return true;
    if (state != TrackingState::Tracking) return false;
    if (texture_points_.empty()) return true;
    const Scalar turned = so3::angle(so3::log(Matrix3<Scalar>(T.linear() * texture_pose_.linear().transpose())));
    const std::size_t usable = texture_term_.usable(T);
    return turned > options_.texture.refresh_angle || Scalar(usable) < options_.texture.min_kept * Scalar(texture_points_.size());
  }

  /// Texture points of the model at T from this frame (texture.hpp), for the next frame.
  template <typename Pixel>
  void learn_texture(const ImageView<const Pixel>& image, const Isometry3<Scalar>& T) {
    texture_points_.clear();
    render::RenderOptions<Scalar> ro;
    ro.near_plane = options_.points.near_plane;
    const auto& pinhole = detail::pinhole_of(levels_[0].camera);
    if (!renderer_.render(mesh_.view(), pinhole, T, texture_maps_, ro)) return;
    texture_box_ = texture_maps_.bounds;
    texture_pose_ = T;
    smooth_for_texture(image, texture_box_.dilated(2, image.width(), image.height()));
    if (!sample_texture(texture_maps_, levels_[0].camera, T, ImageView<const Scalar>(texture_grey_.view()), texture_gradient_,
                        options_.texture, texture_points_))
      texture_points_.clear();
  }

  Camera camera_;
  Options options_;
  Solver solver_;
  EdgeProblem<Camera, Kernel> problem_;
  Status status_;
  EdgeModel<Scalar> model_;
  render::Mesh<Scalar> mesh_;
  render::Renderer<Scalar> renderer_;
  std::array<Level, kMaxLevels> levels_;
  render::RenderMaps<Scalar> maps_;                              ///< the model's z-buffer (at visibility_level) ...
  Isometry3<Scalar> maps_pose_ = Isometry3<Scalar>::Identity();  ///< ... drawn at this pose
  bool maps_current_ = false;                                    ///< maps_ holds the current mesh at maps_pose_
  /// Pixels of image motion between frames the texture term allows for (its frame box).
  static constexpr int kTextureReach = 32;
  render::RenderMaps<Scalar> texture_maps_;                         ///< full maps of the keyframe's pose, for texture sampling
  PixelBox texture_box_;                                            ///< where texture_points_ were sampled
  Isometry3<Scalar> texture_pose_ = Isometry3<Scalar>::Identity();  ///< and at which pose
  std::vector<TexturePoint<Scalar>> texture_points_;                ///< the keyframe's (TextureOptions::refresh_angle)
  TextureTerm<Camera, Kernel> texture_term_;
  Image<Scalar> texture_grey_, texture_scratch_;             ///< the frame as the texture term reads it (TextureOptions::blur)
  GradientImage<Scalar> texture_gradient_;                   ///< and its gradient
  EdgeAppearance<Scalar> appearance_;                        ///< per site: contrast sign and strength, 0 unknown
  std::vector<ControlPoint<Scalar>> points_, other_points_;  ///< the kept pass's, and the other's
  std::vector<EdgeMeasurement<Scalar>> measurements_, other_measurements_;
  track::FrameLoop<track::ConstantVelocity<Scalar>> loop_{
      track::ConstantVelocity<Scalar>(options_.motion)};  ///< the pose and its velocity
  track::ConfidenceGate<Scalar> gate_{options_.gate};
  bool has_model_ = false, has_pose_ = false;
};

}  // namespace edge
}  // namespace posekit
