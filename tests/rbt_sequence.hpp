#pragma once
// The visp_rbt_rgbd_sequence (../shared/data; see its SOURCE.md): 99 real RGB-D frames of static
// objects seen by a handheld camera, and its approximate ground truth from the AprilTag board:
// cMo_k = grid[k] * gMo. As ViSP's own test (catchRBTDataset.cpp), gMo is the mean of
// inverse(grid[k]) * cMo_tracked[k] over the first 10 frames, so a constant offset of the
// hand-made initial pose is not counted as error. Runs a DepthTracker over the frames and
// measures its errors against that ground truth.

#include "../examples/io/mesh_io.hpp"
#include "../examples/io/rgbd_io.hpp"
#include "support.hpp"

#include <posekit/depth/tracker.hpp>
#include <posekit/depth/window_init.hpp>

#include <algorithm>
#include <chrono>
#include <string>
#include <vector>

namespace posekit_test {

/// The model's projected bounding box at T (the rbt camera), grown by `margin` pixels: the
/// window a 2D tracker would give.
inline posekit::PixelBox rbt_window(const posekit::render::Mesh<float>& mesh, const posekit::Isometry3<double>& T, int margin) {
  posekit::PixelBox box;
  for (const auto& v : mesh.vertices) {
    const Eigen::Vector3d p = T * v.cast<double>();
    box.add(static_cast<int>(607.178466796875 * p.x() / p.z() + 321.39129638671875),
            static_cast<int>(607.2342529296875 * p.y() / p.z() + 241.91822814941406));
  }
  return box.dilated(margin, 640, 480);
}

/// The AprilTag board in camera k (cMg: apriltag_data.json's "grid" entry k).
inline posekit::Isometry3<double> board_pose(const nlohmann::json& grid, int k) {
  Eigen::Matrix4d M;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) M(r, c) = grid[std::size_t(k)][std::size_t(r)][std::size_t(c)].get<double>();
  posekit::Isometry3<double> T;
  T.matrix() = M;
  return T;
}

struct RbtRun {
  std::string error;                     ///< non-empty when the data could not be read
  std::vector<double> rot_deg, trans_m;  ///< per frame, against the board's ground truth (gMo fitted, as ViSP)
  /// Against cMo_k = grid[k] inverse(grid[0]) cMo_0 (gMo from the initial pose): independent of
  /// what the tracker did, so the fair reference for "was a frame called Tracking wrong?".
  std::vector<double> rot_init_deg, trans_init_m;
  /// The fitted gMo against the one of the initial pose, inverse(grid[0]) cMo_0: how far the
  /// tracker's first 10 frames put the object from the hand-made initial pose.
  double init_offset_deg = 0, init_offset_m = 0;
  int tracking = 0, uncertain = 0, lost = 0;
  std::vector<bool> tracked;                      ///< per frame: reported Tracking
  std::vector<posekit::Isometry3<double>> poses;  ///< per frame: the tracker's cMo
  std::vector<double> ms;
  /// With a start window: the pose found in frame 0 (before tracking it) and the time taken.
  posekit::Isometry3<double> T_found = posekit::Isometry3<double>::Identity();
  double found_ms = 0;
  static double percentile(std::vector<double> v, double q) {
    if (v.empty()) return 0;
    std::sort(v.begin(), v.end());
    return v[std::min(v.size() - 1, static_cast<std::size_t>(q * double(v.size() - 1) + 0.5))];
  }
};

template <template <typename> class Metric = posekit::icp::Symmetric>
RbtRun run_rbt(const std::string& dir, const std::string& object, const posekit::depth::TrackerOptions<float>& options = {},
               int frames = full_or_instrumented(99, 30), const posekit::PixelBox* start_window = nullptr) {
  RbtRun run;
  posekit::render::Mesh<float> mesh;
  if (!posekit_examples::read_mesh(dir + "/models/" + object + "/" + object + ".obj", mesh, run.error)) return run;
  // The init/*.json poses refer to the model as ViSP's render-based tracker loads it (Panda3D,
  // Z-up): the OBJ's Y-up vertices turned +90 deg about X (docs/depth.md).
  posekit_examples::turn_y_up_to_z_up(mesh);
  posekit::Isometry3<double> cMo0;
  if (!posekit_examples::parse_pose(dir + "/init/" + object + ".json", cMo0, run.error)) return run;
  std::string text;
  if (!posekit_examples::read_text(dir + "/apriltag_data.json", text)) {
    run.error = dir + "/apriltag_data.json: cannot read";
    return run;
  }
  const nlohmann::json grid = nlohmann::json::parse(text)["grid"];
  auto cMg = [&](int k) { return board_pose(grid, k); };
  using Camera = posekit::camera::PinholeCamera<float>;
  const Camera camera(
      posekit::camera::Pinhole<float>(607.178466796875f, 607.2342529296875f, 321.39129638671875f, 241.91822814941406f, 640, 480));
  posekit::depth::DepthTracker<Camera, Metric> tracker(camera, options);
  tracker.set_model(mesh.view());
  posekit::Image<float> depth;
  if (start_window) {  // the pose from the window alone (depth/window_init.hpp)
    if (!posekit_examples::read_depth(dir + "/depth/depth_image_0000.png", 0.001f, depth, run.error)) return run;
    posekit::depth::WindowInitializer<decltype(tracker)> init;
    posekit::depth::WindowInitReport<float> found;
    const auto t0 = std::chrono::steady_clock::now();
    if (const posekit::Status s = init.initialise(tracker, depth.view(), *start_window, found); !s) {
      run.error = std::string("WindowInitializer: ") + s.message();
      return run;
    }
    run.found_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    run.T_found = tracker.pose().template cast<double>();
  } else {
    tracker.reset(cMo0.cast<float>());
  }
  posekit::depth::FrameReport<float> report;
  std::vector<posekit::Isometry3<double>>& estimates = run.poses;
  std::vector<bool> tracked;
  for (int k = 0; k < frames; ++k) {
    if (!posekit_examples::read_depth(posekit_examples::format_frame(dir + "/depth/depth_image_%04d.png", k), 0.001f, depth,
                                      run.error))
      return run;
    const auto t0 = std::chrono::steady_clock::now();
    tracker.track(depth.view(), report);
    run.ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    estimates.push_back(report.T_camera_object.cast<double>());
    tracked.push_back(report.state == posekit::depth::TrackingState::Tracking);
    run.tracking += report.state == posekit::depth::TrackingState::Tracking;
    run.uncertain += report.state == posekit::depth::TrackingState::Uncertain;
    run.lost += report.state == posekit::depth::TrackingState::Lost;
  }
  // gMo: the mean over the first 10 frames (quaternions sign-aligned, then normalised).
  Eigen::Vector4d q_sum = Eigen::Vector4d::Zero();
  Eigen::Vector3d t_sum = Eigen::Vector3d::Zero();
  const int n = std::min(10, frames);
  Eigen::Quaterniond q_ref = Eigen::Quaterniond::Identity();  // frame 0's, set in the loop
  for (int k = 0; k < n; ++k) {
    const posekit::Isometry3<double> g = cMg(k).inverse() * estimates[std::size_t(k)];
    Eigen::Quaterniond q(g.linear());
    if (k == 0) q_ref = q;
    if (q.dot(q_ref) < 0) q.coeffs() = -q.coeffs();
    q_sum += q.coeffs();
    t_sum += g.translation();
  }
  posekit::Isometry3<double> gMo = posekit::Isometry3<double>::Identity();
  gMo.linear() = Eigen::Quaterniond(q_sum.normalized()).toRotationMatrix();
  gMo.translation() = t_sum / n;
  const posekit::Isometry3<double> gMo_init = cMg(0).inverse() * cMo0;
  run.init_offset_deg = posekit::se3::rotation_distance(gMo, gMo_init) * 180 / posekit::kPi;
  run.init_offset_m = (gMo.translation() - gMo_init.translation()).norm();
  for (int k = 0; k < frames; ++k) {
    const posekit::Isometry3<double> gt = cMg(k) * gMo, &est = estimates[std::size_t(k)];
    run.rot_deg.push_back(posekit::se3::rotation_distance(est, gt) * 180 / posekit::kPi);
    run.trans_m.push_back((est.translation() - gt.translation()).norm());
    const posekit::Isometry3<double> gt_init = cMg(k) * cMg(0).inverse() * cMo0;
    run.rot_init_deg.push_back(posekit::se3::rotation_distance(est, gt_init) * 180 / posekit::kPi);
    run.trans_init_m.push_back((est.translation() - gt_init.translation()).norm());
  }
  run.tracked = tracked;
  return run;
}

}  // namespace posekit_test
