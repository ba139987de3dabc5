// track_rgbd: track a rigid object through an RGB-D sequence with posekit's joint tracker
// (track/tracker.hpp): the edges of the colour camera (edge/modality.hpp), the dense depth of a
// depth camera that may be another camera with distortion (depth/dense.hpp) and the texture of
// the colour camera (edge/texture_modality.hpp), any subset of them, in one robust solve.
//
//   track_rgbd --model teabox.cao --color color/%04d_L.jpg --intrinsics "700 700 319.5 239.5"
//       --depth depth/depth_%04d.png --depth-scale 0.0001 --depth-intrinsics "600 600 319.5 239.5"
//       --depth-M-color depth_M_color.txt --init cMo_0001.txt --first 1 --last 49
//       --modalities edges,depth --poses poses.txt [--csv frames.csv] [--overlay DIR] [--every K]
//
// Poses (--init, --poses) are the colour camera's cMo (object to camera, metres). Without
// --depth-intrinsics the depth is registered to the colour image (same camera, same size);
// with it, the depth camera is its own (--depth-distortion, --inverse-distortion) at
// --depth-M-color (X_depth = M X_colour; default the identity). metres = depth-scale * raw +
// depth-offset (raw > 0; 0 is no measurement).
//
// --poses writes "frame tx ty tz qx qy qz qw" per frame. --csv writes per frame: frame, ms,
// state, reason, iterations, conditioning, step_deg, step_mm, then for each modality given:
// its points (edges: control points; depth: samples; texture: keyframe points), fitness,
// residual and scale (edges px, depth mm, texture grey levels), state and reason by its own
// gate. --overlay writes PNGs of the colour frame with the visible model edges at the tracked
// pose in the state's colour (green Tracking, yellow Uncertain, red Lost) and each cue's
// matches in its own colour: edges blue, depth samples (or the projective cue's model points)
// cyan, the dense cue's contour sites magenta, texture points orange. --depth-cue picks the depth modality: dense (depth pixels held
// to the model's faces, as ViSP's dense depth) or projective (the model's surface associated
// with the bilateral-filtered live vertex map, coarse to fine, as DepthTracker). Each cue is
// weighed by its robust scale; --edge-noise / --depth-noise / --texture-noise give one a fixed
// noise instead (track/tracker.hpp), and --visp-units weighs as ViSP's vpMbGenericTracker
// does: the edges at 1 px, the depth at 1 / fx metres of the colour camera.
// --redetect (OpenCV's ORB; io/redetect.hpp) learns keyframes of the colour frames at Tracking
// poses and re-initialises the tracker on a frame it is not confident on from the frame's
// features matched to them; the CSV then adds keyframes, redetect (none, failed, confirmed, rejected, reinitialised) and inliers.
// --blank-frames replaces the listed frames (colour and depth) by empty ones. --motion kalman
// predicts with the Kalman filter on SE(3) (filter/kalman_se3.hpp) measured with the solve's
// covariance, a frame beyond its gate predicting; the CSV adds its d2 and whether it accepted.
// --particles N runs a particle filter with the cues' likelihoods before the tracker
// (ParticleStage below; --recursions, --refine): the CSV adds ess, evidence, confidence, the
// filter's state and reason and the particles refined, the overlays the particles' origins.
// POSE: a ViSP .pos (tx ty tz theta-u), a 4x4 JSON or 16-number text file, or
// "tx ty tz qx qy qz qw". Exit 0 on success, 1 for a file or data error (the message names the
// file), 2 for a usage error.

#include <posekit/depth/dense.hpp>
#include <posekit/depth/projective.hpp>
#include <posekit/edge/modality.hpp>
#include <posekit/edge/texture_modality.hpp>
#include <posekit/edge/tracker.hpp>
#include <posekit/filter/depth_likelihood.hpp>
#include <posekit/filter/edge_likelihood.hpp>
#include <posekit/filter/joint_likelihood.hpp>
#include <posekit/filter/kalman_se3.hpp>
#include <posekit/filter/particle_tracker.hpp>
#include <posekit/track/tracker.hpp>

#include "io/cli.hpp"
#include "io/cao_io.hpp"
#include "io/mesh_io.hpp"
#include "io/overlay.hpp"
#include "io/particle_csv.hpp"
#include "io/redetect.hpp"
#include "io/rgbd_io.hpp"

#include <CLI/CLI.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace {

using Scalar = float;
using Pose = posekit::Isometry3<double>;
using ColorCamera = posekit::camera::PinholeCamera<Scalar>;
using Iso = posekit::Isometry3<Scalar>;

int fail(const std::string& message) {
  std::fprintf(stderr, "track_rgbd: %s\n", message.c_str());
  return 1;
}

int usage(const std::string& message) {
  std::fprintf(stderr, "track_rgbd: %s (see --help)\n", message.c_str());
  return 2;
}

/// --motion: constant velocity or the Kalman filter on SE(3) (filter/kalman_se3.hpp, measured
/// with the solve's own covariance), chosen at run time so the tracker is one type.
struct SwitchedMotion {
  using Scalar = ::Scalar;
  bool kalman = false;
  posekit::track::ConstantVelocity<Scalar> constant;
  posekit::filter::KalmanMotion<Scalar> filter;

  void reset(const Iso& T) { kalman ? filter.reset(T) : constant.reset(T); }
  Iso motion() const { return kalman ? filter.motion() : constant.motion(); }
  Iso predict() const { return kalman ? filter.predict() : constant.predict(); }
  void accept(const Iso& T) { kalman ? filter.accept(T) : constant.accept(T); }
  void accept(const Iso& T, const posekit::Matrix6<Scalar>& information) {
    kalman ? filter.accept(T, information) : constant.accept(T);
  }
  void lose() { kalman ? filter.lose() : constant.lose(); }
  const Iso& pose() const { return kalman ? filter.pose() : constant.pose(); }
};

template <typename M, typename Frame>
auto learn_of(M& m, posekit::TrackingState s, const Frame& f, const Iso& T, int) -> decltype(m.learn(s, f, T), void()) {
  m.learn(s, f, T);
}
template <typename M, typename Frame>
void learn_of(M&, posekit::TrackingState, const Frame&, const Iso&, long) {}
template <typename M>
auto reset_of(M& m, const Iso& T, int) -> decltype(m.reset(T), void()) {
  m.reset(T);
}
template <typename M>
void reset_of(M&, const Iso&, long) {}
template <typename M>
auto min_rounds_of(const M& m, int) -> decltype(int(m.min_rounds())) {
  return m.min_rounds();
}
template <typename M>
int min_rounds_of(const M&, long) {
  return 1;
}

/// A modality switched on or off at run time: off, it prepares nothing and has no data, so one
/// Tracker type serves every subset of --modalities.
template <typename M>
struct Switched {
  using Scalar = typename M::Scalar;
  M m;
  bool on = true;

  template <typename Frame>
  posekit::Status prepare(const Frame& frame, const Iso& T, int round) {
    return on ? m.prepare(frame, T, round) : posekit::Status::ok();
  }
  bool active() const { return on && m.active(); }
  posekit::Result<Scalar> update_scale(const Iso& T) { return m.update_scale(T); }
  template <typename Accumulator>
  posekit::Status linearize(const Iso& T, Accumulator& ne) {
    return m.linearize(T, ne);
  }
  posekit::track::Evidence<Scalar> evidence(const Iso& T) { return m.evidence(T); }
  Scalar weight() const { return m.weight(); }
  Scalar noise() const { return posekit::track::noise_of(m); }
  const posekit::track::GateOptions<Scalar>& gate() const { return m.gate(); }
  template <typename Frame>
  void learn(posekit::TrackingState state, const Frame& frame, const Iso& T) {
    if (on) learn_of(m, state, frame, T, 0);
  }
  void reset(const Iso& T) { reset_of(m, T, 0); }
  int min_rounds() const { return on ? min_rounds_of(m, 0) : 1; }
};

struct Settings {
  std::string model_path, color_pattern, depth_pattern, poses_path, csv_path, overlay_dir;
  float depth_scale = 0.001f, depth_offset = 0.0f, texture_weight = 0.05f, edge_weight = 1.0f;
  float edge_noise = 0.0f, depth_noise = 0.0f, texture_noise = 0.0f;  ///< px, metres, grey levels (0: the robust scale)
  float face_angle = 90.0f, appear_angle = 90.0f, edge_step = 6.0f, threshold = 8.0f;  ///< the edge cue's (degrees, px)
  int range = 8, visibility_scale = 2, hypotheses = posekit::edge::kMaxHypotheses;
  int first = 0, last = -1, every = 10, step = 2, rounds = 2, depth_levels = 2;
  posekit_examples::RoundTolerances round_tolerances;
  bool edges = false, depth = false, texture = false, no_velocity = false, no_contour = false;
  bool kalman = false;                            ///< --motion kalman
  bool redetect = false;                          ///< --redetect (needs --color)
  posekit_examples::FrameRanges blank;            ///< --blank-frames
  bool projective = false;                        ///< --depth-cue projective (else dense)
  int particles = 0, recursions = 3, refine = 3;  ///< --particles (0: no filter), --recursions, --refine
  Pose T_init = Pose::Identity();                 ///< --init: the colour camera's cMo
  Pose T_depth_color = Pose::Identity();          ///< --depth-M-color
  posekit::camera::Pinhole<Scalar> color;
  posekit::render::Mesh<Scalar> mesh;
  std::vector<posekit::edge::ModelLine<Scalar>> free_lines;
};

/// Frame k: the grey colour image (when a cue or the overlay reads it) and the depth in
/// metres (when the depth cue is on). Sizes are checked against the cameras.
bool read_frame(const Settings& s, int depth_width, int depth_height, int k, posekit::Image<std::uint8_t>& grey,
                posekit::Image<Scalar>& depth, std::string& error) {
  if (!s.color_pattern.empty()) {
    const std::string path = posekit_examples::format_frame(s.color_pattern, k);
    if (!posekit_examples::read_grey(path, grey, error)) return false;
    if (grey.width() != s.color.width || grey.height() != s.color.height) {
      error = path + ": " + std::to_string(grey.width()) + "x" + std::to_string(grey.height()) + ", not the first frame's " +
              std::to_string(s.color.width) + "x" + std::to_string(s.color.height);
      return false;
    }
  }
  if (!s.depth) return true;
  const std::string path = posekit_examples::format_frame(s.depth_pattern, k);
  if (!posekit_examples::read_depth(path, s.depth_scale, depth, error, s.depth_offset)) return false;
  if (depth.width() != depth_width || depth.height() != depth_height) {
    error = path + ": " + std::to_string(depth.width()) + "x" + std::to_string(depth.height()) + ", not the depth camera's " +
            std::to_string(depth_width) + "x" + std::to_string(depth_height);
    return false;
  }
  return true;
}

/// The per-modality CSV columns: points, fitness, residual, scale, state, reason.
template <typename Scalar_>
void csv_modality(std::ostringstream& row, std::size_t points, const posekit::track::ModalityReport<Scalar_>& r, double unit) {
  char cell[160];
  if (!r.active) {
    std::snprintf(cell, sizeof cell, ",%zu,,,,,%s", points, r.status.message());
  } else {
    std::snprintf(cell, sizeof cell, ",%zu,%.4f,%.4f,%.4f,%s,%s", points, double(r.evidence.fitness),
                  double(r.evidence.residual) * unit, double(r.scale) * unit, posekit::to_string(r.verdict.state),
                  posekit::track::to_string(r.verdict.reason));
  }
  row << cell;
}

template <typename Tracker, typename EdgesM, typename DepthM, typename TextureM, typename IcpM>
void draw_overlay(posekit_examples::Canvas& canvas, posekit_examples::ModelOutline<Scalar>& outline, const Settings& s,
                  const Tracker&, const EdgesM& edges, const DepthM& depth, const TextureM& texture, const IcpM& icp,
                  const Iso& T, posekit::TrackingState state) {
  outline.draw(canvas, s.mesh.view(), s.color, T, posekit_examples::state_colour(state));
  const ColorCamera camera(s.color);
  const posekit_examples::Rgb cyan{0, 220, 230};
  if (s.depth && !s.projective) {
    const auto& samples = depth.sample_points();
    for (std::size_t i = 0; i < samples.size(); i += 3) {
      posekit::Vector2<Scalar> q;
      if (camera.project(samples[i].point, q)) canvas.put(q, cyan);
    }
    for (const auto& c : depth.contour_sites()) {  // the contour rows' sites, at the tracked pose
      posekit::Vector2<Scalar> q;
      if (camera.project(posekit::Vector3<Scalar>(T * c.point), q)) canvas.put(q, {230, 0, 230}, 1);
    }
  }
  if (s.depth && s.projective) {
    const auto& points = icp.points_object();
    for (std::size_t i = 0; i < points.size(); i += 3) {
      posekit::Vector2<Scalar> q;
      if (camera.project(posekit::Vector3<Scalar>(T * points[i]), q)) canvas.put(q, cyan);
    }
  }
  if (s.texture)
    for (const auto& p : texture.keyframe_points()) {
      posekit::Vector2<Scalar> q;
      if (camera.project(posekit::Vector3<Scalar>(T * p.point_object), q)) canvas.put(q, {255, 140, 0}, 1);
    }
  if (s.edges)
    posekit_examples::draw_edge_matches(canvas, camera, edges.control_points(), edges.measurements(), T,
                                        edges.options().match_distance);
}

/// --particles: a particle filter (filter/particle_tracker.hpp) leads each frame with the
/// product of the cues that are on: the edge likelihood of the colour frame and the depth
/// likelihood of the depth frame (at depth_M_color); the joint tracker then starts from its
/// estimate (its prior). --refine K moves the K heaviest particles per recursion by an
/// EdgeTracker's search and IRLS on the colour frame (with the edges cue). A frame the filter
/// calls Lost keeps the filter's last pose and skips the tracker; a frame is Tracking when both
/// call it so, else Uncertain (the filter's pose unless the tracker's is Tracking); a pose the
/// tracker calls Tracking and the cues support better recentres the filter, and on a frame the
/// filter is still searching, the tracker is tried from the search's candidate.
template <typename DepthCamera>
class ParticleStage {
 public:
  using Edges = posekit::filter::EdgeLikelihood<ColorCamera>;
  using Depth = posekit::filter::DepthLikelihood<DepthCamera>;

  ParticleStage(const Settings& s, const ColorCamera& color, const DepthCamera& depth_camera)
      : likelihood_(Edges(color), Depth(depth_camera)), filter_(options(s)), refining_(color), s_(s) {}

  posekit::Status start() {
    if (posekit::Status st = filter_.status(); !st) return st;
    if (posekit::Status st = likelihood_.template part<0>().set_model(s_.mesh.view()); !st) return st;
    if (posekit::Status st = likelihood_.template part<1>().set_sensor_pose(s_.T_depth_color.cast<Scalar>()); !st) return st;
    if (posekit::Status st = refining_.set_model(s_.mesh.view(), s_.free_lines); !st) return st;
    if (posekit::Status st = likelihood_.set_weights({Scalar(s_.edges ? 1 : 0), Scalar(s_.depth ? 1 : 0)}); !st) return st;
    if (posekit::Status st = refining_.reset(s_.T_init.cast<Scalar>()); !st) return st;
    return filter_.reset(s_.T_init.cast<Scalar>());
  }

  /// The filter's frame, then the joint tracker's from its estimate; `report` is the frame's outcome.
  template <typename Tracker, typename Report>
  posekit::Status step(Tracker& tracker, const posekit::track::RgbdFrame<Scalar>& frame, Report& report) {
    last_ = posekit::filter::ParticleFrameReport<Scalar>();
    const Iso T_ref = filter_.reference_pose();
    bool prepared = true;
    if (s_.edges) prepared = prepared && likelihood_.template part<0>().prepare(frame.grey, T_ref);
    if (s_.depth) prepared = prepared && likelihood_.template part<1>().prepare(frame.depth, s_.mesh.view(), T_ref);
    if (prepared) {
      const bool refine = s_.refine > 0 && s_.edges && refining_.prepare_hypotheses(frame.grey);
      posekit::filter::EdgeRefiner<posekit::edge::EdgeTracker<ColorCamera>> refiner{&refining_, frame.grey, 2, Scalar(0.3)};
      last_ = filter_.track(likelihood_, refine ? &refiner : nullptr);
    }
    if (prepared && last_.status && last_.reason == posekit::filter::ParticleReason::NotReacquired &&
        confirm(tracker, frame, report)) {  // the search's candidate, confirmed by the joint tracker
      last_.state = posekit::TrackingState::Uncertain;
      last_.reason = posekit::filter::ParticleReason::Reacquired;
      report.state = posekit::TrackingState::Uncertain;
      return posekit::Status::ok();
    }
    if (!prepared || !last_.status || last_.state == posekit::TrackingState::Lost) {
      report = Report();
      report.status = posekit::Status::ok();
      report.T_camera_object = filter_.reference_pose();
      return posekit::Status::ok();
    }
    if (posekit::Status st = tracker.track(frame, report, &last_.T_camera_object); !st) return st;
    report.state = posekit::filter::merge_refined(filter_, likelihood_, last_, report.state, report.T_camera_object);
    return posekit::Status::ok();
  }

  const posekit::filter::ParticleFrameReport<Scalar>& last() const { return last_; }
  const posekit::filter::PoseParticleFilter<Scalar>& filter() const { return filter_.filter(); }

 private:
  /// A searching frame: the joint tracker run from the search's candidate; true (the filter
  /// recentred there, `report` the tracker's) when it calls the result Tracking and the cues
  /// there reach the filter's re-acquisition evidence.
  template <typename Tracker, typename Report>
  bool confirm(Tracker& tracker, const posekit::track::RgbdFrame<Scalar>& frame, Report& report) {
    return tracker.track(frame, report, &last_.T_candidate) &&
           posekit::filter::confirm_candidate(filter_, likelihood_, last_, report.state, report.T_camera_object);
  }

  static posekit::filter::ParticleTrackerOptions<Scalar> options(const Settings& s) {
    return posekit::filter::video_options<Scalar>(std::size_t(std::max(1, s.particles)), s.recursions,
                                                  std::size_t(std::max(0, s.refine)));
  }
  posekit::filter::JointLikelihood<Edges, Depth> likelihood_;
  posekit::filter::ParticleTracker<Scalar> filter_;
  posekit::edge::EdgeTracker<ColorCamera> refining_;
  const Settings& s_;
  posekit::filter::ParticleFrameReport<Scalar> last_;
};

template <typename DepthCamera>
int run(const Settings& s, const DepthCamera& depth_camera) {
  using Edges = Switched<posekit::edge::EdgeModality<ColorCamera>>;
  using Depth = Switched<posekit::depth::DenseDepth<DepthCamera>>;
  using Texture = Switched<posekit::edge::TextureModality<ColorCamera>>;
  using Icp = Switched<posekit::depth::ProjectiveDepth<DepthCamera>>;
  using Tracker = posekit::track::Tracker<SwitchedMotion, Edges, Depth, Texture, Icp>;

  const ColorCamera color(s.color);
  posekit::depth::DenseDepthOptions<Scalar> depth_options;
  depth_options.step = s.step;
  depth_options.contour = !s.no_contour;
  depth_options.noise = s.depth_noise;
  posekit::edge::TextureModalityOptions<Scalar> texture_options;
  texture_options.texture.weight = s.texture_weight;
  texture_options.noise = s.texture_noise;
  posekit::edge::EdgeModalityOptions<Scalar> edge_options;
  const float deg = float(posekit::kPi) / 180.0f;
  edge_options.model.max_face_angle = std::min(s.face_angle * deg, 1.5707964f);
  edge_options.model.appear_face_angle = std::min(std::min(s.appear_angle, s.face_angle) * deg, 1.5707964f);
  edge_options.points.step = s.edge_step;
  edge_options.search.range = s.range;
  edge_options.search.threshold = s.threshold;
  edge_options.search.max_hypotheses = s.hypotheses;
  edge_options.visibility_scale = s.visibility_scale;
  edge_options.weight = s.edge_weight;
  edge_options.noise = s.edge_noise;
  Edges edges{posekit::edge::EdgeModality<ColorCamera>(color, edge_options), s.edges};
  Depth depth{posekit::depth::DenseDepth<DepthCamera>(depth_camera, s.T_depth_color.cast<Scalar>(), depth_options),
              s.depth && !s.projective};
  posekit::depth::ProjectiveDepthOptions<Scalar> icp_options;
  icp_options.pyramid.levels = s.depth_levels;
  icp_options.noise = s.depth_noise;
  Icp icp{posekit::depth::ProjectiveDepth<DepthCamera>(depth_camera, s.T_depth_color.cast<Scalar>(), icp_options),
          s.depth && s.projective};
  Texture texture{posekit::edge::TextureModality<ColorCamera>(color, texture_options), s.texture};
  const char* names[3] = {"edges", "depth", "texture"};
  const posekit::Status built[3] = {edges.m.status() ? edges.m.set_model(s.mesh.view(), s.free_lines) : edges.m.status(),
                                    depth.m.status() ? depth.m.set_model(s.mesh.view()) : depth.m.status(),
                                    texture.m.status() ? texture.m.set_model(s.mesh.view()) : texture.m.status()};
  if (posekit::Status st = icp.m.status() ? icp.m.set_model(s.mesh.view()) : icp.m.status(); !st)
    return fail(s.model_path + " (depth): " + st.message());
  for (int i = 0; i < 3; ++i)
    if (!built[i]) return fail(s.model_path + " (" + names[i] + "): " + built[i].message());

  typename Tracker::Options options;
  options.rounds = s.rounds;
  s.round_tolerances.apply(options);
  SwitchedMotion motion;
  motion.kalman = s.kalman;
  motion.constant = posekit::track::ConstantVelocity<Scalar>(posekit::track::ConstantVelocity<Scalar>::Options{!s.no_velocity});
  Tracker tracker(std::make_tuple(edges, depth, texture, icp), options, motion);
  posekit::Vector3<Scalar> lo = s.mesh.vertices.front(), hi = lo;
  for (const auto& v : s.mesh.vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  tracker.set_pivot((lo + hi) / 2);
  if (posekit::Status st = tracker.reset(s.T_init.cast<Scalar>()); !st) return fail("--init: " + std::string(st.message()));
  ParticleStage<DepthCamera> particles(s, color, depth_camera);
  if (s.particles > 0)
    if (posekit::Status st = particles.start(); !st) return fail("--particles: " + std::string(st.message()));

  std::ofstream poses(s.poses_path);
  if (!poses) return fail(s.poses_path + ": cannot write");
  std::ofstream csv;
  if (!s.csv_path.empty()) {
    csv.open(s.csv_path);
    if (!csv) return fail(s.csv_path + ": cannot write");
    csv << "frame,ms,state,reason,iterations,conditioning,step_deg,step_mm";
    const bool on[3] = {s.edges, s.depth, s.texture};
    const char* units[3] = {"px", "mm", "grey"};
    for (int i = 0; i < 3; ++i)
      if (on[i])
        csv << "," << names[i] << "_points," << names[i] << "_fitness," << names[i] << "_residual_" << units[i] << "," << names[i]
            << "_scale_" << units[i] << "," << names[i] << "_state," << names[i] << "_reason";
    csv << (s.redetect ? ",keyframes,redetect,inliers" : "") << (s.kalman ? ",kalman_d2,kalman_accepted" : "")
        << (s.particles > 0 ? posekit_examples::kParticleColumns : "") << "\n";
  }
  posekit_examples::ModelOutline<Scalar> outline;
  posekit_examples::Canvas canvas;
  if (!s.overlay_dir.empty()) {
    if (posekit::Status st = outline.build(s.mesh.view()); !st) return fail(s.model_path + ": " + st.message());
  }
  posekit::Image<std::uint8_t> grey;
  posekit::Image<Scalar> depth_image;
  typename Tracker::Report report;
  std::vector<double> ms;
  int counts[3] = {0, 0, 0}, frames = 0, redetections = 0;
  std::string error;
  const auto& dp = depth_camera.projection();
  posekit_examples::Redetector<ColorCamera> redetector(color, s.mesh.view());
  if (s.redetect && !redetector.status()) return fail(s.model_path + ": " + redetector.status().message());
  posekit::pose::Redetection<Scalar> found;
  posekit_examples::Redetect outcome = posekit_examples::Redetect::off;
  for (int k = s.first; s.last < 0 || k <= s.last; ++k) {
    const std::string key_path = posekit_examples::format_frame(s.color_pattern.empty() ? s.depth_pattern : s.color_pattern, k);
    if (s.last < 0 && k > s.first && !std::ifstream(key_path)) break;  // the end of an open-ended sequence
    if (!read_frame(s, dp.width, dp.height, k, grey, depth_image, error)) return fail(error);
    if (s.blank.contains(k)) {
      grey.fill(0);
      depth_image.fill(0);
    }
    posekit::track::RgbdFrame<Scalar> frame;
    if (!s.color_pattern.empty()) frame.grey = posekit::ImageView<const std::uint8_t>(grey.view());
    if (s.depth) frame.depth = posekit::ImageView<const Scalar>(depth_image.view());
    const auto t0 = std::chrono::steady_clock::now();
    const posekit::Status st = s.particles > 0
                                   ? particles.step(tracker, frame, report)
                                   : posekit_examples::track_with_redetection(
                                         tracker, frame, grey, s.redetect ? &redetector : nullptr, report, found, outcome);
    const double t_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    if (!st) return fail(key_path + ": " + st.message());
    ms.push_back(t_ms);
    if (outcome == posekit_examples::Redetect::reinitialised) ++redetections;
    ++counts[static_cast<int>(report.state)];
    ++frames;
    poses << posekit_examples::pose_line(k, report.T_camera_object.template cast<double>()) << "\n";
    if (csv.is_open()) {
      std::ostringstream row;
      char head[192];
      std::snprintf(head, sizeof head, "%d,%.3f,%s,%s,%d,%.4f,%.3f,%.2f", k, t_ms, posekit::to_string(report.state),
                    posekit::track::to_string(report.reason), report.iterations, double(report.conditioning),
                    double(report.step_rotation) * 180 / posekit::kPi, double(report.step_translation) * 1000);
      row << head;
      if (s.edges) csv_modality(row, tracker.template modality<0>().m.control_points().size(), report.modalities[0], 1.0);
      if (s.depth && !s.projective) csv_modality(row, tracker.template modality<1>().m.samples(), report.modalities[1], 1000.0);
      if (s.depth && s.projective)
        csv_modality(row, tracker.template modality<3>().m.model_points(), report.modalities[3], 1000.0);
      if (s.texture) csv_modality(row, tracker.template modality<2>().m.keyframe_points().size(), report.modalities[2], 1.0);
      if (s.redetect) row << "," << redetector.keyframes() << "," << posekit_examples::to_string(outcome) << "," << found.inliers;
      if (s.kalman) {
        const auto& u = tracker.motion().filter.last_update();
        row << "," << u.d2 << "," << (u.accepted ? 1 : 0);
      }
      if (s.particles > 0) row << posekit_examples::particle_cells(particles.last());
      csv << row.str() << "\n";
    }
    if (!s.overlay_dir.empty() && (k - s.first) % s.every == 0) {
      canvas.from_grey(grey);
      draw_overlay(canvas, outline, s, tracker, tracker.template modality<0>().m, tracker.template modality<1>().m,
                   tracker.template modality<2>().m, tracker.template modality<3>().m, report.T_camera_object, report.state);
      if (s.particles > 0) posekit_examples::draw_particles(canvas, ColorCamera(s.color), particles.filter());
      char name[64];
      std::snprintf(name, sizeof name, "/rgbd_%04d.png", k);
      if (!canvas.write_png(s.overlay_dir + name))
        return fail(s.overlay_dir + name + ": cannot write (does the directory exist?)");
    }
    if (frames % 50 == 0) std::fprintf(stderr, "track_rgbd: frame %d, %s, %.2f ms\n", k, posekit::to_string(report.state), t_ms);
  }
  if (frames == 0) return fail(posekit_examples::format_frame(s.color_pattern, s.first) + ": no frames");
  std::sort(ms.begin(), ms.end());
  std::printf("%d frames: Tracking %d, Uncertain %d, Lost %d; median %.2f ms per frame (one thread)\n", frames, counts[0],
              counts[1], counts[2], ms[ms.size() / 2]);
  if (s.redetect) std::printf("redetect: %d frame(s) re-initialised, %zu keyframe(s)\n", redetections, redetector.keyframes());
  std::printf("poses in %s\n", s.poses_path.c_str());
  return 0;
}

bool ends_with(const std::string& s, const char* ext) {
  const std::size_t n = std::strlen(ext);
  return s.size() >= n && std::equal(s.end() - static_cast<std::ptrdiff_t>(n), s.end(), ext,
                                     [](char a, char b) { return std::tolower(static_cast<unsigned char>(a)) == b; });
}

/// --modalities: a comma-separated subset of edges, depth, texture; false for another word.
bool parse_modalities(const std::string& text, Settings& s, std::string& bad) {
  std::istringstream in(text);
  std::string word;
  while (std::getline(in, word, ',')) {
    if (word == "edges")
      s.edges = true;
    else if (word == "depth")
      s.depth = true;
    else if (word == "texture")
      s.texture = true;
    else {
      bad = word;
      return false;
    }
  }
  return s.edges || s.depth || s.texture;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Track a rigid object (ViSP .cao, .obj or .ply model, metres) through an RGB-D sequence with posekit's "
      "joint tracker: edges, dense depth and texture in one robust solve"};
  Settings s;
  std::string modalities = "edges,depth", intrinsics, depth_intrinsics, distortion, depth_M_color, init;
  bool inverse_distortion = false, model_z_up = false;
  app.add_option("--model", s.model_path, "the object's model: .cao (ViSP), .obj or .ply, in metres")->required();
  app.add_option("--color", s.color_pattern, "colour frames: printf pattern of PNG/JPG, e.g. dir/%04d.png (edges, texture)");
  app.add_option("--depth", s.depth_pattern, "depth frames: printf pattern of 16-bit PNGs (depth)");
  app.add_option("--depth-scale", s.depth_scale, "metres per raw depth unit (0.001 for millimetres)")
      ->check(posekit_examples::positive());
  app.add_option("--depth-offset", s.depth_offset, "metres added to every measured depth pixel after the scale");
  app.add_option("--intrinsics", intrinsics, "\"fx fy cx cy\" of the colour camera (the poses' camera)")->required();
  app.add_option("--depth-intrinsics", depth_intrinsics,
                 "\"fx fy cx cy\" of a separate depth camera (default: the depth is registered to the colour image)");
  app.add_option("--depth-distortion", distortion, "\"k1 k2 p1 p2 k3\": the depth camera's Brown-Conrady coefficients");
  app.add_flag("--inverse-distortion", inverse_distortion,
               "the coefficients map pixels to rays (inverse Brown-Conrady, RealSense)");
  app.add_option("--depth-M-color", depth_M_color, "X_depth = M X_colour (file or pose string); default the identity");
  app.add_option("--init", init, "the first frame's cMo: ViSP .pos, 4x4 JSON or text file, or \"tx ty tz qx qy qz qw\"")
      ->required();
  app.add_option("--first", s.first, "first frame index")->check(CLI::Range(0, 100000000));
  app.add_option("--last", s.last, "last frame index (inclusive; default: until a frame is missing)");
  app.add_option("--modalities", modalities, "comma-separated subset of edges, depth, texture (default edges,depth)");
  app.add_option("--poses", s.poses_path, "write one line per frame: frame tx ty tz qx qy qz qw (cMo)")->required();
  app.add_option("--csv", s.csv_path, "write per-frame and per-modality figures (CSV)");
  app.add_option("--overlay", s.overlay_dir, "write overlay PNGs into this directory (must exist; needs --color)");
  app.add_option("--every", s.every, "overlay every K frames")->check(CLI::Range(1, 100000));
  std::string depth_cue = "dense";
  app.add_option("--depth-cue", depth_cue,
                 "dense: depth pixels held to the model's faces (ViSP's dense depth); projective: the model's surface "
                 "associated with the filtered live vertex map, coarse to fine (DepthTracker's ICP)")
      ->check(CLI::IsMember({"dense", "projective"}));
  app.add_option("--depth-levels", s.depth_levels,
                 "pyramid levels of the projective cue: round r works on level levels - 1 - r (give --rounds >= levels)")
      ->check(CLI::Range(1, 4));
  app.add_option("--step", s.step, "depth sampling grid of the dense cue, depth pixels")->check(CLI::Range(1, 16));
  app.add_option("--rounds", s.rounds, "prepare-and-solve rounds per frame (each renders and searches again)")
      ->check(CLI::Range(1, 16));
  s.round_tolerances.add_to(app);
  app.add_option("--max-face-angle", s.face_angle,
                 "degrees: faces seen more obliquely lose their edges (ViSP's angle_disappear; 90: back-face test only)")
      ->check(CLI::Range(1.0f, 90.0f));
  app.add_option("--appear-face-angle", s.appear_angle,
                 "degrees: a hidden face's edges return only within this angle (ViSP's angle_appear)")
      ->check(CLI::Range(1.0f, 90.0f));
  app.add_option("--edge-step", s.edge_step, "pixels between the edge cue's control points")->check(CLI::Range(1.0f, 100.0f));
  app.add_option("--visibility-scale", s.visibility_scale,
                 "the edge cue's z-buffer (non-convex models) at 1 / this of the colour image's resolution")
      ->check(CLI::Range(1, 2));
  app.add_option("--range", s.range, "moving-edge search range, pixels either side")->check(CLI::Range(1, 48));
  app.add_option("--threshold", s.threshold, "minimum edge strength, grey levels per pixel")->check(CLI::Range(0.0f, 255.0f));
  app.add_option("--hypotheses", s.hypotheses, "edge hypotheses kept per control point (1: the nearest, RAPiD)")
      ->check(CLI::Range(1, posekit::edge::kMaxHypotheses));
  app.add_option("--texture-weight", s.texture_weight, "weight of the texture cue against the others")
      ->check(CLI::Range(0.0, 100.0));
  app.add_option("--edge-weight", s.edge_weight, "weight of the edge cue against the others")->check(CLI::Range(0.0, 1000.0));
  auto* edge_noise =
      app.add_option("--edge-noise", s.edge_noise, "pixels: weigh the edge cue by this fixed noise instead of its robust scale")
          ->check(CLI::Range(0.0, 1000.0));
  auto* depth_noise = app.add_option("--depth-noise", s.depth_noise,
                                     "metres: weigh the depth cue by this fixed noise instead of its robust scale")
                          ->check(CLI::Range(0.0, 1.0));
  app.add_option("--texture-noise", s.texture_noise,
                 "grey levels: weigh the texture cue by this fixed noise instead of its robust scale")
      ->check(CLI::Range(0.0, 255.0));
  bool visp_units = false;
  app.add_flag("--visp-units", visp_units,
               "weigh edges and depth as ViSP's vpMbGenericTracker: 1 px of an edge against 1 / fx metres of depth (fx of the "
               "colour camera)")
      ->excludes(edge_noise)
      ->excludes(depth_noise);
  app.add_flag("--model-z-up", model_z_up, "poses refer to the Y-up mesh turned +90 deg about X (visp_rbt_rgbd_sequence)");
  app.add_flag("--no-velocity", s.no_velocity, "predict the last pose instead of constant velocity");
  app.add_flag("--no-depth-contour", s.no_contour, "the dense depth cue without its occluding-contour term");
  std::string motion_name = "constant";
  app.add_option("--motion", motion_name,
                 "the motion model: constant (velocity) or kalman (the Kalman filter on SE(3), measured with the solve's "
                 "covariance; a frame beyond its gate predicts)")
      ->check(CLI::IsMember({"constant", "kalman"}));
  app.add_flag("--redetect", s.redetect,
               "re-initialise a lost tracker from ORB features of the colour frame matched to keyframes (needs OpenCV, --color)");
  std::string blank_text;
  app.add_option("--blank-frames", blank_text, "frames to replace by black ones, e.g. \"21-30,40\" (tests re-initialisation)");
  app.add_option("--particles", s.particles,
                 "particles of a particle filter (edge and depth likelihoods of the cues on) that leads each frame (0: off)")
      ->check(CLI::Range(0, 100000));
  app.add_option("--recursions", s.recursions, "the filter's annealed recursions per frame")->check(CLI::Range(1, 20));
  app.add_option("--refine", s.refine,
                 "per recursion, the heaviest particles refined by an edge tracker's IRLS on the colour frame (0: none)")
      ->check(CLI::Range(0, 1000));
  if (const int code = posekit_examples::parse(app, argc, argv); code >= 0) return code;

  s.projective = depth_cue == "projective";
  std::string bad;
  if (!parse_modalities(modalities, s, bad))
    return usage("--modalities \"" + modalities + "\": expected a comma-separated subset of edges, depth, texture" +
                 (bad.empty() ? std::string() : " (not \"" + bad + "\")"));
  if ((s.edges || s.texture) && s.color_pattern.empty()) return usage("--modalities " + modalities + " needs --color");
  if (s.depth && s.depth_pattern.empty()) return usage("--modalities " + modalities + " needs --depth");
  if (!s.overlay_dir.empty() && s.color_pattern.empty()) return usage("--overlay needs --color");
  s.kalman = motion_name == "kalman";
  if (s.kalman && s.no_velocity) return usage("--no-velocity is for --motion constant");
  if (s.redetect && s.color_pattern.empty()) return usage("--redetect needs --color");
  if (s.particles > 0 && (s.redetect || s.kalman))
    return usage("--particles cannot be combined with --redetect or --motion kalman");
  if (s.particles > 0 && !s.edges && !s.depth) return usage("--particles needs the edges or the depth modality");
  if (!blank_text.empty() && !posekit_examples::parse_frame_ranges(blank_text, s.blank))
    return usage("--blank-frames \"" + blank_text + "\": expected frame ranges such as \"21-30,40\"");
  if (s.redetect && !posekit_examples::OrbFeatures::available()) return fail(posekit_examples::no_orb_message());
  if (!s.color_pattern.empty() && !posekit_examples::valid_pattern(s.color_pattern))
    return usage("--color " + s.color_pattern + ": needs exactly one integer conversion such as %04d");
  if (!s.depth_pattern.empty() && !posekit_examples::valid_pattern(s.depth_pattern))
    return usage("--depth " + s.depth_pattern + ": needs exactly one integer conversion such as %04d");
  if (inverse_distortion && distortion.empty()) return usage("--inverse-distortion needs --depth-distortion");
  if (depth_intrinsics.empty() && (!distortion.empty() || !depth_M_color.empty()))
    return usage("--depth-distortion and --depth-M-color describe a separate depth camera: give --depth-intrinsics too");

  float fx = 0, fy = 0, cx = 0, cy = 0;
  if (!posekit_examples::parse_intrinsics(intrinsics, fx, fy, cx, cy))
    return usage("--intrinsics \"" + intrinsics + "\": expected \"fx fy cx cy\" with fx, fy > 0");
  float dfx = fx, dfy = fy, dcx = cx, dcy = cy;
  if (!depth_intrinsics.empty() && !posekit_examples::parse_intrinsics(depth_intrinsics, dfx, dfy, dcx, dcy))
    return usage("--depth-intrinsics \"" + depth_intrinsics + "\": expected \"fx fy cx cy\" with fx, fy > 0");
  std::vector<float> k;
  if (!distortion.empty()) {
    std::istringstream in(distortion);
    float v = 0;
    while (in >> v) k.push_back(v);
    if (!in.eof() || k.size() != 5 || !std::all_of(k.begin(), k.end(), [](float c) { return std::isfinite(c); }))
      return usage("--depth-distortion \"" + distortion + "\": expected 5 finite numbers \"k1 k2 p1 p2 k3\"");
  }
  std::string error;
  if (ends_with(s.model_path, ".cao")) {
    if (!posekit_examples::read_cao(s.model_path, s.mesh, error, nullptr, &s.free_lines)) return fail(error);
  } else if (!posekit_examples::read_mesh(s.model_path, s.mesh, error)) {
    return fail(error);
  }
  if (model_z_up) posekit_examples::turn_y_up_to_z_up(s.mesh);
  if (!posekit_examples::parse_pose(init, s.T_init, error)) return fail("--init " + error);
  if (!depth_M_color.empty() && !posekit_examples::parse_pose(depth_M_color, s.T_depth_color, error))
    return fail("--depth-M-color " + error);

  // The cameras' sizes come from the first frames; a registered depth must be the colour's size.
  posekit::Image<std::uint8_t> grey;
  posekit::Image<Scalar> depth;
  int cw = 0, ch = 0, dw = 0, dh = 0;
  if (!s.color_pattern.empty()) {
    if (!posekit_examples::read_grey(posekit_examples::format_frame(s.color_pattern, s.first), grey, error)) return fail(error);
    cw = grey.width();
    ch = grey.height();
  }
  if (s.depth) {
    const std::string path = posekit_examples::format_frame(s.depth_pattern, s.first);
    if (!posekit_examples::read_depth(path, 1.0f, depth, error)) return fail(error);
    dw = depth.width();
    dh = depth.height();
    if (depth_intrinsics.empty() && cw > 0 && (dw != cw || dh != ch))
      return fail(path + ": " + std::to_string(dw) + "x" + std::to_string(dh) + " but the colour frame is " + std::to_string(cw) +
                  "x" + std::to_string(ch) + ": a registered depth must be the colour image's size (or give --depth-intrinsics)");
  }
  if (cw == 0) {  // depth alone, no colour frames: the poses' camera is the (registered) depth camera
    cw = dw;
    ch = dh;
  }
  if (dw == 0) {
    dw = cw;
    dh = ch;
  }
  s.color = posekit::camera::Pinhole<Scalar>(fx, fy, cx, cy, cw, ch);
  if (visp_units) {  // ViSP sums edge distances in normalised image coordinates and depth distances in metres
    s.edge_noise = 1.0f;
    s.depth_noise = 1.0f / float(fx);
  }
  const posekit::camera::Pinhole<Scalar> pinhole(dfx, dfy, dcx, dcy, dw, dh);
  if (k.empty()) return run(s, posekit::camera::PinholeCamera<Scalar>(pinhole));
  if (inverse_distortion)
    return run(s, posekit::camera::InverseBrownConradyCamera<Scalar>(
                      pinhole, posekit::camera::InverseBrownConrady<Scalar>(k[0], k[1], k[2], k[3], k[4])));
  return run(s, posekit::camera::BrownConradyCamera<Scalar>(pinhole,
                                                            posekit::camera::BrownConrady<Scalar>(k[0], k[1], k[2], k[3], k[4])));
}
