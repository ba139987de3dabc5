// pose/pnp.hpp: the second proof that the solvers are generic: PnP through the pinhole camera
// with 30% gross outliers, Tukey IRLS from perturbed starts.
#include "pnp_scene.hpp"

#include <posekit/pose/pnp.hpp>
#include <posekit/solve/gauss_newton.hpp>

#include <catch2/catch.hpp>

using namespace posekit;
using namespace posekit_test;

namespace {
template <typename S>
struct PnpTol;
template <>
struct PnpTol<double> {
  static constexpr double pose = 1e-6;  // the bar, on noise-free inliers
};
template <>
struct PnpTol<float> {
  static constexpr double pose = 2e-4;  // float: ~1e-7 relative precision of a 1.6 m translation, amplified
};
}  // namespace

static_assert(solve::is_scaled_problem_v<pose::ReprojectionProblem<camera::PinholeCamera<double>>>,
              "ReprojectionProblem meets the scaled-problem contract");

TEMPLATE_TEST_CASE("PnP residual Jacobians: the accumulated gradient J^T W r matches finite differences of the cost",
                   "[pnp][jacobian]", float, double) {
  using S = TestType;
  std::mt19937 rng(40);
  const camera::BrownConradyCamera<S> cam(camera::Pinhole<S>(S(600), S(600), S(320), S(240), 640, 480),
                                          camera::BrownConrady<S>(S(-0.2), S(0.05), S(0.001), S(-0.001), S(0)));
  const auto scene = make_pnp_scene<S>(rng, 30, 0.2);
  const Isometry3<S> T = perturb(rng, scene.T_camera_object, 0.05, 0.01);
  // Huber with a scale such that some residuals are inside and some beyond the threshold.
  pose::ReprojectionProblem<camera::BrownConradyCamera<S>, robust::Huber<S>> problem(
      cam, scene.points.data(), scene.pixels.data(), scene.points.size(), robust::Huber<S>{}.with_scale(S(5)));
  solve::NormalEquations<S, 6> ne;
  REQUIRE(problem.linearize(T, ne).is_ok());
  // For a robust cost 0.5 sum rho(|r|^2) the gradient is sum rho'(s) J^T r = g exactly.
  const auto cost_at = [&](const Isometry3<S>& Tp) {
    solve::NormalEquations<S, 6> e;
    problem.linearize(Tp, e);
    return Eigen::Matrix<S, 1, 1>(e.cost);
  };
  const Eigen::Matrix<S, 1, 6> g_num = numeric_pose_jacobian<1, S>(cost_at, T);
  CHECK(relative_error(ne.g.transpose(), g_num) < (std::is_same_v<S, float> ? 2e-2 : 1e-6));
}

TEMPLATE_TEST_CASE("PnP with 30% gross outliers: Tukey IRLS (LM) recovers the pose from 20 degree starts", "[pnp]", float,
                   double) {
  using S = TestType;
  std::mt19937 rng(41);
  int successes = 0, trials = 0;
  for (int scene_seed = 0; scene_seed < 5; ++scene_seed) {
    const auto scene = make_pnp_scene<S>(rng, 120, 0.3);
    for (double angle : {5.0, 10.0, 15.0, 20.0}) {
      for (int k = 0; k < 5; ++k) {
        Isometry3<S> T = perturb(rng, scene.T_camera_object, angle * kPi / 180, 0.05);
        const auto report = pose::refine_pnp(scene.camera, scene.points.data(), scene.pixels.data(), scene.points.size(), T);
        ++trials;
        const double rot = se3::rotation_distance(T, scene.T_camera_object);
        const double trans = se3::translation_distance(T, scene.T_camera_object);
        INFO("start " << angle << " deg, rounds " << report.rounds << ", final scale " << report.final_scale << ", status "
                      << report.status.message() << ", rot " << rot << ", trans " << trans);
        CHECK(report.usable());
        CHECK(rot < PnpTol<S>::pose);
        CHECK(trans < PnpTol<S>::pose);
        successes += (report.usable() && rot < PnpTol<S>::pose && trans < PnpTol<S>::pose) ? 1 : 0;
        // Every outlier ends with weight 0 (Tukey rejects it) and every inlier is kept.
        CHECK(report.last.inliers == 84);
      }
    }
  }
  CHECK(successes == trials);
}

TEST_CASE("PnP: Gauss-Newton IRLS works too, while plain least squares is pulled off by the outliers", "[pnp]") {
  std::mt19937 rng(42);
  const auto scene = make_pnp_scene<double>(rng, 120, 0.3);
  const Isometry3<double> start = perturb(rng, scene.T_camera_object, 20 * kPi / 180, 0.05);

  pose::ReprojectionProblem<camera::PinholeCamera<double>> tukey(scene.camera, scene.points.data(), scene.pixels.data(),
                                                                 scene.points.size());
  Isometry3<double> T = start;
  solve::IrlsOptions<double> irls_options;
  irls_options.min_scale = 0.5;
  const auto report = solve::irls(solve::GaussNewton<double>{}, tukey, T, irls_options);
  REQUIRE(report.usable());
  CHECK(se3::rotation_distance(T, scene.T_camera_object) < 1e-6);
  CHECK(se3::translation_distance(T, scene.T_camera_object) < 1e-6);

  pose::ReprojectionProblem<camera::PinholeCamera<double>, robust::L2<double>> l2(scene.camera, scene.points.data(),
                                                                                  scene.pixels.data(), scene.points.size());
  Isometry3<double> T_l2 = start;
  REQUIRE(solve::LevenbergMarquardt<double>{}.solve(l2, T_l2).usable());
  CHECK(se3::rotation_distance(T_l2, scene.T_camera_object) > 1e-3);  // the bias the kernel removes

  // max_scale caps the MAD scale of this far start (about 260 px) and the solve still
  // converges; a cap that makes every residual an outlier fails with a Status and leaves the
  // pose alone, as does a cap below the floor.
  REQUIRE(report.initial_scale > 100.0);
  irls_options.max_scale = 100.0;
  Isometry3<double> T_capped = start;
  const auto capped = solve::irls(solve::GaussNewton<double>{}, tukey, T_capped, irls_options);
  INFO("uncapped initial scale " << report.initial_scale << ", capped: " << capped.status.message());
  REQUIRE(capped.usable());
  CHECK(capped.initial_scale == 100.0);
  CHECK(se3::rotation_distance(T_capped, scene.T_camera_object) < 1e-6);
  irls_options.max_scale = 3.0;
  Isometry3<double> T_tight = start;
  const auto tight = solve::irls(solve::GaussNewton<double>{}, tukey, T_tight, irls_options);
  CHECK_FALSE(tight.usable());
  CHECK(T_tight.isApprox(start));
  irls_options.max_scale = 0.25;
  Isometry3<double> T_bad = start;
  CHECK(solve::irls(solve::GaussNewton<double>{}, tukey, T_bad, irls_options).status.code() == StatusCode::InvalidArgument);
  CHECK(T_bad.isApprox(start));
}

TEST_CASE("PnP with a distorted camera and pixel noise stays within the noise", "[pnp]") {
  std::mt19937 rng(43);
  const camera::BrownConradyCamera<double> cam(camera::Pinhole<double>(600, 600, 320, 240, 640, 480),
                                               camera::BrownConrady<double>(-0.25, 0.08, 0.001, -0.001, 0.0));
  auto scene = make_pnp_scene<double>(rng, 150, 0.0);
  std::normal_distribution<double> noise(0, 0.5);
  for (std::size_t i = 0; i < scene.points.size(); ++i) {
    Vector2<double> u = Vector2<double>::Zero();
    REQUIRE(cam.project_unbounded(scene.T_camera_object * scene.points[i], u).is_ok());
    const double du = noise(rng);
    scene.pixels[i] = u + Vector2<double>(du, noise(rng));
  }
  Isometry3<double> T = perturb(rng, scene.T_camera_object, 10 * kPi / 180, 0.03);
  const auto report = pose::refine_pnp(cam, scene.points.data(), scene.pixels.data(), scene.points.size(), T);
  REQUIRE(report.usable());
  CHECK(report.final_scale == Approx(0.5).epsilon(0.25));  // MAD recovers the pixel noise
  CHECK(se3::rotation_distance(T, scene.T_camera_object) < 2e-3);
  CHECK(se3::translation_distance(T, scene.T_camera_object) < 3e-3);
}

TEMPLATE_TEST_CASE("PnP bad input: a named Status and the pose unchanged", "[pnp][status]", float, double) {
  using S = TestType;
  std::mt19937 rng(44);
  auto scene = make_pnp_scene<S>(rng, 40, 0.0);
  const Isometry3<S> start = perturb(rng, scene.T_camera_object, 0.1, 0.01);
  auto expect = [&](const camera::PinholeCamera<S>& cam, const std::vector<Vector3<S>>& pts, const std::vector<Vector2<S>>& px,
                    const Isometry3<S>& T0, StatusCode code) {
    Isometry3<S> T = T0;
    const auto report = pose::refine_pnp(cam, pts.data(), px.data(), std::min(pts.size(), px.size()), T);
    INFO(report.status.message());
    CHECK(report.status == code);
    CHECK_FALSE(report.usable());
    CHECK(T.matrix().cwiseEqual(T0.matrix()).count() == 16);
  };
  expect(scene.camera, {}, {}, start, StatusCode::EmptyInput);
  expect(scene.camera, {scene.points[0], scene.points[1]}, {scene.pixels[0], scene.pixels[1]}, start,
         StatusCode::TooFewCorrespondences);
  auto nan_points = scene.points;
  nan_points[7].y() = std::numeric_limits<S>::quiet_NaN();
  expect(scene.camera, nan_points, scene.pixels, start, StatusCode::NonFinite);
  auto bad_camera = scene.camera;
  bad_camera.projection().fx = S(-1);
  expect(bad_camera, scene.points, scene.pixels, start, StatusCode::InvalidArgument);
  // The object behind the camera: flip the pose about the camera's x axis.
  Isometry3<S> behind = start;
  behind.translation().z() = -behind.translation().z();
  expect(scene.camera, scene.points, scene.pixels, behind, StatusCode::BehindCamera);
}

TEST_CASE("PnP on collinear points is reported as degenerate", "[pnp][degenerate]") {
  std::mt19937 rng(45);
  auto scene = make_pnp_scene<double>(rng, 30, 0.0);
  for (std::size_t i = 0; i < scene.points.size(); ++i) {
    scene.points[i] = Vector3<double>(0.02 * double(i) - 0.3, 0.0, 0.0);
    scene.camera.project_unbounded(scene.T_camera_object * scene.points[i], scene.pixels[i]);
  }
  pose::ReprojectionProblem<camera::PinholeCamera<double>, robust::L2<double>> problem(scene.camera, scene.points.data(),
                                                                                       scene.pixels.data(), scene.points.size());
  Isometry3<double> T = perturb(rng, scene.T_camera_object, 0.05, 0.01);
  const auto summary = solve::LevenbergMarquardt<double>{}.solve(problem, T);
  CHECK(summary.degenerate);
  CHECK(summary.rank < 6);  // rotation about the line is unobservable
  solve::Options<double> refuse;
  refuse.degeneracy = solve::DegeneracyPolicy::Refuse;
  Isometry3<double> T2 = perturb(rng, scene.T_camera_object, 0.05, 0.01);
  const Isometry3<double> before = T2;
  const auto refused = solve::GaussNewton<double>(refuse).solve(problem, T2);
  CHECK(refused.status == StatusCode::Degenerate);
  CHECK(T2.matrix() == before.matrix());
  // refine_pnp refuses degenerate geometry by default.
  const auto report = pose::refine_pnp(scene.camera, scene.points.data(), scene.pixels.data(), scene.points.size(), T2);
  CHECK(report.status == StatusCode::Degenerate);
  CHECK_FALSE(report.usable());
  CHECK(T2.matrix() == before.matrix());
}
