// PnP with no initial guess, posekit against OpenCV in the same run (Google Benchmark): the same
// 200 correspondences (tests/pnp_scene.hpp: a 640x480 camera, 0.5 px noise on the inliers, a
// fraction of gross outliers 20-200 px off), posekit's solve_pnp_ransac (P3P, MSAC, LO by
// refine_pnp) against cv::solvePnPRansac with SOLVEPNP_EPNP and SOLVEPNP_P3P (confidence 0.99,
// 8 px, OpenCV's default refinement of the inliers), and EPnP alone on the inliers against
// cv::solvePnP(SOLVEPNP_EPNP). Counters: the rotation (deg) and
// translation (mm) error of the returned pose, and how many of the true inliers and outliers
// the returned inlier set holds. Run single-threaded: OMP_NUM_THREADS=1 and cv::setNumThreads(1).
#include "pnp_scene.hpp"

#include <posekit/pose/epnp.hpp>
#include <posekit/pose/pnp_ransac.hpp>

#include <benchmark/benchmark.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include <cmath>
#include <random>
#include <vector>

using namespace posekit;

namespace {

struct Scene {
  posekit_test::PnpScene<double> scene;
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> image;
};

Scene make_scene(int outlier_percent) {
  std::mt19937 rng(3);
  Scene s;
  s.scene = posekit_test::make_pnp_scene<double>(rng, 200, outlier_percent / 100.0);
  std::normal_distribution<double> noise(0, 0.5);
  for (std::size_t i = 0; i < s.scene.pixels.size(); ++i) {
    if (!s.scene.is_outlier[i]) s.scene.pixels[i] += Vector2<double>(noise(rng), noise(rng));
    s.object.emplace_back(s.scene.points[i].x(), s.scene.points[i].y(), s.scene.points[i].z());
    s.image.emplace_back(s.scene.pixels[i].x(), s.scene.pixels[i].y());
  }
  return s;
}

/// Errors of T against the truth and the inlier set's agreement with it, as counters.
void report(benchmark::State& state, const Scene& s, const Isometry3<double>& T, const std::vector<bool>& inlier) {
  const Isometry3<double>& G = s.scene.T_camera_object;
  state.counters["rot_deg"] = Eigen::AngleAxisd(T.linear().transpose() * G.linear()).angle() * 180 / kPi;
  state.counters["trans_mm"] = (T.translation() - G.translation()).norm() * 1000;
  int true_in = 0, false_in = 0;
  for (std::size_t i = 0; i < inlier.size(); ++i) (s.scene.is_outlier[i] ? false_in : true_in) += inlier[i];
  state.counters["inliers_true"] = true_in;
  state.counters["inliers_false"] = false_in;
}

void BM_posekit(benchmark::State& state) {
  const Scene s = make_scene(int(state.range(0)));
  solve::RansacOptions<double> options;
  options.threshold = double(state.range(1));
  solve::RansacSummary<double> summary;
  std::vector<std::uint8_t> mask;
  Isometry3<double> T = Isometry3<double>::Identity();
  for (auto _ : state) {
    T = Isometry3<double>::Identity();
    pose::solve_pnp_ransac(s.scene.camera, s.scene.points.data(), s.scene.pixels.data(), s.scene.points.size(), T, summary,
                           options, &mask);
    benchmark::DoNotOptimize(T.data());
  }
  report(state, s, T, std::vector<bool>(mask.begin(), mask.end()));
  state.counters["samples"] = summary.iterations;
}

void BM_opencv(benchmark::State& state, int method) {
  cv::setNumThreads(1);
  const Scene s = make_scene(int(state.range(0)));
  const cv::Matx33d K(600, 0, 320, 0, 600, 240, 0, 0, 1);
  cv::Mat rvec, tvec, inliers;
  for (auto _ : state) {
    rvec.release();
    tvec.release();
    cv::solvePnPRansac(s.object, s.image, K, cv::noArray(), rvec, tvec, false, 10000, float(state.range(1)), 0.99, inliers,
                       method);
    benchmark::DoNotOptimize(rvec.data);
  }
  Isometry3<double> T = Isometry3<double>::Identity();
  if (!rvec.empty()) {
    cv::Mat R;
    cv::Rodrigues(rvec, R);
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) T.linear()(r, c) = R.at<double>(r, c);
      T.translation()[r] = tvec.at<double>(r);
    }
  }
  std::vector<bool> mask(s.object.size(), false);
  for (int k = 0; k < inliers.rows; ++k) mask[std::size_t(inliers.at<int>(k))] = true;
  report(state, s, T, mask);
}
void BM_opencv_EPnP(benchmark::State& state) { BM_opencv(state, cv::SOLVEPNP_EPNP); }

/// EPnP alone on the scene's inliers (no RANSAC): posekit's pose::epnp and cv::solvePnP(EPNP).
void BM_posekit_epnp_alone(benchmark::State& state) {
  const Scene s = make_scene(0);
  std::vector<Vector3<double>> bearings;
  for (const Vector2<double>& px : s.scene.pixels) {
    Vector3<double> ray;
    s.scene.camera.ray(px, ray);
    bearings.push_back(ray);
  }
  Isometry3<double> T = Isometry3<double>::Identity();
  for (auto _ : state) {
    pose::epnp(bearings.data(), s.scene.points.data(), bearings.size(), T);
    benchmark::DoNotOptimize(T.data());
  }
  report(state, s, T, std::vector<bool>(s.object.size(), true));
}
void BM_opencv_epnp_alone(benchmark::State& state) {
  cv::setNumThreads(1);
  const Scene s = make_scene(0);
  const cv::Matx33d K(600, 0, 320, 0, 600, 240, 0, 0, 1);
  cv::Mat rvec, tvec;
  for (auto _ : state) {
    cv::solvePnP(s.object, s.image, K, cv::noArray(), rvec, tvec, false, cv::SOLVEPNP_EPNP);
    benchmark::DoNotOptimize(rvec.data);
  }
  cv::Mat R;
  cv::Rodrigues(rvec, R);
  Isometry3<double> T = Isometry3<double>::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) T.linear()(r, c) = R.at<double>(r, c);
    T.translation()[r] = tvec.at<double>(r);
  }
  report(state, s, T, std::vector<bool>(s.object.size(), true));
}
void BM_opencv_P3P(benchmark::State& state) { BM_opencv(state, cv::SOLVEPNP_P3P); }

}  // namespace

// Arguments: outlier percent, threshold in pixels.
BENCHMARK(BM_posekit)->Args({30, 8})->Args({50, 8})->Args({30, 4})->Args({50, 4})->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_opencv_EPnP)->Args({30, 8})->Args({50, 8})->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_opencv_P3P)->Args({30, 8})->Args({50, 8})->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_posekit_epnp_alone)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_opencv_epnp_alone)->Unit(benchmark::kMicrosecond);

BENCHMARK_MAIN();
