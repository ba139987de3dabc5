// Foundation microbenchmarks: the baselines later issues compare against.
//
//   SO(3)/SE(3) exp and log       vs Eigen's AngleAxis (same run)
//   normal-equation accumulation  1e5 point-to-plane-style 1x6 rows, rows/s;
//                                 vs stacking J (n x 6) and one Eigen GEMM J^T J
//   PnP to convergence            LM and GN, plain and Tukey IRLS with 30% outliers
//
// Run single-threaded: OMP_NUM_THREADS=1 build/bench/bench_core
#include "pnp_scene.hpp"

#include <posekit/filter/kalman_se3.hpp>
#include <posekit/pose/p3p.hpp>
#include <posekit/pose/pnp.hpp>
#include <posekit/pose/pnp_ransac.hpp>
#include <posekit/solve/gauss_newton.hpp>

#include <benchmark/benchmark.h>

#include <random>
#include <vector>

using namespace posekit;

namespace {

template <typename S>
std::vector<Vector3<S>> random_rotation_vectors(int n) {
  std::mt19937 rng(1);
  std::vector<Vector3<S>> v;
  for (int i = 0; i < n; ++i) v.push_back(posekit_test::random_rotation_vector<S>(rng, 0.1 + 3.0 * i / n));
  return v;
}

template <typename S>
void BM_SO3_Exp(benchmark::State& state) {
  const auto phis = random_rotation_vectors<S>(1024);
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(so3::exp(phis[i++ & 1023]));
  }
}
template <typename S>
void BM_Eigen_AngleAxis_ToMatrix(benchmark::State& state) {  // baseline for SO3 exp
  const auto phis = random_rotation_vectors<S>(1024);
  std::size_t i = 0;
  for (auto _ : state) {
    const Vector3<S>& p = phis[i++ & 1023];
    const S angle = p.norm();
    benchmark::DoNotOptimize(Eigen::AngleAxis<S>(angle, p / angle).toRotationMatrix());
  }
}
template <typename S>
void BM_SO3_Log(benchmark::State& state) {
  const auto phis = random_rotation_vectors<S>(1024);
  std::vector<Matrix3<S>> Rs;
  for (const auto& p : phis) Rs.push_back(so3::exp(p));
  std::size_t i = 0;
  for (auto _ : state) benchmark::DoNotOptimize(so3::log(Rs[i++ & 1023]));
}
template <typename S>
void BM_Eigen_AngleAxis_FromMatrix(benchmark::State& state) {  // baseline for SO3 log
  const auto phis = random_rotation_vectors<S>(1024);
  std::vector<Matrix3<S>> Rs;
  for (const auto& p : phis) Rs.push_back(so3::exp(p));
  std::size_t i = 0;
  for (auto _ : state) {
    const Eigen::AngleAxis<S> aa(Rs[i++ & 1023]);
    benchmark::DoNotOptimize(Vector3<S>(aa.axis() * aa.angle()));
  }
}
template <typename S>
void BM_SE3_Exp(benchmark::State& state) {
  const auto phis = random_rotation_vectors<S>(1024);
  std::size_t i = 0;
  for (auto _ : state) {
    Vector6<S> xi;
    xi << S(0.1), S(-0.2), S(0.3), phis[i & 1023];
    ++i;
    benchmark::DoNotOptimize(se3::exp(xi));
  }
}
template <typename S>
void BM_SE3_Log(benchmark::State& state) {
  const auto phis = random_rotation_vectors<S>(1024);
  std::vector<Isometry3<S>> Ts;
  for (const auto& p : phis) {
    Vector6<S> xi;
    xi << S(0.1), S(-0.2), S(0.3), p;
    Ts.push_back(se3::exp(xi));
  }
  std::size_t i = 0;
  for (auto _ : state) benchmark::DoNotOptimize(se3::log(Ts[i++ & 1023]));
}

/// Point-to-plane-style rows: J = [n^T, (p x n)^T], r = n . (p - q).
template <typename S>
struct Rows {
  std::vector<RowVector6<S>> J;
  std::vector<S> r;
  explicit Rows(int n) {
    std::mt19937 rng(2);
    std::normal_distribution<double> g(0, 1);
    for (int i = 0; i < n; ++i) {
      const Vector3<S> p = posekit_test::draw3<S>(g, rng) + Vector3<S>(0, 0, 2);
      const Vector3<S> nrm = posekit_test::random_unit<S>(rng);
      const Vector3<S> pxn(
          p.y() * nrm.z() - p.z() * nrm.y(), p.z() * nrm.x() - p.x() * nrm.z(),
          p.x() * nrm.y() - p.y() * nrm.x());  // p x n, spelled out (GCC 12 -Warray-bounds false positive on Eigen's SSE cross)
      RowVector6<S> j;
      j << nrm(0), nrm(1), nrm(2), pxn(0), pxn(1), pxn(2);
      J.push_back(j);
      r.push_back(S(0.01 * g(rng)));
    }
  }
};

template <typename S>
void BM_Accumulate(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const Rows<S> rows(n);
  solve::NormalEquations<S, 6> ne;
  for (auto _ : state) {
    ne.set_zero();
    for (int i = 0; i < n; ++i) ne.add(rows.J[i], Eigen::Matrix<S, 1, 1>(rows.r[i]));
    benchmark::DoNotOptimize(ne.H.data());
  }
  state.SetItemsProcessed(state.iterations() * n);
}
template <typename S>
void BM_AccumulateBlocked(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const Rows<S> rows(n);
  solve::BlockedNormalEquations<S, 6> ne;
  for (auto _ : state) {
    ne.set_zero();
    for (int i = 0; i < n; ++i) ne.add(rows.J[i], Eigen::Matrix<S, 1, 1>(rows.r[i]));
    benchmark::DoNotOptimize(ne.finish().H.data());
  }
  state.SetItemsProcessed(state.iterations() * n);
}
template <typename S>
void BM_AccumulateRobustTukey(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const Rows<S> rows(n);
  const robust::Tukey<S> tukey = robust::Tukey<S>{}.with_scale(S(0.01));
  solve::NormalEquations<S, 6> ne;
  for (auto _ : state) {
    ne.set_zero();
    for (int i = 0; i < n; ++i) ne.add_robust(tukey, rows.J[i], Eigen::Matrix<S, 1, 1>(rows.r[i]));
    benchmark::DoNotOptimize(ne.H.data());
  }
  state.SetItemsProcessed(state.iterations() * n);
}
template <typename S>
void BM_StackedGemmBaseline(benchmark::State& state) {  // stack J (n x 6) and r, one GEMM J^T J
  const int n = static_cast<int>(state.range(0));
  const Rows<S> rows(n);
  Eigen::Matrix<S, Eigen::Dynamic, 6> J(n, 6);
  Eigen::Matrix<S, Eigen::Dynamic, 1> r(n);
  Matrix6<S> H;
  Vector6<S> g;
  for (auto _ : state) {
    for (int i = 0; i < n; ++i) {
      J.row(i) = rows.J[i];
      r(i) = rows.r[i];
    }
    H.noalias() = J.transpose() * J;
    g.noalias() = J.transpose() * r;
    benchmark::DoNotOptimize(H.data());
    benchmark::DoNotOptimize(g.data());
  }
  state.SetItemsProcessed(state.iterations() * n);
}

template <typename Solver, bool kRobust>
void BM_PnP(benchmark::State& state) {
  using S = double;
  std::mt19937 rng(3);
  const auto scene = posekit_test::make_pnp_scene<S>(rng, 200, kRobust ? 0.3 : 0.0);
  const Isometry3<S> start = posekit_test::perturb(rng, scene.T_camera_object, 10 * kPi / 180, 0.03);
  Solver solver;
  pose::ReprojectionProblem<camera::PinholeCamera<S>, robust::Tukey<S>> tukey(scene.camera, scene.points.data(),
                                                                              scene.pixels.data(), scene.points.size());
  pose::ReprojectionProblem<camera::PinholeCamera<S>, robust::L2<S>> l2(scene.camera, scene.points.data(), scene.pixels.data(),
                                                                        scene.points.size());
  solve::IrlsOptions<S> irls_options;
  irls_options.min_scale = 0.5;
  double error = 0;
  int iterations = 0;
  for (auto _ : state) {
    Isometry3<S> T = start;
    if constexpr (kRobust) {
      const auto report = solve::irls(solver, tukey, T, irls_options);
      iterations = report.last.iterations;
    } else {
      iterations = solver.solve(l2, T).iterations;
    }
    error = se3::rotation_distance(T, scene.T_camera_object);
    benchmark::DoNotOptimize(T.data());
  }
  state.counters["rot_error"] = error;
  state.counters["last_iterations"] = iterations;
}

/// One frame of the Kalman filter on SE(3) (filter/kalman_se3.hpp): predict, then fuse a pose.
template <typename S>
void BM_KalmanSE3(benchmark::State& state) {
  filter::KalmanSE3<S> kf;
  kf.reset(Isometry3<S>(Eigen::Translation<S, 3>(0, 0, 1)));
  Vector6<S> step;
  step << S(0.001), S(-0.002), S(0.001), S(0.003), S(0.002), S(-0.001);
  const Matrix6<S> R = Matrix6<S>::Identity() * S(1e-6);
  Isometry3<S> Z = kf.pose();
  filter::KalmanUpdate<S> u;
  for (auto _ : state) {
    Z = se3::exp(step) * Z;
    kf.predict();
    kf.update(Z, R, u);
    benchmark::DoNotOptimize(kf.pose().data());
  }
}

/// One P3P solve (pose/p3p.hpp) of a random triple in front of the camera, cycling 64 triples.
template <typename S>
void BM_P3P(benchmark::State& state) {
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(-0.3, 0.3), depth(0.5, 3.0);
  std::vector<std::array<Vector3<S>, 3>> bearings(64), points(64);
  for (int t = 0; t < 64; ++t) {
    Vector6<S> xi;
    for (int k = 0; k < 6; ++k) xi[k] = S(k < 3 ? u(rng) : 3 * u(rng));
    const Isometry3<S> T = se3::exp(xi);
    for (int i = 0; i < 3; ++i) {
      const Vector3<S> p(S(2 * u(rng)), S(2 * u(rng)), S(depth(rng)));
      points[std::size_t(t)][std::size_t(i)] = T.inverse() * p;
      bearings[std::size_t(t)][std::size_t(i)] = p.normalized();
    }
  }
  pose::P3PSolutions<S> solutions;
  std::size_t t = 0, count = 0;
  for (auto _ : state) {
    pose::p3p(bearings[t], points[t], solutions);
    count += std::size_t(solutions.count);
    t = (t + 1) % 64;
    benchmark::DoNotOptimize(solutions.T_camera_object.data());
  }
  state.counters["solutions"] = double(count) / double(state.iterations());
}

/// PnP with no guess (pose/pnp_ransac.hpp): 200 points, 0.5 px noise, `outlier %` gross outliers.
void BM_PnPRansac(benchmark::State& state) {
  using S = double;
  std::mt19937 rng(3);
  auto scene = posekit_test::make_pnp_scene<S>(rng, 200, double(state.range(0)) / 100);
  std::normal_distribution<double> noise(0, 0.5);
  for (std::size_t i = 0; i < scene.pixels.size(); ++i)
    if (!scene.is_outlier[i]) scene.pixels[i] += Vector2<S>(noise(rng), noise(rng));
  solve::RansacSummary<S> summary;
  double error = 0;
  for (auto _ : state) {
    Isometry3<S> T = Isometry3<S>::Identity();
    pose::solve_pnp_ransac(scene.camera, scene.points.data(), scene.pixels.data(), scene.points.size(), T, summary);
    error = se3::rotation_distance(T, scene.T_camera_object);
    benchmark::DoNotOptimize(T.data());
  }
  state.counters["rot_error"] = error;
  state.counters["samples"] = summary.iterations;
  state.counters["inliers"] = double(summary.inliers);
}

}  // namespace

BENCHMARK_TEMPLATE(BM_KalmanSE3, float);
BENCHMARK_TEMPLATE(BM_KalmanSE3, double);
BENCHMARK_TEMPLATE(BM_P3P, float);
BENCHMARK_TEMPLATE(BM_P3P, double);
BENCHMARK(BM_PnPRansac)->Arg(0)->Arg(30)->Arg(50)->Unit(benchmark::kMicrosecond);

BENCHMARK_TEMPLATE(BM_Eigen_AngleAxis_ToMatrix, float);
BENCHMARK_TEMPLATE(BM_SO3_Exp, float);
BENCHMARK_TEMPLATE(BM_Eigen_AngleAxis_ToMatrix, double);
BENCHMARK_TEMPLATE(BM_SO3_Exp, double);
BENCHMARK_TEMPLATE(BM_Eigen_AngleAxis_FromMatrix, double);
BENCHMARK_TEMPLATE(BM_SO3_Log, double);
BENCHMARK_TEMPLATE(BM_SE3_Exp, float);
BENCHMARK_TEMPLATE(BM_SE3_Exp, double);
BENCHMARK_TEMPLATE(BM_SE3_Log, float);
BENCHMARK_TEMPLATE(BM_SE3_Log, double);
BENCHMARK_TEMPLATE(BM_StackedGemmBaseline, float)->Arg(100000);
BENCHMARK_TEMPLATE(BM_Accumulate, float)->Arg(100000);
BENCHMARK_TEMPLATE(BM_AccumulateBlocked, float)->Arg(100000);
BENCHMARK_TEMPLATE(BM_AccumulateRobustTukey, float)->Arg(100000);
BENCHMARK_TEMPLATE(BM_StackedGemmBaseline, double)->Arg(100000);
BENCHMARK_TEMPLATE(BM_Accumulate, double)->Arg(100000);
BENCHMARK_TEMPLATE(BM_AccumulateBlocked, double)->Arg(100000);
BENCHMARK_TEMPLATE(BM_AccumulateRobustTukey, double)->Arg(100000);
BENCHMARK_TEMPLATE(BM_PnP, solve::LevenbergMarquardt<double>, false)->Name("BM_PnP_LM_L2_clean")->Unit(benchmark::kMicrosecond);
BENCHMARK_TEMPLATE(BM_PnP, solve::GaussNewton<double>, false)->Name("BM_PnP_GN_L2_clean")->Unit(benchmark::kMicrosecond);
BENCHMARK_TEMPLATE(BM_PnP, solve::LevenbergMarquardt<double>, true)
    ->Name("BM_PnP_LM_TukeyIRLS_30pct_outliers")
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_TEMPLATE(BM_PnP, solve::GaussNewton<double>, true)
    ->Name("BM_PnP_GN_TukeyIRLS_30pct_outliers")
    ->Unit(benchmark::kMicrosecond);

BENCHMARK_MAIN();
