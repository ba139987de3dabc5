// ICP microbenchmarks (one thread): choose a metric for your budget.
//
//   BM_IcpIteration<Metric>/n    n source and n target points (synthetic blob, normals and
//                                covariances precomputed): one association + one Gauss-Newton
//                                step; counter per_iteration (10 iterations + the final
//                                evaluation pass per run).
//   BM_IcpConverge<Metric>/n     from 10 deg / 1 cm to convergence (default tolerances).
//   BM_Projective640x480         projective association + point-to-plane step on a 640x480
//                                organised cloud, per iteration; vs BM_KdTree640x480, the same
//                                clouds through the kd-tree association (ratio in one run).
//   BM_S0_Table1_3779Points      seed paper S0's Table 1 case (949 ms there), see below.
//   BM_Normals/n, BM_KdTreeBuild/n   the preprocessing every metric but point-to-point pays.
//
// Run: OMP_NUM_THREADS=1 build/bench/bench_icp
#include "icp_scene.hpp"
#include "support.hpp"

#include <posekit/icp/icp.hpp>

#include <benchmark/benchmark.h>

#include <algorithm>
#include <map>
#include <random>

using namespace posekit;
using namespace posekit::icp;

namespace {

using S = float;

struct Scene {
  posekit_test::BlobPair<S> pair;
  Isometry3<S> start;
};

const Scene& blob_scene(int n) {
  static std::map<int, Scene> cache;
  auto it = cache.find(n);
  if (it != cache.end()) return it->second;
  std::mt19937 rng(1);
  Vector6<S> xi;
  xi << S(0.02), S(-0.01), S(0.03), S(0.2), S(-0.1), S(0.3);
  Scene scene;
  scene.pair = posekit_test::make_blob_pair<S>(rng, se3::exp(xi), n, n, 0.0003);
  for (Cloud<S>* c : {&scene.pair.source, &scene.pair.target}) {
    geometry::KdTree<S> tree(geometry::make_view(c->points));
    PrepareOptions o;
    o.covariances = true;
    prepare_cloud(*c, tree, o);
  }
  Vector6<S> d;
  d << S(0.01), S(0), S(0), posekit_test::random_rotation_vector<S>(rng, 10.0 * M_PI / 180.0);
  scene.start = se3::exp(d) * scene.pair.T_true;
  return cache.emplace(n, std::move(scene)).first->second;
}

template <typename Metric>
void BM_IcpIteration(benchmark::State& state) {
  const Scene& scene = blob_scene(int(state.range(0)));
  Options<S> o;
  o.max_correspondence_distance = S(0.02);
  o.max_iterations = 10;
  o.rotation_tolerance = o.translation_tolerance = o.relative_cost_tolerance = 0;
  o.stall_iterations = 1000;
  Icp<Metric, KdTreeAssociation<S>> icp(o);
  icp.set_target(scene.pair.target.view());
  Report<S> report;
  int iterations = 0;
  for (auto _ : state) {
    Isometry3<S> T = scene.start;
    icp.align(scene.pair.source.view(), T, report);
    iterations += report.iterations + 1;  // + the final evaluation pass
    benchmark::DoNotOptimize(T);
  }
  state.counters["per_iteration"] = benchmark::Counter(double(iterations), benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

template <typename Metric, typename Solver = solve::GaussNewton<S>>
void BM_IcpConverge(benchmark::State& state) {
  const Scene& scene = blob_scene(int(state.range(0)));
  Options<S> o;
  o.max_correspondence_distance = S(0.02);
  Icp<Metric, KdTreeAssociation<S>, robust::L2<S>, Solver> icp(o);
  icp.set_target(scene.pair.target.view());
  Report<S> report;
  double deg = 0;
  for (auto _ : state) {
    Isometry3<S> T = scene.start;
    icp.align(scene.pair.source.view(), T, report);
    deg = double(se3::rotation_distance(T, scene.pair.T_true)) * 180.0 / M_PI;
  }
  state.counters["iterations"] = report.iterations;
  state.counters["error_deg"] = deg;
}

template <typename Metric>
void BM_Normals(benchmark::State& state) {
  const Scene& scene = blob_scene(int(state.range(0)));
  geometry::KdTree<S> tree(geometry::make_view(scene.pair.target.points));
  std::vector<Vector3<S>> normals;
  std::vector<Matrix3<S>> covariances;
  for (auto _ : state) {
    if constexpr (Metric::kNeedsCovariances)
      geometry::estimate_covariances(geometry::make_view(scene.pair.target.points), tree, 10, covariances);
    else
      geometry::estimate_normals(geometry::make_view(scene.pair.target.points), tree, 10, Vector3<S>::Zero(), normals);
    benchmark::ClobberMemory();
  }
}

void BM_KdTreeBuild(benchmark::State& state) {
  const Scene& scene = blob_scene(int(state.range(0)));
  for (auto _ : state) {
    geometry::KdTree<S> tree(geometry::make_view(scene.pair.target.points));
    benchmark::DoNotOptimize(tree.size());
  }
}

using Cam = camera::Camera<camera::Pinhole<S>>;
struct DepthScene {
  Cam cam{camera::Pinhole<S>(S(525), S(525), S(319.5), S(239.5), 640, 480)};
  Cloud<S> source, target;
  Isometry3<S> T_true;
};
const DepthScene& depth_scene() {
  static DepthScene scene = [] {
    DepthScene d;
    Vector6<S> xi;
    xi << S(0.01), S(-0.005), S(0.008), S(0.01), S(-0.015), S(0.005);
    d.T_true = se3::exp(xi);
    d.target = posekit_test::render_scene<S>(d.cam, Isometry3<S>::Identity());
    d.source = posekit_test::render_scene<S>(d.cam, d.T_true.inverse());
    geometry::KdTree<S> tree(geometry::make_view(d.target.points));
    prepare_cloud(d.target, tree, PrepareOptions{});
    return d;
  }();
  return scene;
}

template <typename Association>
void run_depth(benchmark::State& state, Association&& association) {
  const DepthScene& scene = depth_scene();
  Options<S> o;
  o.max_correspondence_distance = S(0.02);
  o.max_iterations = 10;
  o.rotation_tolerance = o.translation_tolerance = o.relative_cost_tolerance = 0;
  o.stall_iterations = 1000;
  Icp<PointToPlane<S>, std::decay_t<Association>> icp(std::forward<Association>(association), o);
  icp.set_target(scene.target.view());
  Report<S> report;
  int iterations = 0;
  for (auto _ : state) {
    Isometry3<S> T = Isometry3<S>::Identity();
    icp.align(scene.source.view(), T, report);
    iterations += report.iterations + 1;
    benchmark::DoNotOptimize(T);
  }
  state.counters["per_iteration"] = benchmark::Counter(double(iterations), benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.counters["valid_points"] = double(scene.source.view().points.count_valid());
}

/// Seed paper S0 (Garrett et al. 2014), Table 1: a 3779-vertex model, 10 ICP iterations,
/// 949 ms there. Here: 3779 model points (an even subset of the moved view) against a 640x480
/// depth map with normals, projective association as S0 and KinectFusion, 10 point-to-plane
/// Gauss-Newton iterations (+ the final evaluation pass).
void BM_S0_Table1_3779Points(benchmark::State& state) {
  const DepthScene& scene = depth_scene();
  static Cloud<S> model = [&] {
    Cloud<S> valid, m;
    for (const auto& p : scene.source.points)
      if (p.allFinite()) valid.points.push_back(p);
    // Every k-th valid point in image order: spatially coherent, as a mesh's vertex order is.
    const double step = double(valid.points.size()) / 3779.0;
    for (int i = 0; i < 3779; ++i) m.points.push_back(valid.points[std::size_t(i * step)]);
    return m;
  }();
  Options<S> o;
  o.max_correspondence_distance = S(0.02);
  o.max_iterations = 10;
  o.rotation_tolerance = o.translation_tolerance = o.relative_cost_tolerance = 0;
  o.stall_iterations = 1000;
  Icp<PointToPlane<S>, ProjectiveAssociation<Cam>> icp(ProjectiveAssociation<Cam>(scene.cam), o);
  icp.set_target(scene.target.view());
  Report<S> report;
  double deg = 0, mm = 0;
  for (auto _ : state) {
    Isometry3<S> T = Isometry3<S>::Identity();
    icp.align(model.view(), T, report);
    deg = double(se3::rotation_distance(T, scene.T_true)) * 180.0 / M_PI;
    mm = double(se3::translation_distance(T, scene.T_true)) * 1000.0;
  }
  state.counters["iterations"] = report.iterations;
  state.counters["error_deg"] = deg;
  state.counters["error_mm"] = mm;
}

void BM_Projective640x480(benchmark::State& state) { run_depth(state, ProjectiveAssociation<Cam>(depth_scene().cam)); }
void BM_KdTree640x480(benchmark::State& state) { run_depth(state, KdTreeAssociation<S>()); }

}  // namespace

BENCHMARK_TEMPLATE(BM_IcpIteration, PointToPoint<S>)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_IcpIteration, PointToPlane<S>)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_IcpIteration, Symmetric<S>)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_IcpIteration, Gicp<S>)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_IcpConverge, PointToPoint<S>, ClosedForm<S>)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_IcpConverge, PointToPoint<S>)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_IcpConverge, PointToPlane<S>)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_IcpConverge, Symmetric<S>)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_IcpConverge, Gicp<S>)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Projective640x480)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_KdTree640x480)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_S0_Table1_3779Points)->Unit(benchmark::kMicrosecond);
BENCHMARK_TEMPLATE(BM_Normals, PointToPlane<S>)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_Normals, Gicp<S>)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_KdTreeBuild)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
