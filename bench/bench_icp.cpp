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
//   BM_S0_Table1_3779Points      seed paper S0's Table 1 case (949 ms there), see below;
//   BM_S0_HandWrittenFloor       its baseline: the same passes as one hand-written loop;
//   BM_S0_VectorisedFloor        and the same passes hand-vectorised across points.
//   BM_Normals/n, BM_KdTreeBuild/n   the preprocessing every metric but point-to-point pays.
//
// Run: OMP_NUM_THREADS=1 build/bench/bench_icp
#include "icp_scene.hpp"
#include "support.hpp"

#include <posekit/icp/icp.hpp>

#include <benchmark/benchmark.h>

#include <algorithm>
#include <array>
#include <limits>
#include <map>
#include <random>
#include <tuple>
#include <vector>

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

/// Exactly 10 iterations (no tolerance, no stall), so every run does the same passes.
void ten_iterations(solve::Options<S>& o) {
  o.max_iterations = 10;
  o.rotation_tolerance = o.translation_tolerance = o.relative_cost_tolerance = 0;
  o.stall_iterations = 0;
}

template <typename Metric>
void BM_IcpIteration(benchmark::State& state) {
  const Scene& scene = blob_scene(int(state.range(0)));
  Icp<Metric, KdTreeAssociation<S>> icp(KdTreeAssociation<S>({S(0.02)}));
  ten_iterations(icp.solver().options());
  icp.set_target(scene.pair.target.view());
  Report<S> report;
  int iterations = 0;
  for (auto _ : state) {
    Isometry3<S> T = scene.start;
    icp.align(scene.pair.source.view(), T, report);
    iterations += report.iterations + 1;  // + the final evaluation pass
    benchmark::DoNotOptimize(T);
  }
  state.counters["per_iteration"] =
      benchmark::Counter(double(iterations), benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

template <typename Metric, typename Solver = solve::GaussNewton<S>>
void BM_IcpConverge(benchmark::State& state) {
  const Scene& scene = blob_scene(int(state.range(0)));
  Icp<Metric, KdTreeAssociation<S>, robust::L2<S>, Solver> icp(KdTreeAssociation<S>({S(0.02)}));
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
  association.options().max_distance = S(0.02);
  Icp<PointToPlane<S>, std::decay_t<Association>> icp(std::forward<Association>(association));
  ten_iterations(icp.solver().options());
  icp.set_target(scene.target.view());
  Report<S> report;
  int iterations = 0;
  for (auto _ : state) {
    Isometry3<S> T = Isometry3<S>::Identity();
    icp.align(scene.source.view(), T, report);
    iterations += report.iterations + 1;
    benchmark::DoNotOptimize(T);
  }
  state.counters["per_iteration"] =
      benchmark::Counter(double(iterations), benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.counters["valid_points"] = double(scene.source.view().points.count_valid());
}

/// 3779 points, every k-th valid point of the moved view in image order: spatially coherent,
/// as a mesh's vertex order is.
const Cloud<S>& s0_model() {
  static const Cloud<S> model = [] {
    Cloud<S> valid, m;
    for (const auto& p : depth_scene().source.points)
      if (p.allFinite()) valid.points.push_back(p);
    const double step = double(valid.points.size()) / 3779.0;
    for (int i = 0; i < 3779; ++i) m.points.push_back(valid.points[std::size_t(i * step)]);
    return m;
  }();
  return model;
}

/// Seed paper S0 (Garrett et al. 2014), Table 1: a 3779-vertex model, 10 ICP iterations,
/// 949 ms there. Here: 3779 model points (an even subset of the moved view) against a 640x480
/// depth map with normals, projective association as S0 and KinectFusion, 10 point-to-plane
/// Gauss-Newton iterations (+ the final evaluation pass).
void BM_S0_Table1_3779Points(benchmark::State& state) {
  const DepthScene& scene = depth_scene();
  const Cloud<S>& model = s0_model();
  Icp<PointToPlane<S>, ProjectiveAssociation<Cam>> icp(ProjectiveAssociation<Cam>(scene.cam, {S(0.02)}));
  ten_iterations(icp.solver().options());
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

/// The floor for the case above: the same 10+1 passes as one hand-written loop with nothing
/// generic in it (project, look up the pixel, point-to-plane row, accumulate; the pixel
/// indices of a pass computed first and the gathers prefetched, which halves its time here).
/// No kernel, rejector, checks or Report. BM_S0_Table1_3779Points / this = the price of the
/// policies: the finiteness and image-bound checks, the kernel's weight and cost, the Report's
/// counts and strided user-memory access (docs/icp.md).
void BM_S0_HandWrittenFloor(benchmark::State& state) {
  const DepthScene& scene = depth_scene();
  const Cloud<S>& model = s0_model();
  const auto& pin = scene.cam.projection();
  const int width = pin.width, height = pin.height;
  const S max_d2 = S(0.02) * S(0.02);
  const std::size_t n = model.points.size();
  std::vector<std::size_t> pixel(n);
  std::vector<Vector3<S>> moved(n);
  constexpr std::size_t kNone = std::numeric_limits<std::size_t>::max();
  double deg = 0;
  for (auto _ : state) {
    Isometry3<S> T = Isometry3<S>::Identity();
    for (int it = 0; it < 11; ++it) {
      Matrix6<S> H = Matrix6<S>::Zero();
      Vector6<S> g = Vector6<S>::Zero();
      const Matrix3<S> R = T.linear();
      const Vector3<S> t = T.translation();
      for (std::size_t i = 0; i < n; ++i) {
        const Vector3<S> p = R * model.points[i] + t;
        moved[i] = p;
        pixel[i] = kNone;
        if (!(p.z() > S(0))) continue;
        const S u = pin.fx * p.x() / p.z() + pin.cx + S(0.5), v = pin.fy * p.y() / p.z() + pin.cy + S(0.5);
        if (u >= S(0) && v >= S(0) && u < S(width) && v < S(height))
          pixel[i] = std::size_t(v) * std::size_t(width) + std::size_t(u);
      }
      for (std::size_t i = 0; i < n; ++i) {
        if (i + 16 < n && pixel[i + 16] != kNone) scene.target.view().prefetch(pixel[i + 16]);
        const std::size_t j = pixel[i];
        if (j == kNone) continue;
        const Vector3<S> q = scene.target.points[j], nq = scene.target.normals[j], p = moved[i];
        if (!((p - q).squaredNorm() < max_d2) || !nq.allFinite()) continue;
        Vector6<S> J;
        J.template head<3>() = nq;
        J.template tail<3>() = Vector3<S>(p.y() * nq.z() - p.z() * nq.y(), p.z() * nq.x() - p.x() * nq.z(),
                                          p.x() * nq.y() - p.y() * nq.x());  // p x n
        H.noalias() += J * J.transpose();
        g.noalias() += J * nq.dot(p - q);
      }
      if (it < 10) T = se3::exp(Vector6<S>(H.ldlt().solve(-g))) * T;
    }
    deg = double(se3::rotation_distance(T, scene.T_true)) * 180.0 / M_PI;
    benchmark::DoNotOptimize(T);
  }
  state.counters["error_deg"] = deg;
}

/// A second floor: the same passes hand-vectorised across points, structure of arrays: move
/// and project all points (one loop the compiler vectorises), gather their pixels' points and
/// normals into rows [J r] (scalar: the gathers), then the 27 sums of H and g as dot products
/// over the rows with 8 partial sums each (vectorised). What posekit's policies would reach if
/// nothing in them were per point; BM_S0_Table1_3779Points / this is their whole price.
void BM_S0_VectorisedFloor(benchmark::State& state) {
  const DepthScene& scene = depth_scene();
  const Cloud<S>& model = s0_model();
  const auto& pin = scene.cam.projection();
  const int width = pin.width;
  const S max_d2 = S(0.02) * S(0.02);
  const std::size_t n = model.points.size();
  std::vector<S> X(n), Y(n), Z(n), px(n), py(n), pz(n);
  std::vector<int> pixel(n);
  std::array<std::vector<S>, 7> rows;  // n_x n_y n_z (p x n)_x (p x n)_y (p x n)_z r
  for (auto& row : rows) row.resize(n + 8);
  for (std::size_t i = 0; i < n; ++i)
    std::tie(X[i], Y[i], Z[i]) = std::make_tuple(model.points[i].x(), model.points[i].y(), model.points[i].z());
  double deg = 0;
  for (auto _ : state) {
    Isometry3<S> T = Isometry3<S>::Identity();
    for (int it = 0; it < 11; ++it) {
      const Matrix3<S> R = T.linear();
      const Vector3<S> t = T.translation();
      const S fx = pin.fx, fy = pin.fy, cx = pin.cx + S(0.5), cy = pin.cy + S(0.5), W = S(pin.width), Hh = S(pin.height);
      for (std::size_t i = 0; i < n; ++i) {
        const S x = R(0, 0) * X[i] + R(0, 1) * Y[i] + R(0, 2) * Z[i] + t.x();
        const S y = R(1, 0) * X[i] + R(1, 1) * Y[i] + R(1, 2) * Z[i] + t.y();
        const S z = R(2, 0) * X[i] + R(2, 1) * Y[i] + R(2, 2) * Z[i] + t.z();
        px[i] = x;
        py[i] = y;
        pz[i] = z;
        const S inv_z = S(1) / z;
        const S u = fx * x * inv_z + cx, v = fy * y * inv_z + cy;
        const bool inside = (z > S(0)) & (u >= S(0)) & (v >= S(0)) & (u < W) & (v < Hh);
        const int ui = int(inside ? u : S(0)), vi = int(inside ? v : S(0));  // converted only inside
        pixel[i] = inside ? vi * width + ui : -1;
      }
      std::size_t m = 0;
      for (std::size_t i = 0; i < n; ++i) {
        if (i + 16 < n && pixel[i + 16] >= 0) scene.target.view().prefetch(std::size_t(pixel[i + 16]));
        if (pixel[i] < 0) continue;
        const Vector3<S> q = scene.target.points[std::size_t(pixel[i])], nq = scene.target.normals[std::size_t(pixel[i])];
        const S dx = px[i] - q.x(), dy = py[i] - q.y(), dz = pz[i] - q.z();
        if (!(dx * dx + dy * dy + dz * dz < max_d2) || !nq.allFinite()) continue;
        rows[0][m] = nq.x();
        rows[1][m] = nq.y();
        rows[2][m] = nq.z();
        rows[3][m] = py[i] * nq.z() - pz[i] * nq.y();
        rows[4][m] = pz[i] * nq.x() - px[i] * nq.z();
        rows[5][m] = px[i] * nq.y() - py[i] * nq.x();
        rows[6][m] = nq.x() * dx + nq.y() * dy + nq.z() * dz;
        ++m;
      }
      for (auto& row : rows) std::fill(row.begin() + std::ptrdiff_t(m), row.begin() + std::ptrdiff_t((m + 7) / 8 * 8), S(0));
      Matrix6<S> H;
      Vector6<S> g;
      for (int a = 0; a < 6; ++a)
        for (int b = a; b < 7; ++b) {
          std::array<S, 8> lane{};
          for (std::size_t k = 0; k < m; k += 8)
            for (std::size_t l = 0; l < 8; ++l) lane[l] += rows[std::size_t(a)][k + l] * rows[std::size_t(b)][k + l];
          S sum = 0;
          for (S x : lane) sum += x;
          if (b < 6)
            H(a, b) = H(b, a) = sum;
          else
            g(a) = sum;
        }
      if (it < 10) T = se3::exp(Vector6<S>(H.ldlt().solve(-g))) * T;
    }
    deg = double(se3::rotation_distance(T, scene.T_true)) * 180.0 / M_PI;
    benchmark::DoNotOptimize(T);
  }
  state.counters["error_deg"] = deg;
}

void BM_Projective640x480(benchmark::State& state) { run_depth(state, ProjectiveAssociation<Cam>(depth_scene().cam)); }
void BM_KdTree640x480(benchmark::State& state) { run_depth(state, KdTreeAssociation<S>()); }

}  // namespace

BENCHMARK_TEMPLATE(BM_IcpIteration, PointToPoint<S>)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_IcpIteration, PointToPlane<S>)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_IcpIteration, Symmetric<S>)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_IcpIteration, Gicp<S>)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_IcpConverge, PointToPoint<S>)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_IcpConverge, PointToPlane<S>)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_IcpConverge, Symmetric<S>)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_IcpConverge, Gicp<S>)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Projective640x480)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_KdTree640x480)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_S0_Table1_3779Points)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_S0_HandWrittenFloor)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_S0_VectorisedFloor)->Unit(benchmark::kMicrosecond);
BENCHMARK_TEMPLATE(BM_Normals, PointToPlane<S>)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_Normals, Gicp<S>)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_KdTreeBuild)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
