// solve/: the accumulator, Gauss-Newton and Levenberg-Marquardt on user-written problems:
// 3D-3D alignment (against Eigen's closed-form Umeyama), a degenerate single-plane problem, and
// every failure path (Status, pose unchanged).
#include "support.hpp"

#include <posekit/core/symmetric_eigen.hpp>
#include <posekit/solve/gauss_newton.hpp>
#include <posekit/solve/levenberg_marquardt.hpp>
#include <posekit/solve/pivot.hpp>

#include <catch2/catch.hpp>

#include <Eigen/Geometry>

#include <vector>

using namespace posekit;
using namespace posekit::solve;
using namespace posekit_test;

namespace {

/// A user-written problem: r_i = T p_i - q_i (3D-3D alignment), J_i = [I, -hat(T p_i)].
template <typename Scalar_>
struct PointAlignment {
  using Scalar = Scalar_;
  const std::vector<Vector3<Scalar>>* source = nullptr;
  const std::vector<Vector3<Scalar>>* target = nullptr;
  int calls = 0;
  Status linearize(const Isometry3<Scalar>& T, NormalEquations<Scalar, 6>& ne) {
    ++calls;
    if (source->empty()) return Status(StatusCode::EmptyInput, "no points");
    Matrix36<Scalar> J;
    for (std::size_t i = 0; i < source->size(); ++i) {
      const Vector3<Scalar> p = se3::transform_point(T, (*source)[i], &J);
      ne.add(J, p - (*target)[i]);
    }
    return Status::ok();
  }
};

/// Point-to-plane on a single plane: r_i = n . (T p_i - q_i). Three directions unobservable.
template <typename Scalar_>
struct SinglePlane {
  using Scalar = Scalar_;
  std::vector<Vector3<Scalar>> source, target;
  Vector3<Scalar> normal;
  Status linearize(const Isometry3<Scalar>& T, NormalEquations<Scalar, 6>& ne) {
    Matrix36<Scalar> J;
    for (std::size_t i = 0; i < source.size(); ++i) {
      const Vector3<Scalar> p = se3::transform_point(T, source[i], &J);
      const Eigen::Matrix<Scalar, 1, 6> Jn = normal.transpose() * J;
      ne.add(Jn, Eigen::Matrix<Scalar, 1, 1>(normal.dot(p - target[i])));
    }
    return Status::ok();
  }
};

/// Returns a fixed Status, or NaN normal equations, or zero-weight rows: the failure paths.
template <typename Scalar_>
struct Broken {
  using Scalar = Scalar_;
  enum Mode { ReturnStatus, ProduceNaN, ZeroWeights } mode = ReturnStatus;
  Status status = StatusCode::EmptyInput;
  Status linearize(const Isometry3<Scalar>&, NormalEquations<Scalar, 6>& ne) {
    if (mode == ReturnStatus) return status;
    const RowVector6<Scalar> J = RowVector6<Scalar>::Ones();
    const Eigen::Matrix<Scalar, 1, 1> r(mode == ProduceNaN ? std::numeric_limits<Scalar>::quiet_NaN() : Scalar(1));
    ne.add(J, r, mode == ZeroWeights ? Scalar(0) : Scalar(1));
    return Status::ok();
  }
};

static_assert(is_problem_v<PointAlignment<double>>, "a user-written problem meets the contract");
static_assert(!is_problem_v<int>, "an int is not a problem");
static_assert(is_problem_v<PivotedProblem<PointAlignment<double>>>, "a pivoted problem is a problem");
static_assert(!is_scaled_problem_v<PivotedProblem<PointAlignment<double>>>,
              "a pivoted problem is a scaled problem only when the wrapped one is");

template <typename S>
void make_cloud(std::mt19937& rng, const Isometry3<S>& T_true, std::vector<Vector3<S>>& src, std::vector<Vector3<S>>& dst, int n,
                double noise) {
  std::uniform_real_distribution<double> u(-1, 1);
  std::normal_distribution<double> g(0, noise > 0 ? noise : 1);
  src.clear();
  dst.clear();
  for (int i = 0; i < n; ++i) {
    const Vector3<S> p = draw3<S>(u, rng).cwiseProduct(Vector3<S>(S(1), S(0.7), S(0.4)));
    Vector3<S> q = T_true * p;
    if (noise > 0) q += draw3<S>(g, rng);
    src.push_back(p);
    dst.push_back(q);
  }
}

template <typename Solver, typename S>
void check_alignment_converges(Solver solver, double max_angle) {
  std::mt19937 rng(31);
  std::vector<Vector3<S>> src, dst;
  for (int trial = 0; trial < 20; ++trial) {
    const Isometry3<S> T_true = random_pose<S>(rng, max_angle, 0.5);
    make_cloud<S>(rng, T_true, src, dst, 200, 0.0);
    PointAlignment<S> problem{&src, &dst};
    Isometry3<S> T = Isometry3<S>::Identity();
    const auto summary = solver.solve(problem, T);
    INFO("trial " << trial << ": " << to_string(summary.termination) << " after " << summary.iterations);
    REQUIRE(summary.converged());
    CHECK(summary.status.is_ok());
    CHECK(summary.rank == 6);
    CHECK_FALSE(summary.degenerate);
    CHECK(se3::rotation_distance(T, T_true) < 50 * Tol<S>::tight);
    CHECK(se3::translation_distance(T, T_true) < 50 * Tol<S>::tight);
    CHECK(summary.final_cost < summary.initial_cost);
    CHECK(summary.cost_history.front() == summary.initial_cost);
    CHECK(summary.cost_history.back() == summary.final_cost);
    CHECK(summary.count == 200);
  }
}

}  // namespace

TEMPLATE_TEST_CASE("NormalEquations accumulates J^T W J, J^T W r and the cost, and merges", "[solve]", float, double) {
  using S = TestType;
  std::mt19937 rng(30);
  std::normal_distribution<double> g(0, 1);
  NormalEquations<S, 6> all, first, second;
  Matrix6<S> H_ref = Matrix6<S>::Zero();
  Vector6<S> g_ref = Vector6<S>::Zero();
  double cost_ref = 0;
  for (int i = 0; i < 50; ++i) {
    Matrix36<S> J;
    Vector3<S> r;
    for (int k = 0; k < 18; ++k) J.data()[k] = S(g(rng));
    for (int k = 0; k < 3; ++k) r(k) = S(g(rng));
    const S w = S(0.5 + 0.01 * i);
    all.add(J, r, w);
    (i < 20 ? first : second).add(J, r, w);
    H_ref += w * J.transpose() * J;
    g_ref += w * J.transpose() * r;
    cost_ref += 0.5 * double(w) * double(r.squaredNorm());
  }
  CHECK(relative_error(all.H, H_ref) < 100 * Tol<S>::tight);
  CHECK(relative_error(all.g, g_ref) < 100 * Tol<S>::tight);
  CHECK(double(all.cost) == Approx(cost_ref).epsilon(100 * Tol<S>::tight));
  CHECK(all.count == 50);
  first += second;
  CHECK(relative_error(first.H, all.H) < 100 * Tol<S>::tight);
  CHECK(first.count == 50);
  CHECK(first.inliers == 50);

  // add_robust: Tukey gives weight 0 past its threshold (counted, not an inlier) and
  // cost 0.5 rho(s).
  NormalEquations<S, 6> robust;
  const robust::Tukey<S> tukey{};
  const RowVector6<S> J = RowVector6<S>::Ones();
  robust.add_robust(tukey, J, Eigen::Matrix<S, 1, 1>(S(1)));
  robust.add_robust(tukey, J, Eigen::Matrix<S, 1, 1>(S(10)));
  CHECK(robust.count == 2);
  CHECK(robust.inliers == 1);
  CHECK(double(robust.cost) == Approx(0.5 * (double(tukey.rho(1)) + double(tukey.rho(100)))));
  CHECK(relative_error(robust.H, (tukey.weight(1) * J.transpose() * J).eval()) < Tol<S>::tight);
  // add_with_cost: the caller's weight and rho (multi-hypothesis estimators).
  NormalEquations<S, 6> manual;
  manual.add_with_cost(J, Eigen::Matrix<S, 1, 1>(S(1)), tukey.weight(1), tukey.rho(1));
  manual.add_with_cost(J, Eigen::Matrix<S, 1, 1>(S(10)), tukey.weight(100), tukey.rho(100));
  CHECK(manual.cost == robust.cost);
  CHECK(manual.H == robust.H);
  CHECK(manual.inliers == 1);
  robust.set_zero();
  CHECK(robust.H.isZero());
  CHECK(robust.count == 0);
}

TEMPLATE_TEST_CASE("BlockedNormalEquations sums what NormalEquations sums, across block boundaries", "[solve]", float, double) {
  using S = TestType;
  std::mt19937 rng(31);
  std::normal_distribution<double> g(0, 1);
  const robust::Tukey<S> tukey{S(1.5)};
  BlockedNormalEquations<S, 6> blocked;
  NormalEquations<S, 6> plain;
  // 3-row and 1-row blocks, 157 of them (several flushes of 64 rows, a tail of 5 rows),
  // some past Tukey's threshold (weight 0: counted, not summed).
  for (int round = 0; round < 2; ++round) {
    blocked.set_zero();
    plain.set_zero();
    for (int i = 0; i < 157; ++i) {
      const S spread = S(i % 7 == 0 ? 4 : 1);
      if (i % 3 == 0) {
        Matrix36<S> J;
        Vector3<S> r;
        for (int k = 0; k < 18; ++k) J.data()[k] = S(g(rng));
        for (int k = 0; k < 3; ++k) r(k) = spread * S(g(rng));
        blocked.add_robust(tukey, J, r);
        plain.add_robust(tukey, J, r);
      } else {
        RowVector6<S> J;
        for (int k = 0; k < 6; ++k) J(k) = S(g(rng));
        const Eigen::Matrix<S, 1, 1> r(spread * S(g(rng)));
        if (i % 3 == 1) {
          blocked.add(J, r, S(0.7));
          plain.add(J, r, S(0.7));
        } else {
          blocked.add_with_cost(J, r, tukey.weight(r.squaredNorm()), tukey.rho(r.squaredNorm()));
          plain.add_with_cost(J, r, tukey.weight(r.squaredNorm()), tukey.rho(r.squaredNorm()));
        }
      }
    }
    const NormalEquations<S, 6>& sums = blocked.finish();
    CHECK(relative_error(sums.H, plain.H) < 100 * Tol<S>::tight);
    CHECK(relative_error(sums.g, plain.g) < 100 * Tol<S>::tight);
    CHECK(sums.H == sums.H.transpose());
    CHECK(sums.cost == plain.cost);
    CHECK(sums.count == 157);
    CHECK(sums.inliers == plain.inliers);
    CHECK(sums.inliers < 157);  // some rows were past the threshold
    CHECK(sums.weight_sum == plain.weight_sum);
    CHECK(blocked.finish().H == sums.H);  // finishing twice adds nothing
  }
}

TEMPLATE_TEST_CASE("Gauss-Newton aligns 3D-3D points from large rotations", "[solve]", float, double) {
  check_alignment_converges<GaussNewton<TestType>, TestType>(GaussNewton<TestType>{}, 2.5);
}

TEMPLATE_TEST_CASE("Levenberg-Marquardt aligns 3D-3D points from large rotations", "[solve]", float, double) {
  check_alignment_converges<LevenbergMarquardt<TestType>, TestType>(LevenbergMarquardt<TestType>{}, 2.5);
}

TEST_CASE("with noise, GN and LM reach the closed-form least-squares optimum (Umeyama)", "[solve]") {
  std::mt19937 rng(32);
  std::vector<Vector3<double>> src, dst;
  for (int trial = 0; trial < 10; ++trial) {
    const Isometry3<double> T_true = random_pose<double>(rng, 1.0, 0.5);
    make_cloud<double>(rng, T_true, src, dst, 300, 0.02);
    Eigen::Matrix3Xd A(3, src.size()), B(3, dst.size());
    for (std::size_t i = 0; i < src.size(); ++i) {
      A.col(long(i)) = src[i];
      B.col(long(i)) = dst[i];
    }
    const Isometry3<double> T_closed(Eigen::umeyama(A, B, false));
    PointAlignment<double> problem{&src, &dst};
    Isometry3<double> T_gn = Isometry3<double>::Identity(), T_lm = T_gn;
    REQUIRE(GaussNewton<double>{}.solve(problem, T_gn).converged());
    const auto lm = LevenbergMarquardt<double>{}.solve(problem, T_lm);
    REQUIRE(lm.converged());
    CHECK(se3::rotation_distance(T_gn, T_closed) < 1e-9);
    CHECK(se3::translation_distance(T_gn, T_closed) < 1e-9);
    CHECK(se3::rotation_distance(T_lm, T_closed) < 1e-9);
    CHECK(se3::translation_distance(T_lm, T_closed) < 1e-9);
    // LM's accepted costs never increase.
    for (std::size_t k = 1; k < lm.cost_history.size(); ++k) CHECK(lm.cost_history[k] <= lm.cost_history[k - 1]);
    // The information matrix at the optimum is J^T J = sum [I -hat(p)]^T [I -hat(p)].
    CHECK(lm.information(0, 0) == Approx(300.0));
  }
}

/// Eigenvalues of the Jacobi-scaled H, ascending.
template <typename S>
Vector6<S> scaled_eigenvalues(const Matrix6<S>& H) {
  const Vector6<S> d = H.diagonal().cwiseSqrt().cwiseInverse();
  const Matrix6<S> Hs = d.asDiagonal() * H * d.asDiagonal();
  SymmetricEigen<S, 6> eigen;
  REQUIRE(eigen.compute(Hs));
  return eigen.eigenvalues();
}

TEMPLATE_TEST_CASE("PivotedProblem: H and g through the adjoint, a better-conditioned H far from the origin, the same optimum",
                   "[solve][pivot]", float, double) {
  using S = TestType;
  std::mt19937 rng(41);
  const Isometry3<S> T_true = random_pose<S>(rng, 0.3, 0.05);
  std::vector<Vector3<S>> src, dst;
  make_cloud<S>(rng, T_true, src, dst, 200, 0.0);
  // The object 5 units in front of the origin, about a tenth of that across.
  for (auto& p : src) p = Vector3<S>(S(0.1) * p.x(), S(0.1) * p.y(), S(0.1) * p.z());
  Isometry3<S> T_far = T_true;
  T_far.translation() += Vector3<S>(0, 0, 5);
  for (std::size_t i = 0; i < src.size(); ++i) dst[i] = T_far * src[i];
  PointAlignment<S> problem{&src, &dst};
  const Vector3<S> centre = T_far.translation();
  PivotedProblem<PointAlignment<S>> about_centre(problem, centre);

  // At any T, the pivoted equations are the plain ones moved through Ad(Translation(c)).
  const Isometry3<S> T = random_pose<S>(rng, 0.2, 0.02) * T_far;
  NormalEquations<S, 6> plain, pivoted;
  REQUIRE(problem.linearize(T, plain));
  REQUIRE(about_centre.linearize(about_centre.to_pivot(T), pivoted));
  Isometry3<S> P = Isometry3<S>::Identity();
  P.translation() = centre;
  const Matrix6<S> A = se3::adjoint(P);
  CHECK((pivoted.H - A.transpose() * plain.H * A).norm() <= 20 * Tol<S>::tight * plain.H.norm());
  CHECK((pivoted.g - A.transpose() * plain.g).norm() <= 20 * Tol<S>::tight * plain.g.norm());
  CHECK(pivoted.cost == Approx(plain.cost).epsilon(20 * Tol<S>::tight));  // T and T_c's round trip differ by rounding
  CHECK(about_centre.from_pivot(about_centre.to_pivot(T)).isApprox(T));

  // A turn about the far object's centre is a large turn and an opposite shift about the
  // origin: nearly parallel columns there, not about the centre.
  const S weakest_plain = scaled_eigenvalues<S>(plain.H)(0), weakest_pivoted = scaled_eigenvalues<S>(pivoted.H)(0);
  CAPTURE(weakest_plain, weakest_pivoted);
  CHECK(weakest_pivoted > 100 * weakest_plain);

  // Both reach the truth from the same start.
  GaussNewton<S> gn;
  Isometry3<S> T_plain = T, T_c = about_centre.to_pivot(T);
  REQUIRE(gn.solve(problem, T_plain).converged());
  REQUIRE(gn.solve(about_centre, T_c).converged());
  CHECK(se3::rotation_distance(about_centre.from_pivot(T_c), T_far) < 50 * Tol<S>::tight);
  CHECK(se3::translation_distance(about_centre.from_pivot(T_c), T_far) < 50 * Tol<S>::tight);
  CHECK(se3::rotation_distance(T_plain, T_far) < 50 * Tol<S>::tight);
}

TEMPLATE_TEST_CASE("point-to-plane on one plane: rank 3 detected, then a subspace step or a refusal", "[solve][degenerate]",
                   float, double) {
  using S = TestType;
  std::mt19937 rng(33);
  // A plane with a generic normal, through a point off the origin; the truth moves along the
  // normal and tilts the plane, which is observable; sliding in the plane and spinning about
  // the normal are not.
  SinglePlane<S> problem;
  problem.normal = Vector3<S>(S(0.3), S(-0.5), S(0.81)).normalized();
  const Matrix3<S> basis = rotation_from_z<S>(problem.normal);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int i = 0; i < 100; ++i) {
    const double x = u(rng);
    const Vector3<S> q = basis * Vector3<S>(S(x), S(u(rng)), S(0)) + problem.normal * S(0.2);
    problem.target.push_back(q);
    problem.source.push_back(q - problem.normal * S(0.05));  // the source lies 5 cm below the plane
  }
  SECTION("ObservableSubspace (default) converges and reports rank 3") {
    Isometry3<S> T = Isometry3<S>::Identity();
    const auto summary = GaussNewton<S>{}.solve(problem, T);
    REQUIRE(summary.converged());
    CHECK(summary.rank == 3);
    CHECK(summary.degenerate);
    CHECK(summary.final_cost < 1e3 * Tol<S>::tight);
    // The observable part is right (the source plane now lies on the target plane) and the
    // unobservable part did not wander: no large slide or spin.
    for (std::size_t i = 0; i < problem.source.size(); ++i)
      CHECK(std::abs(double(problem.normal.dot(T * problem.source[i] - problem.target[i]))) < 1e3 * Tol<S>::tight);
    const Vector3<S> t = T.translation();
    CHECK((t - problem.normal * t.dot(problem.normal)).norm() < 0.05);
    CHECK(se3::rotation_distance(T, Isometry3<S>::Identity()) < 0.05);
    const auto lm = LevenbergMarquardt<S>{}.solve(problem, T);
    CHECK(lm.converged());
    CHECK(lm.rank == 3);
  }
  SECTION("Refuse leaves the pose unchanged and says Degenerate") {
    Options<S> options;
    options.degeneracy = DegeneracyPolicy::Refuse;
    for (int solver = 0; solver < 2; ++solver) {
      Isometry3<S> T = Isometry3<S>::Identity();
      T.translation() << S(0.01), S(0.02), S(0.03);
      const Isometry3<S> before = T;
      const auto summary =
          solver == 0 ? GaussNewton<S>(options).solve(problem, T) : LevenbergMarquardt<S>(options).solve(problem, T);
      CHECK(summary.termination == Termination::Failed);
      CHECK(summary.status == StatusCode::Degenerate);
      CHECK(summary.rank == 3);
      CHECK(T.matrix() == before.matrix());
    }
  }
}

TEMPLATE_TEST_CASE("solver failure paths return a Status and leave the pose unchanged", "[solve][status]", float, double) {
  using S = TestType;
  std::mt19937 rng(34);
  const Isometry3<S> start = random_pose<S>(rng);
  auto run_both = [&](auto& problem, Isometry3<S> T, Termination expected_termination, StatusCode expected_code) {
    for (int solver = 0; solver < 2; ++solver) {
      Isometry3<S> pose = T;
      const auto summary = solver == 0 ? GaussNewton<S>{}.solve(problem, pose) : LevenbergMarquardt<S>{}.solve(problem, pose);
      INFO("solver " << solver << ": " << to_string(summary.termination) << " / " << summary.status.message());
      CHECK(summary.termination == expected_termination);
      CHECK(summary.status == expected_code);
      CHECK_FALSE(summary.usable());
      CHECK(pose.matrix().cwiseEqual(T.matrix()).count() == 16);
    }
  };
  Broken<S> broken;
  for (auto code : {StatusCode::EmptyInput, StatusCode::TooFewCorrespondences, StatusCode::BehindCamera}) {
    broken.status = code;
    run_both(broken, start, Termination::Failed, code);
  }
  broken.mode = Broken<S>::ProduceNaN;
  run_both(broken, start, Termination::Failed, StatusCode::NonFinite);
  broken.mode = Broken<S>::ZeroWeights;
  run_both(broken, start, Termination::Failed, StatusCode::TooFewCorrespondences);

  std::vector<Vector3<S>> src, dst;
  make_cloud<S>(rng, start, src, dst, 50, 0.0);
  PointAlignment<S> good{&src, &dst};
  Isometry3<S> nan_pose = Isometry3<S>::Identity();
  nan_pose.translation().x() = std::numeric_limits<S>::quiet_NaN();
  Isometry3<S> T = nan_pose;
  const auto summary = GaussNewton<S>{}.solve(good, T);
  CHECK(summary.status == StatusCode::NonFinite);
  CHECK(good.calls == 0);

  // Out-of-range options: InvalidArgument before the problem is touched.
  const int calls_before = good.calls;
  auto bad_option = [&](auto mutate) {
    Options<S> o;
    mutate(o);
    Isometry3<S> pose = start;
    const auto gn = GaussNewton<S>(o).solve(good, pose);
    const auto lm = LevenbergMarquardt<S>(o).solve(good, pose);
    CHECK(gn.termination == Termination::Failed);
    CHECK(gn.status == StatusCode::InvalidArgument);
    CHECK(lm.status == StatusCode::InvalidArgument);
    CHECK(pose.matrix() == start.matrix());
  };
  bad_option([](Options<S>& o) { o.max_iterations = -1; });
  bad_option([](Options<S>& o) { o.rotation_tolerance = std::numeric_limits<S>::quiet_NaN(); });
  bad_option([](Options<S>& o) { o.relative_cost_tolerance = S(-1); });
  bad_option([](Options<S>& o) { o.degeneracy_threshold = S(1); });
  bad_option([](Options<S>& o) { o.divergence_factor = S(0.5); });
  bad_option([](Options<S>& o) { o.initial_damping_tau = S(0); });
  bad_option([](Options<S>& o) { o.max_rejections = -3; });
  CHECK(good.calls == calls_before);
  CHECK(validate(Options<S>{}).is_ok());

  // The iteration limit: usable, the pose moved, but the status says NotConverged.
  Options<S> one;
  one.max_iterations = 1;
  T = Isometry3<S>::Identity();
  const auto limited = GaussNewton<S>(one).solve(good, T);
  CHECK(limited.termination == Termination::MaxIterations);
  CHECK(limited.status == StatusCode::NotConverged);
  CHECK(limited.usable());
  CHECK(limited.iterations == 1);
  CHECK_FALSE(T.isApprox(Isometry3<S>::Identity()));
}

TEMPLATE_TEST_CASE("axis-aligned plane: zero-diagonal directions are unobservable and left alone", "[solve][degenerate]", float,
                   double) {
  using S = TestType;
  SinglePlane<S> problem;
  problem.normal = Vector3<S>::UnitZ();
  std::mt19937 rng(35);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int i = 0; i < 50; ++i) {
    const double x = u(rng);
    const Vector3<S> q(S(x), S(u(rng)), S(0));
    problem.target.push_back(q);
    problem.source.push_back(q + Vector3<S>(0, 0, S(0.1)));
  }
  Isometry3<S> T = Isometry3<S>::Identity();
  const auto summary = LevenbergMarquardt<S>{}.solve(problem, T);
  REQUIRE(summary.converged());
  CHECK(summary.rank == 3);
  CHECK(double(T.translation().z()) == Approx(-0.1).epsilon(1e-4));
  // The increments never step along tx, ty; they move only through second-order coupling of
  // the (damped, then undone) rotation with the translation in exp (J_l(phi) rho).
  const double drift = std::is_same_v<S, float> ? 1e-4 : 1e-6;
  CHECK(std::abs(T.translation().x()) < drift);
  CHECK(std::abs(T.translation().y()) < drift);
  CHECK(summary.normalized_eigenvalues.head(3).isZero());  // tx, ty and rz have exactly zero columns
  CHECK(se3::rotation_distance(T, Isometry3<S>::Identity()) < 1e3 * Tol<S>::tight);
}
