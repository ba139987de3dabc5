// icp_register: registers SOURCE onto TARGET (PLY or PCD) with posekit's ICP and prints the
// transform T with p_target = T p_source.
//
//   icp_register bun045.ply bun000.ply --method symmetric --voxel 0.001 --json
//
// Without --voxel the finest voxel is 1/250 of the target's bounding-box diagonal; without
// --max-distance the finest-level bound is 5 voxels. Exit status: 0 on success, 1 for a bad
// file or a failed registration, 2 for bad flags.
#include "io/icp_names.hpp"  // register_clouds, compiled in posekit_register_instances
#include "io/cli.hpp"
#include "io/point_cloud_io.hpp"

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdio>
#include <iostream>
#include <map>
#include <sstream>

namespace {

using Scalar = float;

bool parse_init(const std::string& text, posekit::Isometry3<Scalar>& T, std::string& error) {
  std::istringstream in(text);
  double v[7];
  for (double& x : v)
    if (!(in >> x)) {
      error = "--init needs 7 numbers \"tx ty tz qx qy qz qw\", got \"" + text + "\"";
      return false;
    }
  std::string extra;
  if (in >> extra) {
    error = "--init has more than 7 numbers: \"" + text + "\"";
    return false;
  }
  Eigen::Quaterniond q(v[6], v[3], v[4], v[5]);
  if (!(q.norm() > 1e-6) || !std::isfinite(q.norm())) {
    error = "--init quaternion is zero or not finite";
    return false;
  }
  for (double x : v)
    if (!std::isfinite(x)) {
      error = "--init has a NaN or Inf";
      return false;
    }
  Eigen::Isometry3d Td = Eigen::Isometry3d::Identity();
  Td.linear() = q.normalized().toRotationMatrix();
  Td.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
  T = Td.cast<Scalar>();
  return true;
}

Scalar bbox_diagonal(const std::vector<posekit::Vector3<Scalar>>& points) {
  posekit::Vector3<Scalar> lo = points.front(), hi = points.front();
  for (const auto& p : points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  return (hi - lo).norm();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Register SOURCE onto TARGET with posekit's ICP (p_target = T p_source)"};
  std::string source_path, target_path, init_text;
  std::string method_name = "symmetric", kernel_name = "tukey";
  double max_distance = 0, voxel = 0;
  int max_iterations = 30, levels = 3, threads = 1;
  bool json = false;
  app.add_option("SOURCE", source_path, "source cloud (.ply or .pcd)")->required();
  app.add_option("TARGET", target_path, "target cloud (.ply or .pcd)")->required();
  const auto& methods = posekit_examples::icp_methods();
  const auto& kernels = posekit_examples::icp_kernels();
  app.add_option("--method", method_name, "error metric")->check(CLI::IsMember(methods))->capture_default_str();
  app.add_option("--kernel", kernel_name, "robust kernel (MAD-adaptive, annealed)")
      ->check(CLI::IsMember(kernels))
      ->capture_default_str();
  app.add_option("--max-distance", max_distance, "max correspondence distance at the finest level (default 5 voxels)")
      ->check(posekit_examples::positive());
  app.add_option("--max-iterations", max_iterations, "iterations per pyramid level")
      ->check(CLI::Range(1, 10000))
      ->capture_default_str();
  app.add_option("--voxel", voxel, "finest voxel size (default: target bounding-box diagonal / 250)")
      ->check(posekit_examples::positive());
  app.add_option("--levels", levels, "coarse-to-fine voxel levels (x2 each)")->check(CLI::Range(1, 8))->capture_default_str();
  app.add_option("--init", init_text, "initial T as \"tx ty tz qx qy qz qw\" (default identity)");
  app.add_option("--threads", threads, "threads (0 = OMP_NUM_THREADS; needs an OpenMP build)")
      ->check(CLI::Range(0, 256))
      ->capture_default_str();
  app.add_flag("--json", json, "print one JSON object on stdout");
  if (const int code = posekit_examples::parse(app, argc, argv); code >= 0) return code;

  posekit::Isometry3<Scalar> T = posekit::Isometry3<Scalar>::Identity();
  std::string error;
  if (!init_text.empty() && !parse_init(init_text, T, error)) {
    std::cerr << "icp_register: " << error << "\n";
    return 2;
  }
  posekit_examples::PointCloudFile<Scalar> source, target;
  if (!posekit_examples::read_point_cloud(source_path, source, error) ||
      !posekit_examples::read_point_cloud(target_path, target, error)) {
    std::cerr << "icp_register: " << error << "\n";
    return 1;
  }

  posekit::icp::RegistrationOptions<Scalar> options;
  options.method = methods.at(method_name);
  options.kernel = posekit::robust::RuntimeKernel<Scalar>(kernels.at(kernel_name));
  options.voxel_size = voxel > 0 ? Scalar(voxel) : bbox_diagonal(target.points) / Scalar(250);
  options.max_correspondence_distance = max_distance > 0 ? Scalar(max_distance) : Scalar(5) * options.voxel_size;
  options.levels = levels;
  options.solver.max_iterations = max_iterations;
  options.threads = threads;

  const auto t0 = std::chrono::steady_clock::now();
  const posekit::icp::Report<Scalar> report = posekit::icp::register_clouds(
      posekit::geometry::make_view(source.points), posekit::geometry::make_view(target.points), T, options);
  const posekit::Status& status = report.status;
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  const bool ok = report.usable();

  if (json) {
    nlohmann::json out;
    std::vector<double> m;
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) m.push_back(double(T.matrix()(r, c)));
    out["transform"] = m;
    out["fitness"] = double(report.fitness);
    out["rmse"] = double(report.inlier_rmse);
    out["iterations"] = report.iterations;
    out["converged"] = report.converged();
    out["time_ms"] = ms;
    if (!ok) out["error"] = status.message();
    std::cout << out.dump() << "\n";
  } else {
    std::printf("source %s: %zu points (%s)\ntarget %s: %zu points (%s)\n", source_path.c_str(), source.points.size(),
                source.format.c_str(), target_path.c_str(), target.points.size(), target.format.c_str());
    std::printf("method %s, kernel %s, voxel %.4g x %d levels, max distance %.4g\n", method_name.c_str(), kernel_name.c_str(),
                double(options.voxel_size), options.levels, double(options.max_correspondence_distance));
    std::printf("%s: %s after %d iterations in %.1f ms\n", ok ? "result" : "FAILED",
                posekit::solve::to_string(report.termination), report.iterations, ms);
    if (!ok) std::printf("  %s\n", status.message());
    std::printf("fitness %.4f, inlier RMSE %.4g, normalised information eigenvalues [%.3g .. %.3g]\nT (p_target = T p_source):\n",
                double(report.fitness), double(report.inlier_rmse), double(report.normalized_eigenvalues.minCoeff()),
                double(report.normalized_eigenvalues.maxCoeff()));
    for (int r = 0; r < 4; ++r)
      std::printf("  %12.8f %12.8f %12.8f %12.8f\n", double(T.matrix()(r, 0)), double(T.matrix()(r, 1)), double(T.matrix()(r, 2)),
                  double(T.matrix()(r, 3)));
  }
  if (!ok) std::cerr << "icp_register: registration failed: " << status.message() << "\n";
  return ok ? 0 : 1;
}
