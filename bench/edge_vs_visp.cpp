// edge_vs_visp: posekit's EdgeTracker and ViSP's vpMbGenericTracker (edge features only, the
// settings .xml shipped with the data) on the same frames from the same initial pose, in one
// run, one thread. Prints per-frame and median ms of both, their ratio, and how far apart the
// two poses are (rotation deg, translation mm at the model origin). Built only when Debian's
// libvisp-dev is installed (optional; never needed by the library or its tests).
//
//   edge_vs_visp --model teabox.cao --xml teabox.xml --frames frames/frame_%04d.png
//       --intrinsics "fx fy cx cy" --init teabox.0.pos [--first 0] [--last 38] [--csv out.csv]
//       [--overlay DIR --every K] [--recovery N [--recovery-step S] [--recovery-deg D --recovery-mm M]]
//
// --recovery N: after the run, restart both trackers from perturbed copies of ViSP's own pose
// (every S frames from --first, four perturbations of D deg about the model's centre and M mm,
// in fixed directions), run each N frames, and report how far each ends from ViSP's
// unperturbed track (mean reprojection distance of the model's vertices). ViSP's own track is
// the reference, so the test favours ViSP: it measures how each tracker pulls back onto it.

#include <posekit/edge/tracker.hpp>

#include "../examples/io/cli.hpp"
#include "../examples/io/cao_io.hpp"
#include "../examples/io/pose_compare.hpp"
#include "../examples/io/rgbd_io.hpp"
#include "visp_bridge.hpp"

#include <CLI/CLI.hpp>
#include <stb/stb_image_write.h>
#include <visp3/core/vpCameraParameters.h>
#include <visp3/core/vpHomogeneousMatrix.h>
#include <visp3/core/vpImage.h>
#include <visp3/mbt/vpMbGenericTracker.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace {
using Scalar = float;
using posekit_bench::configure;
using posekit_bench::from_visp;
using posekit_bench::to_visp;

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

struct RecoveryStats {
  std::vector<double> end;  ///< per run: distance from ViSP's track after N frames
  std::vector<int> start;   ///< and its first frame
  int failed = 0;           ///< runs the tracker gave up on (ViSP threw)
  void print(const char* who) const {
    double sum = 0;
    int far = 0;
    std::string where;
    for (std::size_t i = 0; i < end.size(); ++i) {
      sum += end[i];
      if (!(end[i] > 3)) continue;
      ++far;
      where += " " + std::to_string(start[i]);
    }
    std::printf("  %-8s mean %.2f px, median %.2f px, more than 3 px off in %d of %zu runs%s%s%s\n", who,
                end.empty() ? 0.0 : sum / double(end.size()), median(end), far + failed, end.size() + std::size_t(failed),
                failed ? " (counting failed runs)" : "", far ? "; starts:" : "", where.c_str());
  }
};
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"posekit's EdgeTracker against ViSP's edge tracker on the same frames"};
  std::string model, xml, pattern, intrinsics_text, init_spec, csv_path, overlay_dir, visp_poses_path;
  int every = 10;
  int first = 0, last = -1;
  app.add_option("--model", model, "ViSP .cao model")->required();
  app.add_option("--xml", xml, "ViSP tracker settings (.xml)")->required();
  app.add_option("--frames", pattern, "printf pattern of the frames")->required();
  app.add_option("--intrinsics", intrinsics_text, "\"fx fy cx cy\"")->required();
  app.add_option("--init", init_spec, "initial cMo (.pos, JSON or \"tx ty tz qx qy qz qw\")")->required();
  app.add_option("--first", first);
  app.add_option("--last", last);
  app.add_option("--csv", csv_path, "per-frame ms of both and the pose difference");
  app.add_option("--overlay", overlay_dir, "write PNGs of both poses' visible edges (posekit green, ViSP magenta)");
  app.add_option("--every", every, "overlay every K frames");
  app.add_option("--visp-poses", visp_poses_path,
                 "write ViSP's pose per frame: frame tx ty tz qx qy qz qw (cMo), as track_edges --poses");
  int recovery = 0, recovery_step = 10;
  double recovery_deg = 4, recovery_mm = 4;
  app.add_option("--recovery", recovery, "recovery test: frames each tracker runs from a perturbed copy of ViSP's pose (0: off)")
      ->check(posekit_examples::non_negative());
  app.add_option("--recovery-step", recovery_step, "frames between recovery starts")->check(posekit_examples::positive());
  app.add_option("--recovery-deg", recovery_deg, "rotation of the perturbations about the model's centre, degrees");
  app.add_option("--recovery-mm", recovery_mm, "translation of the perturbations, millimetres");
  if (const int code = posekit_examples::parse(app, argc, argv); code >= 0) return code;

  double fx = 0, fy = 0, cx = 0, cy = 0;
  if (!posekit_examples::parse_intrinsics(intrinsics_text, fx, fy, cx, cy)) {
    std::fprintf(stderr, "edge_vs_visp: --intrinsics \"%s\": expected \"fx fy cx cy\" with fx, fy > 0\n",
                 intrinsics_text.c_str());
    return 1;
  }
  std::string error;
  posekit::render::Mesh<Scalar> mesh;
  if (!posekit_examples::read_cao(model, mesh, error)) {
    std::fprintf(stderr, "edge_vs_visp: %s\n", error.c_str());
    return 1;
  }
  posekit::Isometry3<double> T_init;
  if (!posekit_examples::parse_pose(init_spec, T_init, error)) {
    std::fprintf(stderr, "edge_vs_visp: --init %s\n", error.c_str());
    return 1;
  }
  posekit::Image<std::uint8_t> grey;
  if (!posekit_examples::read_grey(posekit_examples::format_frame(pattern, first), grey, error)) {
    std::fprintf(stderr, "edge_vs_visp: %s: cannot read\n", posekit_examples::format_frame(pattern, first).c_str());
    return 1;
  }

  const posekit::camera::Pinhole<Scalar> camera(Scalar(fx), Scalar(fy), Scalar(cx), Scalar(cy), grey.width(), grey.height());
  posekit::edge::EdgeTracker<posekit::camera::Pinhole<Scalar>> ours(camera);
  ours.set_model(mesh.view());
  ours.reset(T_init.cast<Scalar>());

  vpMbGenericTracker visp(1, vpMbGenericTracker::EDGE_TRACKER);
  configure(visp, xml, model, fx, fy, cx, cy);
  vpImage<unsigned char> I(static_cast<unsigned int>(grey.height()), static_cast<unsigned int>(grey.width()));
  auto to_vp = [&] { std::copy(grey.data(), grey.data() + grey.size(), I.bitmap); };
  to_vp();
  visp.initFromPose(I, to_visp(T_init));

  posekit::edge::EdgeModel<Scalar> edges;
  edges.build(mesh.view());
  posekit::render::Renderer<Scalar> renderer;
  posekit::render::RenderMaps<Scalar> maps;
  std::vector<posekit::edge::ControlPoint<Scalar>> points;
  std::ofstream csv;
  if (!csv_path.empty()) {
    csv.open(csv_path);
    csv << "frame,posekit_ms,visp_ms,diff_deg,diff_mm,posekit_state\n";
  }
  std::ofstream visp_poses;
  if (!visp_poses_path.empty()) {
    visp_poses.open(visp_poses_path);
    if (!visp_poses) {
      std::fprintf(stderr, "edge_vs_visp: --visp-poses %s: cannot write\n", visp_poses_path.c_str());
      return 1;
    }
  }
  std::vector<double> ms_ours, ms_visp, diff_deg, diff_mm;
  std::vector<posekit::Image<std::uint8_t>> frames;    // for --recovery
  std::vector<posekit::Isometry3<double>> visp_track;  // ViSP's pose per frame from `first`
  int counts[3] = {0, 0, 0};
  posekit::edge::EdgeFrameReport<Scalar> report;
  for (int k = first; last < 0 || k <= last; ++k) {
    if (k != first) {
      const std::string path = posekit_examples::format_frame(pattern, k);
      if (!posekit_examples::read_grey(path, grey, error)) {
        if (last < 0) break;
        std::fprintf(stderr, "edge_vs_visp: %s: cannot read\n", path.c_str());
        return 1;
      }
      to_vp();
    }
    auto t0 = std::chrono::steady_clock::now();
    ours.track(posekit::ImageView<const std::uint8_t>(grey.view()), report);
    auto t1 = std::chrono::steady_clock::now();
    try {
      visp.track(I);
    } catch (const vpException& e) {
      std::fprintf(stderr, "edge_vs_visp: ViSP failed at frame %d: %s\n", k, e.getMessage());
      break;
    }
    auto t2 = std::chrono::steady_clock::now();
    ms_ours.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
    ms_visp.push_back(std::chrono::duration<double, std::milli>(t2 - t1).count());
    ++counts[static_cast<int>(report.state)];
    vpHomogeneousMatrix cMo;
    visp.getPose(cMo);
    const posekit::Isometry3<double> A = ours.pose().cast<double>(), B = from_visp(cMo);
    if (recovery > 0) {
      frames.push_back(grey);
      visp_track.push_back(B);
    }
    const double deg =
        posekit::so3::angle(posekit::so3::log(Eigen::Matrix3d(A.linear() * B.linear().transpose()))) * 180 / posekit::kPi;
    const double mm = (A.translation() - B.translation()).norm() * 1000;
    if (visp_poses.is_open()) {
      const Eigen::Quaterniond q(B.linear());
      char row[200];
      std::snprintf(row, sizeof row, "%d %.9f %.9f %.9f %.9f %.9f %.9f %.9f\n", k, B.translation().x(), B.translation().y(),
                    B.translation().z(), q.x(), q.y(), q.z(), q.w());
      visp_poses << row;
    }
    diff_deg.push_back(deg);
    diff_mm.push_back(mm);
    if (!overlay_dir.empty() && (k - first) % every == 0) {
      std::vector<unsigned char> rgb(grey.size() * 3);
      for (std::size_t i = 0; i < grey.size(); ++i) rgb[3 * i] = rgb[3 * i + 1] = rgb[3 * i + 2] = grey.data()[i];
      const unsigned char colours[2][3] = {{40, 230, 40}, {230, 40, 230}};
      for (int which = 0; which < 2; ++which) {
        const posekit::Isometry3<Scalar> T = (which == 0 ? A : B).cast<Scalar>();
        edges.classify(T);
        renderer.render(mesh.view(), camera, T, maps);
        posekit::edge::ControlPointOptions<Scalar> dense;
        dense.step = 1;
        dense.border = 0;
        dense.max_points = 100000;
        posekit::edge::sample_control_points(edges, camera, T, maps, dense, points);
        for (const auto& p : points) {
          const int x = int(std::lround(p.pixel.x())), y = int(std::lround(p.pixel.y()));
          if (x < 0 || y < 0 || x >= grey.width() || y >= grey.height()) continue;
          std::copy(colours[which], colours[which] + 3, &rgb[3 * (std::size_t(y) * std::size_t(grey.width()) + std::size_t(x))]);
        }
      }
      char name[64];
      std::snprintf(name, sizeof name, "/compare_%04d.png", k);
      stbi_write_png((overlay_dir + name).c_str(), grey.width(), grey.height(), 3, rgb.data(), grey.width() * 3);
    }
    if (csv.is_open()) {
      char row[160];
      std::snprintf(row, sizeof row, "%d,%.3f,%.3f,%.3f,%.2f,%s\n", k, ms_ours.back(), ms_visp.back(), deg, mm,
                    posekit::to_string(report.state));
      csv << row;
    }
  }
  const double mo = median(ms_ours), mv = median(ms_visp);
  std::vector<double> sorted_deg = diff_deg, sorted_mm = diff_mm;
  std::sort(sorted_deg.begin(), sorted_deg.end());
  std::sort(sorted_mm.begin(), sorted_mm.end());
  const std::size_t n = diff_deg.size(), p90 = n ? std::min(n - 1, n * 9 / 10) : 0;
  std::printf("%zu frames; posekit: Tracking %d, Uncertain %d, Lost %d\n", n, counts[0], counts[1], counts[2]);
  std::printf("median ms per frame: posekit %.3f, ViSP %.3f, ratio posekit/ViSP %.2f\n", mo, mv, mv > 0 ? mo / mv : 0.0);
  if (n)
    std::printf("posekit vs ViSP pose: median %.2f deg / %.1f mm, p90 %.2f deg / %.1f mm, max %.2f deg / %.1f mm\n",
                sorted_deg[n / 2], sorted_mm[n / 2], sorted_deg[p90], sorted_mm[p90], sorted_deg.back(), sorted_mm.back());
  if (recovery > 0) {
    // The model's vertices, each once (the edge model's welded ones), and its centre, the
    // pivot of the perturbations.
    std::vector<Eigen::Vector3d> vertices;
    for (const auto& v : edges.vertices()) vertices.push_back(v.cast<double>());
    Eigen::Vector3d lo = vertices.front(), hi = vertices.front();
    for (const auto& v : vertices) {
      lo = lo.cwiseMin(v);
      hi = hi.cwiseMax(v);
    }
    const Eigen::Vector3d centre = 0.5 * (lo + hi);
    // Four fixed perturbations (camera frame): rotation axes and translation directions.
    const Eigen::Vector3d axes[4] = {Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, 1, 0), Eigen::Vector3d(1, 1, 1).normalized(),
                                     Eigen::Vector3d(1, -1, 0).normalized()};
    const Eigen::Vector3d shifts[4] = {Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, 1, 0),
                                       Eigen::Vector3d(-1, 1, 1).normalized()};
    RecoveryStats stats_ours, stats_visp;
    const int n_frames = static_cast<int>(frames.size());
    for (int f = 0; f + recovery <= n_frames; f += recovery_step) {
      const Eigen::Vector3d c = visp_track[std::size_t(f)] * centre;
      for (int j = 0; j < 4; ++j) {
        posekit::Isometry3<double> D = posekit::Isometry3<double>::Identity();
        D.linear() = Eigen::AngleAxisd(recovery_deg * posekit::kPi / 180, axes[j]).toRotationMatrix();
        D.translation() = c - D.linear() * c + shifts[j] * (recovery_mm / 1000);
        const posekit::Isometry3<double> T_start = D * visp_track[std::size_t(f)];
        posekit::edge::EdgeTracker<posekit::camera::Pinhole<Scalar>> mine(camera);
        mine.set_model(mesh.view());
        mine.reset(T_start.cast<Scalar>());
        vpMbGenericTracker theirs(1, vpMbGenericTracker::EDGE_TRACKER);
        configure(theirs, xml, model, fx, fy, cx, cy);
        bool visp_ok = true;
        for (int g = f; g < f + recovery; ++g) {
          const posekit::Image<std::uint8_t>& frame = frames[std::size_t(g)];
          mine.track(posekit::ImageView<const std::uint8_t>(frame.view()), report);
          std::copy(frame.data(), frame.data() + frame.size(), I.bitmap);
          try {
            if (g == f) theirs.initFromPose(I, to_visp(T_start));
            theirs.track(I);
          } catch (const vpException&) {
            visp_ok = false;
            break;
          }
        }
        const posekit::Isometry3<double>& T_ref = visp_track[std::size_t(f + recovery - 1)];
        stats_ours.end.push_back(posekit_examples::vertex_distance(vertices, mine.pose().cast<double>(), T_ref, fx, fy));
        stats_ours.start.push_back(first + f);
        if (visp_ok) {
          vpHomogeneousMatrix cMo;
          theirs.getPose(cMo);
          stats_visp.end.push_back(posekit_examples::vertex_distance(vertices, from_visp(cMo), T_ref, fx, fy));
          stats_visp.start.push_back(first + f);
        } else {
          ++stats_visp.failed;
        }
      }
    }
    std::printf(
        "recovery: from ViSP's pose moved %.1f deg / %.1f mm (4 directions, every %d frames), after %d frames, distance "
        "from ViSP's unperturbed track (model vertices):\n",
        recovery_deg, recovery_mm, recovery_step, recovery);
    stats_ours.print("posekit");
    stats_visp.print("ViSP");
  }
  return 0;
}
