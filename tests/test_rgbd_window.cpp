// track2d/rgbd_window.hpp: support planes found and followed, and a colour window delineated by
// depth on a ray-cast tabletop whose box is partly the floor's colour.
#include "support.hpp"
#include "tabletop_scene.hpp"

#include <posekit/track2d/rgbd_window.hpp>

#include <catch2/catch.hpp>

#include <cmath>

using namespace posekit;
using namespace posekit::track2d;
using posekit_test::TabletopScene;

namespace {
template <typename S>
Image<Vector3<S>> vertex_map(const TabletopScene<S>& scene, const Image<S>& depth) {
  Image<Vector3<S>> map(depth.width(), depth.height(), Vector3<S>::Zero());
  const auto camera = scene.camera();
  for (int y = 0; y < depth.height(); ++y)
    for (int x = 0; x < depth.width(); ++x) {
      Vector3<S> ray = Vector3<S>::Zero();
      if (camera.ray(Vector2<S>(S(x), S(y)), ray)) map(x, y) = ray * depth(x, y);
    }
  return map;
}

/// The scene's frame 0 and the box's silhouette in it.
template <typename S>
struct FirstFrame {
  TabletopScene<S> scene;
  Image<Rgb8> colour;
  Image<S> depth;
  S centroid[2] = {0, 0};
  PixelBox silhouette;
  FirstFrame() { scene.render(0, colour, depth, centroid, &silhouette); }
};
}  // namespace

TEMPLATE_TEST_CASE("SupportPlanes: the floor and the wall found outside the object's window, then followed", "[track2d][rgbd]",
                   float, double) {
  using S = TestType;
  FirstFrame<S> f;
  SupportPlanes<S> planes;
  REQUIRE(planes.find(vertex_map(f.scene, f.depth), f.silhouette.dilated(6, f.depth.width(), f.depth.height())));
  REQUIRE(planes.planes().size() == 2);
  // The floor (most points) first, 0.55 m from the camera, then the wall, 1.4 m; in the camera's
  // frame, pitched down by 0.6 rad, their normals are (0, cos, sin) and (0, -sin, cos), up to sign.
  const S c = std::cos(f.scene.pitch), s = std::sin(f.scene.pitch), cos_1deg = S(0.99985);
  const auto& floor = planes.planes()[0];
  const auto& wall = planes.planes()[1];
  CHECK(std::abs(floor(1) * c + floor(2) * s) > cos_1deg);
  CHECK(std::abs(std::abs(floor(3)) - S(0.55)) < S(0.002));
  CHECK(std::abs(-wall(1) * s + wall(2) * c) > cos_1deg);
  CHECK(std::abs(std::abs(wall(3)) - S(1.4)) < S(0.003));
  // The camera rises 5 mm: follow() finds the floor 0.555 m away, fitted where the floor meets
  // neither the wall nor the box (the rows below the box).
  f.scene.floor_y = S(0.555);
  f.scene.render(1, f.colour, f.depth, f.centroid);
  planes.follow(vertex_map(f.scene, f.depth), PixelBox{0, 150, 319, 239});
  CHECK(std::abs(std::abs(planes.planes()[0](3)) - S(0.555)) < S(0.001));
  const Vector3<S> on_floor = Vector3<S>(0, S(0.555) * c, S(0.555) * s) + Vector3<S>(0, -s, c) * S(0.3);  // 0.3 m along it
  CHECK(planes.on_plane(on_floor) == 0);
  CHECK(planes.on_plane(on_floor * S(0.9)) == -1);
  // Bad options: InvalidArgument, the planes unchanged.
  SupportPlaneOptions<S> bad;
  bad.min_share = 0;
  SupportPlanes<S> refused(bad);
  CHECK(refused.find(vertex_map(f.scene, f.depth), PixelBox{}).code() == StatusCode::InvalidArgument);
  CHECK(refused.planes().empty());
}

TEMPLATE_TEST_CASE("RgbdWindowTracker: the box's silhouette centroid where colour alone is pulled off it", "[track2d][rgbd]",
                   float, double) {
  using S = TestType;
  FirstFrame<S> f;
  const PixelBox start = f.silhouette;
  using Tracker = RgbdWindowTracker<RgbHistogram<4>, S>;
  typename Tracker::Options options;
  options.colour.background_rule = BackgroundWeighting::Contrast;
  options.planes.threshold = S(0.025);  // the floor's band takes the box's lowest 2.5 cm (~10 px)
  Tracker tracker(RgbHistogram<4>{}, options);
  // The hue histogram masks the white floor and base (low saturation): their pixels carry no
  // probability, the red ones pick the surface all the same.
  typename RgbdWindowTracker<ColorHistogram<16>, S>::Options hue_options;
  hue_options.planes = options.planes;
  RgbdWindowTracker<ColorHistogram<16>, S> hue(ColorHistogram<16>{}, hue_options);
  options.max_base_gap = 0;  // the base is not given back
  Tracker baseless(RgbHistogram<4>{}, options);
  ColorTracker<RgbHistogram<4>, S> colour_only(RgbHistogram<4>{}, options.colour);
  REQUIRE(tracker.start(f.scene.camera(), f.colour.view(), f.depth.view(), start));
  REQUIRE(baseless.start(f.scene.camera(), f.colour.view(), f.depth.view(), start));
  REQUIRE(hue.start(f.scene.camera(), f.colour.view(), f.depth.view(), start));
  REQUIRE(colour_only.start(f.colour.view(), start));
  CHECK(tracker.support_planes().planes().size() == 2);
  const auto error = [&](const Window<S>& w) { return std::hypot(double(w.cx - f.centroid[0]), double(w.cy - f.centroid[1])); };
  const int frames = 12;
  double worst = 0, baseless_error = 0, colour_error = 0, hue_worst = 0;
  for (int k = 1; k <= frames; ++k) {
    f.scene.render(k, f.colour, f.depth, f.centroid);
    const RgbdWindowReport<S> r = tracker.track(f.colour.view(), f.depth.view());
    REQUIRE(r.status);
    CAPTURE(k, r.reason);
    CHECK(r.state == TrackingState::Tracking);
    CHECK(r.delineated);
    CHECK(r.support == 0);      // it stands on the floor
    CHECK(r.base_pixels > 0u);  // whose band took its base, given back
    worst = std::max(worst, error(r.window));
    const RgbdWindowReport<S> b = baseless.track(f.colour.view(), f.depth.view());
    CHECK(b.base_pixels == 0u);
    baseless_error += error(b.window) / frames;
    colour_error += error(colour_only.track(f.colour.view()).window) / frames;
    const RgbdWindowReport<S> h = hue.track(f.colour.view(), f.depth.view());
    CHECK(h.delineated);
    hue_worst = std::max(hue_worst, error(h.window));
  }
  CAPTURE(worst, baseless_error, colour_error, hue_worst);
  CHECK(hue_worst < 1.5);
  CHECK(worst < 1.5);           // px, on a 4-px depth grid (level 2)
  CHECK(baseless_error > 1.5);  // the base missing from the bottom
  CHECK(colour_error > 4.0);    // the red part's centroid, above the silhouette's
}

TEMPLATE_TEST_CASE("RgbdWindowTracker: bad input gives a named Status and leaves the tracker unchanged", "[track2d][rgbd]", float,
                   double) {
  using S = TestType;
  FirstFrame<S> f;
  const PixelBox start = f.silhouette;
  using Tracker = RgbdWindowTracker<RgbHistogram<4>, S>;
  Tracker tracker;
  CHECK(tracker.track(f.colour.view(), f.depth.view()).status.code() == StatusCode::InvalidArgument);  // not started
  const Image<S> small(160, 120, S(1));
  CHECK(tracker.start(f.scene.camera(), f.colour.view(), small.view(), start).code() == StatusCode::SizeMismatch);
  CHECK(tracker.start(f.scene.camera(), f.colour.view(), ImageView<const S>{}, start).code() == StatusCode::EmptyInput);
  CHECK(tracker.start(f.scene.camera(), f.colour.view(), f.depth.view(), PixelBox{400, 300, 420, 320}).code() ==
        StatusCode::OutOfImage);  // the window misses the image: the histogram's Status
  typename Tracker::Options bad;
  bad.level = 5;
  CHECK(Tracker(RgbHistogram<4>{}, bad).start(f.scene.camera(), f.colour.view(), f.depth.view(), start).code() ==
        StatusCode::InvalidArgument);
  REQUIRE(tracker.start(f.scene.camera(), f.colour.view(), f.depth.view(), start));
  const Window<S> before = tracker.window();
  const RgbdWindowReport<S> r = tracker.track(f.colour.view(), small.view());
  CHECK(r.status.code() == StatusCode::SizeMismatch);
  CHECK(tracker.window().cx == before.cx);
  CHECK(tracker.colour_tracker().window().cx == before.cx);
  // A depth frame with nothing measured: the colour still tracks, the depth cannot delineate.
  const Image<S> blank(TabletopScene<S>::kWidth, TabletopScene<S>::kHeight, S(0));
  const RgbdWindowReport<S> undelineated = tracker.track(f.colour.view(), blank.view());
  REQUIRE(undelineated.status);
  CHECK(!undelineated.delineated);
  CHECK(undelineated.state == TrackingState::Uncertain);
  CHECK(tracker.state() == TrackingState::Uncertain);
}
