// track_depth: track a CAD model through a recorded RGB-D sequence with posekit's depth
// tracker (depth/tracker.hpp), from an initial pose.
//
//   track_depth --model dragon.obj --depth dir/depth_image_%04d.png --color dir/color_image_%04d.jpg
//       --depth-scale 0.001 --intrinsics "607.18 607.23 321.39 241.92" --first 0 --last 98
//       --init init/dragon.json --poses poses.txt [--csv frames.csv] [--overlay DIR] [--every K]
//   track_depth --model m.obj --tum DIR --intrinsics "fx fy cx cy" --init POSE --poses out.txt
//   track_depth --model chateau.cao --depth dir/depth_image_%04d.png --color dir/image_%04d.png
//       --depth-scale 0.000124986647 --intrinsics "476.05 476.05 311.48 246.28"
//       --depth-distortion "k1 k2 p1 p2 k3" --inverse-distortion --depth-M-color depth_M_color.txt
//       --color-intrinsics "615.17 615.17 312.19 243.44" --init chateau.0.pos --poses poses.txt
//
// With --depth-M-color (X_depth = M X_colour; a separate, unregistered depth camera) --init and
// --poses are the colour camera's cMo; tracking runs in the depth camera's frame and overlays
// are drawn through --color-intrinsics. --depth-distortion gives the depth camera's
// Brown-Conrady coefficients; with --inverse-distortion they map pixels to rays (RealSense).
//
// --poses writes "frame tx ty tz qx qy qz qw" (cMo: object to camera, metres) per frame,
// --csv one row per frame (frame, ms, iterations, model_points, inliers, fitness, residual_mm,
// conditioning, step_deg, step_mm, state), --overlay PNGs of the model's silhouette and crease edges at the
// tracked pose over the colour image (green Tracking, yellow Uncertain, red Lost).
// POSE: a file with a 4x4 JSON cMo (row-major), a ViSP .pos file (tx ty tz theta-u), or the
// string "tx ty tz qx qy qz qw". --redetect (OpenCV's ORB; io/redetect.hpp) learns keyframes of
// the colour frames at Tracking poses and re-initialises the tracker on a frame it is not
// confident on from the frame's features matched to them (the CSV adds keyframes, redetect and
// redetect_inliers); --blank-frames empties the listed frames.
// --init-window "x y w h" (depth-image pixels: top-left corner, width, height) replaces --init:
// the model is found in the first depth frame inside that window (depth/window_init.hpp).
// --init auto needs no window: the surfaces of the first depth frame off its support planes
// and of the model's size are tried in turn, the best fit kept (WindowInitializer::
// initialise_auto). With --init-window or --init auto and --color as well (registered colour), CAMSHIFT follows the object's colours, learnt
// under its silhouette at the found pose, and a frame the tracker calls Lost is searched
// again from CAMSHIFT's window (the CSV adds reseed: tried, found or -).
// --particles N (N > 0) runs the particle tracker (filter/particle_tracker.hpp) with the depth
// likelihood: --recursions R annealed recursions per frame, the --refine K heaviest particles
// refined by the tracker's ICP, and the tracker then tracks from the filter's estimate; the CSV
// adds the filter's columns (ess, evidence, confidence, filter_state, filter_reason, refined)
// and overlays its particles' origins (orange). Exit 0 on success, 1 for a file or data error
// (the message names the file), 2 for a usage error.

#include <posekit/depth/tracker.hpp>
#include <posekit/depth/window_init.hpp>
#include <posekit/filter/depth_likelihood.hpp>
#include <posekit/filter/multi_object.hpp>
#include <posekit/filter/particle_tracker.hpp>
#include <posekit/track2d/camshift.hpp>

#include "io/cli.hpp"
#include "io/cao_io.hpp"
#include "io/mesh_io.hpp"
#include "io/overlay.hpp"
#include "io/particle_csv.hpp"
#include "io/redetect.hpp"
#include "io/rgbd_io.hpp"

#include <CLI/CLI.hpp>
#include <stb/stb_image_write.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

namespace {

using Scalar = float;

int usage(const std::string& message) {
  std::fprintf(stderr, "track_depth: %s\n", message.c_str());
  return 2;
}

int fail(const std::string& message) {
  std::fprintf(stderr, "track_depth: %s\n", message.c_str());
  return 1;
}

/// The model's silhouette and crease edges (neighbouring pixels whose faces differ by > 30
/// degrees) at the tracked pose, drawn over the colour image.
void draw_model(std::vector<unsigned char>& rgb, int W, int H, const posekit::render::RenderMaps<Scalar>& maps,
                posekit::depth::TrackingState state) {
  const unsigned char colour[3][3] = {{40, 230, 40}, {250, 210, 30}, {240, 40, 40}};
  const unsigned char* c = colour[static_cast<int>(state)];
  if (maps.bounds.empty()) return;
  for (int y = maps.bounds.y0; y <= maps.bounds.y1; ++y)
    for (int x = maps.bounds.x0; x <= maps.bounds.x1; ++x) {
      if (maps.face(x, y) < 0 || x >= W || y >= H) continue;
      bool edge = false;
      for (int k = 0; k < 4 && !edge; ++k) {
        const int u = x + (k == 0) - (k == 1), v = y + (k == 2) - (k == 3);
        if (u < 0 || v < 0 || u >= maps.face.width() || v >= maps.face.height() || maps.face(u, v) < 0)
          edge = true;
        else if (maps.normal(x, y).dot(maps.normal(u, v)) < 0.866f)
          edge = true;
      }
      if (!edge) continue;
      unsigned char* p = &rgb[static_cast<std::size_t>(3 * (y * W + x))];
      p[0] = c[0];
      p[1] = c[1];
      p[2] = c[2];
    }
}

/// CAMSHIFT beside the depth tracker (--init-window with --color): the object's colours are
/// learnt under its silhouette at the found pose, and its window followed on every colour frame
/// (--blank-frames empties the depth only), so a lost depth tracker can search it again.
template <typename Camera>
class ColorReseeder {
 public:
  bool active() const { return active_; }
  /// The window a lost tracker is searched in (depth pixels = colour pixels: registered).
  posekit::PixelBox box() const { return tracker_.window().box(); }

  bool start(const std::string& path, const Camera& camera, const posekit::render::MeshView<Scalar>& mesh,
             const posekit::Isometry3<Scalar>& T_camera_object, std::string& error) {
    if (!posekit_examples::read_rgb(path, image_, error)) return false;
    if (image_.width() != camera.width() || image_.height() != camera.height()) {
      error = path + ": not the depth frames' size (CAMSHIFT's re-seeding needs colour registered to the depth)";
      return false;
    }
    renderer_.render(mesh, camera.projection(), T_camera_object, maps_);
    if (maps_.bounds.empty()) {
      error = "--init-window: the model found shows nothing in " + path;
      return false;
    }
    mask_ = posekit::Image<std::uint8_t>(image_.width(), image_.height(), 0);
    for (int y = maps_.bounds.y0; y <= maps_.bounds.y1; ++y)
      for (int x = maps_.bounds.x0; x <= maps_.bounds.x1; ++x) mask_(x, y) = maps_.face(x, y) >= 0 ? 255 : 0;
    if (const posekit::Status s = tracker_.start(image_.view(), maps_.bounds, mask_.view()); !s) {
      error = path + ": CAMSHIFT: " + s.message();
      return false;
    }
    active_ = true;
    return true;
  }

  /// CAMSHIFT on the frame at `path`; a frame the depth tracker calls Tracking first moves the
  /// window onto the model's projected box at its pose, so the window does not drift.
  bool follow(const std::string& path, const Camera& camera, const posekit::render::MeshView<Scalar>& mesh,
              const posekit::depth::FrameReport<Scalar>& depth_report, std::string& error) {
    if (!posekit_examples::read_rgb(path, image_, error)) return false;
    if (depth_report.state == posekit::TrackingState::Tracking) {
      posekit::PixelBox box;
      for (std::size_t i = 0; i < mesh.vertex_count; ++i) {
        posekit::Vector2<Scalar> pixel;
        if (camera.project(depth_report.T_camera_object * mesh.vertices[i], pixel))
          box.add(static_cast<int>(pixel.x()), static_cast<int>(pixel.y()));
      }
      box = box.dilated(0, camera.width(), camera.height());
      if (!box.empty()) tracker_.relocate(posekit::track2d::Window<Scalar>::from_box(box));
    }
    const posekit::track2d::ColorTrackReport<Scalar> report = tracker_.track(image_.view());
    if (!report.status) {
      error = path + ": CAMSHIFT: " + report.status.message();
      return false;
    }
    return true;
  }

 private:
  using ColorTracker = posekit::track2d::ColorTracker<posekit::track2d::ColorHistogram<16>, Scalar>;
  /// The window keeps the model's projected size (max_growth 1: mean-shift moves it, CAMSHIFT's
  /// moments do not resize it), so similar colours beside the object cannot swell it.
  static typename ColorTracker::Options options() {
    typename ColorTracker::Options o;
    o.max_growth = 1;
    return o;
  }
  ColorTracker tracker_{posekit::track2d::ColorHistogram<16>{}, options()};
  posekit::Image<posekit::track2d::Rgb8> image_;
  posekit::Image<std::uint8_t> mask_;
  posekit::render::Renderer<Scalar> renderer_;
  posekit::render::RenderMaps<Scalar> maps_;
  bool active_ = false;
};

}  // namespace

/// Everything the tracking loop needs besides the camera (whose type carries the distortion).
struct Run {
  std::string model_path, poses_path, csv_path, overlay_dir;
  std::function<std::string(int)> depth_path, color_path;
  float depth_scale = 0.001f, depth_offset = 0.0f;
  int first = 0, last = -1, every = 10, threads = 1;
  int particles = 0, recursions = 3, refine = 5;  ///< --particles (0: no filter), --recursions, --refine
  bool no_velocity = false, redetect = false;
  bool has_init_window = false;
  bool init_auto = false;               ///< --init auto: proposals over the whole first frame
  posekit::PixelBox init_window;        ///< --init-window (depth pixels)
  posekit_examples::FrameRanges blank;  ///< --blank-frames
  posekit::Isometry3<double> T_init_color = posekit::Isometry3<double>::Identity();   ///< --init (colour camera's cMo)
  posekit::Isometry3<double> T_depth_color = posekit::Isometry3<double>::Identity();  ///< --depth-M-color
  bool has_color_camera = false;
  posekit::camera::Pinhole<Scalar> color_camera;  ///< for overlays with --depth-M-color
};

/// --particles: the filter's frame before the tracker's (filter/particle_tracker.hpp). The
/// depth likelihood is prepared at the filter's last estimate; with --refine the tracker's ICP
/// (levels 2-1, on the frame prepared for hypotheses) refines the heaviest particles; the
/// tracker then starts from the filter's estimate unless the filter is Lost (then from its own
/// prediction).
template <typename Camera>
class ParticleStage {
 public:
  using Tracker = posekit::depth::DepthTracker<Camera>;
  ParticleStage(const Camera& camera, const Run& r, Tracker& tracker)
      : tracker_(tracker), likelihood_(camera), filter_(options(r)), refiner_{&tracker, 1, Scalar(0.3)} {}

  void step(const posekit::ImageView<const Scalar>& depth, const posekit::render::MeshView<Scalar>& mesh, bool first) {
    if (first) filter_.reset(tracker_.pose());
    last_ = posekit::filter::ParticleFrameReport<Scalar>{};
    last_.T_camera_object = filter_.reference_pose();
    if (!likelihood_.prepare(depth, mesh, filter_.reference_pose())) return;  // out of view: the tracker predicts
    const bool refine = filter_.options().anneal.refine > 0 && tracker_.prepare_hypotheses(depth);
    last_ = filter_.track(likelihood_, refine ? &refiner_ : nullptr);
    if (last_.status && last_.state != posekit::TrackingState::Lost) tracker_.reset(last_.T_camera_object);
  }
  const posekit::filter::ParticleFrameReport<Scalar>& last() const { return last_; }
  const posekit::filter::PoseParticleFilter<Scalar>& filter() const { return filter_.filter(); }

 private:
  static posekit::filter::ParticleTrackerOptions<Scalar> options(const Run& r) {
    posekit::filter::ParticleTrackerOptions<Scalar> o = posekit::filter::depth_particle_options<Scalar>();
    o.filter.particles = std::size_t(std::max(1, r.particles));
    o.anneal.recursions = r.recursions;
    o.anneal.refine = std::size_t(r.refine);
    return o;
  }
  Tracker& tracker_;
  posekit::filter::DepthLikelihood<Camera> likelihood_;
  posekit::filter::ParticleTracker<Scalar> filter_;
  posekit::filter::TrackerRefiner<Tracker> refiner_;
  posekit::filter::ParticleFrameReport<Scalar> last_;
};

template <typename Camera>
int run(const Camera& camera, const Run& r, const posekit::render::Mesh<Scalar>& mesh, posekit::Image<Scalar>& depth) {
  std::string error;
  posekit::depth::TrackerOptions<Scalar> options;
  options.motion.enabled = !r.no_velocity;
  options.threads = r.threads;
  const posekit::Isometry3<double> T_color_depth = r.T_depth_color.inverse();
  posekit::depth::DepthTracker<Camera> tracker(camera, options);
  if (posekit::Status s = tracker.status(); !s) return fail(std::string("tracker: ") + s.message());
  if (posekit::Status s = tracker.set_model(mesh.view()); !s) return fail(r.model_path + ": " + s.message());
  posekit::depth::WindowInitializer<posekit::depth::DepthTracker<Camera>> initializer;
  posekit::depth::WindowInitReport<Scalar> found_window;
  if (r.init_auto) {
    const auto t0 = std::chrono::steady_clock::now();
    posekit::PixelBox window;
    int tried = 0;
    if (posekit::Status s = initializer.initialise_auto(tracker, depth.view(), found_window, &window, &tried); !s)
      return fail("--init auto: " + r.depth_path(r.first) + ": " + s.message());
    std::printf(
        "--init auto: the model found in %.1f ms in window \"%d %d %d %d\" (%d proposals tried; fitness %.3f, residual "
        "%.2f mm)\n",
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count(), window.x0, window.y0,
        window.x1 - window.x0 + 1, window.y1 - window.y0 + 1, tried, double(found_window.best.fitness),
        double(found_window.best.rmse) * 1000);
  } else if (r.has_init_window) {
    const auto t0 = std::chrono::steady_clock::now();
    if (posekit::Status s = initializer.initialise(tracker, depth.view(), r.init_window, found_window); !s)
      return fail("--init-window: " + r.depth_path(r.first) + ": " + s.message());
    std::printf("--init-window: the model found in %.1f ms (%d hypotheses, fitness %.3f, residual %.2f mm)\n",
                std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count(), found_window.hypotheses,
                double(found_window.best.fitness), double(found_window.best.rmse) * 1000);
  } else if (posekit::Status s = tracker.reset(posekit::Isometry3<double>(r.T_depth_color * r.T_init_color).cast<Scalar>()); !s) {
    return fail("--init: " + std::string(s.message()));
  }
  ParticleStage<Camera> filter_stage(camera, r, tracker);
  ColorReseeder<Camera> reseeder;
  if ((r.has_init_window || r.init_auto) && !r.color_path(r.first).empty())
    if (!reseeder.start(r.color_path(r.first), camera, mesh.view(), tracker.pose(), error)) return fail(error);

  std::ofstream poses(r.poses_path);
  if (!poses) return fail(r.poses_path + ": cannot write");
  std::ofstream csv;
  if (!r.csv_path.empty()) {
    csv.open(r.csv_path);
    if (!csv) return fail(r.csv_path + ": cannot write");
    csv << "frame,ms,iterations,model_points,inliers,fitness,residual_mm,conditioning,step_deg,step_mm,state"
        << (r.redetect ? ",keyframes,redetect,redetect_inliers" : "") << (reseeder.active() ? ",reseed" : "")
        << (r.particles > 0 ? posekit_examples::kParticleColumns : "") << "\n";
  }
  // --redetect: ORB on the colour frames, in the colour camera (at depth_M_color) when it is
  // separate, else in the depth camera (registered colour).
  posekit_examples::Redetector<Camera> redetector(r.has_color_camera ? Camera(r.color_camera) : camera, mesh.view());
  if (r.redetect && !redetector.status()) return fail(r.model_path + ": " + redetector.status().message());
  const posekit::Isometry3<Scalar> T_tracker_detector =
      r.has_color_camera ? r.T_depth_color.cast<Scalar>() : posekit::Isometry3<Scalar>::Identity();
  posekit::Image<std::uint8_t> grey;
  posekit::pose::Redetection<Scalar> found;
  posekit_examples::Redetect outcome = posekit_examples::Redetect::off;
  int redetections = 0;
  posekit::depth::FrameReport<Scalar> report;
  posekit::render::Renderer<Scalar> renderer;
  posekit::render::RenderMaps<Scalar> maps;
  std::vector<unsigned char> rgb;
  std::vector<double> ms;
  int counts[3] = {0, 0, 0}, frames = 0;
  for (int k = r.first; r.last < 0 || k <= r.last; ++k) {
    if (k != r.first) {
      const std::string path = r.depth_path(k);
      if (r.last < 0 && !std::ifstream(path)) break;  // the end of an open-ended sequence
      if (!posekit_examples::read_depth(path, r.depth_scale, depth, error, r.depth_offset)) return fail(error);
    }
    if (r.redetect && !posekit_examples::read_grey(r.color_path(k), grey, error)) return fail(error);
    if (r.blank.contains(k)) {
      depth.fill(0);
      grey.fill(0);
    }
    const auto t0 = std::chrono::steady_clock::now();
    if (r.particles > 0) filter_stage.step(depth.view(), mesh.view(), k == r.first);
    const posekit::Status s = posekit_examples::track_with_redetection(
        tracker, depth.view(), grey, r.redetect ? &redetector : nullptr, report, found, outcome, T_tracker_detector);
    if (!s && s != posekit::StatusCode::EmptyInput) return fail(r.depth_path(k) + ": " + s.message());
    if (!s) report.state = posekit::TrackingState::Lost;  // no depth where the object can be: a Lost frame
    const char* reseed = "-";
    if (reseeder.active()) {
      if (!reseeder.follow(r.color_path(k), camera, mesh.view(), report, error)) return fail(error);
      if (report.state == posekit::TrackingState::Lost && k != r.first) {
        reseed = "tried";
        if (initializer.initialise(tracker, depth.view(), reseeder.box(), found_window) && tracker.track(depth.view(), report) &&
            report.state != posekit::TrackingState::Lost)
          reseed = "found";
      }
    }
    const double t_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    ms.push_back(t_ms);
    if (outcome == posekit_examples::Redetect::reinitialised) ++redetections;
    ++counts[static_cast<int>(report.state)];
    ++frames;
    const posekit::Isometry3<double> T_color_object = T_color_depth * report.T_camera_object.cast<double>();
    poses << posekit_examples::pose_line(k, T_color_object) << "\n";
    if (csv.is_open()) {
      char row[256];
      std::snprintf(row, sizeof row, "%d,%.3f,%d,%zu,%zu,%.4f,%.3f,%.4f,%.3f,%.2f,%s", k, t_ms, report.iterations,
                    report.model_points, report.inliers, double(report.fitness), double(report.rmse) * 1000,
                    double(report.conditioning), double(report.step_rotation) * 180 / posekit::kPi,
                    double(report.step_translation) * 1000, posekit::depth::to_string(report.state));
      csv << row;
      if (r.redetect) csv << "," << redetector.keyframes() << "," << posekit_examples::to_string(outcome) << "," << found.inliers;
      if (reseeder.active()) csv << "," << reseed;
      if (r.particles > 0) csv << posekit_examples::particle_cells(filter_stage.last());
      csv << "\n";
    }
    if (!r.overlay_dir.empty() && (k - r.first) % r.every == 0) {
      int w = 0, h = 0;
      const std::string cpath = r.color_path(k);
      if (cpath.empty() || !posekit_examples::read_rgb(cpath, rgb, w, h, error)) {  // no colour: the depth in grey
        if (!cpath.empty()) return fail(error);
        w = depth.width();
        h = depth.height();
        rgb.assign(static_cast<std::size_t>(w * h * 3), 0);
        for (int i = 0; i < w * h; ++i)
          rgb[std::size_t(3 * i)] = rgb[std::size_t(3 * i + 1)] = rgb[std::size_t(3 * i + 2)] =
              static_cast<unsigned char>(depth.data()[i] > 0 ? std::max(0.0f, 255 - depth.data()[i] * 150) : 0);
      }
      // Drawn in the image shown: the colour camera when it is separate and known, else the
      // depth camera's pinhole (registered colour, or the depth itself).
      const bool in_color = r.has_color_camera && !cpath.empty();
      if (in_color && (w != r.color_camera.width || h != r.color_camera.height))
        return fail(cpath + ": not the size --color-intrinsics assume (" + std::to_string(r.color_camera.width) + "x" +
                    std::to_string(r.color_camera.height) + ")");
      if (in_color)
        renderer.render(mesh.view(), r.color_camera, T_color_object.cast<Scalar>(), maps);
      else
        renderer.render(mesh.view(), camera.projection(), report.T_camera_object, maps);
      draw_model(rgb, w, h, maps, report.state);
      if (r.particles > 0) {  // the filter's spread, in the camera drawn in
        posekit_examples::Canvas canvas{std::move(rgb), w, h};
        if (in_color)
          posekit_examples::draw_particles(canvas, r.color_camera, filter_stage.filter(), T_color_depth.cast<Scalar>());
        else
          posekit_examples::draw_particles(canvas, camera.projection(), filter_stage.filter());
        rgb = std::move(canvas.rgb);
      }
      char name[64];
      std::snprintf(name, sizeof name, "/track_%04d.png", k);
      if (!stbi_write_png((r.overlay_dir + name).c_str(), w, h, 3, rgb.data(), w * 3))
        return fail(r.overlay_dir + name + ": cannot write (does the directory exist?)");
    }
    if (frames % 25 == 0)
      std::fprintf(stderr, "track_depth: frame %d, %s, %.1f ms\n", k, posekit::depth::to_string(report.state), t_ms);
  }
  if (frames == 0) return fail(r.depth_path(r.first) + ": no frames");
  std::sort(ms.begin(), ms.end());
  std::printf(
      "%d frames: Tracking %d, Uncertain %d, Lost %d; median %.2f ms per frame (filter + pyramid + render + ICP, %d thread%s)\n",
      frames, counts[0], counts[1], counts[2], ms[ms.size() / 2], r.threads, r.threads == 1 ? "" : "s");
  if (r.redetect) std::printf("redetect: %d frame(s) re-initialised, %zu keyframe(s)\n", redetections, redetector.keyframes());
  std::printf("poses in %s\n", r.poses_path.c_str());
  return 0;
}

int main(int argc, char** argv) {
  CLI::App app{"Track a CAD model (.obj/.ply/.cao, metres) through an RGB-D sequence with posekit's depth tracker"};
  Run r;
  std::string depth_pattern, color_pattern, tum_dir, intrinsics_text, init_spec;
  std::string distortion_text, extrinsics_spec, color_intrinsics_text;
  bool inverse_distortion = false, model_z_up = false;
  app.add_option("--model", r.model_path, "the object's mesh (.obj, .ply or ViSP .cao), in metres")->required();
  app.add_flag("--model-z-up", model_z_up,
               "poses refer to the Y-up mesh turned +90 deg about X into a Z-up frame, as ViSP's render-based tracker "
               "(Panda3D) loads OBJ files (visp_rbt_rgbd_sequence/init/*.json)");
  auto* depth_opt =
      app.add_option("--depth", depth_pattern, "depth frames: printf pattern of 16-bit PNGs, e.g. dir/depth_%04d.png");
  app.add_option("--color", color_pattern, "colour frames (printf pattern, JPG/PNG), for --overlay");
  auto* tum_opt = app.add_option("--tum", tum_dir, "a TUM RGB-D folder (depth.txt, rgb.txt) instead of --depth/--color");
  depth_opt->excludes(tum_opt);
  app.add_option("--depth-scale", r.depth_scale, "metres per depth unit (0.001 for millimetres; TUM: 0.0002)")
      ->check(posekit_examples::positive());
  app.add_option("--depth-offset", r.depth_offset, "metres added to every measured depth (metres = scale * raw + offset)");
  app.add_option("--intrinsics", intrinsics_text, "\"fx fy cx cy\" of the depth camera")->required();
  app.add_option("--depth-distortion", distortion_text, "\"k1 k2 p1 p2 k3\": the depth camera's Brown-Conrady coefficients");
  app.add_flag("--inverse-distortion", inverse_distortion,
               "the coefficients map pixels to rays (inverse Brown-Conrady, RealSense)");
  app.add_option(
      "--depth-M-color", extrinsics_spec,
      "X_depth = M X_colour (file or pose string): a separate depth camera; --init and --poses stay the colour camera's");
  app.add_option("--color-intrinsics", color_intrinsics_text,
                 "\"fx fy cx cy\" of the colour camera, for overlays with --depth-M-color");
  app.add_option("--first", r.first, "first frame index")->check(posekit_examples::non_negative());
  app.add_option("--last", r.last, "last frame index (inclusive; default: until a frame is missing)");
  auto* init_opt =
      app.add_option("--init", init_spec,
                     "initial cMo: 4x4 JSON file, ViSP .pos file, or \"tx ty tz qx qy qz qw\"; or \"auto\": find the "
                     "model in the first depth frame among the surfaces off its support planes");
  std::string window_text;
  auto* window_opt = app.add_option("--init-window", window_text,
                                    "\"x y w h\": find the model in the first depth frame inside this window (top-left "
                                    "corner, width, height in depth pixels) instead of --init; with --color, CAMSHIFT's "
                                    "window re-seeds a lost tracker");
  init_opt->excludes(window_opt);
  app.add_option("--poses", r.poses_path, "write one line per frame: frame tx ty tz qx qy qz qw (cMo)")->required();
  app.add_option("--csv", r.csv_path, "write per-frame figures (CSV)");
  app.add_option("--overlay", r.overlay_dir, "write overlay PNGs into this directory (must exist)");
  app.add_option("--every", r.every, "overlay every K frames")->check(posekit_examples::positive());
  app.add_option("--threads", r.threads, "ICP threads (OpenMP; 1 = serial)")->check(posekit_examples::non_negative());
  app.add_flag("--no-velocity", r.no_velocity, "predict the last pose instead of constant velocity");
  app.add_option("--particles", r.particles, "N > 0: a particle filter of N particles predicts each frame's pose")
      ->check(posekit_examples::non_negative());
  app.add_option("--recursions", r.recursions, "with --particles: annealed recursions per frame")
      ->check(posekit_examples::positive());
  app.add_option("--refine", r.refine, "with --particles: the heaviest K particles refined by ICP per recursion")
      ->check(posekit_examples::non_negative());
  app.add_flag("--redetect", r.redetect,
               "re-initialise a lost tracker from ORB features of the colour frames matched to keyframes (needs OpenCV, "
               "--color or --tum, and --color-intrinsics with --depth-M-color)");
  std::string blank_text;
  app.add_option("--blank-frames", blank_text, "frames to replace by empty ones, e.g. \"21-30,40\" (tests re-initialisation)");
  if (const int code = posekit_examples::parse(app, argc, argv); code >= 0) return code;
  if (depth_pattern.empty() && tum_dir.empty()) return fail("give --depth PATTERN or --tum DIR");
  if (init_spec.empty() && window_text.empty()) return usage("give --init POSE, --init auto or --init-window \"x y w h\"");
  if (init_spec == "auto") {
    if (!extrinsics_spec.empty()) return usage("--init auto needs registered depth (no --depth-M-color)");
    r.init_auto = true;
  }
  if (!window_text.empty()) {
    if (!posekit_examples::parse_pixel_window(window_text, r.init_window))
      return usage("--init-window \"" + window_text + "\": expected \"x y w h\" with w, h > 0");
    if (!extrinsics_spec.empty()) return usage("--init-window needs registered depth (no --depth-M-color)");
    r.has_init_window = true;
  }
  if (!blank_text.empty() && !posekit_examples::parse_frame_ranges(blank_text, r.blank))
    return usage("--blank-frames \"" + blank_text + "\": expected frame ranges such as \"21-30,40\"");
  if (r.redetect && color_pattern.empty() && tum_dir.empty()) return usage("--redetect needs --color or --tum");
  if (r.redetect && !extrinsics_spec.empty() && color_intrinsics_text.empty())
    return usage("--redetect with --depth-M-color needs --color-intrinsics");
  if (r.redetect && !posekit_examples::OrbFeatures::available()) return fail(posekit_examples::no_orb_message());
  if (!depth_pattern.empty() && !posekit_examples::valid_pattern(depth_pattern))
    return fail("--depth " + depth_pattern + ": needs exactly one integer conversion such as %04d");
  if (!color_pattern.empty() && !posekit_examples::valid_pattern(color_pattern))
    return fail("--color " + color_pattern + ": needs exactly one integer conversion such as %04d");

  float fx = 0, fy = 0, cx = 0, cy = 0;
  if (!posekit_examples::parse_intrinsics(intrinsics_text, fx, fy, cx, cy))
    return fail("--intrinsics \"" + intrinsics_text + "\": expected \"fx fy cx cy\" with fx, fy > 0");
  std::vector<float> k;
  if (!distortion_text.empty()) {
    std::istringstream in(distortion_text);
    float v = 0;
    while (in >> v) k.push_back(v);
    if (!in.eof() || k.size() != 5)
      return fail("--depth-distortion \"" + distortion_text + "\": expected 5 numbers \"k1 k2 p1 p2 k3\"");
  } else if (inverse_distortion) {
    return fail("--inverse-distortion needs --depth-distortion");
  }
  posekit::render::Mesh<Scalar> mesh;
  std::string error;
  const bool cao = r.model_path.size() > 4 && r.model_path.compare(r.model_path.size() - 4, 4, ".cao") == 0;
  if (!(cao ? posekit_examples::read_cao(r.model_path, mesh, error) : posekit_examples::read_mesh(r.model_path, mesh, error)))
    return fail(error);
  if (model_z_up) posekit_examples::turn_y_up_to_z_up(mesh);
  if (!init_spec.empty() && !r.init_auto && !posekit_examples::parse_pose(init_spec, r.T_init_color, error))
    return fail("--init " + error);
  if (!extrinsics_spec.empty() && !posekit_examples::parse_pose(extrinsics_spec, r.T_depth_color, error))
    return fail("--depth-M-color " + error);
  float cfx = 0, cfy = 0, ccx = 0, ccy = 0;
  if (!color_intrinsics_text.empty() && !posekit_examples::parse_intrinsics(color_intrinsics_text, cfx, cfy, ccx, ccy))
    return fail("--color-intrinsics \"" + color_intrinsics_text + "\": expected \"fx fy cx cy\" with fx, fy > 0");

  std::vector<posekit_examples::TumFrame> tum;
  if (!tum_dir.empty()) {
    if (!posekit_examples::read_tum(tum_dir, tum, error)) return fail(error);
    if (r.last < 0 || r.last >= int(tum.size())) r.last = int(tum.size()) - 1;
  }
  auto depth_path = [&](int k) {
    return tum.empty() ? posekit_examples::format_frame(depth_pattern, k) : tum[std::size_t(k)].depth;
  };
  auto color_path = [&](int k) {
    return tum.empty() ? (color_pattern.empty() ? std::string() : posekit_examples::format_frame(color_pattern, k))
                       : tum[std::size_t(k)].rgb;
  };

  posekit::Image<Scalar> depth;
  if (!posekit_examples::read_depth(depth_path(r.first), r.depth_scale, depth, error, r.depth_offset)) return fail(error);
  if (!color_intrinsics_text.empty()) {
    int w = depth.width(), h = depth.height();
    std::vector<unsigned char> rgb;
    if (!color_path(r.first).empty() && !posekit_examples::read_rgb(color_path(r.first), rgb, w, h, error)) return fail(error);
    r.color_camera = posekit::camera::Pinhole<Scalar>(cfx, cfy, ccx, ccy, w, h);
    r.has_color_camera = true;
  }
  r.depth_path = depth_path;
  r.color_path = color_path;
  const posekit::camera::Pinhole<Scalar> pinhole(fx, fy, cx, cy, depth.width(), depth.height());
  if (k.empty()) return run(posekit::camera::PinholeCamera<Scalar>(pinhole), r, mesh, depth);
  if (inverse_distortion)
    return run(posekit::camera::InverseBrownConradyCamera<Scalar>(
                   pinhole, posekit::camera::InverseBrownConrady<Scalar>(k[0], k[1], k[2], k[3], k[4])),
               r, mesh, depth);
  return run(
      posekit::camera::BrownConradyCamera<Scalar>(pinhole, posekit::camera::BrownConrady<Scalar>(k[0], k[1], k[2], k[3], k[4])),
      r, mesh, depth);
}
