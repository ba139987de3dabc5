// Edge tracking per frame at 640x480, one thread: the synthetic bracket (edge/synthetic.hpp)
// sliding 2 mm per frame, tracked by
// - the default EdgeTracker (multi-hypothesis Tukey, 3 pyramid levels, 2 full-resolution
//   search-and-solve rounds),
// - the budget configuration: one full-resolution search with ~500 control points and
//   3 IRLS iterations (multi-hypothesis Tukey),
// - RAPiD (nearest edge, least squares, one step) as the baseline of the ratios,
// and the stages: the z-buffer render (all maps, and depth only as the tracker draws it),
// control-point sampling, gradient + search.
#include <posekit/edge/synthetic.hpp>
#include <posekit/edge/tracker.hpp>

#include <benchmark/benchmark.h>

#include "bracket_scene.hpp"

#include <vector>

namespace {

using S = float;
using Camera = posekit::camera::Pinhole<S>;
using posekit::Image;
using posekit::ImageView;
using posekit::Isometry3;

using Scene = posekit_bench::BracketScene;
const Scene& scene() { return posekit_bench::bracket_scene(); }

template <typename Tracker>
void run_tracker(benchmark::State& state, const posekit::edge::EdgeTrackerOptions<S>& options) {
  const Scene& sc = scene();
  Tracker tracker(sc.camera, options);
  tracker.set_model(sc.mesh.view());
  tracker.reset(sc.poses[0]);
  posekit::edge::EdgeFrameReport<S> report;
  std::size_t k = 0, points = 0, tracked = 0, frames = 0;
  for (auto _ : state) {
    tracker.track(ImageView<const std::uint8_t>(sc.frames[k].view()), report);
    points += report.points;
    tracked += report.state == posekit::TrackingState::Tracking ? 1 : 0;
    ++frames;
    if (++k == sc.frames.size()) {  // restart the sequence (not timed apart: one reset per 16 frames)
      k = 0;
      tracker.reset(sc.poses[0]);
    }
  }
  state.counters["points"] = double(points) / double(frames);
  state.counters["tracking"] = double(tracked) / double(frames);
}

void BM_EdgeFrame_Rapid(benchmark::State& state) {
  auto options = posekit::edge::rapid_options<S>();
  run_tracker<posekit::edge::EdgeTracker<Camera, posekit::robust::L2<S>>>(state, options);
}
void BM_EdgeFrame_Default(benchmark::State& state) {
  run_tracker<posekit::edge::EdgeTracker<Camera>>(state, posekit::edge::EdgeTrackerOptions<S>());
}
void BM_EdgeFrame_Budget500(benchmark::State& state) {
  posekit::edge::EdgeTrackerOptions<S> options;
  options.levels = 1;
  options.searches = 1;
  options.points.step = S(2.4);  // ~500 control points on the bracket
  options.solver.max_iterations = 3;
  options.irls.max_rounds = 1;
  run_tracker<posekit::edge::EdgeTracker<Camera>>(state, options);
}

/// The stages at full resolution, at the frame-0 pose.
void BM_EdgeStages(benchmark::State& state) {
  const Scene& sc = scene();
  const int stage = int(state.range(0));
  posekit::edge::EdgeModel<S> model;
  model.build(sc.mesh.view());
  posekit::render::Renderer<S> renderer;
  posekit::render::RenderMaps<S> maps;
  posekit::edge::GradientImage<S> gradient;
  std::vector<posekit::edge::ControlPoint<S>> points;
  std::vector<posekit::edge::EdgeMeasurement<S>> found;
  points.reserve(2000);
  found.reserve(2000);
  const ImageView<const std::uint8_t> frame(sc.frames[0].view());
  const Isometry3<S>& T = sc.poses[0];
  posekit::edge::ControlPointOptions<S> cpo;
  posekit::edge::SearchOptions<S> so;
  posekit::render::RenderOptions<S> depth_only;
  depth_only.depth_only = true;
  model.classify(T);
  renderer.render(sc.mesh.view(), sc.camera, T, maps);
  posekit::edge::sample_control_points(model, sc.camera, T, maps, cpo, points);
  for (auto _ : state) {
    if (stage == 0) {
      renderer.render(sc.mesh.view(), sc.camera, T, maps);
    } else if (stage == 3) {
      renderer.render(sc.mesh.view(), sc.camera, T, maps, depth_only);
    } else if (stage == 1) {
      model.classify(T);
      posekit::edge::sample_control_points(model, sc.camera, T, maps, cpo, points);
    } else {
      gradient.reset(frame);
      gradient.ensure(frame, posekit::edge::search_box(points, so.range, 640, 480));
      posekit::edge::search_edges(gradient, points, so, found);
    }
    benchmark::ClobberMemory();
  }
  state.counters["points"] = double(points.size());
}

}  // namespace

BENCHMARK(BM_EdgeFrame_Rapid)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_EdgeFrame_Default)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_EdgeFrame_Budget500)->Unit(benchmark::kMillisecond);
// stage 0: z-buffer render (all maps); 3: depth-only render (what the tracker draws);
// 1: candidate edges + control-point sampling; 2: gradient + search.
BENCHMARK(BM_EdgeStages)->Arg(0)->Arg(3)->Arg(1)->Arg(2)->ArgNames({"stage"})->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
