// The portable random source (core/random.hpp), generic RANSAC (solve/ransac.hpp) and PnP
// with no initial guess (pose/pnp_ransac.hpp): the source against values of an independent
// transcription of xoshiro256**, RANSAC's pose and inlier set against the scene's truth with
// 30 % and 50 % gross outliers, through a distorted camera, determinism by seed, and a Status
// with the pose unchanged for bad input; float and double.
#include "pnp_scene.hpp"
#include "support.hpp"

#include <posekit/core/random.hpp>
#include <posekit/pose/pnp_ransac.hpp>

#include <catch2/catch.hpp>

using namespace posekit;
using namespace posekit_test;

TEST_CASE("Random: xoshiro256** from SplitMix64, the same sequence everywhere, unbiased indices and normals", "[random]") {
  Random random(42);
  // From a separate Python transcription of the reference algorithms (seed 42).
  CHECK(random.next() == 0x15780b2e0c2ec716ull);
  CHECK(random.next() == 0x6104d9866d113a7eull);
  CHECK(random.next() == 0xae17533239e499a1ull);
  random.seed(42);
  CHECK(random.next() == 0x15780b2e0c2ec716ull);

  constexpr int kDraws = 200000, kBins = 7;
  int counts[kBins] = {};
  double sum = 0, sum2 = 0, lo = 1, hi = 0;
  for (int i = 0; i < kDraws; ++i) {
    const std::uint64_t k = random.index(kBins);
    REQUIRE(k < kBins);
    ++counts[k];
    const double z = random.normal();
    sum += z;
    sum2 += z * z;
    const double u = random.uniform();
    lo = std::min(lo, u);
    hi = std::max(hi, u);
  }
  double chi2 = 0;
  for (const int c : counts) chi2 += (c - kDraws / double(kBins)) * (c - kDraws / double(kBins)) / (kDraws / double(kBins));
  CHECK(chi2 < 22.5);  // 6 degrees of freedom: p = 0.001
  CHECK(std::abs(sum / kDraws) < 0.01);
  CHECK(std::abs(sum2 / kDraws - 1) < 0.02);
  CHECK((lo >= 0 && lo < 1e-4 && hi < 1 && hi > 1 - 1e-4));
}

TEMPLATE_TEST_CASE("PnP RANSAC: no initial guess, 30 % and 50 % gross outliers, the robust optimum and inlier set recovered",
                   "[pnp][ransac]", float, double) {
  using S = TestType;
  for (const double outliers : {0.3, 0.5}) {
    std::mt19937 rng(11);
    PnpScene<S> scene = make_pnp_scene<S>(rng, 100, outliers);
    std::normal_distribution<double> noise(0, 0.5);  // pixels, on the inliers
    std::vector<Vector3<S>> inlier_points;
    std::vector<Vector2<S>> inlier_pixels;
    for (std::size_t i = 0; i < scene.points.size(); ++i) {
      if (scene.is_outlier[i]) continue;
      scene.pixels[i] += Vector2<S>(S(noise(rng)), S(noise(rng)));
      inlier_points.push_back(scene.points[i]);
      inlier_pixels.push_back(scene.pixels[i]);
    }
    // The reference: refine_pnp from the truth on the true inliers.
    Isometry3<S> T_ref = scene.T_camera_object;
    REQUIRE(pose::refine_pnp(scene.camera, inlier_points.data(), inlier_pixels.data(), inlier_points.size(), T_ref).usable());
    Isometry3<S> T = Isometry3<S>::Identity();
    solve::RansacSummary<S> summary;
    std::vector<std::uint8_t> inliers;
    REQUIRE(pose::solve_pnp_ransac(scene.camera, scene.points.data(), scene.pixels.data(), scene.points.size(), T, summary,
                                   solve::RansacOptions<S>(), &inliers));
    const Eigen::Matrix3d dR = (T.linear().transpose() * T_ref.linear()).template cast<double>();
    INFO("outliers " << outliers << ", iterations " << summary.iterations << ", LO " << summary.local_optimizations);
    CHECK(Eigen::AngleAxisd(dR).angle() < (std::is_same_v<S, float> ? 1e-3 : 1e-6));
    CHECK(double((T.translation() - T_ref.translation()).norm()) < (std::is_same_v<S, float> ? 1e-3 : 1e-6));
    // The inlier set at the returned pose is exactly the scene's (outliers are 20 px or more off).
    REQUIRE(inliers.size() == scene.points.size());
    for (std::size_t i = 0; i < inliers.size(); ++i) CHECK(bool(inliers[i]) == !scene.is_outlier[i]);
    CHECK(summary.inliers == inlier_points.size());
    CHECK(summary.iterations <= summary.required_iterations + 1);
    CHECK(summary.local_optimizations >= 1);
  }
}

TEMPLATE_TEST_CASE("PnP RANSAC honours the camera's distortion and is deterministic by seed", "[pnp][ransac]", float, double) {
  using S = TestType;
  using Camera = camera::Camera<camera::Pinhole<S>, camera::BrownConrady<S>>;
  const Camera camera(camera::Pinhole<S>(S(600), S(600), S(320), S(240), 640, 480),
                      camera::BrownConrady<S>(S(-0.28), S(0.09), S(0.0012), S(-0.0007), S(-0.01)));
  std::mt19937 rng(5);
  PnpScene<S> scene = make_pnp_scene<S>(rng, 60, 0.3);
  for (std::size_t i = 0; i < scene.points.size(); ++i)  // the pixels through the distorted camera
    if (!scene.is_outlier[i]) REQUIRE(camera.project_unbounded(scene.T_camera_object * scene.points[i], scene.pixels[i]));
  Isometry3<S> T1 = Isometry3<S>::Identity(), T2 = Isometry3<S>::Identity();
  solve::RansacSummary<S> s1, s2;
  solve::RansacOptions<S> options;
  options.seed = 3;
  REQUIRE(pose::solve_pnp_ransac(camera, scene.points.data(), scene.pixels.data(), scene.points.size(), T1, s1, options));
  REQUIRE(pose::solve_pnp_ransac(camera, scene.points.data(), scene.pixels.data(), scene.points.size(), T2, s2, options));
  CHECK(s1.iterations == s2.iterations);
  CHECK(T1.matrix() == T2.matrix());
  const Eigen::Matrix3d dR = (T1.linear().transpose() * scene.T_camera_object.linear()).template cast<double>();
  CHECK(Eigen::AngleAxisd(dR).angle() < (std::is_same_v<S, float> ? 2e-3 : 1e-7));
  CHECK(s1.inliers == std::size_t(std::count(scene.is_outlier.begin(), scene.is_outlier.end(), false)));
}

TEMPLATE_TEST_CASE("PnP RANSAC bad input: a named Status and the pose unchanged", "[pnp][ransac][status]", float, double) {
  using S = TestType;
  std::mt19937 rng(2);
  PnpScene<S> scene = make_pnp_scene<S>(rng, 40, 0.0);
  const Isometry3<S> start = Isometry3<S>(Eigen::Translation<S, 3>(S(1), S(2), S(3)));
  Isometry3<S> T = start;
  solve::RansacSummary<S> summary;
  const auto run = [&](std::size_t n, const solve::RansacOptions<S>& o = solve::RansacOptions<S>()) {
    return pose::solve_pnp_ransac(scene.camera, scene.points.data(), scene.pixels.data(), n, T, summary, o).code();
  };
  CHECK(run(0) == StatusCode::EmptyInput);
  CHECK(run(3) == StatusCode::TooFewCorrespondences);
  solve::RansacOptions<S> bad;
  bad.threshold = 0;
  CHECK(run(40, bad) == StatusCode::InvalidArgument);
  bad = solve::RansacOptions<S>();
  bad.confidence = 1;
  CHECK(run(40, bad) == StatusCode::InvalidArgument);
  scene.pixels[7].x() = std::numeric_limits<S>::infinity();
  CHECK(run(40) == StatusCode::NonFinite);
  CHECK(T.matrix() == start.matrix());
  // 95 % outliers and a cap of 30 samples: the confidence cannot be reached.
  std::mt19937 rng2(4);
  const PnpScene<S> hard = make_pnp_scene<S>(rng2, 100, 0.95);
  solve::RansacOptions<S> capped;
  capped.max_iterations = 30;
  const Status s =
      pose::solve_pnp_ransac(hard.camera, hard.points.data(), hard.pixels.data(), hard.points.size(), T, summary, capped);
  CHECK((s.code() == StatusCode::NotConverged || s.code() == StatusCode::TooFewCorrespondences));
  CHECK(summary.iterations == 30);
  CHECK(T.matrix() == start.matrix());
}
