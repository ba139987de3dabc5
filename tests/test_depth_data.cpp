// The depth tracker and the dense-depth modality on real and rendered RGB-D data
// (../shared/data/visp_rbt_rgbd_sequence, visp_castel_rgbd, visp_teabox_blender; each case says
// when the data is absent). Ground truth: the AprilTag board,
// approximate to 1-3 cm (SOURCE.md); for the castle, ViSP's own frame-20 estimate.
#include "rbt_sequence.hpp"
#include "teabox_blender.hpp"

#include "../examples/io/cao_io.hpp"

#include <posekit/camera/camera.hpp>
#include <posekit/depth/dense.hpp>
#include <posekit/depth/odometry.hpp>
#include <posekit/track/tracker.hpp>

#include <catch2/catch.hpp>

#include <algorithm>
#include <fstream>
#include <functional>
#include <vector>

namespace {
const std::string kRbt = std::string(POSEKIT_SHARED_DATA) + "/visp_rbt_rgbd_sequence";
bool have_rbt() {
  if (std::ifstream(kRbt + "/apriltag_data.json")) return true;
  WARN("skipped: " << kRbt << " is absent (the real-data tests need ../shared/data beside the repo)");
  return false;
}

/// The tracker never calls a wrong pose Tracking: every such frame is within 5 cm / 10 deg of
/// the board's ground truth (good to 1-3 cm, 4.5 cm on frame 83). That ground truth is fitted
/// to the tracker's first 10 frames (as ViSP's test does), so those must agree with the
/// hand-made initial pose to its own accuracy (~2 cm, and for the dragon ~8 deg).
void check_never_wrong_tracking(const posekit_test::RbtRun& run, const char* object) {
  WARN(object << ": Tracking " << run.tracking << ", Uncertain " << run.uncertain << ", Lost " << run.lost << "; median error "
              << posekit_test::RbtRun::percentile(run.trans_m, 0.5) * 1000 << " mm / "
              << posekit_test::RbtRun::percentile(run.rot_deg, 0.5) << " deg; the fitted board-to-object pose is "
              << run.init_offset_m * 1000 << " mm / " << run.init_offset_deg << " deg from the initial pose's");
  CHECK(run.init_offset_m < 0.02);
  CHECK(run.init_offset_deg < 10.0);
  for (std::size_t k = 0; k < run.tracked.size(); ++k) {
    if (!run.tracked[k]) continue;
    CAPTURE(object, k);
    CHECK(run.trans_m[k] < 0.05);
    CHECK(run.rot_deg[k] < 10.0);
  }
}
}  // namespace

TEST_CASE(
    "Depth tracking of the real cube: 99 frames, within ViSP's 3 cm / 10 deg at the 90th percentile, never wrongly Tracking",
    "[data][depth]") {
  if (!have_rbt()) return;
  const posekit_test::RbtRun run = posekit_test::run_rbt(kRbt, "cube");
  REQUIRE(run.error.empty());
  const double p90_mm = posekit_test::RbtRun::percentile(run.trans_m, 0.9) * 1000;
  const double p90_deg = posekit_test::RbtRun::percentile(run.rot_deg, 0.9);
  WARN("cube: 90th percentile " << p90_mm << " mm / " << p90_deg << " deg; Tracking " << run.tracking << ", Uncertain "
                                << run.uncertain << ", Lost " << run.lost);
  CHECK(run.lost == 0);
  CHECK(run.tracking >= int(run.tracked.size()) - 4);
  CHECK(p90_mm < 30.0);
  CHECK(p90_deg < 10.0);
  check_never_wrong_tracking(run, "cube");
}

TEST_CASE("Depth tracking of the real dragon: 99 frames, ViSP's 5.5 deg at the 90th percentile, consistent with the cube",
          "[data][depth]") {
  if (!have_rbt()) return;
  // The dragon (14.9k triangles, 10 cm) and the cube are static on the same desk, so the pose
  // of one in the other's frame is constant: its spread measures both trackers without the
  // board's ground truth, which is off by 2-4 cm on some frames for both objects alike
  // (docs/depth.md). ViSP's 2 cm at the 90th percentile is below that ground truth's own error.
  const posekit_test::RbtRun dragon = posekit_test::run_rbt(kRbt, "dragon");
  const posekit_test::RbtRun cube = posekit_test::run_rbt(kRbt, "cube");
  REQUIRE(dragon.error.empty());
  REQUIRE(cube.error.empty());
  const double p90_mm = posekit_test::RbtRun::percentile(dragon.trans_m, 0.9) * 1000;
  const double p90_deg = posekit_test::RbtRun::percentile(dragon.rot_deg, 0.9);
  std::vector<posekit::Isometry3<double>> relative;
  for (std::size_t k = 0; k < dragon.poses.size(); ++k) relative.push_back(cube.poses[k].inverse() * dragon.poses[k]);
  const posekit::Isometry3<double> reference = relative[relative.size() / 2];
  std::vector<double> spread_mm, spread_deg;
  for (const auto& r : relative) {
    spread_mm.push_back((r.translation() - reference.translation()).norm() * 1000);
    spread_deg.push_back(posekit::se3::rotation_distance(r, reference) * 180 / posekit::kPi);
  }
  const double spread_p90_mm = posekit_test::RbtRun::percentile(spread_mm, 0.9);
  const double spread_p90_deg = posekit_test::RbtRun::percentile(spread_deg, 0.9);
  WARN("dragon: 90th percentile " << p90_mm << " mm / " << p90_deg << " deg (cube "
                                  << posekit_test::RbtRun::percentile(cube.trans_m, 0.9) * 1000
                                  << " mm); cube-to-dragon pose against frame 49's, 90th percentile " << spread_p90_mm << " mm / "
                                  << spread_p90_deg << " deg; Tracking " << dragon.tracking << ", Uncertain " << dragon.uncertain
                                  << ", Lost " << dragon.lost);
  CHECK(dragon.lost == 0);
  CHECK(dragon.tracking >= int(dragon.tracked.size()) - 4);
  CHECK(p90_deg < 5.5);
  CHECK(p90_mm < 30.0);
  CHECK(spread_p90_mm < 10.0);
  CHECK(spread_p90_deg < 5.0);
  check_never_wrong_tracking(dragon, "dragon");
}

namespace {
/// The smallest angle (degrees) between R and R_ref G over the cube's 24 rotations G (the
/// signed permutation matrices of determinant +1): the cube's rotation error up to its symmetry.
double cube_symmetric_deg(const posekit::Matrix3<double>& R, const posekit::Matrix3<double>& R_ref) {
  double best = 180;
  const int order[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  for (const auto& p : order)
    for (int signs = 0; signs < 8; ++signs) {
      Eigen::Matrix3d G = Eigen::Matrix3d::Zero();
      for (int r = 0; r < 3; ++r) G(r, p[r]) = (signs >> r & 1) ? -1 : 1;
      if (G.determinant() > 0)
        best = std::min(best, posekit::so3::angular_distance(R, Eigen::Matrix3d(R_ref * G)) * 180 / posekit::kPi);
    }
  return best;
}
}  // namespace

TEST_CASE("The rbt dragon and cube found from a window alone in frame 0, then tracked as well as from the given pose",
          "[data][depth][init]") {
  if (!have_rbt()) return;
  for (const std::string object : {"dragon", "cube"}) {
    posekit::render::Mesh<float> mesh;
    posekit::Isometry3<double> cMo0;
    std::string error;
    REQUIRE(posekit_examples::read_mesh(kRbt + "/models/" + object + "/" + object + ".obj", mesh, error));
    posekit_examples::turn_y_up_to_z_up(mesh);
    REQUIRE(posekit_examples::parse_pose(kRbt + "/init/" + object + ".json", cMo0, error));
    // The window a 2D tracker would give: the model's box at the given pose, 5 px loose.
    const posekit::PixelBox window = posekit_test::rbt_window(mesh, cMo0, 5);
    const posekit_test::RbtRun given = posekit_test::run_rbt(kRbt, object);
    const posekit_test::RbtRun found = posekit_test::run_rbt(kRbt, object, {}, int(given.poses.size()), &window);
    REQUIRE(given.error.empty());
    REQUIRE(found.error.empty());
    const double mm = (found.T_found.translation() - cMo0.translation()).norm() * 1000;
    const double deg = object == "cube" ? cube_symmetric_deg(found.T_found.linear(), cMo0.linear())
                                        : posekit::se3::rotation_distance(found.T_found, cMo0) * 180 / posekit::kPi;
    const double p90_mm = posekit_test::RbtRun::percentile(found.trans_m, 0.9) * 1000;
    const double p90_deg = posekit_test::RbtRun::percentile(found.rot_deg, 0.9);
    const double given_mm = posekit_test::RbtRun::percentile(given.trans_m, 0.9) * 1000;
    const double given_deg = posekit_test::RbtRun::percentile(given.rot_deg, 0.9);
    WARN(object << " from its window: " << mm << " mm / " << deg << " deg from the given initial pose"
                << (object == "cube" ? " (up to the cube's 24 rotations)" : "") << " in " << found.found_ms
                << " ms; 90th percentile " << p90_mm << " mm / " << p90_deg << " deg against " << given_mm << " mm / "
                << given_deg << " deg from the given pose; Tracking " << found.tracking << ", Lost " << found.lost);
    CHECK(mm < 20);
    CHECK(deg < 15);
    CHECK(found.lost == 0);
    CHECK(p90_mm <= 1.1 * given_mm);
    CHECK(p90_deg <= 1.1 * given_deg);
  }
}

// The castle's depth camera is separate from the colour one and distorted (inverse
// Brown-Conrady); its model is a ViSP .cao.
TEST_CASE("Depth tracking of the real castle: frames 0-20 Tracking, near ViSP's frame-20 pose", "[data][depth][castle]") {
  const std::string dir = std::string(POSEKIT_SHARED_DATA) + "/visp_castel_rgbd";
  if (!std::ifstream(dir + "/chateau.cao")) {
    WARN("skipped: " << dir << " is absent (the real-data tests need ../shared/data beside the repo)");
    return;
  }
  using S = float;
  posekit::render::Mesh<S> mesh;
  std::string error;
  REQUIRE(posekit_examples::read_cao(dir + "/chateau.cao", mesh, error));
  posekit::Isometry3<double> T_color_object_0, T_depth_color;
  REQUIRE(posekit_examples::parse_pose(dir + "/chateau.0.pos", T_color_object_0, error));
  REQUIRE(posekit_examples::parse_pose(dir + "/depth_M_color.txt", T_depth_color, error));
  // The depth camera of chateau_depth.xml, deprojected as ViSP's mbtGenericTrackingDepth does.
  const posekit::camera::InverseBrownConradyCamera<S> camera(
      posekit::camera::Pinhole<S>(476.0536193848f, 476.0534973145f, 311.4845581055f, 246.2832336426f, 640, 480),
      posekit::camera::InverseBrownConrady<S>(0.165056542f, -0.0508309528f, 0.00435937941f, 0.00541406544f, 0.250085592f));
  posekit::depth::DepthTracker<posekit::camera::InverseBrownConradyCamera<S>> tracker(camera);
  REQUIRE(tracker.set_model(mesh.view()));
  REQUIRE(tracker.reset(posekit::Isometry3<double>(T_depth_color * T_color_object_0).cast<S>()));
  posekit::Image<S> depth;
  posekit::depth::FrameReport<S> report;
  const int last = posekit_test::full_or_instrumented(20, 4);
  for (int k = 0; k <= last; ++k) {
    char name[64];
    std::snprintf(name, sizeof name, "/depth/depth_image_%04d.png", k);
    REQUIRE(posekit_examples::read_depth(dir + name, 0.000124986647f, depth, error));
    REQUIRE(tracker.track(depth.view(), report));
    CAPTURE(k);
    CHECK(report.state == posekit::TrackingState::Tracking);
  }
  if (posekit_test::kSanitized) return;  // the comparison is of frame 20
  // ViSP's frame-20 colour pose (mbtGenericTrackingDepth.cpp; SOURCE.md), theta-u.
  posekit::Isometry3<double> T_ref;
  REQUIRE(posekit_examples::parse_pose("0.07734634051 0.08993639906 0.342344402 -2.708409543 0.0669276477 -0.3798958303", T_ref,
                                       error));
  const posekit::Isometry3<double> T_color_object = T_depth_color.inverse() * report.T_camera_object.cast<double>();
  const double deg =
      posekit::so3::angle(posekit::so3::log(Eigen::Matrix3d(T_color_object.linear() * T_ref.linear().transpose()))) * 180 /
      posekit::kPi;
  const double mm = (T_color_object.translation() - T_ref.translation()).norm() * 1000;
  WARN("castle frame 20 vs ViSP's reference: " << deg << " deg, " << mm << " mm (the motion since frame 0 is 9.2 deg, 11 mm)");
  // Measured 2.8 deg / 6.3 mm (the frame-0 poses differ by 1.8 deg / 6.6 mm already: depth
  // alone against ViSP's edge + depth fit).
  CHECK(deg < 4.0);
  CHECK(mm < 10.0);
}

TEST_CASE("Frame-to-frame odometry (no model) follows the handheld camera of the real sequence", "[data][depth][odometry]") {
  if (!have_rbt()) return;
  std::string text, error;
  REQUIRE(posekit_examples::read_text(kRbt + "/apriltag_data.json", text));
  const nlohmann::json grid = nlohmann::json::parse(text)["grid"];
  // The board in camera k: the camera's ground truth, good to 1-3 cm.
  auto cMg = [&](int k) { return posekit_test::board_pose(grid, k); };
  using Camera = posekit::camera::PinholeCamera<float>;
  const Camera camera(
      posekit::camera::Pinhole<float>(607.178466796875f, 607.2342529296875f, 321.39129638671875f, 241.91822814941406f, 640, 480));
  posekit::depth::FrameToFrameTracker<Camera> odometry(camera);
  REQUIRE(odometry.reset());
  posekit::Image<float> depth;
  posekit::depth::OdometryReport<float> report;
  std::vector<double> deg, mm;
  int lost = 0;
  const int frames = posekit_test::full_or_instrumented(99, 3);  // ~4 s a frame instrumented
  for (int k = 0; k < frames; ++k) {
    REQUIRE(posekit_examples::read_depth(posekit_examples::format_frame(kRbt + "/depth/depth_image_%04d.png", k), 0.001f, depth,
                                         error));
    REQUIRE(odometry.track(depth.view(), report));
    lost += report.state == posekit::TrackingState::Lost;
    // World = camera 0, so the true T_camera_world is cMg(k) cMg(0)^-1.
    const posekit::Isometry3<double> truth = cMg(k) * cMg(0).inverse(), est = report.T_camera_world.cast<double>();
    deg.push_back(posekit::se3::rotation_distance(est, truth) * 180 / posekit::kPi);
    mm.push_back((est.translation() - truth.translation()).norm() * 1000);
  }
  const double med_deg = posekit_test::RbtRun::percentile(deg, 0.5), p90_deg = posekit_test::RbtRun::percentile(deg, 0.9);
  const double med_mm = posekit_test::RbtRun::percentile(mm, 0.5), p90_mm = posekit_test::RbtRun::percentile(mm, 0.9);
  WARN("odometry: Lost " << lost << "; error median " << med_deg << " deg / " << med_mm << " mm, p90 " << p90_deg << " deg / "
                         << p90_mm << " mm; last frame " << deg.back() << " deg / " << mm.back() << " mm");
  // Measured: no frame Lost; median 0.81 deg / 15.6 mm, p90 2.04 deg / 42.0 mm (the largest on
  // the frames whose board poses SOURCE.md flags, 45-60), last frame 0.28 deg / 6.9 mm.
  CHECK(lost == 0);
  CHECK(med_deg < 1.5);
  CHECK(med_mm < 25.0);
  CHECK(p90_deg < 3.0);
  CHECK(p90_mm < 50.0);
  if (!posekit_test::kSanitized) {
    CHECK(deg.back() < 1.5);
    CHECK(mm.back() < 15.0);
  }
}

namespace {
/// Tracks depth frames first..last (read by pattern and scale, or given by next_frame) with the dense-depth modality in the tracker skeleton (the
/// depth camera at T_depth_color from the colour camera, poses the colour camera's, motion
/// model off as ViSP's); per frame the pose and the state.
template <typename Camera>
void track_dense(const Camera& camera, const posekit::render::Mesh<float>& mesh, const posekit::Isometry3<double>& T_depth_color,
                 const posekit::Isometry3<double>& T_init, const std::string& pattern, float scale, int first, int last,
                 std::vector<posekit::Isometry3<double>>& poses, std::vector<posekit::TrackingState>& states,
                 std::vector<posekit::track::Reason>& reasons,
                 const std::function<posekit::track::RgbdFrame<float>(int)>& next_frame = {},
                 const posekit::depth::DenseDepthOptions<float>& options = {}) {
  using Dense = posekit::depth::DenseDepth<Camera>;
  using Motion = posekit::track::ConstantVelocity<float>;
  Dense dense(camera, T_depth_color.cast<float>(), options);
  REQUIRE(dense.set_model(mesh.view()));
  posekit::track::Tracker<Motion, Dense> tracker(std::make_tuple(dense), {}, Motion(Motion::Options{false}));
  REQUIRE(tracker.set_pivot(posekit_test::box_centre(mesh)));
  REQUIRE(tracker.reset(T_init.cast<float>()));
  posekit::Image<float> depth;
  std::string error;
  typename decltype(tracker)::Report report;
  for (int k = first; k <= last; ++k) {
    posekit::track::RgbdFrame<float> frame;
    if (next_frame) {
      frame = next_frame(k);
    } else {
      REQUIRE(posekit_examples::read_depth(posekit_examples::format_frame(pattern, k), scale, depth, error));
      frame.depth = posekit::ImageView<const float>(depth.view());
    }
    REQUIRE(tracker.track(frame, report));
    poses.push_back(report.T_camera_object.template cast<double>());
    states.push_back(report.state);
    reasons.push_back(report.reason);
  }
}

/// The rendered tea box's depth frames 1..last (teabox_blender.hpp) through track_dense.
void track_dense(posekit_test::TeaboxBlender& box, int last, std::vector<posekit::Isometry3<double>>& poses,
                 std::vector<posekit::TrackingState>& states, std::vector<posekit::track::Reason>& reasons,
                 const posekit::depth::DenseDepthOptions<float>& options = {}) {
  track_dense(
      box.depth_camera, box.mesh, box.T_depth_color, box.T0, "", 0.f, 1, last, poses, states, reasons,
      [&](int k) { return box.frame(k); }, options);
}

double rotation_deg(const posekit::Isometry3<double>& A, const posekit::Isometry3<double>& B) {
  return posekit::so3::angle(posekit::so3::log(Eigen::Matrix3d(A.linear() * B.linear().transpose()))) * 180 / posekit::kPi;
}

/// Rotation (deg) and translation (mm) errors of the tea box's poses against its truth, sorted.
void teabox_errors(posekit_test::TeaboxBlender& box, const std::vector<posekit::Isometry3<double>>& poses,
                   std::vector<double>& deg, std::vector<double>& mm) {
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const posekit::Isometry3<double> G = box.truth(int(i) + 1);
    deg.push_back(rotation_deg(poses[i], G));
    mm.push_back((poses[i].translation() - G.translation()).norm() * 1000);
  }
  std::sort(deg.begin(), deg.end());
  std::sort(mm.begin(), mm.end());
}

}  // namespace

TEST_CASE("Dense depth on the rendered tea box: within 0.1 deg / 0.5 mm at p90 of the exact ground truth, every frame Tracking",
          "[data][depth][dense]") {
  posekit_test::TeaboxBlender box;  // (its two corrections: teabox_blender.hpp)
  if (!box.load()) return;
  const int last = posekit_test::full_or_instrumented(49, 8);
  std::vector<posekit::Isometry3<double>> poses;
  std::vector<posekit::TrackingState> states;
  std::vector<posekit::track::Reason> reasons;
  track_dense(box, last, poses, states, reasons);
  for (std::size_t i = 0; i < states.size(); ++i) {
    CAPTURE(i + 1);
    CHECK(states[i] == posekit::TrackingState::Tracking);
  }
  std::vector<double> d, t;
  teabox_errors(box, poses, d, t);
  const double p90_deg = d[d.size() * 9 / 10], p90_mm = t[t.size() * 9 / 10];
  WARN("rendered tea box, dense depth: rotation median " << d[d.size() / 2] << " / p90 " << p90_deg << " deg, translation median "
                                                         << t[t.size() / 2] << " / p90 " << p90_mm << " mm");
  // Measured 0.010 / 0.023 deg, 0.02 / 0.14 mm (ViSP's dense depth: 0.074 / 0.195 deg, 0.08 / 5.00 mm).
  CHECK(p90_deg < 0.1);
  CHECK(p90_mm < 0.5);
  if (posekit_test::kSanitized) return;  // the slide below starts at frame 29
  // Without the contour rows, from frame 29 the depth camera sees the box along two faces and
  // the pose slides along their common edge: the contour is what holds it.
  posekit::depth::DenseDepthOptions<float> planes_only;
  planes_only.contour = false;
  std::vector<posekit::Isometry3<double>> slid;
  states.clear();
  reasons.clear();
  track_dense(box, last, slid, states, reasons, planes_only);
  std::vector<double> d0, t0;
  teabox_errors(box, slid, d0, t0);
  WARN("the same without the contour rows: translation p90 " << t0[t0.size() * 9 / 10] << " mm");
  CHECK(t0[t0.size() * 9 / 10] > 10.0);  // measured 41.9 mm
}

TEST_CASE("Dense depth on the real castle: all 30 frames Tracking, frame 20 near ViSP's reference", "[data][depth][dense]") {
  const std::string dir = std::string(POSEKIT_SHARED_DATA) + "/visp_castel_rgbd";
  if (!std::ifstream(dir + "/chateau.cao")) {
    WARN("skipped: " << dir << " is absent (the real-data tests need ../shared/data beside the repo)");
    return;
  }
  posekit::render::Mesh<float> mesh;
  std::string error;
  REQUIRE(posekit_examples::read_cao(dir + "/chateau.cao", mesh, error));
  posekit::Isometry3<double> T_depth_color, T0, T_ref;
  REQUIRE(posekit_examples::parse_pose(dir + "/chateau.0.pos", T0, error));
  REQUIRE(posekit_examples::parse_pose(dir + "/depth_M_color.txt", T_depth_color, error));
  const posekit::camera::InverseBrownConradyCamera<float> camera(
      posekit::camera::Pinhole<float>(476.0536193848f, 476.0534973145f, 311.4845581055f, 246.2832336426f, 640, 480),
      posekit::camera::InverseBrownConrady<float>(0.165056542f, -0.0508309528f, 0.00435937941f, 0.00541406544f, 0.250085592f));
  const int last = posekit_test::full_or_instrumented(29, 4);
  std::vector<posekit::Isometry3<double>> poses;
  std::vector<posekit::TrackingState> states;
  std::vector<posekit::track::Reason> reasons;
  track_dense(camera, mesh, T_depth_color, T0, dir + "/depth/depth_image_%04d.png", 0.000124986647f, 0, last, poses, states,
              reasons);
  for (std::size_t k = 0; k < states.size(); ++k) {
    CAPTURE(k);
    CHECK(states[k] == posekit::TrackingState::Tracking);
  }
  if (posekit_test::kSanitized) return;  // the comparison is of frame 20
  REQUIRE(posekit_examples::parse_pose("0.07734634051 0.08993639906 0.342344402 -2.708409543 0.0669276477 -0.3798958303", T_ref,
                                       error));
  const double deg = rotation_deg(poses[20], T_ref), mm = (poses[20].translation() - T_ref.translation()).norm() * 1000;
  WARN("castle frame 20, dense depth vs ViSP's edge + depth reference: " << deg << " deg, " << mm << " mm");
  // Measured 2.67 deg / 6.1 mm; ViSP's own dense depth alone ends 2.69 deg / 6.2 mm from it.
  CHECK(deg < 3.5);
  CHECK(mm < 8.0);
}
