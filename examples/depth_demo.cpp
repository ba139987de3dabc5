// depth_demo: posekit's main job, self-contained (needs nothing but the repo).
//
// posekit synthesises a depth sequence (depth/synthetic.hpp): a procedural mechanical part
// (render::make_bracket) tumbling in front of a wall, rendered by posekit's software
// rasteriser at 640x480 with Kinect-like noise, 1 mm quantisation, dropouts and a bar that
// sweeps across the part for the middle third of the sequence. The depth tracker
// (depth/tracker.hpp: bilateral filter, 3-level vertex/normal pyramid, render of the model at
// the predicted pose, coarse-to-fine projective point-to-plane ICP with a Tukey kernel,
// distance / normal / reprojection gates) follows the part from a perturbed first pose, and
// the demo prints each frame's error against the known ground truth, the ms per frame and the
// tracking state, then a summary. With --overlay DIR it writes PNGs every --every frames: the
// depth image in grey, the model's silhouette at the tracked pose in green (red when not
// Tracking), the occluder's pixels tinted.
//
// Real data: examples/track_depth runs the same tracker on recorded RGB-D frames (see the
// README); in your code, replace SyntheticSequence::frame by your sensor's depth in metres.
//
// Exit status: 0 when every frame was tracked and the 90th-percentile error is under
// --max-deg / --max-mm, 1 otherwise (so CI notices a regression), 2 for a usage error.

#include <posekit/depth/synthetic.hpp>
#include <posekit/depth/tracker.hpp>

#include "io/cli.hpp"

#include <CLI/CLI.hpp>
#include <stb/stb_image_write.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

namespace {

using Scalar = float;
using Pose = posekit::Isometry3<Scalar>;

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const std::size_t k = std::min(v.size() - 1, static_cast<std::size_t>(q * double(v.size() - 1) + 0.5));
  return v[k];
}

/// Depth in grey (near bright), the tracked model's silhouette outline, the occluder tinted.
bool write_overlay(const std::string& path, const posekit::Image<Scalar>& depth, const posekit::render::RenderMaps<Scalar>& scene,
                   const posekit::render::RenderMaps<Scalar>& tracked, bool tracking) {
  const int W = depth.width(), H = depth.height();
  std::vector<unsigned char> rgb(static_cast<std::size_t>(W * H * 3));
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      unsigned char* px = &rgb[static_cast<std::size_t>(3 * (y * W + x))];
      const Scalar d = depth(x, y);
      const int g = d > 0 ? std::clamp(static_cast<int>(255 - (d - 0.3f) * 320), 30, 255) : 0;
      px[0] = px[1] = px[2] = static_cast<unsigned char>(g);
      if (scene.face(x, y) >= posekit::depth::SyntheticSequence<Scalar>::kBarFaces) {
        px[0] = static_cast<unsigned char>(g / 2);
        px[1] = static_cast<unsigned char>(g / 2);
      }
      const bool inside = tracked.face(x, y) >= 0;
      bool edge = false;
      for (int k = 0; k < 4 && inside; ++k) {
        const int u = x + (k == 0) - (k == 1), v = y + (k == 2) - (k == 3);
        if (u < 0 || v < 0 || u >= W || v >= H || tracked.face(u, v) < 0) edge = true;
      }
      if (edge) {
        px[0] = tracking ? 40 : 255;
        px[1] = tracking ? 255 : 40;
        px[2] = 40;
      }
    }
  return stbi_write_png(path.c_str(), W, H, 3, rgb.data(), W * 3) != 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"posekit depth tracking demo on a synthesised sequence with known ground truth"};
  int frames = 120, every = 10;
  unsigned seed = 1;
  std::string overlay, csv;
  bool quiet = false, no_noise = false, no_occluder = false, no_filter = false, no_velocity = false;
  double init_deg = 3.0, init_mm = 10.0, max_deg = 1.0, max_mm = 5.0;
  app.add_option("--frames", frames, "frames to synthesise and track")->check(CLI::Range(2, 100000));
  app.add_option("--seed", seed, "noise seed");
  app.add_option("--overlay", overlay, "write overlay PNGs into this directory (must exist)");
  app.add_option("--every", every, "overlay every K frames")->check(posekit_examples::positive());
  app.add_option("--csv", csv, "write per-frame figures to this CSV file");
  app.add_option("--init-deg", init_deg, "rotation error of the initial pose, degrees");
  app.add_option("--init-mm", init_mm, "translation error of the initial pose, mm");
  app.add_option("--max-deg", max_deg, "fail when the 90th-percentile rotation error exceeds this");
  app.add_option("--max-mm", max_mm, "fail when the 90th-percentile translation error exceeds this");
  app.add_flag("--no-noise", no_noise, "render clean depth (no noise, no dropouts)");
  app.add_flag("--no-occluder", no_occluder, "no occluding bar");
  app.add_flag("--no-filter", no_filter, "track without the bilateral filter");
  app.add_flag("--no-velocity", no_velocity, "predict the last pose instead of constant velocity");
  app.add_flag("--quiet", quiet, "print the summary only");
  if (const int code = posekit_examples::parse(app, argc, argv,
                                               "Exit status: 0 when every frame was tracked within --max-deg / --max-mm at "
                                               "the 90th percentile, 1 otherwise, 2 for a usage error.");
      code >= 0)
    return code;

  posekit::depth::SyntheticSequence<Scalar>::Options so;
  so.frames = frames;
  so.seed = seed;
  so.noise = !no_noise;
  so.occluder = !no_occluder;
  posekit::depth::SyntheticSequence<Scalar> sequence(so);
  posekit::depth::TrackerOptions<Scalar> to;
  to.pyramid.filter = !no_filter;
  to.motion.enabled = !no_velocity;
  posekit::depth::DepthTracker<posekit::camera::PinholeCamera<Scalar>> tracker(sequence.camera(), to);
  if (posekit::Status s = tracker.set_model(sequence.model().view()); !s) {
    std::fprintf(stderr, "depth_demo: model: %s\n", s.message());
    return 1;
  }
  // The initial pose: the ground truth of frame 0 perturbed by init_deg about a fixed oblique
  // axis and init_mm along another (as a detector or a user's click would give).
  Pose T0 = sequence.pose(0);
  T0.linear() =
      Eigen::AngleAxisf(float(init_deg * posekit::kPi / 180), Eigen::Vector3f(1, 2, 3).normalized()).toRotationMatrix() *
      T0.linear();
  T0.translation() += Eigen::Vector3f(3, -2, 1).normalized() * float(init_mm / 1000);
  if (posekit::Status s = tracker.reset(T0); !s) {
    std::fprintf(stderr, "depth_demo: initial pose: %s\n", s.message());
    return 1;
  }
  std::FILE* csv_file = nullptr;
  if (!csv.empty()) {
    csv_file = std::fopen(csv.c_str(), "w");
    if (!csv_file) {
      std::fprintf(stderr, "depth_demo: cannot write %s\n", csv.c_str());
      return 1;
    }
    std::fprintf(csv_file, "frame,ms,iterations,model_points,inliers,fitness,rmse_mm,state,rot_err_deg,trans_err_mm\n");
  }

  posekit::Image<Scalar> depth;
  posekit::render::Renderer<Scalar> overlay_renderer;
  posekit::render::RenderMaps<Scalar> tracked_maps;
  posekit::depth::FrameReport<Scalar> report;
  std::vector<double> rot_err, trans_err, ms;
  int lost = 0, uncertain = 0;
  if (!quiet) std::printf("frame  state      rot_err[deg] trans_err[mm]  fitness  rmse[mm]  iters   ms\n");
  for (int k = 0; k < frames; ++k) {
    Pose T_gt;
    if (posekit::Status s = sequence.frame(k, depth, T_gt); !s) {
      std::fprintf(stderr, "depth_demo: frame %d: %s\n", k, s.message());
      return 1;
    }
    const auto t0 = std::chrono::steady_clock::now();
    const posekit::Status s = tracker.track(depth.view(), report);
    const double t_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    if (!s) {
      std::fprintf(stderr, "depth_demo: frame %d: %s\n", k, s.message());
      return 1;
    }
    const Pose E = report.T_camera_object * T_gt.inverse();
    const double e_deg = double(Eigen::AngleAxisf(E.linear()).angle()) * 180 / posekit::kPi;
    // Translation error at the part's centre (not the camera origin).
    const Eigen::Vector3f centre = T_gt * Eigen::Vector3f(0, 0, 0.03f);
    const double e_mm = double((E * centre - centre).norm()) * 1000;
    rot_err.push_back(e_deg);
    trans_err.push_back(e_mm);
    ms.push_back(t_ms);
    lost += report.state == posekit::depth::TrackingState::Lost;
    uncertain += report.state == posekit::depth::TrackingState::Uncertain;
    if (!quiet)
      std::printf("%5d  %-9s  %12.3f %13.2f  %7.3f  %8.2f  %5d  %5.2f\n", k, posekit::depth::to_string(report.state), e_deg, e_mm,
                  double(report.fitness), double(report.rmse) * 1000, report.iterations, t_ms);
    if (csv_file)
      std::fprintf(csv_file, "%d,%.3f,%d,%zu,%zu,%.4f,%.3f,%s,%.4f,%.3f\n", k, t_ms, report.iterations, report.model_points,
                   report.inliers, double(report.fitness), double(report.rmse) * 1000, posekit::depth::to_string(report.state),
                   e_deg, e_mm);
    if (!overlay.empty() && k % every == 0) {
      overlay_renderer.render(sequence.model().view(), sequence.camera().projection(), report.T_camera_object, tracked_maps);
      char name[64];
      std::snprintf(name, sizeof name, "/depth_%04d.png", k);
      if (!write_overlay(overlay + name, depth, sequence.last_render(), tracked_maps,
                         report.state == posekit::depth::TrackingState::Tracking)) {
        std::fprintf(stderr, "depth_demo: cannot write %s%s (does the directory exist?)\n", overlay.c_str(), name);
        return 1;
      }
    }
  }
  if (csv_file) std::fclose(csv_file);

  const double p90_deg = percentile(rot_err, 0.9), p90_mm = percentile(trans_err, 0.9);
  std::printf("\n%d frames, 640x480, one thread: Tracking %d, Uncertain %d, Lost %d\n", frames, frames - lost - uncertain,
              uncertain, lost);
  std::printf("rotation error    median %.3f deg, 90%% %.3f deg, max %.3f deg\n", percentile(rot_err, 0.5), p90_deg,
              percentile(rot_err, 1.0));
  std::printf("translation error median %.2f mm, 90%% %.2f mm, max %.2f mm\n", percentile(trans_err, 0.5), p90_mm,
              percentile(trans_err, 1.0));
  std::printf("time per frame    median %.2f ms, 90%% %.2f ms (filter + pyramid + render + ICP)\n", percentile(ms, 0.5),
              percentile(ms, 0.9));
  if (!overlay.empty()) std::printf("overlays in %s/depth_*.png\n", overlay.c_str());
  const bool ok = lost == 0 && p90_deg <= max_deg && p90_mm <= max_mm;
  if (!ok) std::printf("FAILED: lost frames or 90th-percentile error above %.2f deg / %.2f mm\n", max_deg, max_mm);
  return ok ? 0 : 1;
}
