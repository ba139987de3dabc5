// icp/: metric Jacobians against finite differences, convergence of every metric from perturbed
// starts, robust kernels against outliers, rejectors, projective association, user-written
// parts, the one-call register_clouds, the Report, and every bad input's Status.
#include "icp_scene.hpp"
#include "support.hpp"

#include <posekit/camera/camera.hpp>
#include <posekit/icp/icp.hpp>
#include <posekit/icp/register.hpp>
#include <posekit/solve/levenberg_marquardt.hpp>

#include <catch2/catch.hpp>

#include <cstring>

using namespace posekit;
using namespace posekit::icp;
using namespace posekit_test;

namespace {

template <typename S>
Isometry3<S> pose_from(const Vector3<S>& axis_angle, const Vector3<S>& t) {
  Vector6<S> xi;
  xi << t, axis_angle;
  return se3::exp(xi);
}

/// Rotation and translation error between two poses, in degrees and cloud units.
template <typename S>
std::pair<double, double> pose_error(const Isometry3<S>& A, const Isometry3<S>& B) {
  return {double(se3::rotation_distance(A, B)) * 180.0 / M_PI, double(se3::translation_distance(A, B))};
}

template <typename S>
void prepare(Cloud<S>& cloud, const Vector3<S>& viewpoint, bool covariances = false) {
  geometry::KdTree<S> tree(geometry::make_view(cloud.points));
  PrepareOptions o;
  o.covariances = covariances;
  REQUIRE(prepare_cloud(cloud, tree, o, viewpoint));
}

/// A pair with normals (and covariances) on both sides; the blob's centre is the viewpoint.
template <typename S>
BlobPair<S> prepared_pair(std::mt19937& rng, const Isometry3<S>& T_true, double noise = 0.0005) {
  BlobPair<S> pair = make_blob_pair<S>(rng, T_true, 4000, 3000, noise);
  prepare<S>(pair.target, Vector3<S>::Zero(), true);
  prepare<S>(pair.source, T_true.inverse() * Vector3<S>::Zero(), true);
  return pair;
}

/// FD check of a metric's Jacobian about a pivot: T' = Tr(c) exp(d) Tr(-c) T.
template <typename Metric, typename S = typename Metric::Scalar>
void check_metric_jacobian(const Metric& metric, const CloudView<S>& source, const CloudView<S>& target,
                           const Isometry3<S>& T, const Vector3<S>& pivot) {
  constexpr int M = Metric::kResidualDim;
  int checked = 0;
  for (std::size_t i = 0; i < source.size() && checked < 20; i += 37) {
    const std::size_t j = (i * 7) % target.size();
    Eigen::Matrix<S, M, 1> r;
    Eigen::Matrix<S, M, 6> J;
    J.setZero();
    if (!metric.evaluate(T, pivot, source, i, target, j, r, &J)) continue;
    Isometry3<S> C = Isometry3<S>::Identity();
    C.translation() = pivot;
    const Eigen::Matrix<S, M, 6> J_num = numeric_jacobian<M, 6, S>(
        [&](const Vector6<S>& d) {
          const Isometry3<S> Td = C * se3::exp(d) * C.inverse() * T;
          Eigen::Matrix<S, M, 1> rd;
          REQUIRE(metric.evaluate(Td, pivot, source, i, target, j, rd, nullptr));
          return rd;
        },
        Vector6<S>::Zero().eval());
    INFO("pair " << i << " -> " << j << "\nanalytic\n" << J << "\nnumeric\n" << J_num);
    CHECK(relative_error(J_num, J) < 5 * Tol<S>::jacobian);
    ++checked;
  }
  CHECK(checked >= 10);
}

template <typename Metric, typename Kernel = robust::L2<typename Metric::Scalar>,
          typename Solver = solve::GaussNewton<typename Metric::Scalar>, typename Rejector = NoRejection>
using KdIcp = Icp<Metric, KdTreeAssociation<typename Metric::Scalar>, Kernel, Solver, Rejector>;

}  // namespace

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

TEST_CASE("Rejectors: distance, normal angle, trimming and their composition", "[icp][rejector]") {
  using S = double;
  Cloud<S> source, target;
  for (int i = 0; i < 10; ++i) {
    source.points.emplace_back(i, 0, 0);
    target.points.emplace_back(i, 0, 0);
    source.normals.emplace_back(0, 0, 1);
    target.normals.emplace_back(i % 2 == 0 ? Vector3<S>(0, 0, 1) : Vector3<S>(0, 1, 0));  // odd ones at 90 deg
  }
  const CloudView<S> sv = source.view(), tv = target.view();
  const Isometry3<S> I = Isometry3<S>::Identity();
  const RejectionContext<S> ctx{sv, tv, I};
  std::vector<Correspondence<S>> pairs;
  auto fill = [&] {
    pairs.clear();
    for (std::size_t i = 0; i < 10; ++i) pairs.push_back({i, i, S(i) * S(0.01)});  // distance^2 grows with i
  };

  fill();
  CHECK(MaxDistanceRejector{0.2}.apply(ctx, pairs.data(), pairs.size()) == 5);  // d^2 <= 0.04: i <= 4
  CHECK(pairs[4].source == 4);

  fill();
  REQUIRE(NormalAngleRejector{}.check(sv, tv));
  const std::size_t kept = NormalAngleRejector{}.apply(ctx, pairs.data(), pairs.size());
  CHECK(kept == 5);
  for (std::size_t k = 0; k < kept; ++k) CHECK(pairs[k].source % 2 == 0);

  fill();
  const std::size_t trimmed = TrimmedRejector{0.3}.apply(ctx, pairs.data(), pairs.size());
  CHECK(trimmed == 3);
  for (std::size_t k = 0; k < trimmed; ++k) CHECK(pairs[k].source < 3);

  fill();
  Rejectors<NormalAngleRejector, TrimmedRejector> both(NormalAngleRejector{}, TrimmedRejector{0.4});
  const std::size_t n_both = both.apply(ctx, pairs.data(), pairs.size());
  CHECK(n_both == 2);  // 5 even ones, then the best 40%: sources 0 and 2
  for (std::size_t k = 0; k < n_both; ++k) CHECK((pairs[k].source == 0 || pairs[k].source == 2));

  Cloud<S> bare;
  bare.points = target.points;
  CHECK(both.check(sv, bare.view()).code() == StatusCode::InvalidArgument);  // no normals
  CHECK(TrimmedRejector{0.0}.check(sv, tv).code() == StatusCode::InvalidArgument);
  CHECK(MaxDistanceRejector{-1}.check(sv, tv).code() == StatusCode::InvalidArgument);
}


TEMPLATE_TEST_CASE("Projective association finds the pixel's point; projective ICP tracks a small camera motion",
                   "[icp][projective]", float, double) {
  using S = TestType;
  using Cam = camera::Camera<camera::Pinhole<S>>;
  const Cam cam(camera::Pinhole<S>(S(160), S(160), S(79.5), S(59.5), 160, 120));
  Cloud<S> target = render_scene<S>(cam, Isometry3<S>::Identity());
  const Isometry3<S> T_true = pose_from<S>({S(0.01), S(-0.015), S(0.005)}, {S(0.01), S(-0.005), S(0.008)});
  // The source frame is the moved camera: p_target = T_true p_source.
  Cloud<S> source = render_scene<S>(cam, T_true.inverse());
  geometry::KdTree<S> tree(geometry::make_view(target.points));
  PrepareOptions po;
  REQUIRE(prepare_cloud(target, tree, po));

  ProjectiveAssociation<Cam> association(cam);
  REQUIRE(association.set_target(target.view()));
  geometry::Neighbor<S> nb;
  const std::size_t j = 60 * 160 + 80;
  REQUIRE(target.points[j].allFinite());
  REQUIRE(association.find(target.points[j], S(0.01), nb));
  CHECK(nb.index == j);
  CHECK(nb.squared_distance == S(0));
  CHECK_FALSE(association.find(Vector3<S>(0, 0, -1), S(1), nb));  // behind the camera

  Options<S> o;
  o.max_correspondence_distance = S(0.02);  // silhouette pairs (sphere rim to wall) are farther
  o.max_iterations = 30;
  Icp<PointToPlane<S>, ProjectiveAssociation<Cam>, robust::L2<S>, solve::GaussNewton<S>, NormalAngleRejector> icp(
      association, o, robust::L2<S>{}, NormalAngleRejector{0.5, true});
  {
    geometry::KdTree<S> stree(geometry::make_view(source.points));
    REQUIRE(prepare_cloud(source, stree, po));
  }
  REQUIRE(icp.set_target(target.view()));
  Isometry3<S> T = Isometry3<S>::Identity();
  const Report<S> report = icp.align(source.view(), T);
  const auto [deg, dt] = pose_error(T, T_true);
  INFO(to_string(report.termination) << " " << report.status.message() << " " << report.iterations << " it, " << deg << " deg, " << dt * 1000 << " mm");
  REQUIRE(report.converged());
  CHECK(report.iterations < 30);
  CHECK(deg < 0.05);
  CHECK(dt < 0.001);

  Cloud<S> unorganised;
  unorganised.points = target.points;
  CHECK(association.set_target(unorganised.view()).code() == StatusCode::SizeMismatch);
}

namespace {
/// A user's own association: brute-force nearest neighbour (the oracle of the kd-tree).
template <typename S>
struct BruteForceAssociation {
  using Scalar = S;
  CloudView<S> target;
  Status set_target(const CloudView<S>& t) {
    target = t;
    return Status::ok();
  }
  bool find(const Vector3<S>& p, S max_distance, geometry::Neighbor<S>& out) const {
    S best = max_distance * max_distance;
    bool found = false;
    for (std::size_t j = 0; j < target.size(); ++j) {
      if (!target.points.valid(j)) continue;
      const S d2 = (target.points[j] - p).squaredNorm();
      if (d2 < best) {
        best = d2;
        out = {j, d2};
        found = true;
      }
    }
    return found;
  }
};
/// A user's own metric: point-to-plane with the plane distance scaled by 2 (same minimiser).
template <typename S>
struct ScaledPointToPlane {
  using Scalar = S;
  static constexpr int kResidualDim = 1;
  static constexpr bool kNeedsSourceNormals = false;
  static constexpr bool kNeedsTargetNormals = true;
  static constexpr bool kNeedsCovariances = false;
  bool evaluate(const Isometry3<S>& T, const Vector3<S>& pivot, const CloudView<S>& source, std::size_t i,
                const CloudView<S>& target, std::size_t j, Eigen::Matrix<S, 1, 1>& r, Eigen::Matrix<S, 1, 6>* J) const {
    const Vector3<S> n = target.normals[j];
    if (!n.allFinite()) return false;
    const Vector3<S> p = T * Vector3<S>(source.points[i]);
    r(0) = S(2) * n.dot(p - target.points[j]);
    if (J) *J = S(2) * n.transpose() * point_jacobian<S>(p - pivot);
    return true;
  }
};
}  // namespace

TEST_CASE("A user-written metric and a user-written association drop in", "[icp][policy]") {
  using S = double;
  static_assert(is_metric_v<ScaledPointToPlane<S>> && is_association_v<BruteForceAssociation<S>>);
  static_assert(!is_metric_v<BruteForceAssociation<S>> && !is_association_v<PointToPlane<S>>);
  std::mt19937 rng(8);
  const Isometry3<S> T_true = pose_from<S>({0.1, 0.1, -0.1}, {0.01, 0.0, 0.02});
  BlobPair<S> pair = make_blob_pair<S>(rng, T_true, 1500, 500, 0.0003);
  prepare<S>(pair.target, Vector3<S>::Zero());
  Options<S> o;
  o.max_correspondence_distance = 0.05;
  const Isometry3<S> start = pose_from<S>({0.1, 0, 0}, {0.01, 0, 0}) * T_true;

  Icp<ScaledPointToPlane<S>, BruteForceAssociation<S>> user(o);
  REQUIRE(user.set_target(pair.target.view()));
  Isometry3<S> T_user = start;
  REQUIRE(user.align(pair.source.view(), T_user).usable());

  KdIcp<PointToPlane<S>> builtin(o);
  REQUIRE(builtin.set_target(pair.target.view()));
  Isometry3<S> T_builtin = start;
  REQUIRE(builtin.align(pair.source.view(), T_builtin).usable());

  CHECK(pose_error(T_user, T_true).first < 0.3);
  CHECK(pose_error(T_user, T_builtin).first < 1e-6);
  CHECK(pose_error(T_user, T_builtin).second < 1e-8);
}

TEMPLATE_TEST_CASE("register_clouds converges from 30 deg with every method", "[icp][register]", float, double) {
  using S = TestType;
  std::mt19937 rng(21);
  const Isometry3<S> T_true = pose_from<S>({S(0.3), S(0.2), S(-0.4)}, {S(0.03), S(0.01), S(-0.02)});
  BlobPair<S> pair = make_blob_pair<S>(rng, T_true, 20000, 15000, 0.0005);
  for (const Method method : {Method::PointToPoint, Method::PointToPlane, Method::Symmetric, Method::Gicp}) {
    RegistrationOptions<S> o;
    o.method = method;
    o.voxel_size = S(0.003);
    o.max_correspondence_distance = S(0.01);
    Isometry3<S> T = pose_from<S>(random_rotation_vector<S>(rng, 30.0 * M_PI / 180.0), Vector3<S>(S(0.01), 0, 0)) * T_true;
    Report<S> report;
    const Status s = register_clouds(geometry::make_view(pair.source.points), geometry::make_view(pair.target.points), T, o, &report);
    const auto [deg, dt] = pose_error(T, T_true);
    INFO(to_string(method) << ": " << s.message() << ", " << report.iterations << " it, " << deg << " deg, " << dt * 1000
                           << " mm");
    REQUIRE(report.usable());
    CHECK(deg < 0.3);
    CHECK(dt < 0.001);
  }
}

TEMPLATE_TEST_CASE("The Report: exact data gives fitness 1, RMSE 0 and a full-rank information matrix", "[icp][report]",
                   float, double) {
  using S = TestType;
  std::mt19937 rng(13);
  const Isometry3<S> T_true = pose_from<S>({S(0.1), S(0), S(0)}, {S(0), S(0.01), S(0)});
  BlobPair<S> pair;
  pair.target.points = sample_blob<S>(rng, 2000);
  pair.source.points = pair.target.points;
  transform_points<S>(T_true.inverse(), pair.source.points);
  KdIcp<PointToPoint<S>, robust::L2<S>, ClosedForm<S>> icp;
  REQUIRE(icp.set_target(pair.target.view()));
  Isometry3<S> T = pose_from<S>({S(0.02), S(0), S(0.01)}, {S(0.002), S(0), S(0)}) * T_true;
  const Report<S> report = icp.align(pair.source.view(), T);
  REQUIRE(report.converged());
  CHECK(report.fitness == S(1));
  CHECK(report.inlier_rmse < S(1e-5) * S(std::is_same_v<S, float> ? 10 : 1));
  CHECK(report.correspondences == 2000);
  CHECK(report.normalized_eigenvalues.minCoeff() > S(0.01));
  CHECK(report.eigenvalues.minCoeff() > S(0));
  CHECK((report.information - report.information.transpose()).norm() <= S(1e-6) * report.information.norm());
  for (std::size_t k = 1; k < report.cost_history.size(); ++k) CHECK(report.cost_history[k] <= report.cost_history[k - 1] * S(1.0001));
}

TEST_CASE("Results do not depend on the thread count", "[icp][threads]") {
  using S = double;
  std::mt19937 rng(17);
  const Isometry3<S> T_true = pose_from<S>({0.2, -0.1, 0.1}, {0.01, 0.02, 0.0});
  BlobPair<S> pair = prepared_pair<S>(rng, T_true);
  Options<S> o;
  o.max_correspondence_distance = 0.05;
  Isometry3<S> T1 = pose_from<S>({0.1, 0, 0}, {0, 0, 0.01}) * T_true, T2 = T1;
  KdIcp<Gicp<S>> serial(o);
  o.threads = 2;
  KdIcp<Gicp<S>> parallel(o);
  REQUIRE(serial.set_target(pair.target.view()));
  REQUIRE(parallel.set_target(pair.target.view()));
  const Report<S> r1 = serial.align(pair.source.view(), T1);
  const Report<S> r2 = parallel.align(pair.source.view(), T2);
  REQUIRE(r1.usable());
  CHECK(r1.iterations == r2.iterations);
  CHECK(std::memcmp(T1.matrix().data(), T2.matrix().data(), sizeof(S) * 16) == 0);
}

TEST_CASE("The general path (with a rejector) also does not depend on the thread count", "[icp][threads]") {
  using S = double;
  std::mt19937 rng(18);
  const Isometry3<S> T_true = pose_from<S>({0.2, -0.1, 0.1}, {0.01, 0.02, 0.0});
  BlobPair<S> pair = prepared_pair<S>(rng, T_true);
  Options<S> o;
  o.max_correspondence_distance = 0.05;
  o.kernel_scale = KernelScale::Mad;
  Isometry3<S> T1 = pose_from<S>({0.1, 0, 0}, {0, 0, 0.01}) * T_true, T2 = T1;
  using Trimmed = KdIcp<PointToPlane<S>, robust::Tukey<S>, solve::GaussNewton<S>, TrimmedRejector>;
  Trimmed serial(o);
  o.threads = 2;
  Trimmed parallel(o);
  REQUIRE(serial.set_target(pair.target.view()));
  REQUIRE(parallel.set_target(pair.target.view()));
  const Report<S> r1 = serial.align(pair.source.view(), T1);
  const Report<S> r2 = parallel.align(pair.source.view(), T2);
  REQUIRE(r1.usable());
  CHECK(r1.iterations == r2.iterations);
  CHECK(std::memcmp(T1.matrix().data(), T2.matrix().data(), sizeof(S) * 16) == 0);
}

TEMPLATE_TEST_CASE("The one-pass iteration (no rejector, fixed scale) equals associate-then-linearise", "[icp][fused]", float,
                   double) {
  // Icp fuses association into the accumulation when nothing sits between them; a rejector
  // that keeps every pair forces the general path, which must give the same iterates.
  using S = TestType;
  std::mt19937 rng(19);
  const Isometry3<S> T_true = random_pose<S>(rng, 1.0, 0.1);
  BlobPair<S> pair = prepared_pair<S>(rng, T_true);
  const Isometry3<S> start = pose_from<S>(random_rotation_vector<S>(rng, 10.0 * M_PI / 180.0), Vector3<S>(S(0.01), 0, 0)) * T_true;
  Options<S> o;
  o.max_correspondence_distance = S(0.05);
  o.max_iterations = 8;
  o.rotation_tolerance = o.translation_tolerance = o.relative_cost_tolerance = 0;
  o.stall_iterations = 100;
  MaxDistanceRejector keep_all;
  keep_all.max_distance = 1e9;
  KdIcp<PointToPlane<S>, robust::Huber<S>> fused(o, KdTreeAssociation<S>(), robust::Huber<S>(S(0.01)));
  KdIcp<PointToPlane<S>, robust::Huber<S>, solve::GaussNewton<S>, MaxDistanceRejector> general(
      o, KdTreeAssociation<S>(), robust::Huber<S>(S(0.01)), keep_all);
  REQUIRE(fused.set_target(pair.target.view()));
  REQUIRE(general.set_target(pair.target.view()));
  Isometry3<S> T1 = start, T2 = start;
  const Report<S> r1 = fused.align(pair.source.view(), T1);
  const Report<S> r2 = general.align(pair.source.view(), T2);
  REQUIRE(r1.usable());
  REQUIRE(r2.usable());
  CHECK(r1.iterations == r2.iterations);
  CHECK(r1.correspondences == r2.correspondences);
  const S tol = std::is_same_v<S, float> ? S(1e-4) : S(1e-10);  // summation order differs
  for (std::size_t k = 0; k < r1.cost_history.size(); ++k)
    CHECK(std::abs(r1.cost_history[k] - r2.cost_history[k]) <= tol * r2.cost_history[k]);
  CHECK(pose_error(T1, T2).first < (std::is_same_v<S, float> ? 1e-3 : 1e-8));
  CHECK(pose_error(T1, T_true).first < 0.1);
}

TEMPLATE_TEST_CASE("Bad ICP input returns its Status and leaves the pose unchanged", "[icp][status]", float, double) {
  using S = TestType;
  std::mt19937 rng(19);
  const Isometry3<S> T_true = pose_from<S>({S(0.1), S(0), S(0)}, {S(0), S(0), S(0)});
  BlobPair<S> pair = prepared_pair<S>(rng, T_true);
  const Isometry3<S> start = pose_from<S>({S(0.05), S(0.02), S(0)}, {S(0.001), S(0), S(0)});
  Options<S> o;
  o.max_correspondence_distance = S(0.05);

  auto expect = [&](auto& icp, const CloudView<S>& source, Isometry3<S> T, StatusCode code, Termination termination) {
    const Isometry3<S> before = T;
    const Report<S> report = icp.align(source, T);
    INFO(report.status.message());
    CHECK(report.status.code() == code);
    CHECK(report.termination == termination);
    CHECK_FALSE(report.usable());
    CHECK(std::memcmp(before.matrix().data(), T.matrix().data(), sizeof(S) * 16) == 0);
  };

  KdIcp<PointToPlane<S>> icp(o);
  // No target yet; then an empty target.
  expect(icp, pair.source.view(), start, StatusCode::EmptyInput, Termination::InvalidInput);
  CHECK(icp.set_target(CloudView<S>{}).code() == StatusCode::EmptyInput);
  REQUIRE(icp.set_target(pair.target.view()));

  // Empty and all-NaN sources.
  expect(icp, CloudView<S>{}, start, StatusCode::EmptyInput, Termination::InvalidInput);
  Cloud<S> nan_cloud;
  nan_cloud.points.assign(100, Vector3<S>::Constant(std::numeric_limits<S>::quiet_NaN()));
  expect(icp, nan_cloud.view(), start, StatusCode::EmptyInput, Termination::InvalidInput);

  // NaN / Inf in the initial guess; a non-orthonormal rotation.
  Isometry3<S> bad = start;
  bad.matrix()(0, 3) = std::numeric_limits<S>::quiet_NaN();
  expect(icp, pair.source.view(), bad, StatusCode::NonFinite, Termination::InvalidInput);
  bad = start;
  bad.matrix()(1, 1) = std::numeric_limits<S>::infinity();
  expect(icp, pair.source.view(), bad, StatusCode::NonFinite, Termination::InvalidInput);
  bad = start;
  bad.linear() *= S(2);
  expect(icp, pair.source.view(), bad, StatusCode::InvalidArgument, Termination::InvalidInput);

  // Zero / negative max distance.
  for (const S d : {S(0), S(-1), std::numeric_limits<S>::quiet_NaN()}) {
    icp.options().max_correspondence_distance = d;
    expect(icp, pair.source.view(), start, StatusCode::InvalidArgument, Termination::InvalidInput);
  }
  icp.options().max_correspondence_distance = S(0.05);

  // Fewer than 6 correspondences: 5 source points.
  Cloud<S> five;
  five.points.assign(pair.source.points.begin(), pair.source.points.begin() + 5);
  expect(icp, five.view(), T_true, StatusCode::TooFewCorrespondences, Termination::TooFewCorrespondences);
  // ... or a source far away from the target.
  Cloud<S> far = pair.source;
  for (auto& p : far.points) p += Vector3<S>(S(10), S(0), S(0));
  expect(icp, far.view(), T_true, StatusCode::TooFewCorrespondences, Termination::TooFewCorrespondences);

  // A metric's missing inputs: point-to-plane without target normals, symmetric without source normals.
  Cloud<S> bare_target;
  bare_target.points = pair.target.points;
  KdIcp<PointToPlane<S>> no_normals(o);
  REQUIRE(no_normals.set_target(bare_target.view()));
  expect(no_normals, pair.source.view(), start, StatusCode::InvalidArgument, Termination::InvalidInput);
  Cloud<S> bare_source;
  bare_source.points = pair.source.points;
  KdIcp<Symmetric<S>> symmetric(o);
  REQUIRE(symmetric.set_target(pair.target.view()));
  expect(symmetric, bare_source.view(), start, StatusCode::InvalidArgument, Termination::InvalidInput);
  KdIcp<Gicp<S>> gicp(o);
  REQUIRE(gicp.set_target(bare_target.view()));
  expect(gicp, pair.source.view(), start, StatusCode::InvalidArgument, Termination::InvalidInput);

  // Degenerate geometry: point-to-plane on one plane (3 DoF free), point-to-point on one line (1 free).
  Cloud<S> plane;
  std::uniform_real_distribution<double> u(-0.1, 0.1);
  for (int i = 0; i < 2000; ++i) plane.points.emplace_back(S(u(rng)), S(u(rng)), S(0));
  plane.normals.assign(plane.points.size(), Vector3<S>::UnitZ());
  KdIcp<PointToPlane<S>> on_plane(o);
  REQUIRE(on_plane.set_target(plane.view()));
  const Isometry3<S> small = pose_from<S>({S(0.01), S(0), S(0)}, {S(0), S(0), S(0.002)});
  expect(on_plane, plane.view(), small, StatusCode::Degenerate, Termination::Degenerate);
  Cloud<S> line;
  for (int i = 0; i < 500; ++i) line.points.emplace_back(S(u(rng)), S(0), S(0));
  KdIcp<PointToPoint<S>> on_line(o);
  REQUIRE(on_line.set_target(line.view()));
  expect(on_line, line.view(), small, StatusCode::Degenerate, Termination::Degenerate);
  KdIcp<PointToPoint<S>, robust::L2<S>, ClosedForm<S>> on_line_closed(o);
  REQUIRE(on_line_closed.set_target(line.view()));
  expect(on_line_closed, line.view(), small, StatusCode::Degenerate, Termination::Degenerate);

  // Bad options.
  KdIcp<PointToPlane<S>> bad_options(o);
  REQUIRE(bad_options.set_target(pair.target.view()));
  bad_options.options().min_correspondences = 3;
  expect(bad_options, pair.source.view(), start, StatusCode::InvalidArgument, Termination::InvalidInput);
}
