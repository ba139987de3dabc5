// The edge tracker on real and rendered videos (../shared/data; each case says when the data is
// absent), and the examples' ViSP .cao reader.
// - visp_teabox_blender: 49 Blender frames of the tea box with exact ground truth: accuracy.
// - visp_teabox_mono: 39 real frames (no ground truth): every frame tracked.
// - visp_mbt_cube: 218 real frames, hand-pushed, occluded by a tube and an arm: no loss that
//   lasts more than a few frames.
#include "../examples/io/cao_io.hpp"
#include "../examples/io/pose_compare.hpp"
#include "../examples/io/rgbd_io.hpp"

#include <posekit/edge/tracker.hpp>

#include <catch2/catch.hpp>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

namespace {
const std::string kData = std::string(POSEKIT_SHARED_DATA);

bool have(const std::string& file) {
  if (std::ifstream(file)) return true;
  WARN("skipped: " << file << " is absent (the real-data tests need ../shared/data beside the repo)");
  return false;
}

using Tracker = posekit::edge::EdgeTracker<posekit::camera::Pinhole<float>>;

struct Run {
  std::vector<posekit::Isometry3<double>> poses;
  std::vector<posekit::TrackingState> states;
  int tracking = 0, uncertain = 0, lost = 0;
};

Run track(const std::string& model, const std::string& pattern, int first, int last,
          const posekit::camera::Pinhole<float>& camera, const posekit::Isometry3<double>& T_init) {
  Run run;
  posekit::render::Mesh<float> mesh;
  std::string error;
  REQUIRE(posekit_examples::read_cao(model, mesh, error));
  Tracker tracker(camera);
  REQUIRE(tracker.set_model(mesh.view()));
  REQUIRE(tracker.reset(T_init.cast<float>()));
  posekit::Image<std::uint8_t> grey;
  posekit::edge::EdgeFrameReport<float> report;
  for (int k = first; k <= last; ++k) {
    const std::string path = posekit_examples::format_frame(pattern, k);
    REQUIRE(posekit_examples::read_grey(path, grey, error));
    REQUIRE(tracker.track(posekit::ImageView<const std::uint8_t>(grey.view()), report));
    run.states.push_back(report.state);
    run.poses.push_back(report.T_camera_object.cast<double>());
    (report.state == posekit::TrackingState::Tracking    ? run.tracking
     : report.state == posekit::TrackingState::Uncertain ? run.uncertain
                                                         : run.lost) += 1;
  }
  return run;
}

bool read_matrix(const std::string& path, posekit::Isometry3<double>& T) {
  std::ifstream in(path);
  Eigen::Matrix4d M;
  for (int i = 0; i < 16; ++i)
    if (!(in >> M(i / 4, i % 4))) return false;
  T.matrix() = M;
  return true;
}

double percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * double(v.size())))];
}
}  // namespace

TEST_CASE("Edge tracking of the rendered tea box: every frame, within 0.5 deg / 1.5 mm of the exact ground truth",
          "[data][edge]") {
  const std::string dir = kData + "/visp_teabox_blender";
  if (!have(dir + "/model/teabox/teabox.cao")) return;
  auto gt = [&](int k) {
    char name[64];
    std::snprintf(name, sizeof name, "/ground-truth/Camera_L_%04d.txt", k);
    posekit::Isometry3<double> T = posekit::Isometry3<double>::Identity();
    REQUIRE(read_matrix(dir + name, T));
    return T;
  };
  const posekit::camera::Pinhole<float> camera(700, 700, 320, 240, 640, 480);  // Camera_L.xml
  const Run run = track(dir + "/model/teabox/teabox.cao", dir + "/color/%04d_L.jpg", 1, 49, camera, gt(1));
  std::vector<double> deg, mm;
  for (std::size_t i = 0; i < run.poses.size(); ++i) {
    const posekit::Isometry3<double> G = gt(int(i) + 1);
    deg.push_back(posekit::so3::angle(posekit::so3::log(Eigen::Matrix3d(run.poses[i].linear() * G.linear().transpose()))) * 180 /
                  posekit::kPi);
    mm.push_back((run.poses[i].translation() - G.translation()).norm() * 1000);
  }
  WARN("rendered tea box: rotation median " << percentile(deg, 0.5) << " / p90 " << percentile(deg, 0.9)
                                            << " deg, translation median " << percentile(mm, 0.5) << " / p90 "
                                            << percentile(mm, 0.9) << " mm; Tracking " << run.tracking << "/49");
  CHECK(run.tracking == 49);
  CHECK(percentile(deg, 0.9) < 0.5);
  CHECK(percentile(mm, 0.9) < 1.5);
}

TEST_CASE("Edge tracking of the real tea box: all 39 frames Tracking", "[data][edge]") {
  const std::string dir = kData + "/visp_teabox_mono";
  if (!have(dir + "/teabox.cao")) return;
  posekit::Isometry3<double> T0;
  std::string error;
  REQUIRE(posekit_examples::parse_pose(dir + "/teabox_frame0_DERIVED.0.pos", T0, error));
  const posekit::camera::Pinhole<float> camera(839.21470f, 839.44555f, 325.66776f, 243.69727f, 640, 480);  // teabox.xml
  const Run run = track(dir + "/teabox.cao", dir + "/frames/frame_%04d.png", 0, 38, camera, T0);
  WARN("real tea box: Tracking " << run.tracking << ", Uncertain " << run.uncertain << ", Lost " << run.lost);
  CHECK(run.tracking == 39);
}

TEST_CASE("Edge tracking of the real cube: 218 frames, none Lost, and the cube alone agrees with the cube and its tube",
          "[data][edge]") {
  const std::string dir = kData + "/visp_mbt_cube";
  if (!have(dir + "/cube.cao")) return;
  posekit::Isometry3<double> T0;
  std::string error;
  REQUIRE(posekit_examples::parse_pose(dir + "/cube.0.pos", T0, error));
  const posekit::camera::Pinhole<float> camera(547.7367575f, 542.0744058f, 338.7036994f, 234.5083345f, 640, 480);  // cube.xml
  const Run cube = track(dir + "/cube.cao", dir + "/images/image%04d.png", 0, 217, camera, T0);
  // The same video with cube_and_cylinder.cao, which also models the cardboard tube standing
  // on the same sheet: a second, independent set of edges for the same rigid motion.
  const Run both = track(dir + "/cube_and_cylinder.cao", dir + "/images/image%04d.png", 0, 217, camera, T0);
  WARN("real cube: Tracking " << cube.tracking << ", Uncertain " << cube.uncertain << ", Lost " << cube.lost
                              << "; with the tube: " << both.tracking << " / " << both.uncertain << " / " << both.lost);
  // Measured: 203 / 15 / 0, the Uncertain frames all from 201 (the cube's left edge then
  // runs along the tube in front of it); with the tube 218 / 0 / 0. The two tracks' cube
  // corners agree to a median 0.86 px, at most 1.9 px to frame 214 and 5.3 px at 217. Against ViSP's own track of the
  // same video (bench/edge_vs_visp, not needed here): 217 of 218 frames within 4 px, median
  // 0.87 px; with the tube all 218 within 1.9 px of ViSP's tube track (docs/edge.md).
  posekit::render::Mesh<float> mesh;
  REQUIRE(posekit_examples::read_cao(dir + "/cube.cao", mesh, error));
  std::vector<Eigen::Vector3d> corners;
  for (const auto& v : mesh.vertices) corners.push_back(v.cast<double>());
  CHECK(cube.lost == 0);
  CHECK(both.lost == 0);
  CHECK(both.tracking >= 210);
  for (std::size_t k = 0; k < cube.states.size(); ++k) {
    CAPTURE(k);
    if (k <= 200) CHECK(cube.states[k] == posekit::TrackingState::Tracking);
    if (k <= 214) CHECK(posekit_examples::vertex_distance(corners, cube.poses[k], both.poses[k], camera.fx, camera.fy) < 4.0);
  }
}

TEST_CASE("ViSP .cao reader: points, lines, faces, cylinders, load(), and errors that name the file", "[data][edge][io]") {
  const std::string dir = kData + "/visp_mbt_cube";
  if (!have(dir + "/cube_and_cylinder.cao")) return;
  posekit::render::Mesh<double> mesh;
  std::string error;
  posekit_examples::CaoInfo info;
  REQUIRE(posekit_examples::read_cao(dir + "/cube.cao", mesh, error, &info));
  CHECK(info.points == 8);
  CHECK(info.faces == 6);
  CHECK(mesh.triangles.size() == 12);
  // Outward winding: every triangle's normal points away from the cube's centre.
  const posekit::Vector3<double> centre(-0.042, 0.042, 0.042);
  for (const auto& t : mesh.triangles) {
    const auto &a = mesh.vertices[std::size_t(t[0])], &b = mesh.vertices[std::size_t(t[1])],
               &c = mesh.vertices[std::size_t(t[2])];
    CHECK((b - a).cross(c - a).dot((a + b + c) / 3 - centre) > 0);
  }
  REQUIRE(posekit_examples::read_cao(dir + "/cube_and_cylinder.cao", mesh, error, &info));
  CHECK(info.cylinders == 1);
  CHECK(mesh.triangles.size() == 12 + 4 * 32);
  // The castle: a file of load()s only.
  if (std::ifstream(kData + "/visp_castel_rgbd/chateau.cao")) {
    REQUIRE(posekit_examples::read_cao(kData + "/visp_castel_rgbd/chateau.cao", mesh, error, &info));
    CHECK(info.faces > 6);
  }
  // Faces from lines, written here: a unit square from 4 lines given out of chain order.
  const std::string path = "edge_data_square.cao";
  {
    std::ofstream out(path);
    out << "V1\n# points\n4\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n# lines\n5\n0 1\n2 1\n2 3\n3 0\n0 2\n# faces from lines\n1\n4 0 1 2 3\n"
           "# faces from points\n0\n0\n0\n";
  }
  std::vector<posekit::edge::ModelLine<double>> free_lines;
  REQUIRE(posekit_examples::read_cao(path, mesh, error, &info, &free_lines));
  CHECK(mesh.triangles.size() == 2);
  // The diagonal bounds no face: a free line, returned with its end points.
  CHECK(info.free_lines == 1);
  REQUIRE(free_lines.size() == 1);
  CHECK(free_lines[0].a.isApprox(posekit::Vector3<double>(0, 0, 0)));
  CHECK(free_lines[0].b.isApprox(posekit::Vector3<double>(1, 1, 0)));
  // Errors name the file (and the line).
  CHECK_FALSE(posekit_examples::read_cao("no_such_model.cao", mesh, error));
  CHECK(error.find("no_such_model.cao") != std::string::npos);
  {
    std::ofstream out(path);
    out << "V1\n2\n0 0 0\n1 x 0\n";
  }
  CHECK_FALSE(posekit_examples::read_cao(path, mesh, error));
  CHECK(error.find(path + ":4") != std::string::npos);
  {
    std::ofstream out(path);
    out << "V1\n3\n0 0 0\n1 0 0\n0 1 0\n0\n0\n1\n3 0 1 7\n";
  }
  CHECK_FALSE(posekit_examples::read_cao(path, mesh, error));
  CHECK(error.find("missing 3D point") != std::string::npos);
  std::remove(path.c_str());
}
