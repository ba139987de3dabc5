// The joint RGB-D frame against the single-cue trackers' frames, 640x480, one thread: the
// synthetic bracket (render/mesh.hpp) 45 cm away sliding 2 mm per frame, its grey image
// (edge/synthetic.hpp: flat shading, clutter, noise) and its depth (the render, 1 mm noise),
// tracked by
// - EdgeTracker (edge/tracker.hpp, defaults) on the grey image and DepthTracker
//   (depth/tracker.hpp, defaults) on the depth: today's two trackers, whose frames' sum is
//   the baseline of the joint frame;
// - track::Tracker with EdgeModality + DenseDepth (step 2) and with EdgeModality +
//   ProjectiveDepth, and each modality alone on the skeleton.
// After the runs it prints each joint frame's median time over the sum of the two trackers'.
#include <posekit/depth/dense.hpp>
#include <posekit/depth/projective.hpp>
#include <posekit/depth/tracker.hpp>
#include <posekit/edge/modality.hpp>
#include <posekit/edge/synthetic.hpp>
#include <posekit/edge/tracker.hpp>
#include <posekit/track/tracker.hpp>

#include <benchmark/benchmark.h>

#include <cstdio>
#include <map>
#include <random>
#include <string>
#include <vector>

namespace {

using S = float;
using Camera = posekit::camera::PinholeCamera<S>;
using posekit::Image;
using posekit::ImageView;
using posekit::Isometry3;

struct Scene {
  posekit::camera::Pinhole<S> pinhole{S(600), S(600), S(319.5), S(239.5), 640, 480};
  posekit::render::Mesh<S> mesh = posekit::render::make_bracket<S>();
  std::vector<Image<std::uint8_t>> grey;
  std::vector<Image<S>> depth;
  std::vector<Isometry3<S>> poses;
  Scene() {
    Isometry3<S> T = Isometry3<S>::Identity();
    T.linear() = posekit::so3::exp(posekit::Vector3<S>(S(-2.2), S(0.5), S(0.3)));
    T.translation() = posekit::Vector3<S>(S(-0.01), S(0.01), S(0.45));
    posekit::edge::SceneOptions<S> options;
    posekit::render::Renderer<S> renderer;
    posekit::render::RenderMaps<S> maps;
    std::mt19937 rng(3);
    std::normal_distribution<S> noise(0, S(0.001));
    for (int k = 0; k < 16; ++k) {
      Isometry3<S> Tk = T;
      Tk.translation().x() += S(0.002) * S(k);
      options.seed = unsigned(k + 1);
      grey.emplace_back();
      posekit::edge::render_scene(mesh.view(), pinhole, Tk, options, grey.back());
      renderer.render(mesh.view(), pinhole, Tk, maps);
      depth.emplace_back(640, 480);
      for (int y = 0; y < 480; ++y)
        for (int x = 0; x < 640; ++x) depth.back()(x, y) = std::isfinite(maps.depth(x, y)) ? maps.depth(x, y) + noise(rng) : S(0);
      poses.push_back(Tk);
    }
  }
  posekit::track::RgbdFrame<S> frame(std::size_t k) const {
    posekit::track::RgbdFrame<S> f;
    f.grey = ImageView<const std::uint8_t>(grey[k].view());
    f.depth = ImageView<const S>(depth[k].view());
    return f;
  }
  posekit::Vector3<S> centre() const {
    posekit::Vector3<S> lo = mesh.vertices.front(), hi = lo;
    for (const auto& v : mesh.vertices) {
      lo = lo.cwiseMin(v);
      hi = hi.cwiseMax(v);
    }
    return (lo + hi) / 2;
  }
};

const Scene& scene() {
  static const Scene s;
  return s;
}

/// Tracks the 16 frames over and over (a reset at each wrap, within the timing: one per 16).
template <typename Track, typename Reset>
void loop(benchmark::State& state, Track&& track, Reset&& reset) {
  const Scene& sc = scene();
  reset(sc.poses[0]);
  std::size_t k = 0, frames = 0, tracked = 0;
  for (auto _ : state) {
    tracked += track(k) ? 1 : 0;
    ++frames;
    if (++k == sc.poses.size()) {
      k = 0;
      reset(sc.poses[0]);
    }
  }
  state.counters["tracking"] = double(tracked) / double(frames);
}

void BM_EdgeTracker(benchmark::State& state) {
  const Scene& sc = scene();
  posekit::edge::EdgeTracker<Camera> tracker{Camera(sc.pinhole)};
  tracker.set_model(sc.mesh.view());
  posekit::edge::EdgeFrameReport<S> report;
  loop(
      state,
      [&](std::size_t k) {
        tracker.track(ImageView<const std::uint8_t>(sc.grey[k].view()), report);
        return report.state == posekit::TrackingState::Tracking;
      },
      [&](const Isometry3<S>& T) { tracker.reset(T); });
}

void BM_DepthTracker(benchmark::State& state) {
  const Scene& sc = scene();
  posekit::depth::DepthTracker<Camera> tracker{Camera(sc.pinhole)};
  tracker.set_model(sc.mesh.view());
  posekit::depth::FrameReport<S> report;
  loop(
      state,
      [&](std::size_t k) {
        tracker.track(ImageView<const S>(sc.depth[k].view()), report);
        return report.state == posekit::TrackingState::Tracking;
      },
      [&](const Isometry3<S>& T) { tracker.reset(T); });
}

template <typename... Modalities>
void run_skeleton(benchmark::State& state, Modalities... modalities) {
  const Scene& sc = scene();
  posekit::track::Tracker<posekit::track::ConstantVelocity<S>, Modalities...> tracker(std::make_tuple(modalities...));
  tracker.set_pivot(sc.centre());
  typename decltype(tracker)::Report report;
  loop(
      state,
      [&](std::size_t k) {
        tracker.track(sc.frame(k), report);
        return report.state == posekit::TrackingState::Tracking;
      },
      [&](const Isometry3<S>& T) { tracker.reset(T); });
}

posekit::edge::EdgeModality<Camera> edges() {
  posekit::edge::EdgeModality<Camera> m{Camera(scene().pinhole)};
  m.set_model(scene().mesh.view());
  return m;
}
posekit::depth::DenseDepth<Camera> dense() {
  posekit::depth::DenseDepth<Camera> m{Camera(scene().pinhole)};
  m.set_model(scene().mesh.view());
  return m;
}
posekit::depth::ProjectiveDepth<Camera> projective() {
  posekit::depth::ProjectiveDepth<Camera> m{Camera(scene().pinhole)};
  m.set_model(scene().mesh.view());
  return m;
}

void BM_Skeleton_Edges(benchmark::State& state) { run_skeleton(state, edges()); }
void BM_Skeleton_Dense(benchmark::State& state) { run_skeleton(state, dense()); }
void BM_Skeleton_Projective(benchmark::State& state) { run_skeleton(state, projective()); }
void BM_Joint_EdgesDense(benchmark::State& state) { run_skeleton(state, edges(), dense()); }
void BM_Joint_EdgesProjective(benchmark::State& state) { run_skeleton(state, edges(), projective()); }

/// Keeps each benchmark's median real time (ms) for the ratios printed at the end.
class Reporter : public benchmark::ConsoleReporter {
 public:
  std::map<std::string, double> median_ms;

 private:
  std::map<std::string, bool> medians_;

 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& run : runs) {
      const std::string& name = run.run_name.function_name;
      if (run.run_type == Run::RT_Aggregate ? run.aggregate_name == "median" : !medians_.count(name))
        median_ms[name] = run.GetAdjustedRealTime();  // milliseconds: every benchmark's unit
      if (run.run_type == Run::RT_Aggregate) medians_[name] = true;
    }
    ConsoleReporter::ReportRuns(runs);
  }
};

}  // namespace

BENCHMARK(BM_EdgeTracker)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_DepthTracker)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Skeleton_Edges)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Skeleton_Dense)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Skeleton_Projective)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Joint_EdgesDense)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Joint_EdgesProjective)->Unit(benchmark::kMillisecond);

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  Reporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  const auto& t = reporter.median_ms;
  const auto at = [&](const char* name) {
    const auto it = t.find(name);
    return it == t.end() ? 0.0 : it->second;
  };
  const double baseline = at("BM_EdgeTracker") + at("BM_DepthTracker");
  if (baseline > 0) {
    std::printf("joint frame / (EdgeTracker + DepthTracker frames), medians of this run:\n");
    for (const char* joint : {"BM_Joint_EdgesDense", "BM_Joint_EdgesProjective"})
      if (at(joint) > 0) std::printf("  %-26s %.2f ms / %.2f ms = %.2f\n", joint, at(joint), baseline, at(joint) / baseline);
  }
  return 0;
}
