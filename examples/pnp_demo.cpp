// pnp_demo: posekit's self-contained demo (needs nothing but the repo).
//
// It builds a procedural mechanical part (an L-bracket with a cylindrical boss), moves it along
// a smooth trajectory in front of a 640x480 pinhole camera, and for every frame synthesises
// 2D detections of its surface points: Gaussian pixel noise, a moving occluder that hides some
// points, and a fraction of gross outliers (detections displaced 20-200 px). It then tracks
// the pose frame to frame with three estimators built from posekit's parts:
//
//   L2     Levenberg-Marquardt on plain least squares
//   Huber  Levenberg-Marquardt + IRLS, Huber kernel, MAD scale
//   Tukey  Levenberg-Marquardt + IRLS, Tukey kernel, MAD scale (pose::refine_pnp)
//
// and prints the per-frame error against the known ground truth, ms per frame, and a summary.
// With --overlay DIR it writes PNGs of the detections and the model wireframe at the
// estimated pose. Real data: replace the synthetic detections by your own 2D-3D matches and
// call posekit::pose::refine_pnp the same way.

#include <posekit/posekit.hpp>

#include "io/cli.hpp"

#include <CLI/CLI.hpp>
#include <stb/stb_image_write.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

namespace {

using Scalar = double;
using Vec2 = posekit::Vector2<Scalar>;
using Vec3 = posekit::Vector3<Scalar>;
using Pose = posekit::Isometry3<Scalar>;
using Camera = posekit::camera::PinholeCamera<Scalar>;

struct Box {
  Vec3 min, max;
};

/// The procedural part: two boxes forming an L and a cylinder standing on the base.
struct Part {
  std::vector<Box> boxes{{Vec3(-0.12, -0.08, -0.02), Vec3(0.12, 0.08, 0.02)},
                         {Vec3(-0.12, -0.08, 0.02), Vec3(-0.08, 0.08, 0.14)}};
  Vec3 boss_centre{0.05, 0.0, 0.02};
  double boss_radius = 0.035, boss_height = 0.06;

  /// A point of the boss's top disk at angle a and squared radius fraction v in [0, 1]
  /// (uniform over the disk for uniform a and v).
  Vec3 top_disk_point(double a, double v) const {
    const double r = boss_radius * std::sqrt(v);
    return Vec3(r * std::cos(a), r * std::sin(a), boss_height);
  }

  std::vector<Vec3> sample_surface(std::mt19937& rng, int n) const {
    std::uniform_real_distribution<double> u(0, 1);
    std::vector<Vec3> points;
    while (static_cast<int>(points.size()) < n) {
      if (u(rng) < 0.3) {  // on the boss's side or top
        const double a = 2 * posekit::kPi * u(rng);
        if (u(rng) < 0.7)
          points.push_back(boss_centre + Vec3(boss_radius * std::cos(a), boss_radius * std::sin(a), boss_height * u(rng)));
        else  // uniform on the top disk
          points.push_back(boss_centre + top_disk_point(a, u(rng)));
        continue;
      }
      const Box& b = boxes[u(rng) < 0.6 ? 0 : 1];
      Vec3 p;  // one draw a statement: argument order is unspecified, the demo's scene is not
      for (int k = 0; k < 3; ++k) p(k) = b.min(k) + u(rng) * (b.max(k) - b.min(k));
      const int axis = static_cast<int>(u(rng) * 3) % 3;  // snap one coordinate to a face
      p(axis) = u(rng) < 0.5 ? b.min(axis) : b.max(axis);
      points.push_back(p);
    }
    return points;
  }

  /// Wireframe segments for the overlay.
  std::vector<std::array<Vec3, 2>> edges() const {
    std::vector<std::array<Vec3, 2>> e;
    for (const Box& b : boxes) {
      auto corner = [&](int i) {
        return Vec3(i & 1 ? b.max.x() : b.min.x(), i & 2 ? b.max.y() : b.min.y(), i & 4 ? b.max.z() : b.min.z());
      };
      for (int i = 0; i < 8; ++i)
        for (int bit : {1, 2, 4})
          if (!(i & bit)) e.push_back({corner(i), corner(i | bit)});
    }
    for (double z : {0.0, boss_height}) {
      for (int k = 0; k < 24; ++k) {
        const double a0 = 2 * posekit::kPi * k / 24, a1 = 2 * posekit::kPi * (k + 1) / 24;
        e.push_back({boss_centre + Vec3(boss_radius * std::cos(a0), boss_radius * std::sin(a0), z),
                     boss_centre + Vec3(boss_radius * std::cos(a1), boss_radius * std::sin(a1), z)});
      }
    }
    return e;
  }
};

/// Ground-truth pose of the part at frame k of n: a slow tumble and drift at 0.65-0.8 m.
Pose ground_truth(int k, int n) {
  const double t = n > 1 ? double(k) / double(n - 1) : 0.0;
  const double s = std::sin(2 * posekit::kPi * t), c = std::cos(2 * posekit::kPi * t);
  Pose T = Pose::Identity();
  T.linear() = posekit::so3::exp(Vec3(-2.0 + 0.35 * s, 0.5 * t - 0.25, 0.4 * c));
  T.translation() = Vec3(0.06 * s, 0.03 * c, 0.65 + 0.15 * t);
  return T;
}

struct Frame {
  std::vector<Vec3> points;
  std::vector<Vec2> pixels;
  std::vector<bool> outlier;
  int occluded = 0;
};

Frame synthesise(const Camera& camera, const std::vector<Vec3>& model, const Pose& T_camera_object, int k, int n, double noise_px,
                 double outlier_fraction, std::mt19937& rng) {
  std::normal_distribution<double> noise(0, noise_px);
  std::uniform_real_distribution<double> u(0, 1);
  // A vertical bar (say, a robot arm) sweeping across the image.
  const double bar_x = 120 + 400.0 * (n > 1 ? double(k) / double(n - 1) : 0.0), bar_half_width = 45;
  Frame f;
  for (const Vec3& X : model) {
    Vec2 pixel;
    if (!camera.project(T_camera_object * X, pixel)) continue;
    if (std::abs(pixel.x() - bar_x) < bar_half_width) {
      ++f.occluded;
      continue;
    }
    const bool outlier = u(rng) < outlier_fraction;
    if (outlier) {
      const double a = 2 * posekit::kPi * u(rng), d = 20 + 180 * u(rng);
      pixel += Vec2(d * std::cos(a), d * std::sin(a));
    } else {
      const double du = noise(rng);
      pixel += Vec2(du, noise(rng));
    }
    f.points.push_back(X);
    f.pixels.push_back(pixel);
    f.outlier.push_back(outlier);
  }
  return f;
}

// ---- overlay drawing (RGB, stb_image_write) ------------------------------------------------
struct Canvas {
  int w, h;
  std::vector<unsigned char> rgb;
  Canvas(int w_, int h_) : w(w_), h(h_), rgb(static_cast<std::size_t>(w_ * h_ * 3), 40) {}
  void dot(int x, int y, std::array<unsigned char, 3> c, int r = 1) {
    for (int dy = -r; dy <= r; ++dy)
      for (int dx = -r; dx <= r; ++dx) {
        const int px = x + dx, py = y + dy;
        if (px < 0 || py < 0 || px >= w || py >= h) continue;
        std::copy(c.begin(), c.end(), rgb.begin() + 3 * (py * w + px));
      }
  }
  void line(Vec2 a, Vec2 b, std::array<unsigned char, 3> c) {
    const int steps = static_cast<int>(std::max(std::abs(b.x() - a.x()), std::abs(b.y() - a.y()))) + 1;
    for (int i = 0; i <= steps; ++i) {
      const Vec2 p = a + (b - a) * (double(i) / steps);
      dot(static_cast<int>(std::lround(p.x())), static_cast<int>(std::lround(p.y())), c, 0);
    }
  }
};

bool write_overlay(const std::string& path, const Camera& camera, const Part& part, const Frame& f, const Pose& T_estimated,
                   double bar_x) {
  Canvas canvas(camera.width(), camera.height());
  for (int y = 0; y < canvas.h; ++y)  // the occluder
    for (int x = std::max(0, int(bar_x - 45)); x < std::min(canvas.w, int(bar_x + 45)); ++x) canvas.dot(x, y, {90, 90, 90}, 0);
  for (std::size_t i = 0; i < f.points.size(); ++i) {
    if (f.outlier[i])
      canvas.dot(int(f.pixels[i].x()), int(f.pixels[i].y()), {230, 60, 60}, 1);
    else
      canvas.dot(int(f.pixels[i].x()), int(f.pixels[i].y()), {80, 220, 80}, 1);
  }
  for (const auto& e : part.edges()) {
    Vec2 a, b;
    if (camera.project_unbounded(T_estimated * e[0], a) && camera.project_unbounded(T_estimated * e[1], b))
      canvas.line(a, b, {90, 160, 255});
  }
  return stbi_write_png(path.c_str(), canvas.w, canvas.h, 3, canvas.rgb.data(), canvas.w * 3) != 0;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + long(v.size() / 2), v.end());
  return v[v.size() / 2];
}

struct Track {
  const char* name;
  Pose T;
  std::vector<double> rot_deg, trans_mm, ms;
  int failures = 0;
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"posekit demo: robust PnP tracking of a synthetic mechanical part with outliers and occlusion"};
  int frames = 60, points = 200, seed = 1, every = 15;
  double outliers = 0.3, noise = 0.5, start_deg = 15.0;
  std::string overlay;
  bool quiet = false;
  app.add_option("--frames", frames, "number of frames")->check(CLI::Range(1, 100000));
  app.add_option("--points", points, "model surface points")->check(CLI::Range(6, 1000000));
  app.add_option("--outliers", outliers, "fraction of gross outlier detections")->check(CLI::Range(0.0, 0.9));
  app.add_option("--noise", noise, "pixel noise sigma")->check(CLI::Range(0.0, 20.0));
  app.add_option("--start-error", start_deg, "rotation error of the frame-0 initial guess, degrees")
      ->check(CLI::Range(0.0, 60.0));
  app.add_option("--seed", seed, "random seed");
  app.add_option("--overlay", overlay, "directory for overlay PNGs");
  app.add_option("--every", every, "write an overlay every K frames")->check(posekit_examples::positive());
  app.add_flag("--quiet", quiet, "print only the summary");
  if (const int code = posekit_examples::parse(
          app, argc, argv,
          "Exit status: 0 when the Tukey IRLS tracker holds every frame (1 deg / 10 mm), 1 otherwise or for a file "
          "error, 2 for a usage error.");
      code >= 0)
    return code;

  const Camera camera(posekit::camera::Pinhole<Scalar>(600, 600, 319.5, 239.5, 640, 480));
  const Part part;
  std::mt19937 rng(static_cast<unsigned>(seed));
  const std::vector<Vec3> model = part.sample_surface(rng, points);

  // Frame-0 initial guess: the truth perturbed by start_deg about a random axis and 3 cm.
  std::normal_distribution<double> g(0, 1);
  posekit::Vector6<Scalar> d;
  Vec3 axis;
  for (int k = 0; k < 3; ++k) axis(k) = g(rng);
  axis.normalize();
  d << 0.03, -0.02, 0.03, 0, 0, 0;
  d.tail<3>() = axis * (start_deg * posekit::kPi / 180);
  const Pose T0 = posekit::se3::retract(ground_truth(0, frames), d);

  Track tracks[3] = {{"L2", T0, {}, {}, {}, 0}, {"Huber", T0, {}, {}, {}, 0}, {"Tukey", T0, {}, {}, {}, 0}};
  posekit::solve::LevenbergMarquardt<Scalar> lm;
  posekit::solve::IrlsOptions<Scalar> irls_options;
  irls_options.min_scale = 0.5;

  if (!quiet) std::printf("frame  points  outliers  occluded | Tukey: rot[deg]  trans[mm]    ms | L2: rot[deg] trans[mm]\n");
  for (int k = 0; k < frames; ++k) {
    const Pose T_true = ground_truth(k, frames);
    const Frame f = synthesise(camera, model, T_true, k, frames, noise, outliers, rng);
    const auto n = f.points.size();
    for (int m = 0; m < 3; ++m) {
      Track& tr = tracks[m];
      Pose T = tr.T;  // constant-position prediction from the previous frame
      const auto t0 = std::chrono::steady_clock::now();
      bool usable = false;
      if (m == 0) {
        posekit::pose::ReprojectionProblem<Camera, posekit::robust::L2<Scalar>> p(camera, f.points.data(), f.pixels.data(), n);
        usable = lm.solve(p, T).usable();
      } else if (m == 1) {
        posekit::pose::ReprojectionProblem<Camera, posekit::robust::Huber<Scalar>> p(camera, f.points.data(), f.pixels.data(), n);
        usable = posekit::solve::irls(lm, p, T, irls_options).usable();
      } else {
        usable = posekit::pose::refine_pnp(camera, f.points.data(), f.pixels.data(), n, T).usable();
      }
      const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      if (usable)
        tr.T = T;
      else
        ++tr.failures;
      tr.rot_deg.push_back(posekit::se3::rotation_distance(tr.T, T_true) * 180 / posekit::kPi);
      tr.trans_mm.push_back(posekit::se3::translation_distance(tr.T, T_true) * 1000);
      tr.ms.push_back(ms);
    }
    int n_out = static_cast<int>(std::count(f.outlier.begin(), f.outlier.end(), true));
    if (!quiet)
      std::printf("%5d  %6zu  %8d  %8d | %14.4f  %9.3f  %5.2f | %12.3f %9.1f\n", k, n, n_out, f.occluded,
                  tracks[2].rot_deg.back(), tracks[2].trans_mm.back(), tracks[2].ms.back(), tracks[0].rot_deg.back(),
                  tracks[0].trans_mm.back());
    if (!overlay.empty() && (k % every == 0 || k == frames - 1)) {
      char name[64];
      std::snprintf(name, sizeof(name), "/pnp_%04d.png", k);
      const double bar_x = 120 + 400.0 * (frames > 1 ? double(k) / double(frames - 1) : 0.0);
      if (!write_overlay(overlay + name, camera, part, f, tracks[2].T, bar_x)) {
        std::fprintf(stderr, "pnp_demo: cannot write overlay %s%s\n", overlay.c_str(), name);
        return 1;
      }
    }
  }

  std::printf("\n%d frames, %d model points, %.0f%% gross outliers, %.2f px noise, frame-0 start %.0f deg off\n", frames, points,
              outliers * 100, noise, start_deg);
  std::printf("estimator  median rot[deg]  max rot[deg]  median trans[mm]  max trans[mm]  median ms  failures\n");
  for (const Track& tr : tracks)
    std::printf("%-9s  %15.4f  %12.4f  %16.3f  %13.3f  %9.3f  %8d\n", tr.name, median(tr.rot_deg),
                *std::max_element(tr.rot_deg.begin(), tr.rot_deg.end()), median(tr.trans_mm),
                *std::max_element(tr.trans_mm.begin(), tr.trans_mm.end()), median(tr.ms), tr.failures);
  if (!overlay.empty()) std::printf("overlays (Tukey pose; green inliers, red outliers, grey occluder): %s\n", overlay.c_str());

  // The demo checks itself: the robust tracker must hold every frame.
  const Track& tukey = tracks[2];
  const double worst_rot = *std::max_element(tukey.rot_deg.begin(), tukey.rot_deg.end());
  const double worst_trans = *std::max_element(tukey.trans_mm.begin(), tukey.trans_mm.end());
  const bool ok = tukey.failures == 0 && worst_rot < 1.0 && worst_trans < 10.0;
  std::printf("%s: Tukey IRLS worst frame %.3f deg / %.2f mm (bar: 1 deg / 10 mm)\n", ok ? "OK" : "FAILED", worst_rot,
              worst_trans);
  return ok ? 0 : 1;
}
