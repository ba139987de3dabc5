// posekit's ICP side by side with PCL and Open3D on the Stanford bunny pair bun045 -> bun000
// (../shared/data/stanford_bunny_scans), one thread each, in one binary so every ratio is
// measured in one run. Built only when Debian's libpcl-dev and libopen3d-dev are installed.
//
// Every case starts from the same pose (ground truth moved by 5 deg about the source centroid
// and 3 mm), uses all points (no downsampling), the same max correspondence distance (5 mm),
// at most 30 iterations, and includes what it must compute besides the iterations:
//   point-to-plane: kd-tree + normals of the target (k = 10), then ICP;
//   GICP:           kd-trees + covariances of both clouds (k = 20), then GICP.
// Counters: error_deg / error_mm to the ground truth (which itself sits ~0.1 deg from where
// the three converge: see docs/icp.md), iterations.
//
// Run: OMP_NUM_THREADS=1 build/bench/bench_icp_peers
#include "../examples/io/point_cloud_io.hpp"

#include <posekit/core/se3.hpp>
#include <posekit/geometry/covariances.hpp>
#include <posekit/icp/icp.hpp>

#include <benchmark/benchmark.h>

#include <pcl/features/normal_3d.h>
#include <pcl/point_types.h>
#include <pcl/registration/gicp.h>
#include <pcl/registration/icp.h>
#include <pcl/search/kdtree.h>

#include <open3d/geometry/KDTreeSearchParam.h>
#include <open3d/geometry/PointCloud.h>
#include <open3d/pipelines/registration/GeneralizedICP.h>
#include <open3d/pipelines/registration/Registration.h>
#include <open3d/pipelines/registration/TransformationEstimation.h>

#include <omp.h>

#include <cstdio>
#include <fstream>
#include <iostream>
#include <random>
#include <sstream>

namespace {

#ifndef POSEKIT_SHARED_DATA
#define POSEKIT_SHARED_DATA "../shared/data"
#endif

using S = float;
constexpr double kMaxDistance = 0.005;
constexpr int kMaxIterations = 30;

struct Pair {
  bool ok = false;
  std::vector<posekit::Vector3<S>> source, target;
  Eigen::Isometry3d T_gt = Eigen::Isometry3d::Identity(), start = Eigen::Isometry3d::Identity();
};

const Pair& bunny() {
  static Pair pair = [] {
    Pair p;
    const std::string dir = std::string(POSEKIT_SHARED_DATA) + "/stanford_bunny_scans";
    posekit_examples::PointCloudFile<S> s, t;
    std::string error;
    if (!posekit_examples::read_point_cloud(dir + "/bun045.ply", s, error) ||
        !posekit_examples::read_point_cloud(dir + "/bun000.ply", t, error)) {
      std::fprintf(stderr, "bench_icp_peers: %s (the bunny cases are skipped)\n", error.c_str());
      return p;
    }
    std::ifstream in(dir + "/gt_T_common_from_scan_DERIVED.txt");
    std::string line;
    while (std::getline(in, line))
      if (line.rfind("bun045.ply", 0) == 0 && std::getline(in, line)) {
        std::istringstream ls(line);
        for (int r = 0; r < 4; ++r)
          for (int c = 0; c < 4; ++c) ls >> p.T_gt.matrix()(r, c);
      }
    p.source = s.points;
    p.target = t.points;
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    for (const auto& q : p.source) centroid += q.cast<double>();
    Eigen::Isometry3d C = Eigen::Isometry3d::Identity();
    C.translation() = p.T_gt * (centroid / double(p.source.size()));
    posekit::Vector6<double> xi;
    xi << 0.003, -0.001, 0.002, Eigen::Vector3d(1, 2, -1).normalized() * (5.0 * M_PI / 180.0);
    p.start = C * posekit::se3::exp(xi) * C.inverse() * p.T_gt;
    p.ok = true;
    return p;
  }();
  return pair;
}

void report_error(benchmark::State& state, const Eigen::Isometry3d& T, int iterations) {
  const Pair& p = bunny();
  state.counters["error_deg"] = posekit::se3::rotation_distance(T, p.T_gt) * 180.0 / M_PI;
  state.counters["error_mm"] = posekit::se3::translation_distance(T, p.T_gt) * 1000.0;
  state.counters["iterations"] = iterations;
}

bool skip(benchmark::State& state) {
  if (bunny().ok) return false;
  state.SkipWithError("../shared/data/stanford_bunny_scans is absent");
  return true;
}

// ---------------------------------------------------------------- posekit
void BM_PointToPlane_Posekit(benchmark::State& state) {
  if (skip(state)) return;
  const Pair& p = bunny();
  Eigen::Isometry3d result;
  int iterations = 0;
  for (auto _ : state) {
    posekit::icp::Cloud<S> target;
    target.points = p.target;
    posekit::geometry::KdTree<S> tree(posekit::geometry::make_view(target.points));
    posekit::geometry::estimate_normals(posekit::geometry::make_view(target.points), tree, 10, posekit::Vector3<S>::Zero(),
                                        target.normals);
    posekit::icp::Options<S> o;
    o.max_correspondence_distance = S(kMaxDistance);
    o.max_iterations = kMaxIterations;
    posekit::icp::Icp<posekit::icp::PointToPlane<S>, posekit::icp::KdTreeAssociation<S>> icp(
        o, posekit::icp::KdTreeAssociation<S>(std::move(tree)));
    icp.set_target(target.view());
    posekit::icp::Cloud<S> source;
    source.points = p.source;
    posekit::Isometry3<S> T = p.start.cast<S>();
    const auto report = icp.align(source.view(), T);
    result = T.cast<double>();
    iterations = report.iterations;
  }
  report_error(state, result, iterations);
}

void BM_Gicp_Posekit(benchmark::State& state) {
  if (skip(state)) return;
  const Pair& p = bunny();
  Eigen::Isometry3d result;
  int iterations = 0;
  for (auto _ : state) {
    posekit::icp::Cloud<S> source, target;
    source.points = p.source;
    target.points = p.target;
    posekit::geometry::KdTree<S> source_tree(posekit::geometry::make_view(source.points));
    posekit::geometry::estimate_covariances(posekit::geometry::make_view(source.points), source_tree, 20, source.covariances);
    posekit::geometry::KdTree<S> tree(posekit::geometry::make_view(target.points));
    posekit::geometry::estimate_covariances(posekit::geometry::make_view(target.points), tree, 20, target.covariances);
    posekit::icp::Options<S> o;
    o.max_correspondence_distance = S(kMaxDistance);
    o.max_iterations = kMaxIterations;
    posekit::icp::Icp<posekit::icp::Gicp<S>, posekit::icp::KdTreeAssociation<S>> icp(
        o, posekit::icp::KdTreeAssociation<S>(std::move(tree)));
    icp.set_target(target.view());
    posekit::Isometry3<S> T = p.start.cast<S>();
    const auto report = icp.align(source.view(), T);
    result = T.cast<double>();
    iterations = report.iterations;
  }
  report_error(state, result, iterations);
}

// ---------------------------------------------------------------- PCL
pcl::PointCloud<pcl::PointXYZ>::Ptr to_pcl(const std::vector<posekit::Vector3<S>>& points) {
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  cloud->reserve(points.size());
  for (const auto& q : points) cloud->push_back(pcl::PointXYZ(q.x(), q.y(), q.z()));
  return cloud;
}

void BM_PointToPlane_PCL(benchmark::State& state) {
  if (skip(state)) return;
  const Pair& p = bunny();
  const auto source_xyz = to_pcl(p.source), target_xyz = to_pcl(p.target);
  Eigen::Isometry3d result;
  int iterations = 0;
  for (auto _ : state) {
    pcl::PointCloud<pcl::Normal>::Ptr normals(new pcl::PointCloud<pcl::Normal>);
    pcl::NormalEstimation<pcl::PointXYZ, pcl::Normal> ne;
    ne.setInputCloud(target_xyz);
    ne.setSearchMethod(pcl::search::KdTree<pcl::PointXYZ>::Ptr(new pcl::search::KdTree<pcl::PointXYZ>));
    ne.setKSearch(10);
    ne.setViewPoint(0, 0, 0);
    ne.compute(*normals);
    pcl::PointCloud<pcl::PointNormal>::Ptr target(new pcl::PointCloud<pcl::PointNormal>),
        source(new pcl::PointCloud<pcl::PointNormal>);
    pcl::concatenateFields(*target_xyz, *normals, *target);
    pcl::copyPointCloud(*source_xyz, *source);
    pcl::IterativeClosestPointWithNormals<pcl::PointNormal, pcl::PointNormal> icp;
    icp.setInputSource(source);
    icp.setInputTarget(target);
    icp.setMaxCorrespondenceDistance(kMaxDistance);
    icp.setMaximumIterations(kMaxIterations);
    icp.setTransformationEpsilon(1e-10);
    icp.setEuclideanFitnessEpsilon(1e-10);
    pcl::PointCloud<pcl::PointNormal> aligned;
    icp.align(aligned, p.start.matrix().cast<float>());
    result.matrix() = icp.getFinalTransformation().cast<double>();
    iterations = -1;  // PCL does not report its iteration count
  }
  report_error(state, result, iterations);
}

void BM_Gicp_PCL(benchmark::State& state) {
  if (skip(state)) return;
  const Pair& p = bunny();
  const auto source = to_pcl(p.source), target = to_pcl(p.target);
  Eigen::Isometry3d result;
  for (auto _ : state) {
    pcl::GeneralizedIterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> gicp;  // covariances (k = 20) inside
    gicp.setInputSource(source);
    gicp.setInputTarget(target);
    gicp.setMaxCorrespondenceDistance(kMaxDistance);
    gicp.setMaximumIterations(kMaxIterations);
    gicp.setTransformationEpsilon(1e-10);
    pcl::PointCloud<pcl::PointXYZ> aligned;
    gicp.align(aligned, p.start.matrix().cast<float>());
    result.matrix() = gicp.getFinalTransformation().cast<double>();
  }
  report_error(state, result, -1);
}

// ---------------------------------------------------------------- Open3D
open3d::geometry::PointCloud to_open3d(const std::vector<posekit::Vector3<S>>& points) {
  open3d::geometry::PointCloud cloud;
  cloud.points_.reserve(points.size());
  for (const auto& q : points) cloud.points_.push_back(q.cast<double>());
  return cloud;
}

void BM_PointToPlane_Open3D(benchmark::State& state) {
  if (skip(state)) return;
  const Pair& p = bunny();
  const auto source = to_open3d(p.source), target0 = to_open3d(p.target);
  namespace reg = open3d::pipelines::registration;
  Eigen::Isometry3d result;
  for (auto _ : state) {
    open3d::geometry::PointCloud target = target0;
    target.EstimateNormals(open3d::geometry::KDTreeSearchParamKNN(10));
    target.OrientNormalsTowardsCameraLocation(Eigen::Vector3d::Zero());
    const auto r =
        reg::RegistrationICP(source, target, kMaxDistance, p.start.matrix(), reg::TransformationEstimationPointToPlane(),
                             reg::ICPConvergenceCriteria(1e-10, 1e-10, kMaxIterations));
    result.matrix() = r.transformation_;
  }
  report_error(state, result, -1);
}

void BM_Gicp_Open3D(benchmark::State& state) {
  if (skip(state)) return;
  const Pair& p = bunny();
  const auto source0 = to_open3d(p.source), target0 = to_open3d(p.target);
  namespace reg = open3d::pipelines::registration;
  Eigen::Isometry3d result;
  for (auto _ : state) {
    open3d::geometry::PointCloud source = source0, target = target0;
    source.EstimateCovariances(open3d::geometry::KDTreeSearchParamKNN(20));
    target.EstimateCovariances(open3d::geometry::KDTreeSearchParamKNN(20));
    const auto r = reg::RegistrationGeneralizedICP(source, target, kMaxDistance, p.start.matrix(),
                                                   reg::TransformationEstimationForGeneralizedICP(),
                                                   reg::ICPConvergenceCriteria(1e-10, 1e-10, kMaxIterations));
    result.matrix() = r.transformation_;
  }
  report_error(state, result, -1);
}

}  // namespace

BENCHMARK(BM_PointToPlane_Posekit)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PointToPlane_PCL)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PointToPlane_Open3D)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Gicp_Posekit)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Gicp_PCL)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Gicp_Open3D)->Unit(benchmark::kMillisecond);

int main(int argc, char** argv) {
  omp_set_num_threads(1);  // Open3D (and PCL's OpenMP parts) single-threaded, as posekit
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
