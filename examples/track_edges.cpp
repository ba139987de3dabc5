// track_edges: track a rigid object through a grey or colour video with posekit's edge tracker
// (edge/tracker.hpp: model edges, z-buffer hidden-edge removal, moving-edge search,
// multi-hypothesis Tukey IRLS), from an initial pose.
//
//   track_edges --model teabox.cao --frames frames/frame_%04d.png --first 0 --last 38
//       --intrinsics "839.2147 839.44555 325.66776 243.69727" --init teabox.0.pos --poses poses.txt
//       [--csv frames.csv] [--overlay DIR] [--every K] [--rapid] [--redetect] [--blank-frames 21-30]
//       [--particles N [--recursions R] [--refine K] [--rough-init]]
//
// --model: a ViSP .cao (faces, lines, cylinders, circles; load() includes), .obj or .ply, in
// metres. --poses writes "frame tx ty tz qx qy qz qw" (cMo: object to camera, metres) for
// every frame, the first included (its pose is the init refined on that frame). --csv writes
// frame, ms, points, matched, fitness, residual (px), scale (px), step_deg, step_mm (the
// correction of the prediction), state. --overlay writes PNGs
// with the visible model edges at the tracked pose (green Tracking, yellow Uncertain, red Lost)
// and the matched edge points (blue). POSE: a ViSP .pos file (tx ty tz theta-u), a 4x4 JSON cMo
// or "tx ty tz qx qy qz qw". --redetect (OpenCV's ORB; io/redetect.hpp) learns keyframes from
// Tracking frames and re-initialises the tracker on a frame it is not confident on from the
// frame's features matched to them; the CSV then adds keyframes, redetect (none, failed,
// confirmed, rejected, reinitialised, started) and inliers. --save-keyframes writes the
// keyframes learnt; --keyframes reads them, and without --init the first frame they find the
// object in starts the tracker (the frames before it: Lost, no pose line). --blank-frames
// replaces the listed frames by black ones. --particles N runs a particle filter with the
// edge likelihood before the tracker (filter/particle_tracker.hpp; ParticleStage below): the
// CSV adds ess, evidence, confidence, the filter's state and reason and the particles refined,
// and the overlays the particles' projected origins (orange). Exit 0 on success, 1 for a file or data error (the
// message names the file), 2 for a usage error.

#include <posekit/edge/tracker.hpp>
#include <posekit/filter/edge_likelihood.hpp>
#include <posekit/filter/particle_tracker.hpp>

#include "io/cli.hpp"
#include "io/cao_io.hpp"
#include "io/mesh_io.hpp"
#include "io/overlay.hpp"
#include "io/particle_csv.hpp"
#include "io/keyframes_io.hpp"
#include "io/redetect.hpp"
#include "io/rgbd_io.hpp"

#include <CLI/CLI.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

namespace {

using Scalar = float;
using Camera = posekit::camera::Pinhole<Scalar>;

int fail(const std::string& message) {
  std::fprintf(stderr, "track_edges: %s\n", message.c_str());
  return 1;
}

int usage(const std::string& message) {
  std::fprintf(stderr, "track_edges: %s\n", message.c_str());
  return 2;
}

bool ends_with(const std::string& s, const char* ext) {
  const std::size_t n = std::strlen(ext);
  return s.size() >= n && std::equal(s.end() - static_cast<std::ptrdiff_t>(n), s.end(), ext,
                                     [](char a, char b) { return std::tolower(static_cast<unsigned char>(a)) == b; });
}

/// The frame in grey, the visible model edges at the tracked pose in the state's colour, and
/// each control point's matched edge (the hypothesis nearest the model, within match_distance)
/// in blue.
template <typename Tracker>
void draw_overlay(posekit_examples::Canvas& canvas, posekit_examples::ModelOutline<Scalar>& outline,
                  const posekit::Image<std::uint8_t>& grey, const posekit::render::Mesh<Scalar>& mesh, const Camera& camera,
                  const Tracker& tracker, const posekit::Isometry3<Scalar>& T, posekit::TrackingState state) {
  canvas.from_grey(grey);
  outline.draw(canvas, mesh.view(), camera, T, posekit_examples::state_colour(state));
  posekit_examples::draw_edge_matches(canvas, camera, tracker.control_points(), tracker.measurements(), T,
                                      tracker.options().match_distance);
}

/// --particles: a particle filter with the edge likelihood (filter/particle_tracker.hpp) leads
/// each frame from its own estimate, and the IRLS tracker refines from there (its prior). A
/// frame the filter calls Lost keeps the filter's last pose and skips the tracker; a frame is
/// Tracking when both call it so, else Uncertain with the tracker's pose when it is Tracking
/// and the filter's estimate when not. A pose the tracker calls Tracking and the edges support
/// better than the filter's estimate recentres the filter (ParticleTracker::recentre); on a
/// frame the filter is still searching, the tracker is tried from the search's candidate. --refine K: per
/// recursion the K heaviest particles are moved by the tracker's own search and IRLS.
template <typename Tracker>
class ParticleStage {
 public:
  ParticleStage(const Camera& camera, int particles, int recursions, int refine)
      : filter_(options(particles, recursions, refine)), likelihood_(camera), refine_(refine) {}

  posekit::Status start(const posekit::render::Mesh<Scalar>& mesh, const posekit::Isometry3<Scalar>& T, bool rough) {
    if (posekit::Status s = filter_.status(); !s) return s;
    if (posekit::Status s = likelihood_.status(); !s) return s;
    if (posekit::Status s = likelihood_.set_model(mesh.view()); !s) return s;
    return filter_.reset(T, rough);
  }

  /// The filter's frame, then the tracker's from its estimate; `report` is the frame's outcome.
  posekit::Status step(Tracker& tracker, const posekit::ImageView<const std::uint8_t>& grey,
                       posekit::edge::EdgeFrameReport<Scalar>& report) {
    last_ = posekit::filter::ParticleFrameReport<Scalar>();
    report = posekit::edge::EdgeFrameReport<Scalar>();
    const posekit::Status prepared = likelihood_.prepare(grey, filter_.reference_pose());
    if (prepared.code() == posekit::StatusCode::SizeMismatch || prepared.code() == posekit::StatusCode::EmptyInput)
      return prepared;
    if (prepared) {
      const bool refine = refine_ > 0 && tracker.prepare_hypotheses(grey);
      posekit::filter::EdgeRefiner<Tracker> refiner{&tracker, grey, 2, Scalar(0.3)};
      last_ = filter_.track(likelihood_, refine ? &refiner : nullptr);
    }
    report.status = posekit::Status::ok();
    report.T_camera_object = filter_.reference_pose();
    if (prepared && last_.status && last_.reason == posekit::filter::ParticleReason::NotReacquired &&
        confirm(tracker, grey, report)) {  // the search's candidate, confirmed by the IRLS tracker
      last_.state = posekit::TrackingState::Uncertain;
      last_.reason = posekit::filter::ParticleReason::Reacquired;
      report.state = posekit::TrackingState::Uncertain;
      return posekit::Status::ok();
    }
    if (!prepared || !last_.status || last_.state == posekit::TrackingState::Lost) {
      report.T_camera_object = filter_.reference_pose();  // the pose kept
      report.state = posekit::TrackingState::Lost;
      report.reason = prepared ? last_.status : prepared;  // e.g. the model out of view
      return posekit::Status::ok();
    }
    if (posekit::Status s = tracker.track(grey, report, &last_.T_camera_object); !s) return s;
    report.state = posekit::filter::merge_refined(filter_, likelihood_, last_, report.state, report.T_camera_object);
    return posekit::Status::ok();
  }

  const posekit::filter::ParticleFrameReport<Scalar>& last() const { return last_; }
  const posekit::filter::PoseParticleFilter<Scalar>& filter() const { return filter_.filter(); }

 private:
  /// A searching frame: the tracker run from the search's candidate; true (the filter
  /// recentred there, `report` the tracker's) when it calls the result Tracking and the edges
  /// there reach the filter's re-acquisition evidence.
  bool confirm(Tracker& tracker, const posekit::ImageView<const std::uint8_t>& grey,
               posekit::edge::EdgeFrameReport<Scalar>& report) {
    return tracker.track(grey, report, &last_.T_candidate) &&
           posekit::filter::confirm_candidate(filter_, likelihood_, last_, report.state, report.T_camera_object);
  }

  static posekit::filter::ParticleTrackerOptions<Scalar> options(int particles, int recursions, int refine) {
    return posekit::filter::video_options<Scalar>(std::size_t(std::max(1, particles)), recursions,
                                                  std::size_t(std::max(0, refine)));
  }
  posekit::filter::ParticleTracker<Scalar> filter_;
  posekit::filter::EdgeLikelihood<Camera> likelihood_;
  int refine_ = 0;
  posekit::filter::ParticleFrameReport<Scalar> last_;
};

/// --redetect and --blank-frames: the detector (null when off) and the frames to blank.
struct Recovery {
  posekit_examples::Redetector<Camera>* redetector = nullptr;
  posekit_examples::FrameRanges blank;
  bool started = true;         ///< false: no --init, the first detection starts the tracker
  std::string save_keyframes;  ///< --save-keyframes
};

template <typename Tracker>
int run(Tracker& tracker, const posekit::render::Mesh<Scalar>& mesh, const Camera& camera, posekit::Image<std::uint8_t>& grey,
        const std::string& pattern, int first, int last, const std::string& poses_path, const std::string& csv_path,
        const std::string& overlay_dir, int every, Recovery& recovery, ParticleStage<Tracker>* particles) {
  std::ofstream poses(poses_path);
  if (!poses) return fail(poses_path + ": cannot write");
  std::ofstream csv;
  if (!csv_path.empty()) {
    csv.open(csv_path);
    if (!csv) return fail(csv_path + ": cannot write");
    csv << "frame,ms,points,matched,fitness,residual,scale,step_deg,step_mm,state"
        << (recovery.redetector ? ",keyframes,redetect,inliers" : "") << (particles ? posekit_examples::kParticleColumns : "")
        << "\n";
  }
  posekit_examples::ModelOutline<Scalar> outline;
  posekit_examples::Canvas canvas;
  if (!overlay_dir.empty()) outline.build(mesh.view());
  posekit::edge::EdgeFrameReport<Scalar> report;
  std::vector<double> ms;
  int counts[3] = {0, 0, 0}, frames = 0, redetections = 0;
  posekit::pose::Redetection<Scalar> found;
  posekit_examples::Redetect outcome = posekit_examples::Redetect::off;
  std::string error;
  for (int k = first; last < 0 || k <= last; ++k) {
    const std::string path = posekit_examples::format_frame(pattern, k);
    if (k != first) {
      if (last < 0 && !std::ifstream(path)) break;  // the end of an open-ended sequence
      if (!posekit_examples::read_grey(path, grey, error)) return fail(error);
    }
    if (recovery.blank.contains(k)) grey.fill(0);
    const auto t0 = std::chrono::steady_clock::now();
    posekit::pose::Redetection<Scalar> start;
    if (!recovery.started) {  // no pose yet: the keyframes must find the object first
      start = recovery.redetector->detect(grey);
      recovery.started = start.status && tracker.reset(start.T_camera_object);
      if (!recovery.started) {
        ++counts[static_cast<int>(posekit::TrackingState::Lost)];
        ++frames;
        if (csv.is_open()) csv << k << ",0,0,0,0,0,0,0,0,Lost," << recovery.redetector->keyframes() << ",failed,0\n";
        continue;  // no pose line: nothing is known of this frame
      }
    }
    const posekit::Status s =
        particles ? particles->step(tracker, posekit::ImageView<const std::uint8_t>(grey.view()), report)
                  : posekit_examples::track_with_redetection(tracker, posekit::ImageView<const std::uint8_t>(grey.view()), grey,
                                                             recovery.redetector, report, found, outcome);
    if (start.status) {  // this frame's detection started the tracker
      found = start;
      outcome = posekit_examples::Redetect::started;
    }
    const double t_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    if (!s) return fail(path + ": " + s.message());
    ms.push_back(t_ms);
    if (outcome == posekit_examples::Redetect::reinitialised) ++redetections;
    ++counts[static_cast<int>(report.state)];
    ++frames;
    poses << posekit_examples::pose_line(k, report.T_camera_object.template cast<double>()) << "\n";
    if (csv.is_open()) {
      char row[256];
      std::snprintf(row, sizeof row, "%d,%.3f,%zu,%zu,%.4f,%.3f,%.3f,%.3f,%.2f,%s", k, t_ms, report.points, report.matched,
                    double(report.fitness), double(report.residual), double(report.scale),
                    double(report.step_rotation) * 180 / posekit::kPi, double(report.step_translation) * 1000,
                    posekit::to_string(report.state));
      csv << row;
      if (recovery.redetector)
        csv << "," << recovery.redetector->keyframes() << "," << posekit_examples::to_string(outcome) << "," << found.inliers;
      if (particles) csv << posekit_examples::particle_cells(particles->last());
      csv << "\n";
    }
    if (!overlay_dir.empty() && (k - first) % every == 0) {
      draw_overlay(canvas, outline, grey, mesh, camera, tracker, report.T_camera_object, report.state);
      if (particles) posekit_examples::draw_particles(canvas, camera, particles->filter());  // the filter's spread
      char name[64];
      std::snprintf(name, sizeof name, "/edges_%04d.png", k);
      if (!canvas.write_png(overlay_dir + name)) return fail(overlay_dir + name + ": cannot write (does the directory exist?)");
    }
    if (frames % 50 == 0) std::fprintf(stderr, "track_edges: frame %d, %s, %.2f ms\n", k, posekit::to_string(report.state), t_ms);
  }
  if (frames == 0) return fail(posekit_examples::format_frame(pattern, first) + ": no frames");
  if (!recovery.save_keyframes.empty() &&
      !posekit_examples::write_keyframes(recovery.save_keyframes, recovery.redetector->detector(), error))
    return fail(error);
  std::sort(ms.begin(), ms.end());
  std::printf("%d frames: Tracking %d, Uncertain %d, Lost %d; median %.2f ms per frame (one thread)\n", frames, counts[0],
              counts[1], counts[2], ms[ms.size() / 2]);
  if (recovery.redetector)
    std::printf("redetect: %d frame(s) re-initialised, %zu keyframe(s)\n", redetections, recovery.redetector->keyframes());
  std::printf("poses in %s\n", poses_path.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Track a rigid object (ViSP .cao, .obj or .ply model, metres) through a video with posekit's edge tracker"};
  std::string model_path, pattern, intrinsics_text, init_spec, poses_path, csv_path, overlay_dir;
  int first = 0, last = -1, every = 10, range = 8, hypotheses = 4, levels = 3;
  float threshold = 8, step = 6, contrast = 0.0f, face_angle = 90.0f, appear_angle = 90.0f, max_scale = 0.0f,
        coarse_below = -1.0f;
  bool rapid = false, no_velocity = false, primitives = false, texture = false, redetect = false;
  std::string blank_text;
  app.add_option("--model", model_path, "the object's model: .cao (ViSP), .obj or .ply, in metres")->required();
  app.add_option("--frames", pattern, "frames: printf pattern of grey or colour PNG/JPG, e.g. dir/frame_%04d.png")->required();
  app.add_option("--first", first, "first frame index")->check(posekit_examples::non_negative());
  app.add_option("--last", last, "last frame index (inclusive; default: until a frame is missing)");
  app.add_option("--intrinsics", intrinsics_text, "\"fx fy cx cy\" (pixels, no distortion)")->required();
  app.add_option("--init", init_spec,
                 "the first frame's cMo: ViSP .pos file, 4x4 JSON file, or \"tx ty tz qx qy qz qw\" (or give --keyframes)");
  std::string keyframes_path, save_keyframes_path;
  app.add_option("--keyframes", keyframes_path,
                 "keyframes saved by --save-keyframes: --redetect starts from them, and without --init they find the "
                 "first pose");
  app.add_option("--save-keyframes", save_keyframes_path, "write the keyframes --redetect learnt into this file");
  app.add_option("--poses", poses_path, "write one line per frame: frame tx ty tz qx qy qz qw (cMo)")->required();
  app.add_option("--csv", csv_path, "write per-frame figures (CSV)");
  app.add_option("--overlay", overlay_dir, "write overlay PNGs into this directory (must exist)");
  app.add_option("--every", every, "overlay every K frames")->check(posekit_examples::positive());
  app.add_option("--range", range, "moving-edge search range, pixels either side")->check(CLI::Range(1, 48));
  app.add_option("--threshold", threshold, "minimum edge strength, grey levels per pixel")
      ->check(posekit_examples::non_negative());
  app.add_option("--step", step, "pixels between control points")->check(posekit_examples::positive());
  app.add_option("--contrast-tolerance", contrast,
                 "keep edges whose contrast is within this fraction of the model edge's last one (<= 0: off)");
  app.add_option("--max-face-angle", face_angle,
                 "degrees: faces seen more obliquely count as hidden (ViSP's angle_disappear; 90: back-face test only)")
      ->check(CLI::Range(1.0f, 90.0f));
  app.add_option("--appear-face-angle", appear_angle,
                 "degrees: a hidden face reappears only within this angle (ViSP's angle_appear; default: --max-face-angle)")
      ->check(CLI::Range(1.0f, 90.0f));
  app.add_option("--max-scale", max_scale, "pixels: cap of the robust (MAD) scale (<= 0: none)");
  app.add_option("--coarse-below", coarse_below,
                 "run the coarse pyramid levels only when full resolution matches less than this fraction (<= 0: always)");
  app.add_option("--hypotheses", hypotheses, "edge hypotheses per control point (1 = nearest only)")->check(CLI::Range(1, 4));
  app.add_option("--levels", levels, "image-pyramid levels (coarse-to-fine)")->check(CLI::Range(1, 3));
  int shift_search = -1, texture_step = 4, texture_points = 600;
  float texture_weight = 0.05f, texture_gradient = 4.0f, texture_refresh = 10.0f;
  app.add_option("--texture-refresh", texture_refresh,
                 "degrees the object turns before its texture is sampled again (0: every frame)")
      ->check(posekit_examples::non_negative());
  app.add_flag("--texture", texture, "add the texture cue: photometric residuals of the faces' texture from a keyframe");
  app.add_option("--texture-weight", texture_weight, "weight of the texture cue against the edges")
      ->check(posekit_examples::non_negative());
  app.add_option("--texture-step", texture_step, "pixels between texture samples")->check(CLI::Range(1, 64));
  app.add_option("--texture-points", texture_points, "at most this many texture samples")->check(CLI::Range(6, 100000));
  app.add_option("--texture-gradient", texture_gradient, "minimum |grad I| of a texture sample, grey levels per pixel")
      ->check(posekit_examples::non_negative());
  app.add_option("--shift-search", shift_search,
                 "coarsest-level pixels of the image-shift search on the first frame and after a loss (0: off; default 8)")
      ->check(CLI::Range(0, 64));
  app.add_flag("--rapid", rapid, "the RAPiD baseline: nearest edge, least squares, one step per frame");
  app.add_flag("--primitives", primitives, "edge primitives: RANSAC one image line per model edge (Armstrong & Zisserman)");
  app.add_flag("--no-velocity", no_velocity, "predict the last pose instead of constant velocity");
  app.add_flag("--redetect", redetect,
               "re-initialise a lost tracker from ORB features matched to keyframes of its confident frames (needs OpenCV)");
  app.add_option("--blank-frames", blank_text, "frames to replace by black ones, e.g. \"21-30,40\" (tests re-initialisation)");
  int particles = 0, recursions = 3, refine = 3;
  bool rough_init = false;
  app.add_option("--particles", particles,
                 "particles of a particle filter with the edge likelihood that leads each frame (0: off)")
      ->check(CLI::Range(0, 100000));
  app.add_option("--recursions", recursions, "the filter's annealed recursions per frame")->check(CLI::Range(1, 20));
  app.add_option("--refine", refine, "per recursion, the heaviest particles refined by the tracker's IRLS (0: none)")
      ->check(CLI::Range(0, 1000));
  app.add_flag("--rough-init", rough_init, "with --particles: the --init pose is a rough guess, searched about widely");
  if (const int code = posekit_examples::parse(app, argc, argv); code >= 0) return code;
  posekit_examples::FrameRanges blank;
  if (!blank_text.empty() && !posekit_examples::parse_frame_ranges(blank_text, blank))
    return usage("--blank-frames \"" + blank_text + "\": expected frame ranges such as \"21-30,40\"");
  if (!keyframes_path.empty() || !save_keyframes_path.empty()) redetect = true;
  if (init_spec.empty() && keyframes_path.empty()) return usage("give --init POSE or --keyframes FILE");
  if (redetect && !posekit_examples::OrbFeatures::available()) return fail(posekit_examples::no_orb_message());
  if (particles > 0 && (redetect || init_spec.empty()))
    return usage("--particles needs --init and cannot be combined with --redetect or --keyframes");
  if (rough_init && particles == 0) return usage("--rough-init needs --particles");
  if (!posekit_examples::valid_pattern(pattern))
    return fail("--frames " + pattern + ": needs exactly one integer conversion such as %04d");

  float fx = 0, fy = 0, cx = 0, cy = 0;
  if (!posekit_examples::parse_intrinsics(intrinsics_text, fx, fy, cx, cy))
    return fail("--intrinsics \"" + intrinsics_text + "\": expected \"fx fy cx cy\" with fx, fy > 0");
  posekit::render::Mesh<Scalar> mesh;
  std::vector<posekit::edge::ModelLine<Scalar>> free_lines;
  std::string error;
  std::vector<posekit_examples::KeyframeRecord> keyframes;
  if (!keyframes_path.empty() && !posekit_examples::read_keyframes(keyframes_path, keyframes, error)) return fail(error);
  if (ends_with(model_path, ".cao")) {
    posekit_examples::CaoInfo info;
    if (!posekit_examples::read_cao(model_path, mesh, error, &info, &free_lines)) return fail(error);
    if (info.free_lines > 0)
      std::fprintf(stderr, "track_edges: %s: %d line(s) belong to no face: tracked as free lines\n", model_path.c_str(),
                   info.free_lines);
  } else if (!posekit_examples::read_mesh(model_path, mesh, error)) {
    return fail(error);
  }
  posekit::Isometry3<double> T_init = posekit::Isometry3<double>::Identity();
  if (!init_spec.empty() && !posekit_examples::parse_pose(init_spec, T_init, error)) return fail("--init " + error);
  posekit::Image<std::uint8_t> grey;
  if (!posekit_examples::read_grey(posekit_examples::format_frame(pattern, first), grey, error)) return fail(error);
  const Camera camera(fx, fy, cx, cy, grey.width(), grey.height());

  posekit::edge::EdgeTrackerOptions<Scalar> options =
      rapid ? posekit::edge::rapid_options<Scalar>() : posekit::edge::EdgeTrackerOptions<Scalar>();
  options.motion.enabled = !no_velocity;
  options.search.range = range;
  options.search.threshold = threshold;
  options.points.step = step;
  options.search.contrast_tolerance = contrast;
  if (max_scale > 0) options.irls.max_scale = max_scale;
  if (coarse_below >= 0) options.coarse_below_fitness = coarse_below;
  options.model.max_face_angle = std::min(face_angle * float(posekit::kPi) / 180.0f, 1.5707964f);
  options.model.appear_face_angle = std::min(std::min(appear_angle, face_angle) * float(posekit::kPi) / 180.0f, 1.5707964f);
  options.primitives.enabled = primitives;
  options.texture.enabled = texture;
  options.texture.weight = texture_weight;
  options.texture.step = texture_step;
  options.texture.max_points = static_cast<std::size_t>(texture_points);
  options.texture.min_gradient = texture_gradient;
  options.texture.refresh_angle = texture_refresh * float(posekit::kPi) / 180.0f;
  if (!rapid) {
    options.search.max_hypotheses = hypotheses;
    options.levels = levels;
    if (shift_search >= 0) options.shift_search_radius = shift_search;
  }
  auto start = [&](auto& tracker) -> int {
    if (posekit::Status s = tracker.status(); !s) return fail(std::string("tracker: ") + s.message());
    if (posekit::Status s = tracker.set_model(mesh.view(), free_lines); !s) return fail(model_path + ": " + s.message());
    if (!init_spec.empty())
      if (posekit::Status s = tracker.reset(T_init.cast<Scalar>()); !s) return fail("--init: " + std::string(s.message()));
    Recovery recovery;
    recovery.blank = blank;
    recovery.started = !init_spec.empty();
    recovery.save_keyframes = save_keyframes_path;
    posekit_examples::Redetector<Camera> redetector(camera, mesh.view());
    if (redetect) {
      if (posekit::Status s = redetector.status(); !s) return fail(model_path + ": " + s.message());
      if (posekit::Status s = redetector.load(keyframes); !s) return fail(keyframes_path + ": " + s.message());
      recovery.redetector = &redetector;
    }
    using Tracker = std::decay_t<decltype(tracker)>;
    ParticleStage<Tracker> stage(camera, particles, recursions, refine);
    if (particles > 0)
      if (posekit::Status s = stage.start(mesh, T_init.cast<Scalar>(), rough_init); !s)
        return fail(std::string("--particles: ") + s.message());
    return run(tracker, mesh, camera, grey, pattern, first, last, poses_path, csv_path, overlay_dir, every, recovery,
               particles > 0 ? &stage : nullptr);
  };
  if (rapid) {
    posekit::edge::EdgeTracker<Camera, posekit::robust::L2<Scalar>> tracker(camera, options);
    return start(tracker);
  }
  posekit::edge::EdgeTracker<Camera> tracker(camera, options);
  return start(tracker);
}
