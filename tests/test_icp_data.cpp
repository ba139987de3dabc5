// ICP on real scans (../shared/data, when present): the Stanford bunny pairs against their
// ground truth, and the milk carton recovered inside its Kinect scene. Also the examples'
// PLY / PCD reader over every format the data uses (ascii / binary LE / BE PLY; ascii, binary
// and binary_compressed PCD), with its errors.
#include "../examples/io/mesh_io.hpp"
#include "../examples/io/point_cloud_io.hpp"
#include "../bench/basin_starts.hpp"
#include "support.hpp"

#include "../examples/io/register_instances.hpp"  // register_clouds, compiled once

#include <catch2/catch.hpp>

#include <cstdio>
#include <fstream>
#include <sstream>

using namespace posekit;
using namespace posekit::icp;
using namespace posekit_test;
using posekit_examples::PointCloudFile;
using posekit_examples::read_point_cloud;

namespace {

#ifndef POSEKIT_SHARED_DATA
#define POSEKIT_SHARED_DATA "../shared/data"
#endif

std::string data_dir(const std::string& set) { return std::string(POSEKIT_SHARED_DATA) + "/" + set; }

bool have(const std::string& path) { return std::ifstream(path).good(); }

/// True when the data file exists; otherwise says the test is skipped and why.
bool have_data(const std::string& path) {
  if (have(path)) return true;
  WARN("skipped: " << path << " is absent (../shared/data not beside the repo)");
  return false;
}

/// T_common_from_scan for `scan` (e.g. "bun045.ply") from gt_T_common_from_scan_DERIVED.txt.
bool bunny_ground_truth(const std::string& scan, Isometry3<double>& T) {
  std::ifstream in(data_dir("stanford_bunny_scans") + "/gt_T_common_from_scan_DERIVED.txt");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(scan, 0) != 0) continue;
    if (!std::getline(in, line)) return false;
    std::istringstream ls(line);
    Eigen::Matrix4d M;
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) ls >> M(r, c);
    T.matrix() = M;
    return bool(ls);
  }
  return false;
}

std::pair<double, double> error_deg_mm(const Isometry3<double>& A, const Isometry3<double>& B) {
  return {se3::rotation_distance(A, B) * 180.0 / M_PI, se3::translation_distance(A, B) * 1000.0};
}

std::string temp_path(const std::string& name) { return std::string("/tmp/posekit_test_") + name; }

/// The translation to the source centroid in the target frame (T_gt moves it there): starts
/// are rotations about it, as the convergence-basin study draws them.
template <typename Points>
Isometry3<double> centroid_frame(const Points& source, const Isometry3<double>& T_gt) {
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& p : source) centroid += p.template cast<double>();
  Isometry3<double> C = Isometry3<double>::Identity();
  C.translation() = T_gt * (centroid / double(source.size()));
  return C;
}
}  // namespace

TEST_CASE("The examples' reader: PLY ascii / binary LE / BE round trips, faces skipped", "[io]") {
  std::mt19937 rng(2);
  std::vector<Vector3<float>> points;
  std::uniform_real_distribution<float> u(-1, 1);
  for (int i = 0; i < 257; ++i) points.push_back(draw3<float>(u, rng));
  for (const char* format : {"ascii", "binary_little_endian", "binary_big_endian"}) {
    const std::string path = temp_path(std::string(format) + ".ply");
    REQUIRE(posekit_examples::write_ply(path, points, format, true));
    PointCloudFile<double> cloud;
    std::string error;
    INFO(format << ": " << error);
    REQUIRE(read_point_cloud(path, cloud, error));
    CHECK(cloud.format == std::string("ply ") + format);
    REQUIRE(cloud.points.size() == points.size());
    for (std::size_t i = 0; i < points.size(); ++i)
      CHECK((cloud.points[i].cast<float>() - points[i]).norm() < (std::string(format) == "ascii" ? 1e-5f : 0.0f) + 1e-12f);
    std::remove(path.c_str());
  }
}

TEST_CASE("The examples' reader: PCD ascii and binary with NaN points, and its errors", "[io]") {
  const std::string ascii = temp_path("a.pcd"), binary = temp_path("b.pcd");
  {
    std::ofstream out(ascii);
    out << "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\nWIDTH 3\nHEIGHT 1\n"
           "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 3\nDATA ascii\n1 2 3 0\nnan nan nan 0\n4 5 6 0\n";
  }
  {
    std::ofstream out(binary, std::ios::binary);
    out << "VERSION 0.7\nFIELDS x y z normal_x normal_y normal_z\nSIZE 4 4 4 4 4 4\nTYPE F F F F F F\nCOUNT 1 1 1 1 1 1\n"
           "WIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA binary\n";
    const float data[12] = {1, 2, 3, 0, 0, 1, 7, 8, 9, 1, 0, 0};
    out.write(reinterpret_cast<const char*>(data), sizeof(data));
  }
  PointCloudFile<float> cloud;
  std::string error;
  REQUIRE(read_point_cloud(ascii, cloud, error));
  REQUIRE(cloud.points.size() == 2);  // the NaN point is skipped
  CHECK(cloud.points[1] == Vector3<float>(4, 5, 6));
  REQUIRE(read_point_cloud(binary, cloud, error));
  REQUIRE(cloud.points.size() == 2);
  REQUIRE(cloud.normals.size() == 2);
  CHECK(cloud.points[1] == Vector3<float>(7, 8, 9));
  CHECK(cloud.normals[0] == Vector3<float>(0, 0, 1));

  // Errors name the file and the problem.
  CHECK_FALSE(read_point_cloud(temp_path("missing.ply"), cloud, error));
  CHECK(error.find("missing.ply") != std::string::npos);
  CHECK(error.find("cannot open") != std::string::npos);
  {
    std::ofstream out(binary, std::ios::binary);
    out << "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 10\nHEIGHT 1\nPOINTS 10\nDATA binary\n";
    const float data[3] = {1, 2, 3};  // 1 point of 10
    out.write(reinterpret_cast<const char*>(data), sizeof(data));
  }
  CHECK_FALSE(read_point_cloud(binary, cloud, error));
  CHECK(error.find("shorter") != std::string::npos);
  {
    std::ofstream out(ascii);
    out << "ply\nformat binary_middle_endian 1.0\nelement vertex 1\nproperty float x\nend_header\n";
  }
  const std::string bad_ply = temp_path("bad.ply");
  std::rename(ascii.c_str(), bad_ply.c_str());
  CHECK_FALSE(read_point_cloud(bad_ply, cloud, error));
  CHECK(error.find("unsupported PLY format") != std::string::npos);
  std::remove(bad_ply.c_str());
  std::remove(binary.c_str());
}

TEST_CASE("The examples' readers refuse hostile headers, naming the file and the limit", "[io]") {
  PointCloudFile<float> cloud;
  posekit::render::Mesh<float> mesh;
  std::string error;
  const auto write = [](const std::string& path, const std::string& text) {
    std::ofstream out(path, std::ios::binary);
    out << text;
  };
  const std::string pcd = temp_path("hostile.pcd"), ply = temp_path("hostile.ply");
  // A negative COUNT (read as 2^64 - 1 before) with binary data: refused, nothing read.
  write(pcd, "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT -1 1 1\nWIDTH 1\nHEIGHT 1\nDATA binary\nxxxxxxxxxxxx");
  CHECK_FALSE(read_point_cloud(pcd, cloud, error));
  CHECK(error.find("hostile.pcd") != std::string::npos);
  CHECK(error.find("PCD COUNT") != std::string::npos);
  // A point count beyond the limit, and one within it that the file is far too short for
  // (refused before the 1.2 GB it would allocate).
  write(pcd, "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1000000000000\nHEIGHT 1\nDATA binary\n");
  CHECK_FALSE(read_point_cloud(pcd, cloud, error));
  CHECK(error.find("above the limit") != std::string::npos);
  write(pcd, "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 100000000\nHEIGHT 1\nDATA binary\n0123456789ab");
  CHECK_FALSE(read_point_cloud(pcd, cloud, error));
  CHECK(error.find("shorter") != std::string::npos);
  write(pcd, "FIELDS x y z\nSIZE 4 4 16\nTYPE F F F\nWIDTH 1\nHEIGHT 1\nDATA binary\n0123456789ab");
  CHECK_FALSE(read_point_cloud(pcd, cloud, error));
  CHECK(error.find("PCD SIZE") != std::string::npos);
  // PLY: an element count beyond the limit; ASCII "nan nan nan" vertices (as PCL writes
  // organised clouds) are dropped, not an error.
  write(ply,
        "ply\nformat ascii 1.0\nelement vertex 1000000000000\nproperty float x\nproperty float y\nproperty float z\n"
        "end_header\n");
  CHECK_FALSE(read_point_cloud(ply, cloud, error));
  CHECK(error.find("above the limit") != std::string::npos);
  write(ply,
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n"
        "1 2 3\nnan nan nan\n4 5 6\n");
  REQUIRE(read_point_cloud(ply, cloud, error));
  CHECK(cloud.points.size() == 2);
  // A binary element without properties declaring 2e8 items (fuzz_ply_cloud's first timeout):
  // its items hold no bytes and are not counted through.
  {
    std::ofstream out(ply, std::ios::binary);
    out << "ply\nformat binary_little_endian 1.0\nelement junk 200000000\nelement vertex 1\nproperty float x\n"
           "property float y\nproperty float z\nend_header\n";
    const float xyz[3] = {1, 2, 3};
    out.write(reinterpret_cast<const char*>(xyz), sizeof xyz);
  }
  REQUIRE(read_point_cloud(ply, cloud, error));
  CHECK(cloud.points.size() == 1);
  // A PLY mesh whose face names vertex 1e17 (undefined behaviour as an int before).
  write(ply,
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
        "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 1e17\n");
  CHECK_FALSE(posekit_examples::read_mesh(ply, mesh, error));
  CHECK(error.find("names vertex") != std::string::npos);
  write(ply, "ply\nformat ascii 1.0\nelement vertex -5\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n");
  CHECK_FALSE(posekit_examples::read_mesh(ply, mesh, error));
  CHECK(error.find("the count must be in") != std::string::npos);
  std::remove(pcd.c_str());
  std::remove(ply.c_str());
}

TEST_CASE("Real data: the milk carton PCDs (binary_compressed) decode to the documented clouds", "[io][data]") {
  const std::string scene = data_dir("pcl_milk_recognition") + "/milk_cartoon_all_small_clorox.pcd";
  if (!have_data(scene)) return;
  PointCloudFile<float> cloud;
  std::string error;
  REQUIRE(read_point_cloud(scene, cloud, error, /*keep_invalid=*/true));
  CHECK(cloud.format == "pcd binary_compressed");
  CHECK(cloud.width == 640);
  CHECK(cloud.height == 480);
  std::size_t finite = 0;
  for (const auto& p : cloud.points) finite += p.allFinite() ? 1 : 0;
  CHECK(finite == 241407);  // SOURCE.md
  REQUIRE(read_point_cloud(data_dir("pcl_milk_recognition") + "/milk.pcd", cloud, error));
  CHECK(cloud.points.size() == 13704);
}

TEST_CASE("Real data: bunny scan pairs register to the ground truth within 1 deg / 2 mm", "[icp][data]") {
  const std::string dir = data_dir("stanford_bunny_scans");
  if (!have_data(dir + "/bun000.ply")) return;
  PointCloudFile<float> target;
  std::string error;
  REQUIRE(read_point_cloud(dir + "/bun000.ply", target, error));
  CHECK(target.points.size() == 40256);
  std::mt19937 rng(45);
  for (const char* scan : {"bun045.ply", "bun315.ply", "bun090.ply"}) {
    PointCloudFile<float> source;
    REQUIRE(read_point_cloud(dir + "/" + scan, source, error));
    Isometry3<double> T_gt;
    REQUIRE(bunny_ground_truth(scan, T_gt));
    const Isometry3<double> C = centroid_frame(source.points, T_gt);
    for (int trial = 0; trial < full_or_instrumented(3, 1); ++trial) {
      // 20 deg about a random axis through the source centroid plus up to 1 cm, around the
      // ground truth (the convergence-basin study of docs/icp.md does 10-40 deg).
      const Vector3<double> dt = random_unit<double>(rng) * 0.01;
      Vector6<double> xi;
      xi << dt, random_rotation_vector<double>(rng, 20.0 * M_PI / 180.0);
      Isometry3<float> T = (C * se3::exp(xi) * C.inverse() * T_gt).cast<float>();
      RegistrationOptions<float> o;  // the default pipeline: symmetric, Tukey, 3 levels
      o.voxel_size = 0.001f;
      o.max_correspondence_distance = 0.005f;
      const Report<float> report = register_clouds(geometry::make_view(source.points), geometry::make_view(target.points), T, o);
      const auto [deg, mm] = error_deg_mm(T.cast<double>(), T_gt);
      INFO(scan << " trial " << trial << ": " << report.status.message() << ", " << report.iterations << " iterations, " << deg
                << " deg, " << mm << " mm, fitness " << report.fitness);
      REQUIRE(report.usable());
      CHECK(deg < 1.0);
      CHECK(mm < 2.0);
    }
  }
}

TEST_CASE("Real data: compare_deeper_pyramid escapes bun090's second minimum from a 30 deg start", "[icp][data]") {
  // icp_basin's start 2 at 30 deg (the same random draws): 3 levels alone end in the second
  // minimum (39.5 deg / 42 mm off, fitness 0.33, docs/icp.md); with one level more also tried
  // (the default), the higher fitness picks the true pose.
  const std::string dir = data_dir("stanford_bunny_scans");
  if (!have_data(dir + "/bun000.ply")) return;
  PointCloudFile<float> target, source;
  std::string error;
  REQUIRE(read_point_cloud(dir + "/bun000.ply", target, error));
  REQUIRE(read_point_cloud(dir + "/bun090.ply", source, error));
  Isometry3<double> T_gt;
  REQUIRE(bunny_ground_truth("bun090.ply", T_gt));
  const Isometry3<double> C = centroid_frame(source.points, T_gt);
  posekit_bench::BasinStarts starts(30.0);
  Isometry3<float> start;
  for (int s = 0; s <= 2; ++s) start = starts.next(C, T_gt).cast<float>();
  RegistrationOptions<float> o;
  o.voxel_size = 0.001f;
  o.max_correspondence_distance = 0.005f;
  Isometry3<float> T_plain = start, T_compared = start;
  const Report<float> compared =
      register_clouds(geometry::make_view(source.points), geometry::make_view(target.points), T_compared, o);
  REQUIRE(compared.status);
  o.compare_deeper_pyramid = false;
  const Report<float> plain = register_clouds(geometry::make_view(source.points), geometry::make_view(target.points), T_plain, o);
  INFO("3 levels alone: " << plain.status.message());
  REQUIRE(plain.usable());  // the wrong minimum is a usable pose: only the fitness tells
  const auto [deg_plain, mm_plain] = error_deg_mm(T_plain.cast<double>(), T_gt);
  const auto [deg, mm] = error_deg_mm(T_compared.cast<double>(), T_gt);
  INFO("3 levels: " << deg_plain << " deg, " << mm_plain << " mm, fitness " << plain.fitness << "; compared: " << deg << " deg, "
                    << mm << " mm, fitness " << compared.fitness);
  CHECK(deg_plain > 10.0);  // the case this option is for
  CHECK(compared.fitness > plain.fitness);
  CHECK(compared.iterations > plain.iterations);  // both pyramids' coarse levels counted
  CHECK(deg < 1.0);
  CHECK(mm < 2.0);
}

TEST_CASE("Real data: the milk carton is recovered inside the cluttered Kinect scene (true pose = identity)", "[icp][data]") {
  const std::string dir = data_dir("pcl_milk_recognition");
  if (!have_data(dir + "/milk.pcd")) return;
  PointCloudFile<float> model, scene;
  std::string error;
  REQUIRE(read_point_cloud(dir + "/milk.pcd", model, error));
  REQUIRE(read_point_cloud(dir + "/milk_cartoon_all_small_clorox.pcd", scene, error));
  // Move the model by a known transform about its centroid; registration must find the inverse.
  const Isometry3<double> C = centroid_frame(model.points, Isometry3<double>::Identity());
  std::mt19937 rng(7);
  for (int trial = 0; trial < full_or_instrumented(5, 2); ++trial) {
    Vector6<double> xi;
    xi << random_unit<double>(rng) * 0.02, random_rotation_vector<double>(rng, 15.0 * M_PI / 180.0);
    const Isometry3<double> M = C * se3::exp(xi) * C.inverse();  // model_moved = M model
    std::vector<Vector3<float>> moved = model.points;
    for (auto& p : moved) p = (M * p.cast<double>()).cast<float>();
    Isometry3<float> T = Isometry3<float>::Identity();  // p_scene = T p_moved, truth M^-1
    RegistrationOptions<float> o;
    o.voxel_size = 0.003f;
    o.max_correspondence_distance = 0.01f;
    const Report<float> report = register_clouds(geometry::make_view(moved), geometry::make_view(scene.points), T, o);
    const auto [deg, mm] = error_deg_mm(T.cast<double>(), M.inverse());
    INFO("trial " << trial << ": " << report.status.message() << ", " << report.iterations << " iterations, " << deg << " deg, "
                  << mm << " mm, fitness " << report.fitness);
    REQUIRE(report.usable());
    CHECK(deg < 0.5);
    CHECK(mm < 1.0);
  }
}
