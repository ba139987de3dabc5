// depth/: bilateral filter, vertex and normal maps, depth pyramid, and the frame-to-model
// DepthTracker on the synthetic sequence (convergence, loss and recovery, bad input).
#include "icp_scene.hpp"
#include "support.hpp"

#include <posekit/depth/maps.hpp>
#include <posekit/depth/odometry.hpp>
#include <posekit/depth/synthetic.hpp>
#include <posekit/depth/tracker.hpp>
#include <posekit/icp/icp.hpp>

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

using namespace posekit;
using namespace posekit::depth;
using namespace posekit_test;

namespace {
template <typename S>
camera::PinholeCamera<S> small_camera() {
  return camera::PinholeCamera<S>(camera::Pinhole<S>(S(120), S(120), S(39.5), S(29.5), 80, 60));
}

/// Depth of the plane n . X = d seen through a pinhole camera (Z along each pixel's ray).
template <typename S>
Image<S> plane_depth(const camera::PinholeCamera<S>& cam, const Vector3<S>& n, S d) {
  Image<S> depth(cam.width(), cam.height());
  for (int y = 0; y < cam.height(); ++y)
    for (int x = 0; x < cam.width(); ++x) {
      const Vector3<S> ray((S(x) - cam.projection().cx) / cam.projection().fx, (S(y) - cam.projection().cy) / cam.projection().fy,
                           1);
      depth(x, y) = d / n.dot(ray);
    }
  return depth;
}

template <typename S>
S rotation_error_deg(const Isometry3<S>& A, const Isometry3<S>& B) {
  return S(se3::rotation_distance(A, B) * S(180 / kPi));
}
}  // namespace

TEMPLATE_TEST_CASE("bilateral_filter: smooths noise on a surface, keeps a step, ignores invalid pixels", "[depth]", float,
                   double) {
  using S = TestType;
  const int W = 64, H = 48;
  Image<S> depth(W, H);
  std::mt19937 rng(4);
  std::normal_distribution<double> noise(0, 0.002);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) depth(x, y) = S((x < W / 2 ? 0.6 : 0.9) + noise(rng));
  for (int k = 0; k < 200; ++k) depth(int(rng() % W), int(rng() % H)) = (k % 2) ? S(0) : std::numeric_limits<S>::quiet_NaN();
  Image<S> out;
  REQUIRE(bilateral_filter<S>(depth.view(), out, {}));
  double sq_in = 0, sq_out = 0;
  int n = 0;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      if (!valid_depth(depth(x, y))) {
        CHECK(std::isnan(out(x, y)));  // invalid stays invalid
        continue;
      }
      const double truth = x < W / 2 ? 0.6 : 0.9;
      REQUIRE(valid_depth(out(x, y)));
      CHECK(std::abs(out(x, y) - truth) < 0.01);  // never pulled across the 30 cm step
      sq_in += (depth(x, y) - truth) * (depth(x, y) - truth);
      sq_out += (out(x, y) - truth) * (out(x, y) - truth);
      ++n;
    }
  CHECK(std::sqrt(sq_out / n) < 0.5 * std::sqrt(sq_in / n));  // noise at least halved

  // A region: only its pixels are written, and they equal the whole-image result.
  Image<S> part(W, H, S(-1));
  const PixelBox roi{10, 5, 40, 30};
  REQUIRE(bilateral_filter<S>(depth.view(), part, {}, &roi));
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      if (!roi.contains(x, y))
        CHECK(part(x, y) == S(-1));
      else if (valid_depth(depth(x, y)))
        CHECK(part(x, y) == out(x, y));
    }
}

TEMPLATE_TEST_CASE("vertex_map and normal_map: a plane through a distorted camera", "[depth]", float, double) {
  using S = TestType;
  camera::BrownConrady<S> k;
  k.k1 = S(-0.2);
  k.k2 = S(0.05);
  k.p1 = S(0.001);
  const camera::BrownConradyCamera<S> cam(camera::Pinhole<S>(S(120), S(118), S(40.2), S(29.7), 80, 60), k);
  const Vector3<S> n = Vector3<S>(S(0.2), S(-0.1), S(-1)).normalized();  // faces the camera
  const S d = S(-0.8);                                                   // n . X = d
  RayTable<S> rays;
  REQUIRE(rays.build(cam));
  // Depth of the plane at each (distorted) pixel, from the camera's own ray.
  Image<S> depth(cam.width(), cam.height());
  for (int y = 0; y < cam.height(); ++y)
    for (int x = 0; x < cam.width(); ++x) {
      Vector3<S> ray = Vector3<S>::Zero();
      REQUIRE(cam.ray(Vector2<S>(S(x), S(y)), ray));
      depth(x, y) = d / n.dot(ray);
    }
  depth(10, 10) = 0;  // a hole
  Image<Vector3<S>> V, N;
  REQUIRE(vertex_map<S>(depth.view(), rays, V));
  REQUIRE(normal_map<S>(V.view(), N, {}));
  for (int y = 0; y < cam.height(); ++y)
    for (int x = 0; x < cam.width(); ++x) {
      if (x == 10 && y == 10) {
        CHECK(std::isnan(V(x, y).z()));
        CHECK(std::isnan(N(x, y).z()));
        continue;
      }
      // The vertex projects back to its pixel and lies on the plane.
      Vector2<S> pixel = Vector2<S>::Zero();
      REQUIRE(cam.project(V(x, y), pixel));
      CHECK((pixel - Vector2<S>(S(x), S(y))).norm() < S(std::is_same_v<S, float> ? 5e-3 : 1e-6));  // iterative undistortion
      CHECK(std::abs(n.dot(V(x, y)) - d) < S(1e-4));
      REQUIRE(all_finite(N(x, y)));
      CHECK((N(x, y) - n).norm() < S(2e-3));  // the hole's neighbours use one-sided differences
    }
}

TEMPLATE_TEST_CASE("normal_map: invalid across a depth discontinuity", "[depth]", float, double) {
  using S = TestType;
  const auto cam = small_camera<S>();
  Image<S> depth = plane_depth<S>(cam, Vector3<S>(0, 0, -1), S(-0.5));
  for (int y = 0; y < cam.height(); ++y)
    for (int x = 40; x < cam.width(); ++x) depth(x, y) = S(1.0);
  depth(20, 20) = 0;
  depth(21, 20) = 0;  // a horizontal pair of holes: pixel (22, 20) keeps its right neighbour
  RayTable<S> rays;
  REQUIRE(rays.build(cam));
  Image<Vector3<S>> V, N;
  REQUIRE(vertex_map<S>(depth.view(), rays, V));
  REQUIRE(normal_map<S>(V.view(), N, {}));
  for (int y = 0; y < cam.height(); ++y) {
    CHECK((N(39, y) - Vector3<S>(0, 0, -1)).norm() < S(1e-4));  // one-sided, away from the step
    CHECK((N(40, y) - Vector3<S>(0, 0, -1)).norm() < S(1e-4));
  }
  // An isolated valid pixel between holes and a step has no valid neighbour in x: invalid.
  depth(60, 30) = S(0.5);
  depth(59, 30) = 0;
  depth(61, 30) = 0;
  REQUIRE(vertex_map<S>(depth.view(), rays, V));
  REQUIRE(normal_map<S>(V.view(), N, {}));
  CHECK(std::isnan(N(60, 30).x()));
}

TEMPLATE_TEST_CASE("downsample_depth and pyramid_camera: half resolution without mixing surfaces", "[depth]", float, double) {
  using S = TestType;
  Image<S> depth(4, 2);
  const S values[8] = {S(1.0), S(1.02), S(0.5), S(0.0), S(1.04), S(1.5), S(0.52), std::numeric_limits<S>::quiet_NaN()};
  for (int i = 0; i < 8; ++i) depth(i % 4, i / 4) = values[i];
  Image<S> half;
  REQUIRE(downsample_depth<S>(depth.view(), half, S(0.05)));
  REQUIRE(half.width() == 2);
  REQUIRE(half.height() == 1);
  CHECK(half(0, 0) == Approx((1.0 + 1.02 + 1.04) / 3).epsilon(1e-6));  // 1.5 is another surface
  CHECK(half(1, 0) == Approx((0.5 + 0.52) / 2).epsilon(1e-6));         // the 0 and the NaN are holes
  Image<S> tiny(1, 1, S(1));
  CHECK(downsample_depth<S>(tiny.view(), half, S(0.05)).code() == StatusCode::InvalidArgument);

  // The level-l camera projects a point to (pixel_0 + 0.5) / 2^l - 0.5.
  const auto cam = small_camera<S>();
  const Vector3<S> X(S(0.05), S(-0.03), S(0.7));
  Vector2<S> p0 = Vector2<S>::Zero();
  REQUIRE(cam.project(X, p0));
  for (int level = 1; level <= 2; ++level) {
    const auto c = pyramid_camera(cam, level);
    CHECK(c.width() == cam.width() >> level);
    Vector2<S> p = Vector2<S>::Zero();
    REQUIRE(c.project(X, p));
    const S s = S(1 << level);
    CHECK((p - ((p0.array() + S(0.5)) / s - S(0.5)).matrix()).norm() < S(1e-4));
  }
}

TEST_CASE("depth maps: bad input gives a Status", "[depth]") {
  using S = float;
  Image<S> out;
  CHECK(bilateral_filter<S>(ImageView<const S>(), out, {}).code() == StatusCode::EmptyInput);
  Image<S> depth(8, 8, S(1));
  BilateralOptions<S> bad;
  bad.sigma_depth = 0;
  CHECK(bilateral_filter<S>(depth.view(), out, bad).code() == StatusCode::InvalidArgument);
  bad = {};
  bad.radius = 40;
  CHECK(bilateral_filter<S>(depth.view(), out, bad).code() == StatusCode::InvalidArgument);
  RayTable<S> rays;
  REQUIRE(rays.build(small_camera<S>()));
  Image<Vector3<S>> V;
  CHECK(vertex_map<S>(depth.view(), rays, V).code() == StatusCode::SizeMismatch);
  camera::PinholeCamera<S> broken(camera::Pinhole<S>(0, 1, 0, 0, 8, 8));
  CHECK(rays.build(broken).code() == StatusCode::InvalidArgument);
}

// ---- the tracker ------------------------------------------------------------------------

TEST_CASE("align_level keeps a pyramid level's fit only when it holds min_fitness of the points", "[depth][tracker]") {
  using S = float;
  std::mt19937 rng(11);
  Isometry3<S> T_true = Isometry3<S>::Identity();
  T_true.linear() = Eigen::AngleAxis<S>(S(0.05), Vector3<S>(1, 2, -1).normalized()).toRotationMatrix();
  T_true.translation() = Vector3<S>(S(0.004), S(-0.003), S(0.002));
  posekit_test::BlobPair<S> pair = posekit_test::make_blob_pair<S>(rng, T_true);
  const std::vector<Vector3<S>> normals(pair.source.points.size(), Vector3<S>::UnitZ());  // unused by point-to-point
  typename icp::KdTreeAssociation<S>::Options association;
  association.max_distance = S(0.05);
  icp::Icp<icp::PointToPoint<S>, icp::KdTreeAssociation<S>> level((icp::KdTreeAssociation<S>(association)));
  REQUIRE(level.set_target(pair.target.view()));
  icp::Report<S> report;
  int iterations = 0;
  // A fit that keeps fewer inliers than asked for leaves T where it was.
  Isometry3<S> T = Isometry3<S>::Identity();
  CHECK_FALSE(depth::detail::align_level(level, pair.source.points, normals, T, report, iterations, S(1.01)));
  CHECK(report.usable());
  CHECK(T.isApprox(Isometry3<S>::Identity()));
  CHECK(iterations > 0);
  // The same fit with no demand on it is kept.
  CHECK(depth::detail::align_level(level, pair.source.points, normals, T, report, iterations, S(0)));
  CHECK(report.fitness > S(0.9));
  CHECK(rotation_error_deg(T, T_true) < S(1));  // from 2.9 deg (point-to-point between independent samples)
}

TEMPLATE_TEST_CASE("DepthTracker follows the synthetic part through noise, dropouts and an occluder", "[depth][tracker]", float,
                   double) {
  using S = TestType;
  typename SyntheticSequence<S>::Options so;
  so.frames = 36;  // up to ~5 degrees per frame; the occluder crosses the part in frames 12-24
  SyntheticSequence<S> seq(so);
  DepthTracker<camera::PinholeCamera<S>> tracker(seq.camera());
  REQUIRE(tracker.status());
  REQUIRE(tracker.set_model(seq.model().view()));
  // Start 4 degrees and 1.5 cm away from the truth.
  Isometry3<S> T0 = seq.pose(0);
  T0.linear() = Eigen::AngleAxis<S>(S(4 * kPi / 180), Vector3<S>(1, -2, 1).normalized()).toRotationMatrix() * T0.linear();
  T0.translation() += Vector3<S>(S(0.01), S(-0.01), S(0.005));
  REQUIRE(tracker.reset(T0));
  Image<S> depth;
  FrameReport<S> report;
  std::vector<double> rot, trans;
  int occluded_frames = 0;
  for (int k = 0; k < so.frames; ++k) {
    Isometry3<S> T_gt;
    REQUIRE(seq.frame(k, depth, T_gt));
    REQUIRE(tracker.track(depth.view(), report));
    CHECK(report.state == TrackingState::Tracking);
    rot.push_back(double(rotation_error_deg(report.T_camera_object, T_gt)));
    const Vector3<S> centre = T_gt * Vector3<S>(0, 0, S(0.03));
    trans.push_back(double((report.T_camera_object * seq.pose(k).inverse() * centre - centre).norm()));
    std::size_t bar = 0;
    for (int y = 0; y < depth.height(); ++y)
      for (int x = 0; x < depth.width(); ++x) bar += seq.last_render().face(x, y) >= SyntheticSequence<S>::kBarFaces;
    occluded_frames += bar > 0;
  }
  CHECK(occluded_frames >= 6);  // the occluder is really there
  std::sort(rot.begin(), rot.end());
  std::sort(trans.begin(), trans.end());
  CAPTURE(rot.back(), trans.back());
  CHECK(rot[rot.size() * 9 / 10] < 0.5);        // degrees, 90th percentile
  CHECK(trans[trans.size() * 9 / 10] < 0.002);  // metres
  CHECK(rot.back() < 1.5);                      // a near-frontal view of the plate (conditioning ~0.04) is the worst frame
}

TEST_CASE("DepthTracker says Lost when the part is gone, keeps the last good pose, and recovers", "[depth][tracker]") {
  using S = float;
  typename SyntheticSequence<S>::Options so;
  so.frames = 60;
  so.occluder = false;
  SyntheticSequence<S> seq(so);
  DepthTracker<camera::PinholeCamera<S>> tracker(seq.camera());
  REQUIRE(tracker.set_model(seq.model().view()));
  REQUIRE(tracker.reset(seq.pose(0)));
  Image<S> depth;
  Isometry3<S> T_gt;
  FrameReport<S> report;
  for (int k = 0; k < 3; ++k) {
    REQUIRE(seq.frame(k, depth, T_gt));
    REQUIRE(tracker.track(depth.view(), report));
    REQUIRE(report.state == TrackingState::Tracking);
  }
  const Isometry3<S> last_good = tracker.pose();
  // The part leaves: only the wall remains (the sequence without its part).
  Image<S> wall(depth.width(), depth.height(), S(0.9));
  for (int k = 0; k < 3; ++k) {
    REQUIRE(tracker.track(wall.view(), report));
    CHECK(report.state == TrackingState::Lost);
    CHECK(tracker.pose().isApprox(last_good));
    CHECK(report.T_camera_object.isApprox(last_good));
  }
  // A flat surface where the part was: fits its face, but not the part.
  Image<S> flat = wall;
  const auto& model_render = tracker.model_render();
  for (int y = 0; y < flat.height(); ++y)
    for (int x = 0; x < flat.width(); ++x)
      if (model_render.face(x, y) >= 0) flat(x, y) = S(0.55);
  REQUIRE(tracker.track(flat.view(), report));
  CHECK(report.state != TrackingState::Tracking);
  // The part returns near where it was lost: tracking resumes.
  REQUIRE(seq.frame(3, depth, T_gt));
  REQUIRE(tracker.track(depth.view(), report));
  CHECK(report.state == TrackingState::Tracking);
  CHECK(rotation_error_deg(report.T_camera_object, T_gt) < S(0.5));
}

TEST_CASE("DepthTracker: bad input gives a named Status and leaves the pose unchanged", "[depth][tracker]") {
  using S = float;
  SyntheticSequence<S> seq;
  DepthTracker<camera::PinholeCamera<S>> tracker(seq.camera());
  Image<S> depth;
  Isometry3<S> T_gt;
  REQUIRE(seq.frame(0, depth, T_gt));
  FrameReport<S> report;
  CHECK(tracker.track(depth.view(), report).code() == StatusCode::InvalidArgument);  // no model
  CHECK(tracker.set_model(render::MeshView<S>{}).code() == StatusCode::EmptyInput);
  REQUIRE(tracker.set_model(seq.model().view()));
  CHECK(tracker.track(depth.view(), report).code() == StatusCode::InvalidArgument);  // no pose
  Isometry3<S> nan_pose = T_gt;
  nan_pose(0, 3) = std::nanf("");
  CHECK(tracker.reset(nan_pose).code() == StatusCode::NonFinite);
  Isometry3<S> behind = T_gt;
  behind.translation().z() = -0.5f;
  CHECK(tracker.reset(behind).code() == StatusCode::BehindCamera);
  REQUIRE(tracker.reset(T_gt));
  Image<S> small(320, 240, S(1));
  CHECK(tracker.track(small.view(), report).code() == StatusCode::SizeMismatch);
  CHECK(report.state == TrackingState::Lost);
  CHECK(tracker.track(ImageView<const S>(), report).code() == StatusCode::EmptyInput);
  CHECK(tracker.track(depth.view(), nan_pose, report).code() == StatusCode::NonFinite);
  CHECK(tracker.pose().isApprox(T_gt));

  TrackerOptions<S> bad;
  bad.pyramid.levels = 7;
  CHECK(DepthTracker<camera::PinholeCamera<S>>(seq.camera(), bad).status().code() == StatusCode::InvalidArgument);
  bad = {};
  bad.gate.min_fitness_tracking = 0.1f;  // below min_fitness_uncertain
  CHECK(DepthTracker<camera::PinholeCamera<S>>(seq.camera(), bad).status().code() == StatusCode::InvalidArgument);
  DepthTracker<camera::PinholeCamera<S>> broken(camera::PinholeCamera<S>(camera::Pinhole<S>(-1, 1, 0, 0, 640, 480)));
  CHECK(broken.status().code() == StatusCode::InvalidArgument);
  CHECK(broken.set_model(seq.model().view()).code() == StatusCode::InvalidArgument);
}

TEST_CASE("identify_models ranks the true model first (S0's object identification)", "[depth][tracker]") {
  using S = float;
  SyntheticSequence<S> seq;
  Image<S> depth;
  Isometry3<S> T_gt;
  REQUIRE(seq.frame(5, depth, T_gt));
  // Candidates: a plain plate of the bracket's footprint, the bracket, a cylinder of its size.
  const render::Mesh<S> plate = render::make_box<S>(Vector3<S>(S(0.12), S(0.08), S(0.02)));
  const render::Mesh<S> cylinder = render::make_cylinder<S>(S(0.05), S(0.06), 32);
  const render::MeshView<S> candidates[3] = {plate.view(), seq.model().view(), cylinder.view()};
  DepthTracker<camera::PinholeCamera<S>> tracker(seq.camera());
  Isometry3<S> start = T_gt;
  start.translation() += Vector3<S>(S(0.005), 0, S(-0.005));
  std::vector<ModelScore<S>> scores;
  REQUIRE(identify_models(tracker, candidates, 3, start, depth.view(), scores));
  REQUIRE(scores.size() == 3);
  CHECK(scores[0].model == 1);
  CHECK(scores[0].state == TrackingState::Tracking);
  CHECK(scores[0].fitness > scores[1].fitness + S(0.1));
  CHECK(rotation_error_deg(scores[0].T_camera_object, T_gt) < S(0.5));
  // The tracker is left on the winner, at its refined pose.
  CHECK(tracker.pose().isApprox(scores[0].T_camera_object));
  CHECK(identify_models(tracker, candidates, 0, start, depth.view(), scores).code() == StatusCode::EmptyInput);
  CHECK(scores.empty());
}

TEST_CASE("FrameToFrameTracker follows a moving camera through a static scene (no model)", "[depth][odometry]") {
  using S = float;
  // The scene: the bracket and a box on a wall, seen by a camera that pans and slides.
  const render::Mesh<S> part = render::make_bracket<S>();
  const render::Mesh<S> box = render::make_box<S>(Vector3<S>(S(0.1), S(0.15), S(0.1)));
  const render::Mesh<S> wall = render::make_box<S>(Vector3<S>(S(4), S(3), S(0.02)));
  auto at = [](const Vector3<S>& axis_angle, const Vector3<S>& t) {
    Isometry3<S> T = Isometry3<S>::Identity();
    T.linear() = so3::exp(axis_angle);
    T.translation() = t;
    return T;
  };
  const Isometry3<S> T_world_part = at(Vector3<S>(S(2.4), 0, 0), Vector3<S>(S(-0.05), 0, S(0.6)));
  const Isometry3<S> T_world_box = at(Vector3<S>(0, S(0.5), 0), Vector3<S>(S(0.15), S(0.05), S(0.7)));
  const Isometry3<S> T_world_wall = at(Vector3<S>::Zero(), Vector3<S>(0, 0, S(1.0)));
  auto T_camera_world = [&](int k) {  // camera k's pose; frame 0 is the world
    return at(Vector3<S>(S(0.004) * S(k), S(-0.006) * S(k), S(0.002) * S(k)),
              Vector3<S>(S(0.003) * S(k), S(-0.002) * S(k), S(0.002) * S(k)));
  };
  const camera::PinholeCamera<S> cam(camera::Pinhole<S>(S(525), S(525), S(319.5), S(239.5), 640, 480));
  render::Renderer<S> renderer;
  render::RenderMaps<S> maps;
  Image<S> depth(640, 480);
  auto frame = [&](int k) {
    const Isometry3<S> T = T_camera_world(k);
    REQUIRE(renderer.render(part.view(), cam.projection(), T * T_world_part, maps));
    render::RenderOptions<S> more;
    more.clear = false;
    REQUIRE(renderer.render(box.view(), cam.projection(), T * T_world_box, maps, more));
    REQUIRE(renderer.render(wall.view(), cam.projection(), T * T_world_wall, maps, more));
    for (int y = 0; y < 480; ++y)
      for (int x = 0; x < 640; ++x) depth(x, y) = std::isnan(maps.depth(x, y)) ? S(0) : maps.depth(x, y);
  };
  FrameToFrameTracker<camera::PinholeCamera<S>> odometry(cam);
  REQUIRE(odometry.status());
  REQUIRE(odometry.reset());
  OdometryReport<S> report;
  frame(0);
  REQUIRE(odometry.track(depth.view(), report));
  CHECK(report.reference_only);
  const int frames = posekit_test::full_or_instrumented(12, 4);
  for (int k = 1; k <= frames; ++k) {
    frame(k);
    REQUIRE(odometry.track(depth.view(), report));
    CHECK(report.state == TrackingState::Tracking);
  }
  // After 12 frames (5.1 deg, 5 cm of motion) the accumulated pose is within 0.2 deg / 2 mm.
  CHECK(rotation_error_deg(report.T_camera_world, T_camera_world(frames)) < S(0.2));
  CHECK((report.T_camera_world.translation() - T_camera_world(frames).translation()).norm() < S(0.002));
  // A blank frame is Lost, and neither the pose nor the reference moves.
  const Isometry3<S> before = odometry.pose();
  Image<S> blank(640, 480, S(0));
  REQUIRE(odometry.track(blank.view(), report));
  CHECK(report.state == TrackingState::Lost);
  CHECK(odometry.pose().isApprox(before));
  frame(frames + 1);
  REQUIRE(odometry.track(depth.view(), report));
  CHECK(report.state == TrackingState::Tracking);
  CHECK(rotation_error_deg(report.T_camera_world, T_camera_world(frames + 1)) < S(0.2));
  // Bad input.
  Image<S> small(320, 240, S(1));
  CHECK(odometry.track(small.view(), report).code() == StatusCode::SizeMismatch);
  CHECK(odometry.pose().isApprox(report.T_camera_world));
}
