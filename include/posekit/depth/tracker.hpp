#pragma once
/// \file
/// `DepthTracker`: frame-to-model tracking of a rigid CAD model in depth images, after S0
/// (Garrett et al. 2014) and the KinectFusion front end (Newcombe et al., ISMAR 2011).
///
/// Per frame:
/// 1. the live depth (metres) is bilateral-filtered (S0 eq. 1) and reduced to a 3-level pyramid;
///    each level gives a vertex map through the full camera model (eq. 2) and a normal map (eq. 3);
/// 2. the model is rendered at the predicted pose T_pred (the last pose, or constant velocity)
///    at each level's resolution (render/renderer.hpp): its visible surface points, in the
///    predicted camera frame, are the source cloud;
/// 3. ICP, coarse to fine (10/5/4 iterations on levels 2/1/0, as KinectFusion), aligns them to
///    the live vertex map by projective association through the live camera (so lens
///    distortion is honoured), the chosen metric, a Tukey kernel,
///    a distance gate, a normal-angle gate and S0's reprojection check (eq. 8-10: a matched
///    model point must land within `max_pixel_shift` of the pixel it was rendered at);
/// 4. the result T_live_ref gives T_camera_object = T_live_ref * T_pred, and a confidence:
///    fitness (matched fraction of the visible model points), inlier RMSE, the smallest
///    Jacobi-scaled eigenvalue of the ICP information matrix (conditioning) and a free-space
///    check (the fraction of model points the sensor saw through), hence a state.
///
/// States: Tracking (the fit is good), Uncertain (a usable but weak fit: the pose is updated
/// and flagged), Lost (no acceptable fit: the pose is *not* updated; the tracker keeps the last
/// good pose and keeps trying from it). Tracking needs the fitness, RMSE, conditioning and
/// see-through thresholds all met, so a model that slid onto its surroundings is not called
/// Tracking; a compact shape turned in place can still fit depth alone (docs/depth.md).
///
/// The metric is a template parameter. S0 and KinectFusion use point-to-plane
/// (`icp::PointToPlane`); the default is the symmetric metric (Rusinkiewicz 2019,
/// `icp::Symmetric`), which uses the model's normals too (docs/depth.md compares the two).
///
/// The tracker owns every buffer; after the first frame (which sizes them) tracking allocates
/// nothing. Not thread-safe; ICP threads via Options::threads (OpenMP).
///
///     depth::DepthTracker<camera::PinholeCamera<float>> tracker(camera);
///     tracker.set_model(mesh.view());              // the mesh must outlive the tracker
///     tracker.reset(T_camera_object_initial);
///     depth::FrameReport<float> report;
///     for (each frame) {
///       Status s = tracker.track(depth_metres_view, report);   // report.T_camera_object, report.state
///     }

#include <posekit/core/tracking_state.hpp>
#include <posekit/depth/maps.hpp>
#include <posekit/depth/pyramid.hpp>
#include <posekit/icp/icp.hpp>
#include <posekit/render/renderer.hpp>
#include <posekit/robust/kernels.hpp>
#include <posekit/track/frame_loop.hpp>
#include <posekit/track/gate.hpp>
#include <posekit/track/motion.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <vector>

namespace posekit {
namespace depth {

using posekit::to_string;
using posekit::TrackingState;  // core/tracking_state.hpp, shared with edge/

/// S0's reprojection check (eq. 8-10) as an ICP rejector: a pair is kept when the target pixel
/// its moved source point projects to is within `max_pixel_shift` of the pixel the source
/// point came from. `source_pixels[i]` is source point i's pixel index (v * width + u) and
/// `width` the image width; both clouds' pixels are in the same image.
struct ReprojectionRejector {
  double max_pixel_shift = 20;              ///< pixels; > 0
  std::vector<std::int32_t> source_pixels;  ///< one per source point
  int width = 0;

  template <typename S>
  Status check(const icp::CloudView<S>& source, const icp::CloudView<S>& target) const {
    if (!(max_pixel_shift > 0)) return Status(StatusCode::InvalidArgument, "ReprojectionRejector::max_pixel_shift must be > 0");
    if (source_pixels.size() != source.size() || width <= 0 || target.width != width)
      return Status(StatusCode::InvalidArgument,
                    "ReprojectionRejector needs a pixel per source point and an organised target of their width");
    return Status::ok();
  }
  template <typename S>
  auto gate(const icp::PairContext<S>&) const {
    return [bound2 = max_pixel_shift * max_pixel_shift, pixels = source_pixels.data(),
            w = static_cast<std::int64_t>(width)](const icp::Correspondence<S>& c) {
      const std::int64_t from = pixels[c.source], to = static_cast<std::int64_t>(c.target);
      const double du = double(from % w - to % w), dv = double(from / w - to / w);
      return du * du + dv * dv <= bound2;
    };
  }
};

/// Each level's ICP solver, l = 0 the finest: KinectFusion's 4 / 5 / 10 (/ 10) iterations,
/// 1e-5 tolerances, a stall after 10 iterations without a new best cost (pairs join as the
/// model slides into place, so a rising cost is not yet a stall), rank-deficient equations refused.
template <typename Scalar, std::size_t N>
std::array<solve::Options<Scalar>, N> default_level_solvers() {
  std::array<solve::Options<Scalar>, N> levels;
  const int iterations[] = {4, 5, 10, 10};
  for (std::size_t l = 0; l < N; ++l) {
    solve::Options<Scalar>& o = levels[l];
    o = icp::default_solver_options<Scalar>();
    o.max_iterations = iterations[std::min<std::size_t>(l, 3)];
    o.rotation_tolerance = o.translation_tolerance = o.relative_cost_tolerance = Scalar(1e-5);
    o.stall_iterations = 10;
  }
  return levels;
}

/// The depth trackers' thresholds: Tracking at fitness >= 0.5, RMSE <= 6 mm, conditioning >=
/// 0.02 and at most 10% seen through; Lost below fitness 0.25, above 30% seen through, or for a
/// correction beyond 0.35 rad / 0.08 m.
template <typename Scalar>
track::GateOptions<Scalar> default_gate() {
  track::GateOptions<Scalar> g;
  g.min_fitness_tracking = Scalar(0.5);
  g.max_residual_tracking = Scalar(0.006);
  g.min_conditioning = Scalar(0.02);
  g.max_see_through = Scalar(0.1);
  g.min_fitness_uncertain = Scalar(0.25);
  g.max_see_through_uncertain = Scalar(0.3);
  g.max_step_rotation = Scalar(0.35);
  g.max_step_translation = Scalar(0.08);
  return g;
}

template <typename Scalar>
struct TrackerOptions {
  static constexpr int kMaxLevels = PyramidOptions<Scalar>::kMaxLevels;  ///< the live pyramid's
  PyramidOptions<Scalar> pyramid;  ///< the live side: levels, bilateral filter, normals, downsampling
  /// Each level's ICP solver (l = 0 the finest): its iterations, tolerances and degeneracy policy.
  std::array<solve::Options<Scalar>, kMaxLevels> solver = default_level_solvers<Scalar, kMaxLevels>();
  Scalar max_distance = Scalar(0.02);        ///< pair gate at level 0, metres (x2 per coarser level)
  Scalar max_normal_angle = Scalar(0.7854);  ///< normal-angle gate, radians (45 degrees)
  Scalar max_pixel_shift = Scalar(24);       ///< S0 reprojection check, level-0 pixels (halved per level)
  Scalar kernel_threshold = Scalar(0.01);    ///< Tukey's c at level 0, metres (x2 per coarser level)
  int min_model_points = 50;                 ///< fewer visible model pixels at level 0: Lost; >= 6
  /// The prediction: V T_last with the last frame's velocity V (motion.enabled), else T_last.
  typename track::ConstantVelocity<Scalar>::Options motion;
  /// A coarser level with fewer model points than this is skipped (the finer ones decide); >= 6.
  int min_coarse_model_points = 600;
  /// Per level, at most about this many model points: a larger view of the model is taken on
  /// an s x s pixel grid (s the smallest that fits). 0: every pixel.
  std::size_t max_model_points = 20000;
  /// Tracking / Uncertain / Lost from fitness (inliers / model points), inlier RMSE (metres),
  /// conditioning, see-through fraction and the correction of the prediction (track/gate.hpp).
  /// A coarse level's fit is kept only at fitness >= gate.min_fitness_tracking.
  track::GateOptions<Scalar> gate = default_gate<Scalar>();
  Scalar see_through_gap = Scalar(0.02);  ///< metres: live depth this far behind the model is "seen through"
  /// The live maps are computed only within the model's predicted bounding box grown by this
  /// many level-0 pixels (max_pixel_shift plus the filter's and normals' support); < 0: the
  /// whole image.
  int roi_margin = 28;
  int threads = 1;  ///< ICP threads (OpenMP)
};

template <typename Scalar>
Status validate(const TrackerOptions<Scalar>& o) {
  if (o.pyramid.levels < 1 || o.pyramid.levels > TrackerOptions<Scalar>::kMaxLevels)
    return Status(StatusCode::InvalidArgument, "DepthTracker: pyramid.levels must be in [1, 4]");
  for (int l = 0; l < o.pyramid.levels; ++l) {
    const solve::Options<Scalar>& so = o.solver[static_cast<std::size_t>(l)];
    if (so.max_iterations < 1) return Status(StatusCode::InvalidArgument, "DepthTracker: solver[l].max_iterations must be >= 1");
    if (Status s = solve::validate(so); !s) return s;
  }
  if (!(o.max_distance > 0) || !(o.max_normal_angle > 0) || !(o.max_pixel_shift > 0) || !(o.kernel_threshold > 0))
    return Status(StatusCode::InvalidArgument, "DepthTracker: distances, angle, pixel shift and kernel threshold must be > 0");
  if (o.min_model_points < 6 || o.min_coarse_model_points < 6)
    return Status(StatusCode::InvalidArgument, "DepthTracker: min_model_points and min_coarse_model_points must be >= 6");
  if (Status s = track::validate(o.gate); !s) return s;
  if (!(o.see_through_gap > 0)) return Status(StatusCode::InvalidArgument, "DepthTracker: see_through_gap must be > 0");
  if (o.threads < 0) return Status(StatusCode::InvalidArgument, "DepthTracker: threads must be >= 0");
  return Status::ok();
}

namespace detail {
/// The ICP of pyramid level l: projective association through that level's camera, the
/// distance gate and the kernel doubled per coarser level, the pixel gate halved.
template <typename Icp, typename Camera, typename Scalar = typename Camera::Scalar>
Icp make_level_icp(const Camera& level_camera, const TrackerOptions<Scalar>& options, int l) {
  const Scalar factor = Scalar(1 << l);
  typename Icp::Association::Options association;
  association.max_distance = options.max_distance * factor;
  typename Icp::Rejector rejector;
  rejector.template get<icp::NormalAngleRejector>().max_angle = double(options.max_normal_angle);
  ReprojectionRejector& reprojection = rejector.template get<ReprojectionRejector>();
  reprojection.max_pixel_shift = double(options.max_pixel_shift) / double(1 << l);
  reprojection.width = level_camera.width();
  const std::size_t pixels = static_cast<std::size_t>(level_camera.width()) * static_cast<std::size_t>(level_camera.height());
  reprojection.source_pixels.reserve(pixels);  // the model can cover at most every pixel
  icp::Options<Scalar> icp_options;
  icp_options.threads = options.threads;
  Icp icp(typename Icp::Association(level_camera, association), typename Icp::Kernel(options.kernel_threshold * factor),
          std::move(rejector), icp_options, typename Icp::Solver(options.solver[static_cast<std::size_t>(l)]));
  icp.reserve(pixels);
  return icp;
}

/// The pixel table of a level ICP's reprojection gate (filled with the source points).
template <typename Icp>
std::vector<std::int32_t>& source_pixels(Icp& icp) {
  return icp.rejector().template get<ReprojectionRejector>().source_pixels;
}

/// One pyramid level's ICP: the source points (with normals, and the pixels in the rejector)
/// aligned to the target already set, from T. True, and T written, when the Report is usable
/// and its fitness (inliers / valid source points) is at least `min_fitness`; else T is
/// unchanged. `iterations` accumulates.
template <typename Icp, typename Scalar>
bool align_level(Icp& icp, const std::vector<Vector3<Scalar>>& points, const std::vector<Vector3<Scalar>>& normals,
                 Isometry3<Scalar>& T, icp::Report<Scalar>& report, int& iterations, Scalar min_fitness = 0) {
  icp::CloudView<Scalar> source;
  source.points = geometry::make_view(points);
  source.normals = geometry::make_view(normals);
  const Isometry3<Scalar> T_start = T;
  icp.align(source, T, report);
  iterations += report.iterations;
  if (!report.usable()) return false;
  if (report.fitness < min_fitness) {
    T = T_start;
    return false;
  }
  return true;
}
}  // namespace detail

template <typename Scalar>
struct FrameReport {
  Status status = Status(StatusCode::EmptyInput, "no frame tracked");
  TrackingState state = TrackingState::Lost;
  Isometry3<Scalar> T_camera_object = Isometry3<Scalar>::Identity();  ///< the tracker's pose after this frame
  int iterations = 0;                                                 ///< ICP iterations over all levels
  std::size_t model_points = 0;  ///< model points used at level 0 (visible pixels; a grid of them above max_model_points)
  std::size_t inliers = 0;       ///< of which matched with a positive weight
  Scalar fitness = 0;            ///< inliers / model_points
  Scalar rmse = 0;               ///< inlier RMSE, metres
  Scalar conditioning = 0;       ///< smallest Jacobi-scaled eigenvalue of the information (0..6)
  Scalar step_rotation = 0;      ///< this frame's correction of the prediction, radians
  Scalar step_translation = 0;   ///< and metres (at the model's origin)
  Scalar see_through = 0;        ///< fraction of model points with the sensor's surface clearly behind them
  track::Reason reason = track::Reason::NotSolved;  ///< why the state (track/gate.hpp)
};

/// One pose hypothesis refined against a prepared frame (DepthTracker::refine_hypothesis).
template <typename Scalar>
struct HypothesisFit {
  Status status = Status(StatusCode::EmptyInput, "no hypothesis refined");
  Isometry3<Scalar> T_camera_object = Isometry3<Scalar>::Identity();  ///< the refined pose
  int level = 0;                                                      ///< the finest level aligned (the figures below are its)
  std::size_t model_points = 0;                                       ///< visible model points there
  Scalar fitness = 0;                                                 ///< inliers / model_points
  Scalar rmse = 0;                                                    ///< inlier RMSE, metres
  Scalar see_through = 0;  ///< fraction of model points with the sensor's surface clearly behind them
  int iterations = 0;      ///< ICP iterations over the levels
};

template <typename Camera_, template <typename> class Metric_ = icp::Symmetric>
class DepthTracker {
 public:
  using Camera = Camera_;
  using Scalar = typename Camera::Scalar;
  using Options = TrackerOptions<Scalar>;
  using Metric = Metric_<Scalar>;
  using Kernel = robust::Tukey<Scalar>;
  using Rejector = icp::Rejectors<icp::NormalAngleRejector, ReprojectionRejector>;
  using Icp = icp::Icp<Metric, icp::ProjectiveAssociation<Camera>, Kernel, solve::GaussNewton<Scalar>, Rejector>;
  static constexpr int kMaxLevels = Options::kMaxLevels;

  explicit DepthTracker(const Camera& camera, const Options& options = Options()) : camera_(camera), options_(options) {
    status_ = camera_.validate();
    if (status_) status_ = validate(options_);
    if (!status_) return;
    if (status_ = live_.configure(camera_, options_.pyramid); !status_) return;
    for (int l = 0; l < options_.pyramid.levels; ++l) {
      Level& L = levels_[static_cast<std::size_t>(l)];
      icps_.push_back(detail::make_level_icp<Icp>(live_.camera(l), options_, l));
      const std::size_t pixels =
          static_cast<std::size_t>(live_.camera(l).width()) * static_cast<std::size_t>(live_.camera(l).height());
      L.source_points.reserve(pixels);
      L.source_normals.reserve(pixels);
    }
  }

  /// Ok, or why the tracker cannot run (bad camera or options, no model, no pose).
  const Status& status() const { return status_; }
  const Options& options() const { return options_; }
  const Camera& camera() const { return camera_; }

  /// The model to track (its unit must be the depth's: metres). The mesh must outlive the
  /// tracker or the next set_model. InvalidArgument etc. from MeshView::validate.
  Status set_model(const render::MeshView<Scalar>& mesh) {
    if (Status s = construction_status(); !s) return s;
    if (Status s = mesh.validate(); !s) return s;
    mesh_ = mesh;
    has_model_ = true;
    return Status::ok();
  }

  /// The model set_model gave (empty before).
  const render::MeshView<Scalar>& model() const { return mesh_; }

  /// Starts (or restarts) tracking from T_camera_object; velocity is zeroed. NonFinite for a
  /// non-finite pose, BehindCamera when the model's origin is not in front of the camera.
  Status reset(const Isometry3<Scalar>& T_camera_object) {
    if (Status s = construction_status(); !s) return s;
    if (!T_camera_object.matrix().allFinite())
      return Status(StatusCode::NonFinite, "DepthTracker::reset: the pose is not finite");
    if (!(T_camera_object.translation().z() > Scalar(0)))
      return Status(StatusCode::BehindCamera, "DepthTracker::reset: the model is behind the camera");
    loop_.reset(T_camera_object);
    has_pose_ = true;
    return Status::ok();
  }

  /// The last good pose (what reset set, or the last Tracking/Uncertain frame's).
  const Isometry3<Scalar>& pose() const { return loop_.pose(); }

  /// Tracks one frame: `depth` in metres (0 or NaN = no measurement), the camera's size.
  /// Returns report.status: Ok when the frame was processed (whatever the state), else
  /// SizeMismatch / EmptyInput / InvalidArgument for a bad image, or the construction /
  /// model / pose error; the tracker's pose is then unchanged and report.state is Lost.
  Status track(const ImageView<const Scalar>& depth, FrameReport<Scalar>& report) { return track(depth, nullptr, report); }

  /// As above with the caller's own prediction of T_camera_object (e.g. from odometry or a 2D
  /// tracker) instead of constant velocity.
  Status track(const ImageView<const Scalar>& depth, const Isometry3<Scalar>& prediction, FrameReport<Scalar>& report) {
    return track(depth, &prediction, report);
  }

  /// Pose hypotheses (start from a window, re-acquisition): computes the live pyramid of
  /// `depth` (metres) within `region` (level-0 pixels; nullptr: the whole image) once, for
  /// refine_hypothesis. Neither changes the pose, velocity or state; track() computes its own.
  /// SizeMismatch / EmptyInput for a bad image, InvalidArgument without a model.
  Status prepare_hypotheses(const ImageView<const Scalar>& depth, const PixelBox* region = nullptr) {
    prepared_ = false;
    if (Status s = construction_status(); !s) return s;
    if (!has_model_) return Status(StatusCode::InvalidArgument, "DepthTracker: no model (call set_model)");
    if (Status s = live_.compute(depth, region); !s) return s;
    prepared_ = true;
    return Status::ok();
  }

  /// Aligns the model from T_camera_object to the prepared frame by the levels' ICP, coarsest
  /// to `finest_level` (a level with fewer than `min_points` visible model points is skipped),
  /// and reports the finest level's fit. InvalidArgument before prepare_hypotheses or for a
  /// level out of range, NonFinite / BehindCamera for such a pose, TooFewCorrespondences when
  /// the finest level sees too little of the model. Allocates nothing once a frame has sized
  /// the buffers (track() or an earlier hypothesis).
  Status refine_hypothesis(const Isometry3<Scalar>& T_camera_object, int finest_level, HypothesisFit<Scalar>& fit,
                           std::size_t min_points = 50) {
    fit = HypothesisFit<Scalar>{};
    fit.T_camera_object = T_camera_object;
    min_points = std::max<std::size_t>(min_points, 6);
    if (!prepared_) return fit.status = Status(StatusCode::InvalidArgument, "DepthTracker: no prepared frame");
    if (finest_level < 0 || finest_level >= options_.pyramid.levels)
      return fit.status = Status(StatusCode::InvalidArgument, "DepthTracker: the level is not in the pyramid");
    if (!T_camera_object.matrix().allFinite())
      return fit.status = Status(StatusCode::NonFinite, "DepthTracker: the hypothesis is not finite");
    if (!(T_camera_object.translation().z() > Scalar(0)))
      return fit.status = Status(StatusCode::BehindCamera, "DepthTracker: the hypothesis is behind the camera");
    const Isometry3<Scalar> T = se3::normalized(T_camera_object);
    Isometry3<Scalar> T_live_ref = Isometry3<Scalar>::Identity();
    for (int l = options_.pyramid.levels - 1; l >= finest_level; --l) {
      if (Status s = model_source(l, T); !s) return fit.status = s;
      Level& L = levels_[static_cast<std::size_t>(l)];
      if (L.source_points.size() < min_points) {
        if (l > finest_level) continue;
        return fit.status = Status(StatusCode::TooFewCorrespondences, "DepthTracker: too little of the hypothesis is visible");
      }
      Icp& icp = icps_[static_cast<std::size_t>(l)];
      if (Status s = icp.set_target(live_.cloud(l)); !s) return fit.status = s;
      const bool aligned =
          detail::align_level(icp, L.source_points, L.source_normals, T_live_ref, icp_report_, fit.iterations, Scalar(0));
      if (l == finest_level && !aligned) return fit.status = icp_report_.status;
    }
    const Level& fine = levels_[static_cast<std::size_t>(finest_level)];
    fit.level = finest_level;
    fit.model_points = fine.source_points.size();
    fit.fitness = Scalar(icp_report_.inliers) / Scalar(fit.model_points);
    fit.rmse = icp_report_.inlier_rmse;
    fit.see_through = see_through_fraction(fine, T_live_ref);
    fit.T_camera_object = se3::normalized(Isometry3<Scalar>(T_live_ref * T));
    return fit.status = Status::ok();
  }

  /// The level-l maps of the last frame (for overlays and tests): live vertices / normals and
  /// the model render at the prediction.
  const Image<Vector3<Scalar>>& live_vertices(int level = 0) const { return live_.vertices(level); }
  const Image<Vector3<Scalar>>& live_normals(int level = 0) const { return live_.normals(level); }
  const render::RenderMaps<Scalar>& model_render(int level = 0) const { return levels_[static_cast<std::size_t>(level)].render; }
  const Image<Scalar>& filtered_depth() const { return live_.depth(0); }

 private:
  struct Level {  ///< the model side of one pyramid level (the live side is live_)
    render::RenderMaps<Scalar> render;
    std::vector<Vector3<Scalar>> source_points;
    std::vector<Vector3<Scalar>> source_normals;  ///< (their pixels are in the level ICP's reprojection gate)
  };

  Status construction_status() const { return status_; }

  /// The frame loop (track/frame_loop.hpp) with this tracker's correction: the model rendered
  /// at the prediction, the live pyramid within its reach, ICP coarse to fine.
  Status track(const ImageView<const Scalar>& depth, const Isometry3<Scalar>* prediction, FrameReport<Scalar>& report) {
    report = FrameReport<Scalar>{};
    report.T_camera_object = loop_.pose();
    if (Status s = check_frame(depth, prediction); !s) return refuse(s, report);
    const auto correct = [&](const Isometry3<Scalar>& T_pred, track::Correction<Scalar>& c) {
      return correct_frame(depth, T_pred, c, report);
    };
    const auto judge = [&](const track::Correction<Scalar>&, const Isometry3<Scalar>&) {
      return gate_.judge({true, report.fitness, report.rmse, report.conditioning, report.see_through, report.step_rotation,
                          report.step_translation});
    };
    const auto learn = [](TrackingState, const Isometry3<Scalar>&) {};
    track::Verdict verdict;
    if (Status s = loop_.run(prediction, verdict, correct, judge, learn); !s) return refuse(s, report);
    report.state = verdict.state;
    report.reason = verdict.reason;
    report.T_camera_object = loop_.pose();
    // A processed frame is Ok even when Lost (the state says so); report.status keeps why.
    return Status::ok();
  }

  /// Steps 1-3 of a frame from T_pred; c.T = T_live_ref T_pred when level 0 aligned.
  Status correct_frame(const ImageView<const Scalar>& depth, const Isometry3<Scalar>& T_pred, track::Correction<Scalar>& c,
                       FrameReport<Scalar>& report) {
    // 1. The model rendered at the prediction, every level.
    for (int l = 0; l < options_.pyramid.levels; ++l)
      if (Status s = model_source(l, T_pred); !s) return s;

    // 2. The live pyramid, within the region the model can be in.
    const int W = camera_.width(), H = camera_.height();
    const PixelBox roi =
        options_.roi_margin < 0 ? PixelBox::whole(W, H) : levels_[0].render.bounds.dilated(options_.roi_margin, W, H);
    prepared_ = false;  // live_ now holds this frame's region only
    if (Status s = live_.compute(depth, &roi); !s) return s;

    // 3. ICP coarse to fine, and the fit's confidence.
    Isometry3<Scalar> T_live_ref = Isometry3<Scalar>::Identity();
    Status aligned = Status::ok();
    if (Status s = align_levels(T_live_ref, report, aligned); !s) return s;
    report.status = aligned;
    c.solved = aligned.is_ok();
    if (aligned) {
      measure_confidence(T_live_ref, T_pred, report);
      c.T = T_live_ref * T_pred;
    }
    return Status::ok();
  }

  static Status refuse(const Status& s, FrameReport<Scalar>& report) {
    report.status = s;
    report.state = TrackingState::Lost;
    return s;
  }

  Status check_frame(const ImageView<const Scalar>& depth, const Isometry3<Scalar>* prediction) const {
    if (Status s = construction_status(); !s) return s;
    if (!has_model_) return Status(StatusCode::InvalidArgument, "DepthTracker: no model (call set_model)");
    if (!has_pose_) return Status(StatusCode::InvalidArgument, "DepthTracker: no initial pose (call reset)");
    if (Status s = depth.validate(); !s) return s;
    if (depth.width() != camera_.width() || depth.height() != camera_.height())
      return Status(StatusCode::SizeMismatch, "DepthTracker: the depth image is not the camera's size");
    if (prediction && !prediction->matrix().allFinite())
      return Status(StatusCode::NonFinite, "DepthTracker: the prediction is not finite");
    return Status::ok();
  }

  /// ICP from the coarsest level to level 0, refining T_live_ref; `aligned` says whether level
  /// 0 gave a usable fit (a coarse level that cannot is skipped). The returned Status is a
  /// failure to set a level's target.
  Status align_levels(Isometry3<Scalar>& T_live_ref, FrameReport<Scalar>& report, Status& aligned) {
    for (int l = options_.pyramid.levels - 1; l >= 0; --l) {
      Level& L = levels_[static_cast<std::size_t>(l)];
      if (l == 0) report.model_points = L.source_points.size();
      if (L.source_points.size() <
          static_cast<std::size_t>(l == 0 ? options_.min_model_points : options_.min_coarse_model_points)) {
        if (l > 0) continue;  // a coarse level too small to help: the finer ones decide
        aligned = Status(StatusCode::TooFewCorrespondences, "DepthTracker: too little of the model is visible");
        return Status::ok();
      }
      Icp& icp = icps_[static_cast<std::size_t>(l)];
      if (Status s = icp.set_target(live_.cloud(l)); !s) return s;
      // A coarse level's fit is kept only when it holds on to the model (gate.min_fitness_tracking):
      // a level that slides off it would hand the finer ones a worse start than the prediction.
      const Scalar min_fitness = l > 0 ? options_.gate.min_fitness_tracking : Scalar(0);
      if (!detail::align_level(icp, L.source_points, L.source_normals, T_live_ref, icp_report_, report.iterations, min_fitness) &&
          l == 0)
        aligned = icp_report_.status;
    }
    return Status::ok();
  }

  /// The fit of level 0's ICP (icp_report_) and the correction's size, for the state.
  void measure_confidence(const Isometry3<Scalar>& T_live_ref, const Isometry3<Scalar>& T_pred,
                          FrameReport<Scalar>& report) const {
    const icp::Report<Scalar>& fine = icp_report_;
    report.inliers = static_cast<std::size_t>(fine.inliers);
    report.fitness = report.model_points ? Scalar(fine.inliers) / Scalar(report.model_points) : Scalar(0);
    report.rmse = fine.inlier_rmse;
    report.conditioning = fine.normalized_eigenvalues(0);
    // How far the correction moves the model's origin (not the camera's, which a rotation
    // about the model would swing by its distance).
    track::Evidence<Scalar> step;
    track::step_at(T_live_ref, Vector3<Scalar>(T_pred.translation()), step);
    report.step_rotation = step.step_rotation;
    report.step_translation = step.step_translation;
    report.see_through = see_through_fraction(levels_[0], T_live_ref);
  }

  /// Free-space check: the fraction of the visible model points (moved by T_live_ref) where the
  /// sensor measured a surface clearly *behind* the model (live depth > model depth +
  /// see_through_gap), i.e. it saw through where the model should be. An occluder only ever
  /// makes the live depth nearer, so this stays near 0 for a correct pose, occluded or not,
  /// and grows when the model has slid off the object onto its surroundings.
  Scalar see_through_fraction(const Level& L, const Isometry3<Scalar>& T_live_ref) const {
    std::size_t measured = 0, behind = 0;
    const Matrix3<Scalar> R = T_live_ref.linear();
    const Vector3<Scalar> t = T_live_ref.translation();
    for (const Vector3<Scalar>& p_ref : L.source_points) {
      const Vector3<Scalar> p = R * p_ref + t;
      Vector2<Scalar> pixel;
      if (!live_.camera(0).project(p, pixel)) continue;
      const Image<Scalar>& live_depth = live_.depth(0);
      const int u = std::min(static_cast<int>(pixel.x() + Scalar(0.5)), live_depth.width() - 1);
      const int v = std::min(static_cast<int>(pixel.y() + Scalar(0.5)), live_depth.height() - 1);
      const Scalar z = live_depth(u, v);
      if (!valid_depth(z)) continue;
      ++measured;
      behind += z > p.z() + options_.see_through_gap;
    }
    return measured ? Scalar(behind) / Scalar(measured) : Scalar(0);
  }

  /// Renders the model at T_pred with level l's pinhole and gathers its visible points.
  Status model_source(int l, const Isometry3<Scalar>& T_pred) {
    Level& L = levels_[static_cast<std::size_t>(l)];
    if (Status s = renderer_.render(mesh_, live_.camera(l).projection(), T_pred, L.render); !s) return s;
    std::vector<std::int32_t>& pixels = detail::source_pixels(icps_[static_cast<std::size_t>(l)]);
    L.source_points.clear();
    L.source_normals.clear();
    pixels.clear();
    const render::PixelBox& b = L.render.bounds;
    if (b.empty()) return Status::ok();
    const int W = L.render.depth.width();
    // Above max_model_points, every s-th pixel in x and y (s the smallest that fits).
    int stride = 1;
    if (options_.max_model_points > 0) {
      std::size_t visible = 0;
      for (int y = b.y0; y <= b.y1; ++y)
        for (int x = b.x0; x <= b.x1; ++x) visible += L.render.face(x, y) >= 0;
      while (visible > options_.max_model_points * std::size_t(stride * stride)) ++stride;
    }
    for (int y = b.y0; y <= b.y1; ++y) {
      if (y % stride != 0) continue;
      for (int x = b.x0; x <= b.x1; ++x) {
        if (x % stride != 0 || L.render.face(x, y) < 0) continue;
        L.source_points.push_back(L.render.vertex(x, y));
        L.source_normals.push_back(L.render.normal(x, y));
        pixels.push_back(y * W + x);
      }
    }
    return Status::ok();
  }

  Camera camera_;
  Options options_;
  Status status_ = Status::ok();
  LivePyramid<Camera> live_;
  std::array<Level, kMaxLevels> levels_{};
  std::vector<Icp> icps_;
  render::Renderer<Scalar> renderer_;
  render::MeshView<Scalar> mesh_{};
  bool has_model_ = false;
  bool has_pose_ = false;
  bool prepared_ = false;  ///< live_ holds a frame prepared for hypotheses
  track::FrameLoop<track::ConstantVelocity<Scalar>> loop_{
      track::ConstantVelocity<Scalar>(options_.motion)};  ///< the pose and its velocity
  track::ConfidenceGate<Scalar> gate_{options_.gate};
  icp::Report<Scalar> icp_report_;
};

/// One candidate's result in identify_models.
template <typename Scalar>
struct ModelScore {
  std::size_t model = 0;  ///< index into the candidates
  TrackingState state = TrackingState::Lost;
  Scalar fitness = 0;                                                 ///< matched fraction of the model's visible pixels
  Scalar rmse = 0;                                                    ///< inlier RMSE, metres
  Isometry3<Scalar> T_camera_object = Isometry3<Scalar>::Identity();  ///< the refined pose
};

/// S0's object identification: which of several reference models is the object at
/// T_camera_object in this depth frame? Each candidate is tracked on the frame from that pose
/// (set_model, reset, track) and `scores` is filled best first: by fitness, ties by RMSE.
/// The tracker is left with the best model at its refined pose, ready to track the next
/// frame. EmptyInput for no candidates; a candidate's bad mesh or a bad frame returns its Status
/// (scores cleared). `scores` allocates (this is a one-off step, not the tracking loop).
template <typename Tracker>
Status identify_models(Tracker& tracker, const render::MeshView<typename Tracker::Scalar>* models, std::size_t count,
                       const Isometry3<typename Tracker::Scalar>& T_camera_object,
                       const ImageView<const typename Tracker::Scalar>& depth,
                       std::vector<ModelScore<typename Tracker::Scalar>>& scores) {
  using Scalar = typename Tracker::Scalar;
  scores.clear();
  if (models == nullptr || count == 0) return Status(StatusCode::EmptyInput, "identify_models: no candidate models");
  FrameReport<Scalar> report;
  for (std::size_t i = 0; i < count; ++i) {
    Status s = tracker.set_model(models[i]);
    if (s) s = tracker.reset(T_camera_object);
    if (s) s = tracker.track(depth, report);
    if (!s) {
      scores.clear();
      return s;
    }
    scores.push_back(ModelScore<Scalar>{i, report.state, report.fitness, report.rmse, report.T_camera_object});
  }
  std::stable_sort(scores.begin(), scores.end(), [](const ModelScore<Scalar>& a, const ModelScore<Scalar>& b) {
    return a.fitness > b.fitness || (a.fitness == b.fitness && a.rmse < b.rmse);
  });
  const ModelScore<Scalar>& best = scores.front();
  tracker.set_model(models[best.model]);
  tracker.reset(best.state == TrackingState::Lost ? T_camera_object : best.T_camera_object);
  return Status::ok();
}

}  // namespace depth
}  // namespace posekit
