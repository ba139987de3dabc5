// The particle filter's frame with the edge likelihood, 640x480, one thread, against the IRLS
// edge tracker's frame on the same images: the synthetic bracket (render/mesh.hpp) 45 cm away
// sliding 2 mm per frame (edge/synthetic.hpp: flat shading, clutter, noise).
//
// A ParticleTracker frame (filter/particle_tracker.hpp) is timed whole: the likelihood's
// preparation (hidden-edge z-buffer at the mean, control points, the frame's integral image),
// the recursions (propagate, weigh, resample), the Karcher mean and the evidence, for
// particles x samples x recursions. After the runs it prints each one's median time and its
// ratio to the edge tracker's frame.
#include <posekit/edge/synthetic.hpp>
#include <posekit/edge/tracker.hpp>
#include <posekit/filter/edge_likelihood.hpp>
#include <posekit/filter/particle_tracker.hpp>

#include <benchmark/benchmark.h>

#include "bracket_scene.hpp"

#include <cstdio>
#include <map>
#include <string>
#include <vector>

namespace {

using S = float;
using Camera = posekit::camera::Pinhole<S>;
using posekit::Image;
using posekit::ImageView;
using posekit::Isometry3;

using Scene = posekit_bench::BracketScene;
const Scene& scene() { return posekit_bench::bracket_scene(); }

void BM_EdgeTracker(benchmark::State& state) {
  const Scene& sc = scene();
  posekit::edge::EdgeTracker<Camera> tracker{sc.camera};
  tracker.set_model(sc.mesh.view());
  tracker.reset(sc.poses[0]);
  posekit::edge::EdgeFrameReport<S> report;
  std::size_t k = 0;
  for (auto _ : state) {
    tracker.track(ImageView<const std::uint8_t>(sc.frames[k].view()), report);
    if (++k == sc.poses.size()) {
      k = 0;
      tracker.reset(sc.poses[0]);
    }
  }
}

/// Arguments: particles, samples, recursions.
void BM_EdgeParticles(benchmark::State& state) {
  const Scene& sc = scene();
  posekit::filter::ParticleTrackerOptions<S> o;
  o.filter.particles = std::size_t(state.range(0));
  o.anneal.recursions = int(state.range(2));
  o.motion.sigma << S(0.003), S(0.003), S(0.003), S(0.015), S(0.015), S(0.015);
  posekit::filter::ParticleTracker<S> tracker(o);
  posekit::filter::EdgeLikelihoodOptions<S> lo;
  lo.samples = std::size_t(state.range(1));
  lo.points.step = S(2);  // enough control points to keep `samples` of them
  posekit::filter::EdgeLikelihood<Camera> likelihood(sc.camera, lo);
  likelihood.set_model(sc.mesh.view());
  tracker.reset(sc.poses[0]);
  std::size_t k = 0, frames = 0, tracked = 0, samples = 0;
  for (auto _ : state) {
    likelihood.prepare(ImageView<const std::uint8_t>(sc.frames[k].view()), tracker.reference_pose());
    samples += likelihood.samples().size();
    const auto r = tracker.track(likelihood);
    tracked += r.state == posekit::TrackingState::Tracking ? 1 : 0;
    ++frames;
    if (++k == sc.poses.size()) {
      k = 0;
      tracker.reset(sc.poses[0]);
    }
  }
  state.counters["tracking"] = double(tracked) / double(frames);
  state.counters["samples"] = double(samples) / double(frames);
}

/// The likelihood's preparation alone (z-buffer, control points, integral image).
void BM_EdgeLikelihoodPrepare(benchmark::State& state) {
  const Scene& sc = scene();
  posekit::filter::EdgeLikelihood<Camera> likelihood(sc.camera);
  likelihood.set_model(sc.mesh.view());
  std::size_t k = 0;
  for (auto _ : state) {
    likelihood.prepare(ImageView<const std::uint8_t>(sc.frames[k].view()), sc.poses[k]);
    k = (k + 1) % sc.poses.size();
  }
}

/// Keeps each benchmark's median real time (ms) for the ratios printed at the end.
class Reporter : public benchmark::ConsoleReporter {
 public:
  std::map<std::string, double> median_ms;
  std::vector<std::string> order;

  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& run : runs) {
      const std::string name = run.benchmark_name();
      const bool median = run.run_type == Run::RT_Aggregate && run.aggregate_name == "median";
      const std::string key = median ? run.run_name.str() : name;
      if (run.run_type != Run::RT_Aggregate || median) {
        if (!median_ms.count(key)) order.push_back(key);
        if (run.run_type != Run::RT_Aggregate && median_ms.count(key)) continue;
        median_ms[key] = run.GetAdjustedRealTime();
      }
    }
    ConsoleReporter::ReportRuns(runs);
  }
};

}  // namespace

BENCHMARK(BM_EdgeTracker)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_EdgeLikelihoodPrepare)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_EdgeParticles)
    ->ArgNames({"particles", "samples", "recursions"})
    ->Args({150, 200, 1})
    ->Args({1000, 200, 1})
    ->Args({150, 100, 1})
    ->Args({150, 400, 1})
    ->Args({1000, 100, 1})
    ->Args({1000, 400, 1})
    ->Args({3000, 200, 1})
    ->Args({150, 200, 3})
    ->Args({1000, 200, 3})
    ->Unit(benchmark::kMillisecond);

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  Reporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  const auto base = reporter.median_ms.find("BM_EdgeTracker");
  if (base == reporter.median_ms.end() || !(base->second > 0)) return 0;
  std::printf("\nmedian ms per frame, and over the IRLS edge tracker's frame (%.3f ms):\n", base->second);
  for (const std::string& name : reporter.order)
    std::printf("  %-62s %8.3f ms  %6.2fx\n", name.c_str(), reporter.median_ms[name], reporter.median_ms[name] / base->second);
  return 0;
}
