// icp/: metric Jacobians, GICP covariances, convergence of every metric, robust kernels.
#include "icp_test_support.hpp"

TEMPLATE_TEST_CASE("ICP metric Jacobians match central differences about a pivot", "[icp][jacobian]", float, double) {
  using S = TestType;
  std::mt19937 rng(3);
  const Isometry3<S> T_true = pose_from<S>({S(0.2), S(-0.1), S(0.3)}, {S(0.05), S(0.02), S(-0.03)});
  BlobPair<S> pair = prepared_pair<S>(rng, T_true);
  const Isometry3<S> T = pose_from<S>({S(0.25), S(-0.05), S(0.2)}, {S(0.06), S(0.0), S(-0.02)});
  const Vector3<S> pivot(S(0.03), S(-0.02), S(0.05));
  check_metric_jacobian(PointToPoint<S>{}, pair.source.view(), pair.target.view(), T, pivot);
  check_metric_jacobian(PointToPlane<S>{}, pair.source.view(), pair.target.view(), T, pivot);
  check_metric_jacobian(Symmetric<S>{}, pair.source.view(), pair.target.view(), T, pivot);
}

namespace {
/// GICP holds M = (C_q + R C_p R^T)^-1 fixed within a linearisation (Segal et al.; small_gicp):
/// its Jacobian is that of L^-1 (T'p - q) with L from the current R.
template <typename S>
struct FrozenCovarianceGicp : Gicp<S> {
  const Isometry3<S>* frozen = nullptr;
  bool evaluate(const Isometry3<S>& T, const Vector3<S>& pivot, const CloudView<S>& source, std::size_t i,
                const CloudView<S>& target, std::size_t j, Vector3<S>& r, Matrix36<S>* J) const {
    if (J) return Gicp<S>::evaluate(T, pivot, source, i, target, j, r, J);
    const Matrix3<S> C = target.covariances[j] + frozen->linear() * source.covariances[i] * frozen->linear().transpose();
    const Eigen::LLT<Matrix3<S>> llt(C);
    r = llt.matrixL().solve(Vector3<S>(T * Vector3<S>(source.points[i]) - target.points[j]));
    return true;
  }
};
}  // namespace

TEMPLATE_TEST_CASE("The GICP Jacobian matches central differences with its covariance held fixed", "[icp][jacobian]",
                   float, double) {
  using S = TestType;
  std::mt19937 rng(3);
  const Isometry3<S> T_true = pose_from<S>({S(0.2), S(-0.1), S(0.3)}, {S(0.05), S(0.02), S(-0.03)});
  BlobPair<S> pair = prepared_pair<S>(rng, T_true);
  const Isometry3<S> T = pose_from<S>({S(0.25), S(-0.05), S(0.2)}, {S(0.06), S(0.0), S(-0.02)});
  FrozenCovarianceGicp<S> metric;
  metric.frozen = &T;
  check_metric_jacobian(metric, pair.source.view(), pair.target.view(), T, Vector3<S>(S(0.03), S(-0.02), S(0.05)));
}

TEMPLATE_TEST_CASE("GICP covariances are planar: eigenvalues (epsilon, 1, 1) with the normal as the small axis", "[icp]",
                   float, double) {
  using S = TestType;
  std::mt19937 rng(4);
  Cloud<S> cloud;
  cloud.points = sample_blob<S>(rng, 3000);
  prepare<S>(cloud, Vector3<S>::Zero(), true);
  int checked = 0;
  for (std::size_t i = 0; i < cloud.points.size(); i += 101) {
    Eigen::SelfAdjointEigenSolver<Matrix3<S>> eig(cloud.covariances[i]);
    CHECK(eig.eigenvalues()(0) == Approx(1e-3).margin(1e-4));
    CHECK(eig.eigenvalues()(1) == Approx(1).epsilon(1e-4));
    CHECK(eig.eigenvalues()(2) == Approx(1).epsilon(1e-4));
    CHECK(std::abs(eig.eigenvectors().col(0).dot(cloud.normals[i])) == Approx(1).epsilon(1e-3));
    CHECK(cloud.normals[i].dot(-cloud.points[i]) >= 0);  // oriented toward the viewpoint (origin)
    ++checked;
  }
  CHECK(checked > 20);
}

TEMPLATE_TEST_CASE("Every metric converges to the true pose from 15 deg / 2 cm starts", "[icp][convergence]", float, double) {
  using S = TestType;
  std::mt19937 rng(11);
  int runs = 0;
  for (int trial = 0; trial < 4; ++trial) {
    const Isometry3<S> T_true = random_pose<S>(rng, 1.0, 0.1);
    BlobPair<S> pair = prepared_pair<S>(rng, T_true);
    const Isometry3<S> start = pose_from<S>(random_rotation_vector<S>(rng, 15.0 * M_PI / 180.0),
                                            (random_unit<S>(rng) * S(0.02)).eval()) * T_true;
    Options<S> o;
    o.max_correspondence_distance = S(0.05);
    o.max_iterations = 100;
    Isometry3<S> T = start;
    auto run = [&](auto icp, const char* name, double max_deg, double max_t) {
      REQUIRE(icp.set_target(pair.target.view()));
      T = start;
      const Report<S> report = icp.align(pair.source.view(), T);
      const auto [deg, dt] = pose_error(T, T_true);
      INFO(name << " trial " << trial << ": " << to_string(report.termination) << " after " << report.iterations
                << " iterations, error " << deg << " deg, " << dt * 1000 << " mm, fitness " << report.fitness);
      REQUIRE(report.usable());
      CHECK(deg < max_deg);
      CHECK(dt < max_t);
      CHECK(report.fitness > S(0.95));
      CHECK(report.inlier_rmse < S(0.006));  // |Tp - q| to the nearest of ~5 mm-spaced samples
      CHECK(report.cost_history.size() == static_cast<std::size_t>(report.iterations));
      ++runs;
    };
    // Point-to-point between independently sampled clouds slides along the surface and stops
    // short (the known weakness that point-to-plane fixes): a looser bound.
    run(KdIcp<PointToPoint<S>>(o), "point-to-point GN", 1.0, 0.002);
    const Isometry3<S> T_gn = T;
    run(KdIcp<PointToPoint<S>, robust::L2<S>, ClosedForm<S>>(o), "point-to-point closed form", 1.0, 0.002);
    CHECK(pose_error(T, T_gn).first < 0.1);  // both stop on the same plateau
    run(KdIcp<PointToPlane<S>>(o), "point-to-plane", 0.1, 0.0005);
    run(KdIcp<Symmetric<S>>(o), "symmetric", 0.1, 0.0005);
    run(KdIcp<Gicp<S>>(o), "gicp", 0.1, 0.0005);
    run(KdIcp<PointToPlane<S>, robust::L2<S>, solve::LevenbergMarquardt<S>>(o), "point-to-plane LM", 0.1, 0.0005);
  }
  CHECK(runs == 24);
}

TEMPLATE_TEST_CASE("A MAD-scaled Tukey kernel ignores 30% outliers that pull least squares away", "[icp][robust]", float,
                   double) {
  using S = TestType;
  std::mt19937 rng(5);
  const Isometry3<S> T_true = pose_from<S>({S(0.1), S(0.3), S(-0.2)}, {S(0.02), S(-0.01), S(0.03)});
  BlobPair<S> pair = make_blob_pair<S>(rng, T_true, 4000, 3000, 0.0003);
  // 30% of the source replaced by clutter near the surface (up to 2 cm off it).
  std::uniform_real_distribution<double> off(0.004, 0.02);
  for (std::size_t i = 0; i < pair.source.points.size(); i += 3) {
    const Vector3<S> p = pair.source.points[i];
    pair.source.points[i] = p + random_unit<S>(rng) * S(off(rng));
  }
  prepare<S>(pair.target, Vector3<S>::Zero());
  const Isometry3<S> start = pose_from<S>({S(0.05), S(0), S(0.05)}, {S(0.005), S(0), S(0)}) * T_true;
  Options<S> o;
  o.max_correspondence_distance = S(0.05);
  o.max_iterations = 100;

  KdIcp<PointToPlane<S>> plain(o);
  REQUIRE(plain.set_target(pair.target.view()));
  Isometry3<S> T_plain = start;
  REQUIRE(plain.align(pair.source.view(), T_plain).usable());

  o.kernel_scale = KernelScale::Mad;
  o.min_kernel_scale = S(1e-4);
  KdIcp<PointToPlane<S>, robust::Tukey<S>> robust_icp(o);
  REQUIRE(robust_icp.set_target(pair.target.view()));
  Isometry3<S> T_robust = start;
  const Report<S> report = robust_icp.align(pair.source.view(), T_robust);
  REQUIRE(report.usable());

  const auto [deg_plain, t_plain] = pose_error(T_plain, T_true);
  const auto [deg_robust, t_robust] = pose_error(T_robust, T_true);
  INFO("L2: " << deg_plain << " deg " << t_plain * 1000 << " mm; Tukey+MAD: " << deg_robust << " deg " << t_robust * 1000
              << " mm, fitness " << report.fitness << ", scale " << report.kernel_scale);
  CHECK(deg_robust < 0.1);
  CHECK(t_robust < 0.0003);
  CHECK(t_robust * 3 < t_plain);
  CHECK(report.fitness > S(0.6));
  CHECK(report.fitness < S(0.8));  // the clutter is not counted as inliers
}
