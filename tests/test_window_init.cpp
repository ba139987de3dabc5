// depth/window_init.hpp: the super-Fibonacci grid on SO(3), the window's segment without its
// support planes, and the 6-DoF pose found from a window alone on the synthetic part (S3).
#include "support.hpp"

#include <posekit/depth/synthetic.hpp>
#include <posekit/depth/window_init.hpp>

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <vector>

using namespace posekit;
using namespace posekit::depth;
using namespace posekit_test;

namespace {
template <typename S>
double init_rotation_deg(const Isometry3<S>& A, const Isometry3<S>& B) {
  return double(so3::angular_distance(A.linear(), B.linear())) * 180 / kPi;
}

/// The model's projected bounding box at T, grown by `margin` pixels.
template <typename S>
PixelBox projected_window(const render::Mesh<S>& mesh, const camera::PinholeCamera<S>& camera, const Isometry3<S>& T,
                          int margin) {
  PixelBox box;
  for (const Vector3<S>& v : mesh.vertices) {
    Vector2<S> pixel;
    if (camera.project(T * v, pixel)) box.add(static_cast<int>(pixel.x()), static_cast<int>(pixel.y()));
  }
  return box.dilated(margin, camera.width(), camera.height());
}

/// The synthetic part (no occluder unless asked), a depth tracker of its camera, an initialiser
/// and a frame's buffers: the setup of the initialiser's tests.
template <typename S>
struct InitScene {
  using Tracker = DepthTracker<camera::PinholeCamera<S>>;
  static typename SyntheticSequence<S>::Options options(bool occluder) {
    typename SyntheticSequence<S>::Options so;
    so.occluder = occluder;
    return so;
  }
  explicit InitScene(bool occluder = false) : seq(options(occluder)), tracker(seq.camera()) {}
  SyntheticSequence<S> seq;
  Tracker tracker;
  WindowInitializer<Tracker> init;
  Image<S> depth;
  Isometry3<S> T_gt;
};
}  // namespace

TEMPLATE_TEST_CASE("super_fibonacci: rotations spread over SO(3), every rotation near a sample", "[depth][init]", float, double) {
  using S = TestType;
  const std::size_t n = 120;
  std::vector<Matrix3<S>> grid;
  for (std::size_t i = 0; i < n; ++i) {
    grid.push_back(so3::super_fibonacci<S>(i, n));
    CHECK((grid.back().transpose() * grid.back() - Matrix3<S>::Identity()).norm() < S(1e-5));
    CHECK(grid.back().determinant() > S(0.9999));
  }
  // Covering: a ball of radius r (rotation angle) holds (r - sin r) / pi of SO(3)'s volume, so
  // 120 samples leave some rotation at least 31 degrees from all of them. The grid's worst is
  // within 1.6x that bound (50 degrees); 120 random rotations leave gaps of 60-70 degrees.
  Random random(7);
  double worst = 0;
  for (int k = 0; k < 2000; ++k) {
    Eigen::Quaterniond q(random.normal(), random.normal(), random.normal(), random.normal());
    const Matrix3<S> R = q.normalized().toRotationMatrix().cast<S>();
    double nearest = kPi;
    for (const Matrix3<S>& G : grid) nearest = std::min(nearest, double(so3::angular_distance(G, R)));
    worst = std::max(worst, nearest);
  }
  CAPTURE(worst * 180 / kPi);
  CHECK(worst < 50 * kPi / 180);
  // Distinct samples: no two within 10 degrees.
  double closest = kPi;
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = i + 1; j < n; ++j) closest = std::min(closest, double(so3::angular_distance(grid[i], grid[j])));
  CHECK(closest > 10 * kPi / 180);
}

TEMPLATE_TEST_CASE("WindowSegmenter: the box on a floor without the floor, nor the wall behind", "[depth][init]", float, double) {
  using S = TestType;
  // A 60 x 40 map (a pinhole of 50 px focal length) of a floor (y = 0.1 m below the camera's axis), a wall at
  // z = 1 m, and a box in the middle, its front face at z = 0.5 m.
  Image<Vector3<S>> vertices(60, 40, Vector3<S>::Zero());
  for (int y = 0; y < 40; ++y)
    for (int x = 0; x < 60; ++x) {
      // The pinhole's ray through the pixel, scaled to z = 1.
      const Vector3<S> ray((S(x) - S(29.5)) / S(50), (S(y) - S(19.5)) / S(50), S(1));
      S z = S(1);                                             // the wall
      if (ray.y() > S(0)) z = std::min(z, S(0.1) / ray.y());  // the floor
      const Vector3<S> p = ray * S(0.5);                      // the box's front face
      if (std::abs(p.x()) < S(0.05) && p.y() > S(-0.05) && p.y() < S(0.1)) z = std::min(z, S(0.5));
      vertices(x, y) = ray * z;
    }
  const PixelBox window{20, 12, 39, 31};  // the box's face spans x 25-34, y 15-29
  WindowSegmenter<S> segmenter;
  WindowSegment<S> segment;
  const Status found = segmenter.segment(vertices, window, segment);
  CAPTURE(found.message());
  REQUIRE(found);
  CHECK(segment.planes_removed == 2);
  CHECK(std::abs(segment.centroid.z() - S(0.5)) < S(0.003));
  CHECK(std::abs(segment.centroid.x()) < S(0.005));
  CHECK(segment.box.x0 >= 24);
  CHECK(segment.box.x1 <= 35);
  CHECK(segment.box.y1 <= 30);
  // A window on the wall alone holds nothing off its support planes.
  const WindowSegment<S> before = segment;
  CHECK(segmenter.segment(vertices, PixelBox{2, 1, 12, 6}, segment).code() == StatusCode::TooFewCorrespondences);
  CHECK(segment.centroid == before.centroid);
  CHECK(segmenter.segment(vertices, PixelBox{70, 10, 80, 20}, segment).code() == StatusCode::InvalidArgument);
  CHECK(segmenter.segment(vertices, PixelBox{}, segment).code() == StatusCode::InvalidArgument);
  SegmentOptions<S> bad;
  bad.max_gap = S(0);
  CHECK(WindowSegmenter<S>(bad).segment(vertices, window, segment).code() == StatusCode::InvalidArgument);
}

TEMPLATE_TEST_CASE("WindowSegmenter: a floor holding a quarter of the surround is removed, however few samples certify it",
                   "[depth][init]", float, double) {
  using S = TestType;
  // A box (front face at z = 0.8 m) standing on a floor 0.2 m below the camera's axis, with
  // clutter behind it (each pixel at a random depth in 1.0-1.6 m, no plane). The floor holds
  // 24 % of the surround's points: RANSAC's 200 samples find it, but 99 % confidence in it
  // would need 28 %; the segmenter judges a plane by its share (min_plane_share 0.2), so the
  // search is a budget (RansacOptions::refuse_unconverged off) and the floor goes.
  Image<Vector3<S>> vertices(60, 40, Vector3<S>::Zero());
  Random random(3);
  const S floor_y = S(0.2);
  for (int y = 0; y < 40; ++y)
    for (int x = 0; x < 60; ++x) {
      const Vector3<S> ray((S(x) - S(29.5)) / S(50), (S(y) - S(19.5)) / S(50), S(1));
      S z = S(1) + S(0.6) * S(random.uniform());
      if (ray.y() > S(0)) z = std::min(z, floor_y / ray.y());
      const Vector3<S> p = ray * S(0.8);
      if (std::abs(p.x()) < S(0.08) && p.y() > S(-0.1) && p.y() < floor_y && z > S(0.8)) z = S(0.8);
      vertices(x, y) = ray * z;
    }
  const PixelBox window{18, 10, 41, 39};  // the face spans x 25-34, y 14 to the floor; the floor in front
  WindowSegmenter<S> segmenter;
  WindowSegment<S> segment;
  REQUIRE(segmenter.segment(vertices, window, segment));
  CHECK(segment.planes_removed == 1);
  CHECK(segment.box.x0 >= 24);  // with the floor kept, the segment is the floor and the face: x 18-41
  CHECK(segment.box.x1 <= 35);
  CHECK(std::abs(segment.centroid.z() - S(0.8)) < S(0.002));

  // The same search with confidence demanded: NotConverged, and the plane left as it was.
  std::vector<Vector3<S>> ring, scratch;
  for (int y = 0; y < 40; ++y)
    for (int x = 6; x < 54; ++x)
      if (!window.contains(x, y)) ring.push_back(vertices(x, y));
  detail::PlaneProblem<S> problem{ring.data(), ring.size(), &scratch};
  solve::RansacOptions<S> options;
  options.threshold = S(0.01);
  options.max_iterations = options.min_iterations = 200;
  options.seed = 1;
  typename detail::PlaneProblem<S>::Hypothesis plane = decltype(plane)::Zero(), untouched = plane;
  solve::RansacSummary<S> summary;
  CHECK(solve::Ransac<detail::PlaneProblem<S>>(options).estimate(problem, plane, summary).code() == StatusCode::NotConverged);
  CHECK(summary.required_iterations > 200);
  CHECK(plane == untouched);
  options.refuse_unconverged = false;
  REQUIRE(solve::Ransac<detail::PlaneProblem<S>>(options).estimate(problem, plane, summary));
  CHECK(summary.inlier_ratio > S(0.2));
  CHECK(summary.inlier_ratio < S(0.28));
  CHECK(std::abs(std::abs(plane(1)) - S(1)) < S(1e-3));     // the floor's normal is the y axis
  CHECK(std::abs(std::abs(plane(3)) - floor_y) < S(1e-3));  // 0.2 m from the camera
}

TEMPLATE_TEST_CASE("WindowInitializer: the synthetic part's pose from its window alone, then tracked", "[depth][init]", float,
                   double) {
  using S = TestType;
  InitScene<S> scene;
  auto& [seq, tracker, init, depth, T_gt] = scene;
  REQUIRE(tracker.set_model(seq.model().view()));
  for (int k : {0, 17, 40, 75}) {
    REQUIRE(seq.frame(k, depth, T_gt));
    // The window as a 2D tracker would give it: the part's box, 10 px loose.
    const PixelBox window = projected_window(seq.model(), seq.camera(), T_gt, 10);
    WindowInitReport<S> report;
    REQUIRE(init.initialise(tracker, depth.view(), window, report));
    CAPTURE(k, report.score, report.segment.points, init_rotation_deg(report.best.T_camera_object, T_gt));
    CHECK(report.finalists >= 1);
    CHECK(init_rotation_deg(tracker.pose(), T_gt) < 2);
    CHECK((tracker.pose().translation() - T_gt.translation()).norm() < S(0.005));
    // The tracker goes on from it.
    REQUIRE(seq.frame(k + 1, depth, T_gt));
    FrameReport<S> frame;
    REQUIRE(tracker.track(depth.view(), frame));
    CHECK(frame.state == TrackingState::Tracking);
    CHECK(init_rotation_deg(frame.T_camera_object, T_gt) < 1);
  }
}

TEST_CASE("WindowInitializer: bad input gives a named Status and leaves the tracker's pose unchanged", "[depth][init]") {
  using S = float;
  InitScene<S> scene(/*occluder=*/true);
  auto& [seq, tracker, init, depth, T_gt] = scene;
  using Tracker = InitScene<S>::Tracker;
  REQUIRE(seq.frame(3, depth, T_gt));
  const PixelBox window = projected_window(seq.model(), seq.camera(), T_gt, 10);
  WindowInitReport<S> report;
  CHECK(init.initialise(tracker, depth.view(), window, report).code() == StatusCode::InvalidArgument);  // no model
  REQUIRE(tracker.set_model(seq.model().view()));
  const Isometry3<S> before = T_gt * Isometry3<S>(Eigen::Translation<S, 3>(S(0.01), 0, 0));
  REQUIRE(tracker.reset(before));
  // A window on the wall: nothing but a support plane.
  CHECK(init.initialise(tracker, depth.view(), PixelBox{5, 5, 60, 60}, report).code() == StatusCode::TooFewCorrespondences);
  CHECK(tracker.pose().isApprox(before));
  // A window off the image, an empty depth image, one of another size.
  CHECK(init.initialise(tracker, depth.view(), PixelBox{700, 10, 800, 90}, report).code() == StatusCode::InvalidArgument);
  Image<S> small(320, 240, S(0.5));
  CHECK(init.initialise(tracker, small.view(), window, report).code() == StatusCode::SizeMismatch);
  // All depth missing: nothing to segment.
  Image<S> blank(depth.width(), depth.height(), S(0));
  CHECK(init.initialise(tracker, blank.view(), window, report).code() == StatusCode::TooFewCorrespondences);
  CHECK(tracker.pose().isApprox(before));
  WindowInitOptions<S> bad;
  bad.coarse_level = 5;
  CHECK(WindowInitializer<Tracker>(bad).initialise(tracker, depth.view(), window, report).code() == StatusCode::InvalidArgument);
  bad = WindowInitOptions<S>();
  bad.rotations = 0;
  CHECK(WindowInitializer<Tracker>(bad).initialise(tracker, depth.view(), window, report).code() == StatusCode::InvalidArgument);
  CHECK(tracker.pose().isApprox(before));
}

TEMPLATE_TEST_CASE("WindowInitializer::initialise_auto: the synthetic part found with no window", "[depth][init]", float,
                   double) {
  using S = TestType;
  InitScene<S> scene;
  auto& [seq, tracker, init, depth, T_gt] = scene;
  using Tracker = typename InitScene<S>::Tracker;
  REQUIRE(tracker.set_model(seq.model().view()));
  for (int k : {0, 40}) {
    REQUIRE(seq.frame(k, depth, T_gt));
    WindowInitReport<S> report;
    PixelBox window;
    int tried = 0;
    const Status found = init.initialise_auto(tracker, depth.view(), report, &window, &tried);
    CAPTURE(k, found.message(), tried, report.score);
    REQUIRE(found);
    CHECK(tried >= 1);
    CHECK(init_rotation_deg(tracker.pose(), T_gt) < 2);
    CHECK((tracker.pose().translation() - T_gt.translation()).norm() < S(0.005));
    // The window it came from holds the part's projection.
    const PixelBox part = projected_window(seq.model(), seq.camera(), T_gt, 0);
    CHECK(window.x0 <= part.x0 + 10);
    CHECK(window.x1 >= part.x1 - 10);
  }
  // Nothing to find: a blank frame, and proposals bounded below anything in view; the tracker's
  // pose stays as it was.
  const Isometry3<S> before = tracker.pose();
  Image<S> blank(depth.width(), depth.height(), S(0));
  WindowInitReport<S> report;
  CHECK(init.initialise_auto(tracker, blank.view(), report).code() == StatusCode::TooFewCorrespondences);
  WindowInitOptions<S> tiny;
  tiny.max_extent = S(0.01);  // nothing in view is this small
  tiny.min_extent = S(0);
  CHECK(WindowInitializer<Tracker>(tiny).initialise_auto(tracker, depth.view(), report).code() ==
        StatusCode::TooFewCorrespondences);
  CHECK(tracker.pose().isApprox(before));
  WindowInitOptions<S> bad;
  bad.max_proposals = 0;
  CHECK(WindowInitializer<Tracker>(bad).initialise_auto(tracker, depth.view(), report).code() == StatusCode::InvalidArgument);
}
