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
  bool evaluate(const PairContext<S>& c, std::size_t i, const Vector3<S>& p, std::size_t j, Vector3<S>& r, Matrix36<S>* J) const {
    if (J) return Gicp<S>::evaluate(c, i, p, j, r, J);
    const Matrix3<S> C = c.target.covariances[j] + frozen->linear() * c.source.covariances[i] * frozen->linear().transpose();
    const Eigen::LLT<Matrix3<S>> llt(C);
    r = llt.matrixL().solve(Vector3<S>(p - c.target.points[j]));
    return true;
  }
};
}  // namespace

TEMPLATE_TEST_CASE("The GICP Jacobian matches central differences with its covariance held fixed", "[icp][jacobian]", float,
                   double) {
  using S = TestType;
  std::mt19937 rng(3);
  const Isometry3<S> T_true = pose_from<S>({S(0.2), S(-0.1), S(0.3)}, {S(0.05), S(0.02), S(-0.03)});
  BlobPair<S> pair = prepared_pair<S>(rng, T_true);
  const Isometry3<S> T = pose_from<S>({S(0.25), S(-0.05), S(0.2)}, {S(0.06), S(0.0), S(-0.02)});
  FrozenCovarianceGicp<S> metric;
  metric.frozen = &T;
  check_metric_jacobian(metric, pair.source.view(), pair.target.view(), T, Vector3<S>(S(0.03), S(-0.02), S(0.05)));
}

TEMPLATE_TEST_CASE("GICP covariances are planar: eigenvalues (epsilon, 1, 1) with the normal as the small axis", "[icp]", float,
                   double) {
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
    const Vector3<S> rotation = random_rotation_vector<S>(rng, 15.0 * M_PI / 180.0);
    const Vector3<S> translation = random_unit<S>(rng) * S(0.02);
    const Isometry3<S> start = pose_from<S>(rotation, translation) * T_true;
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
      // The start's cost and each accepted step's (Levenberg-Marquardt rejects some trials).
      CHECK(report.cost_history.size() == static_cast<std::size_t>(report.iterations - report.rejected_steps) + 1);
      ++runs;
    };
    // Point-to-point between independently sampled clouds slides along the surface and stops
    // short (the known weakness that point-to-plane fixes): a looser bound.
    run(kd_icp<KdIcp<PointToPoint<S>>>(S(0.05), 100), "point-to-point", 1.0, 0.002);
    run(kd_icp<KdIcp<PointToPlane<S>>>(S(0.05), 100), "point-to-plane", 0.1, 0.0005);
    run(kd_icp<KdIcp<Symmetric<S>>>(S(0.05), 100), "symmetric", 0.1, 0.0005);
    run(kd_icp<KdIcp<Gicp<S>>>(S(0.05), 100), "gicp", 0.1, 0.0005);
    using LmIcp = KdIcp<PointToPlane<S>, robust::L2<S>, solve::LevenbergMarquardt<S>>;
    run(kd_icp<LmIcp>(S(0.05), 100), "point-to-plane LM", 0.1, 0.0005);
  }
  CHECK(runs == 20);
}

TEMPLATE_TEST_CASE("A MAD-scaled Tukey kernel ignores 30% outliers that pull least squares away", "[icp][robust]", float,
                   double) {
  using S = TestType;
  std::mt19937 rng(5);
  const Isometry3<S> T_true = pose_from<S>({S(0.1), S(0.3), S(-0.2)}, {S(0.02), S(-0.01), S(0.03)});
  BlobPair<S> pair = make_blob_pair<S>(rng, T_true, 4000, 3000, 0.0003);
  // A third of the source moved 4-20 mm in random directions with a positive x (clutter on one
  // side), which pulls a least-squares fit towards +x.
  std::uniform_real_distribution<double> off(0.004, 0.02);
  for (std::size_t i = 0; i < pair.source.points.size(); i += 3) {
    Vector3<S> direction = random_unit<S>(rng);
    direction.x() = std::abs(direction.x());
    pair.source.points[i] += direction * S(off(rng));
  }
  prepare<S>(pair.target, Vector3<S>::Zero());
  const Isometry3<S> start = pose_from<S>({S(0.05), S(0), S(0.05)}, {S(0.005), S(0), S(0)}) * T_true;
  auto plain = kd_icp<KdIcp<PointToPlane<S>>>(S(0.05), 100);
  REQUIRE(plain.set_target(pair.target.view()));
  Isometry3<S> T_plain = start;
  REQUIRE(plain.align(pair.source.view(), T_plain).usable());

  auto robust_icp = kd_icp<KdIcp<PointToPlane<S>, robust::Tukey<S>>>(S(0.05), 100);
  robust_icp.options().schedule.estimate = KernelSchedule<S>::Estimate::Mad;
  robust_icp.options().schedule.min_scale = S(1e-4);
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
  CHECK(t_robust * 10 < t_plain);
  // Most of the clutter is not counted as inliers (a point moved along the surface's tangent
  // plane is, rightly, one for a point-to-plane metric).
  CHECK(report.fitness > S(0.6));
  CHECK(report.fitness < S(0.85));
}

TEMPLATE_TEST_CASE("Trimmed ICP (a Quantile scale with a Truncated kernel) keeps the best pairs and ignores 30% outliers",
                   "[icp][robust]", float, double) {
  using S = TestType;
  std::mt19937 rng(5);
  const Isometry3<S> T_true = pose_from<S>({S(0.1), S(0.3), S(-0.2)}, {S(0.02), S(-0.01), S(0.03)});
  BlobPair<S> pair = make_blob_pair<S>(rng, T_true, 4000, 3000, 0.0003);
  std::uniform_real_distribution<double> off(0.004, 0.02);
  for (std::size_t i = 0; i < pair.source.points.size(); i += 3) {
    const Vector3<S> direction = random_unit<S>(rng);
    pair.source.points[i] += direction * S(off(rng));
  }
  prepare<S>(pair.target, Vector3<S>::Zero());
  const Isometry3<S> start = pose_from<S>({S(0.05), S(0), S(0.05)}, {S(0.005), S(0), S(0)}) * T_true;
  auto trimmed = kd_icp<KdIcp<PointToPlane<S>, robust::Truncated<S>>>(S(0.05), 100, robust::Truncated<S>(S(1)));
  trimmed.options().schedule.estimate = KernelSchedule<S>::Estimate::Quantile;
  trimmed.options().schedule.quantile = S(0.6);
  REQUIRE(trimmed.set_target(pair.target.view()));
  Isometry3<S> T = start;
  const Report<S> report = trimmed.align(pair.source.view(), T);
  REQUIRE(report.usable());
  const auto [deg, dt] = pose_error(T, T_true);
  INFO(deg << " deg " << dt * 1000 << " mm, fitness " << report.fitness << ", scale " << report.kernel_scale);
  CHECK(deg < 0.1);
  CHECK(dt < 0.0003);
  // Weight 1 within the 60% quantile of |r|, 0 beyond: that fraction of the pairs (ties aside).
  CHECK(double(report.inliers) == Approx(0.6 * double(report.correspondences)).epsilon(0.01));
}
