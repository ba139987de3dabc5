// icp_basin: the convergence-basin study on the Stanford bunny pairs. For each pair
// (bun045, bun315, bun090 -> bun000), each initial rotation angle (random axes) plus up to
// 1 cm translation around the ground truth, and each method/kernel given, it registers from
// many seeds and counts a success when the result is within 1 deg / 2 mm of the ground truth.
//
//   icp_basin --data ../shared/data/stanford_bunny_scans --seeds 25 --angles 10 20 30 40
//             --methods point_to_plane symmetric --kernels none tukey --levels 1 3     (one line)
//
// Prints a Markdown table (success %, median error of the successes and of all runs, median ms). Built as
// icp_basin_peers too when PCL and Open3D are installed: then the methods pcl_point_to_plane
// and open3d_point_to_plane (all points, target normals k = 10, --peer-max-distance, default
// 2 cm = posekit's coarsest level, and --peer-iterations, default 50) run from exactly the
// same starts.
#include "../examples/io/cli.hpp"
#include "../examples/io/point_cloud_io.hpp"
#include "../examples/io/icp_names.hpp"
#include "basin_starts.hpp"

#include <posekit/core/se3.hpp>

#include <CLI/CLI.hpp>

#if defined(POSEKIT_WITH_PEERS)
#include <pcl/features/normal_3d.h>
#include <pcl/point_types.h>
#include <pcl/registration/icp.h>
#include <pcl/search/kdtree.h>

#include <open3d/geometry/KDTreeSearchParam.h>
#include <open3d/geometry/PointCloud.h>
#include <open3d/pipelines/registration/Registration.h>
#include <open3d/pipelines/registration/TransformationEstimation.h>

#include <omp.h>
#endif

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>

namespace {

bool ground_truth(const std::string& dir, const std::string& scan, Eigen::Isometry3d& T) {
  std::ifstream in(dir + "/gt_T_common_from_scan_DERIVED.txt");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(scan, 0) != 0) continue;
    if (!std::getline(in, line)) return false;
    std::istringstream ls(line);
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) ls >> T.matrix()(r, c);
    return bool(ls);
  }
  return false;
}

#if defined(POSEKIT_WITH_PEERS)
/// Peer point-to-plane ICP from T (in place): "pcl" or "open3d".
bool peer_point_to_plane(const std::string& which, const std::vector<posekit::Vector3<float>>& source,
                         const std::vector<posekit::Vector3<float>>& target, double max_distance, int iterations,
                         Eigen::Isometry3d& T) {
  if (which == "pcl") {
    pcl::PointCloud<pcl::PointXYZ>::Ptr t(new pcl::PointCloud<pcl::PointXYZ>);
    for (const auto& q : target) t->push_back(pcl::PointXYZ(q.x(), q.y(), q.z()));
    pcl::PointCloud<pcl::Normal>::Ptr normals(new pcl::PointCloud<pcl::Normal>);
    pcl::NormalEstimation<pcl::PointXYZ, pcl::Normal> ne;
    ne.setInputCloud(t);
    ne.setSearchMethod(pcl::search::KdTree<pcl::PointXYZ>::Ptr(new pcl::search::KdTree<pcl::PointXYZ>));
    ne.setKSearch(10);
    ne.compute(*normals);
    pcl::PointCloud<pcl::PointNormal>::Ptr tn(new pcl::PointCloud<pcl::PointNormal>), sn(new pcl::PointCloud<pcl::PointNormal>);
    pcl::concatenateFields(*t, *normals, *tn);
    for (const auto& q : source) {
      pcl::PointNormal p;
      p.x = q.x(), p.y = q.y(), p.z = q.z();
      p.normal_x = p.normal_y = p.normal_z = 0;
      sn->push_back(p);
    }
    pcl::IterativeClosestPointWithNormals<pcl::PointNormal, pcl::PointNormal> icp;
    icp.setInputSource(sn);
    icp.setInputTarget(tn);
    icp.setMaxCorrespondenceDistance(max_distance);
    icp.setMaximumIterations(iterations);
    pcl::PointCloud<pcl::PointNormal> aligned;
    icp.align(aligned, T.matrix().cast<float>());
    T.matrix() = icp.getFinalTransformation().cast<double>();
    return icp.hasConverged();
  }
  namespace reg = open3d::pipelines::registration;
  open3d::geometry::PointCloud s, t;
  for (const auto& q : source) s.points_.push_back(q.cast<double>());
  for (const auto& q : target) t.points_.push_back(q.cast<double>());
  t.EstimateNormals(open3d::geometry::KDTreeSearchParamKNN(10));
  const auto r = reg::RegistrationICP(s, t, max_distance, T.matrix(), reg::TransformationEstimationPointToPlane(),
                                      reg::ICPConvergenceCriteria(1e-6, 1e-6, iterations));
  T.matrix() = r.transformation_;
  return true;
}
#endif

double median(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Convergence-basin study of posekit's ICP on the Stanford bunny scan pairs"};
  std::string dir = "../shared/data/stanford_bunny_scans";
  int seeds = 20;
  std::vector<double> angles{10, 20, 30, 40};
  std::vector<std::string> method_names{"point_to_plane", "symmetric"}, kernel_names{"tukey"};
  std::vector<std::string> pairs{"bun045", "bun315", "bun090"};
  std::vector<int> level_counts{3};
  double voxel = 0.001, max_distance = 0.005, anneal = 4, peer_max_distance = 0.02;
  double degeneracy_threshold = double(posekit::solve::default_degeneracy_threshold<float>());
  int max_iterations = 30, peer_iterations = 50, stall = 10;
  app.add_option("--data", dir, "the stanford_bunny_scans folder")->capture_default_str();
  app.add_option("--seeds", seeds, "starts per angle")->check(CLI::Range(1, 10000))->capture_default_str();
  app.add_option("--angles", angles, "initial rotation angles (degrees)");
  app.add_option("--methods", method_names, "metrics");
  app.add_option("--kernels", kernel_names, "kernels");
  app.add_option("--pairs", pairs, "source scans (registered onto bun000)");
  app.add_option("--levels", level_counts, "pyramid level counts to compare");
  app.add_option("--voxel", voxel, "finest voxel (m)")->capture_default_str();
  app.add_option("--max-distance", max_distance, "finest max correspondence distance (m)")->capture_default_str();
  app.add_option("--anneal", anneal, "kernel-scale annealing factor (1: off)")->capture_default_str();
  app.add_option("--max-iterations", max_iterations, "per level")->capture_default_str();
  app.add_option("--stall", stall, "posekit: stop after this many iterations without a new best cost")->capture_default_str();
  app.add_option("--degeneracy-threshold", degeneracy_threshold, "posekit: the solver's degeneracy threshold (float)")
      ->capture_default_str();
  app.add_option("--peer-max-distance", peer_max_distance, "PCL/Open3D max correspondence distance (m)")->capture_default_str();
  app.add_option("--peer-iterations", peer_iterations, "PCL/Open3D iteration limit")->capture_default_str();
  bool verbose = false, compare_deeper = true;
  app.add_option("--compare-deeper", compare_deeper,
                 "posekit: RegistrationOptions::compare_deeper_pyramid (also one level more, the fitter one refined)")
      ->capture_default_str();
  app.add_flag("--verbose", verbose, "print each failed start (angle, seed, termination, error, fitness) on stderr");
  if (const int code = posekit_examples::parse(app, argc, argv); code >= 0) return code;
#if defined(POSEKIT_WITH_PEERS)
  omp_set_num_threads(1);
#endif

  const auto& methods = posekit_examples::icp_methods();
  const auto& kernels = posekit_examples::icp_kernels();
  posekit_examples::PointCloudFile<float> target;
  std::string error;
  if (!posekit_examples::read_point_cloud(dir + "/bun000.ply", target, error)) {
    std::cerr << "icp_basin: " << error << "\n";
    return 1;
  }
  std::printf("| pair | method | kernel | levels |");
  for (double a : angles) std::printf(" %g deg |", a);
  std::printf(" median error of successes | median error of all | median ms |\n|---|---|---|---|");
  for (std::size_t k = 0; k < angles.size(); ++k) std::printf("---|");
  std::printf("---|---|---|\n");
  for (const std::string& pair : pairs) {
    posekit_examples::PointCloudFile<float> source;
    Eigen::Isometry3d T_gt;
    if (!posekit_examples::read_point_cloud(dir + "/" + pair + ".ply", source, error) ||
        !ground_truth(dir, pair + ".ply", T_gt)) {
      std::cerr << "icp_basin: " << (error.empty() ? dir + ": no ground truth for " + pair : error) << "\n";
      return 1;
    }
    // Starts rotate about the source centroid (in the target frame), so the angle is the
    // object's own rotation error, not a swing about a far-away scanner origin.
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    for (const auto& p : source.points) centroid += p.cast<double>();
    Eigen::Isometry3d C = Eigen::Isometry3d::Identity();
    C.translation() = T_gt * (centroid / double(source.points.size()));
    for (const std::string& mname : method_names) {
      for (const std::string& kname : kernel_names) {
        for (int levels : level_counts) {
          const bool peer = mname == "pcl_point_to_plane" || mname == "open3d_point_to_plane";
#if !defined(POSEKIT_WITH_PEERS)
          if (peer) {
            std::cerr << "icp_basin: " << mname << " needs icp_basin_peers (built when PCL and Open3D are installed)\n";
            return 2;
          }
#endif
          if ((!peer && !methods.count(mname)) || !kernels.count(kname)) {
            std::cerr << "icp_basin: unknown method or kernel '" << mname << "' / '" << kname << "'\n";
            return 2;
          }
          if (peer)
            std::printf("| %s | %s | - | 1 |", pair.c_str(), mname.c_str());
          else
            std::printf("| %s | %s | %s | %d |", pair.c_str(), mname.c_str(), kname.c_str(), levels);
          std::vector<double> deg_ok, mm_ok, deg_all, mm_all, ms;
          for (double angle : angles) {
            posekit_bench::BasinStarts starts(angle);  // the same starts for every configuration
            int ok = 0;
            for (int s = 0; s < seeds; ++s) {
              posekit::Isometry3<float> T = starts.next(C, T_gt).cast<float>();
              posekit::icp::Report<float> report;
              const auto t0 = std::chrono::steady_clock::now();
#if defined(POSEKIT_WITH_PEERS)
              if (peer) {
                Eigen::Isometry3d Tp = T.cast<double>();
                peer_point_to_plane(mname.substr(0, mname.find('_')), source.points, target.points, peer_max_distance,
                                    peer_iterations, Tp);
                T = Tp.cast<float>();
                report.termination = posekit::solve::Termination::StepTolerance;
              }
#endif
              if (!peer) {
                posekit::icp::RegistrationOptions<float> o;
                o.method = methods.at(mname);
                o.kernel = posekit::robust::RuntimeKernel<float>(kernels.at(kname));
                o.voxel_size = float(voxel);
                o.levels = levels;
                o.max_correspondence_distance = float(max_distance);
                o.solver.max_iterations = max_iterations;
                o.solver.stall_iterations = stall;
                o.solver.degeneracy_threshold = float(degeneracy_threshold);
                o.schedule.anneal_factor = float(anneal);
                o.compare_deeper_pyramid = compare_deeper;
                report = posekit::icp::register_clouds(posekit::geometry::make_view(source.points),
                                                       posekit::geometry::make_view(target.points), T, o);
              }
              ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
              const Eigen::Isometry3d Td = T.cast<double>();
              const double deg = posekit::se3::rotation_distance(Td, T_gt) * 180.0 / M_PI;
              const double mm = posekit::se3::translation_distance(Td, T_gt) * 1000.0;
              deg_all.push_back(deg);
              mm_all.push_back(mm);
              if (verbose && !(report.usable() && deg < 1.0 && mm < 2.0))
                std::fprintf(stderr, "fail angle %.0f seed %d: %s %.2f deg %.2f mm it %d fit %.3f\n", angle, s,
                             posekit::solve::to_string(report.termination), deg, mm, report.iterations, double(report.fitness));
              if (report.usable() && deg < 1.0 && mm < 2.0) {
                ++ok;
                deg_ok.push_back(deg);
                mm_ok.push_back(mm);
              }
            }
            std::printf(" %.0f%% |", 100.0 * ok / seeds);
            std::fflush(stdout);
          }
          std::printf(" %.2f deg, %.2f mm | %.2f deg, %.2f mm | %.0f |\n", median(deg_ok), median(mm_ok), median(deg_all),
                      median(mm_all), median(ms));
        }
      }
    }
  }
  return 0;
}
