// Depth tracking per frame at 640x480, one thread, and its stages: the bilateral filter (whole
// image and the tracker's region of interest), the live pyramid, the model render (the
// synthetic bracket, and the 15k-triangle dragon of ../shared/data when present), and the
// whole DepthTracker frame (filter + pyramid + render + ICP). ICP's share is the frame minus
// the other stages. Run with OMP_NUM_THREADS=1.
#include <posekit/depth/maps.hpp>
#include <posekit/depth/synthetic.hpp>
#include <posekit/depth/tracker.hpp>

#include "../examples/io/mesh_io.hpp"

#include <benchmark/benchmark.h>

#include <string>

namespace {

using S = float;
using Camera = posekit::camera::PinholeCamera<S>;

/// Frame k of the default synthetic sequence, and the tracker's region of interest for it.
struct Scene {
  posekit::depth::SyntheticSequence<S> sequence;
  posekit::Image<S> depth;
  posekit::Isometry3<S> T_gt, T_previous;
  posekit::PixelBox roi;
  explicit Scene(int k = 50) {
    sequence.frame(k, depth, T_gt);
    T_previous = sequence.pose(k - 1);
    posekit::render::Renderer<S> r;
    posekit::render::RenderMaps<S> maps;
    r.render(sequence.model().view(), sequence.camera().projection(), T_previous, maps);
    roi = maps.bounds.dilated(posekit::depth::TrackerOptions<S>().roi_margin, depth.width(), depth.height());
  }
};

void BM_Bilateral_Whole(benchmark::State& state) {
  Scene scene;
  posekit::Image<S> out;
  for (auto _ : state) {
    posekit::depth::bilateral_filter<S>(scene.depth.view(), out, {});
    benchmark::DoNotOptimize(out.data());
  }
}
BENCHMARK(BM_Bilateral_Whole)->Unit(benchmark::kMillisecond);

void BM_Bilateral_Roi(benchmark::State& state) {
  Scene scene;
  posekit::Image<S> out;
  for (auto _ : state) {
    posekit::depth::bilateral_filter<S>(scene.depth.view(), out, {}, &scene.roi);
    benchmark::DoNotOptimize(out.data());
  }
  state.counters["roi_pixels"] = double(scene.roi.area());
}
BENCHMARK(BM_Bilateral_Roi)->Unit(benchmark::kMillisecond);

/// Downsampling, vertex and normal maps of 3 levels within the region (what follows the filter).
void BM_Pyramid_Roi(benchmark::State& state) {
  Scene scene;
  posekit::Image<S> filtered;
  posekit::depth::bilateral_filter<S>(scene.depth.view(), filtered, {}, &scene.roi);
  const Camera camera = scene.sequence.camera();
  posekit::depth::RayTable<S> rays[3];
  posekit::Image<S> depth[3];
  posekit::Image<posekit::Vector3<S>> vertices[3], normals[3];
  for (int l = 0; l < 3; ++l) rays[l].build(posekit::depth::pyramid_camera(camera, l));
  for (auto _ : state) {
    posekit::PixelBox roi = scene.roi;
    for (int l = 0; l < 3; ++l) {
      const int w = rays[l].width(), h = rays[l].height();
      if (l > 0) {
        roi = roi.halved(w, h).dilated(1, w, h);
        posekit::depth::downsample_depth<S>((l == 1 ? filtered : depth[l - 1]).view(), depth[l], S(0.03), &roi);
      }
      posekit::depth::vertex_map<S>((l == 0 ? filtered : depth[l]).view(), rays[l], vertices[l], &roi);
      posekit::depth::normal_map<S>(vertices[l].view(), normals[l], {}, &roi);
    }
    benchmark::DoNotOptimize(normals[2].data());
  }
}
BENCHMARK(BM_Pyramid_Roi)->Unit(benchmark::kMillisecond);

/// The model at its predicted pose at levels 0, 1 and 2 (what the tracker renders per frame).
void BM_Render_Bracket_3Levels(benchmark::State& state) {
  Scene scene;
  const Camera camera = scene.sequence.camera();
  posekit::render::Renderer<S> renderer;
  posekit::render::RenderMaps<S> maps[3];
  for (auto _ : state)
    for (int l = 0; l < 3; ++l)
      renderer.render(scene.sequence.model().view(), posekit::depth::pyramid_camera(camera, l).projection(), scene.T_previous,
                      maps[l]);
  state.counters["triangles"] = double(scene.sequence.model().triangles.size());
  state.counters["pixels_l0"] = double(maps[0].covered);
}
BENCHMARK(BM_Render_Bracket_3Levels)->Unit(benchmark::kMillisecond);

/// The 14,897-triangle Stanford dragon of visp_rbt_rgbd_sequence, 640x480, at its frame-0 pose.
void BM_Render_Dragon_640x480(benchmark::State& state) {
  const std::string path = std::string(POSEKIT_SHARED_DATA) + "/visp_rbt_rgbd_sequence/models/dragon/dragon.obj";
  posekit::render::Mesh<S> dragon;
  std::string error;
  if (!posekit_examples::read_obj(path, dragon, error)) {
    state.SkipWithError(("skipped: " + error + " (../shared/data absent?)").c_str());
    return;
  }
  posekit::Isometry3<S> T = posekit::Isometry3<S>::Identity();  // ~0.35 m ahead, seen from its side
  T.linear() = Eigen::AngleAxis<S>(S(-1.5708), posekit::Vector3<S>::UnitX()).toRotationMatrix();
  T.translation() = posekit::Vector3<S>(0, 0, S(0.35));
  const Camera camera(posekit::camera::Pinhole<S>(S(607.18), S(607.23), S(321.39), S(241.92), 640, 480));
  posekit::render::Renderer<S> renderer;
  posekit::render::RenderMaps<S> maps;
  for (auto _ : state) renderer.render(dragon.view(), camera.projection(), T, maps);
  state.counters["triangles"] = double(dragon.triangles.size());
  state.counters["pixels"] = double(maps.covered);
}
BENCHMARK(BM_Render_Dragon_640x480)->Unit(benchmark::kMillisecond);

/// One tracked frame: from the previous frame's pose (reset, so no velocity help) to frame 50.
void track_frame(benchmark::State& state, const posekit::depth::TrackerOptions<S>& options) {
  Scene scene;
  posekit::depth::DepthTracker<Camera> tracker(scene.sequence.camera(), options);
  tracker.set_model(scene.sequence.model().view());
  posekit::depth::FrameReport<S> report;
  for (auto _ : state) {
    tracker.reset(scene.T_previous);
    tracker.track(scene.depth.view(), report);
  }
  state.counters["iterations"] = report.iterations;
  state.counters["err_deg"] = double(posekit::se3::rotation_distance(report.T_camera_object, scene.T_gt)) * 180 / posekit::kPi;
  state.counters["model_points"] = double(report.model_points);
}

void BM_TrackFrame(benchmark::State& state) { track_frame(state, {}); }
BENCHMARK(BM_TrackFrame)->Unit(benchmark::kMillisecond);

void BM_TrackFrame_WholeImage(benchmark::State& state) {
  posekit::depth::TrackerOptions<S> o;
  o.roi_margin = -1;  // live maps over all 640x480 pixels, as KinectFusion
  track_frame(state, o);
}
BENCHMARK(BM_TrackFrame_WholeImage)->Unit(benchmark::kMillisecond);

void BM_TrackFrame_NoFilter(benchmark::State& state) {
  posekit::depth::TrackerOptions<S> o;
  o.pyramid.filter = false;
  track_frame(state, o);
}
BENCHMARK(BM_TrackFrame_NoFilter)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
