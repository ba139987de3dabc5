// Steady state allocates nothing: the solvers' iterations, the PnP problem's linearisation and
// scale estimate, the PnP solvers with no guess, kd-tree queries, a second ICP align() of a same-sized source. Counts calls of the global operator new while a flag is set.
#include "icp_scene.hpp"
#include "pnp_scene.hpp"
#include "tabletop_scene.hpp"
#include "two_object_scene.hpp"

#include <posekit/depth/dense.hpp>
#include <posekit/depth/projective.hpp>
#include <posekit/depth/odometry.hpp>
#include <posekit/depth/synthetic.hpp>
#include <posekit/depth/tracker.hpp>
#include <posekit/depth/window_init.hpp>
#include <posekit/edge/modality.hpp>
#include <posekit/filter/color_likelihood.hpp>
#include <posekit/filter/depth_likelihood.hpp>
#include <posekit/filter/edge_likelihood.hpp>
#include <posekit/filter/multi_object.hpp>
#include <posekit/filter/particle_tracker.hpp>
#include <posekit/render/mesh.hpp>
#include <posekit/filter/particle_filter.hpp>
#include <posekit/edge/texture_modality.hpp>
#include <posekit/edge/synthetic.hpp>
#include <posekit/edge/tracker.hpp>
#include <posekit/geometry/kdtree.hpp>
#include <posekit/icp/icp.hpp>
#include <posekit/pose/epnp.hpp>
#include <posekit/pose/pnp.hpp>
#include <posekit/pose/pnp_ransac.hpp>
#include <posekit/pose/sqpnp.hpp>
#include <posekit/solve/gauss_newton.hpp>
#include <posekit/track/tracker.hpp>
#include <posekit/track2d/camshift.hpp>
#include <posekit/track2d/rgbd_window.hpp>

#include <catch2/catch.hpp>

#include <atomic>
#include <cmath>
#include <cstddef>
#include <cstdlib>
#include <new>

namespace {
std::atomic<bool> g_counting{false};
std::atomic<long> g_allocations{0};
}  // namespace

// GCC 12 (-O1, sanitizers) inlines these replacements into library code and then reports
// free() on memory from operator new; every form below pairs malloc/aligned_alloc with free.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

// Every replaceable form, so that each allocation and its release go through malloc/free
// (under AddressSanitizer a partial replacement mixes its new with our free).
namespace {
void* counted_alloc(std::size_t size, std::size_t alignment) noexcept {
  if (g_counting.load()) ++g_allocations;
  if (size == 0) size = 1;
  if (alignment <= alignof(std::max_align_t)) return std::malloc(size);
  return std::aligned_alloc(alignment, (size + alignment - 1) / alignment * alignment);
}
void* counted_alloc_or_throw(std::size_t size, std::size_t alignment) {
  if (void* p = counted_alloc(size, alignment)) return p;
  throw std::bad_alloc();
}
}  // namespace

void* operator new(std::size_t n) { return counted_alloc_or_throw(n, 0); }
void* operator new[](std::size_t n) { return counted_alloc_or_throw(n, 0); }
void* operator new(std::size_t n, std::align_val_t a) { return counted_alloc_or_throw(n, std::size_t(a)); }
void* operator new[](std::size_t n, std::align_val_t a) { return counted_alloc_or_throw(n, std::size_t(a)); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept { return counted_alloc(n, 0); }
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept { return counted_alloc(n, 0); }
void* operator new(std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept { return counted_alloc(n, std::size_t(a)); }
void* operator new[](std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  return counted_alloc(n, std::size_t(a));
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept { std::free(p); }

using namespace posekit;
using namespace posekit_test;

namespace {
template <typename F>
long allocations_in(F&& f) {
  g_allocations = 0;
  g_counting = true;
  f();
  g_counting = false;
  return g_allocations.load();
}
}  // namespace

TEMPLATE_TEST_CASE("solver iterations and PnP linearisation allocate nothing in steady state", "[alloc]", float, double) {
  using S = TestType;
  std::mt19937 rng(51);
  const auto scene = make_pnp_scene<S>(rng, 200, 0.3);
  pose::ReprojectionProblem<camera::PinholeCamera<S>> problem(scene.camera, scene.points.data(), scene.pixels.data(),
                                                              scene.points.size());
  problem.set_scale(S(40));
  solve::LevenbergMarquardt<S> lm;
  solve::GaussNewton<S> gn;
  solve::Summary<S> summary;
  Isometry3<S> T = perturb(rng, scene.T_camera_object, 0.2, 0.02);
  lm.solve(problem, T, summary);  // warm-up: the summary's history gets its capacity

  solve::NormalEquations<S, 6> ne;
  CHECK(allocations_in([&] { problem.linearize(T, ne); }) == 0);
  CHECK(allocations_in([&] { (void)problem.estimate_scale(T); }) == 0);
  Isometry3<S> T2 = perturb(rng, scene.T_camera_object, 0.2, 0.02), T3 = T2;
  CHECK(allocations_in([&] { lm.solve(problem, T2, summary); }) == 0);
  CHECK(summary.iterations > 1);
  CHECK(allocations_in([&] { gn.solve(problem, T3, summary); }) == 0);
  CHECK(summary.iterations > 1);
}

TEMPLATE_TEST_CASE("RANSAC PnP allocates nothing once its problem and buffers exist", "[alloc][ransac]", float, double) {
  using S = TestType;
  std::mt19937 rng(52);
  const auto scene = make_pnp_scene<S>(rng, 200, 0.5);
  pose::PnpRansacProblem<camera::PinholeCamera<S>> problem(scene.camera, scene.points.data(), scene.pixels.data(),
                                                           scene.points.size());
  REQUIRE(problem.validate());
  solve::Ransac<pose::PnpRansacProblem<camera::PinholeCamera<S>>> ransac;
  solve::RansacSummary<S> summary;
  Isometry3<S> T = Isometry3<S>::Identity();
  REQUIRE(ransac.estimate(problem, T, summary));  // the first call sizes the buffers
  const long allocated = allocations_in([&] { ransac.estimate(problem, T, summary); });
  CHECK(allocated == 0);
  CHECK(summary.status);
  CHECK(summary.local_optimizations >= 1);  // the refinement ran inside the counted call
}

TEMPLATE_TEST_CASE("SQPnP and EPnP allocate nothing", "[alloc][sqpnp]", float, double) {
  using S = TestType;
  std::mt19937 rng(53);
  const auto scene = make_pnp_scene<S>(rng, 50, 0.0);
  std::vector<Vector3<S>> y;
  for (const auto& px : scene.pixels) {
    Vector3<S> ray;
    REQUIRE(scene.camera.ray(px, ray));
    y.push_back(ray);
  }
  Isometry3<S> T = Isometry3<S>::Identity();
  pose::SqpnpSummary summary;
  CHECK(allocations_in([&] { REQUIRE(pose::sqpnp(y.data(), scene.points.data(), y.size(), T, &summary)); }) == 0);
  CHECK(summary.iterations >= 1);
  CHECK(allocations_in([&] { REQUIRE(pose::epnp(y.data(), scene.points.data(), y.size(), T)); }) == 0);
}

TEST_CASE("colour tracking allocates nothing after start()", "[alloc][track2d]") {
  using namespace posekit::track2d;
  const auto frame = [](int k) {  // a red disc moving over grey
    Image<Rgb8> im(160, 120, Rgb8{90, 90, 90});
    for (int y = 0; y < 120; ++y)
      for (int x = 0; x < 160; ++x)
        if (std::hypot(x - (50.0 + 2 * k), y - 60.0) < 15) im(x, y) = Rgb8{210, 30, 40};
    return im;
  };
  ColorTracker<ColorHistogram<16>> tracker;
  const Image<Rgb8> first = frame(0), second = frame(1), blank(160, 120, Rgb8{0, 0, 0});
  REQUIRE(tracker.start(first.view(), PixelBox{35, 45, 65, 75}));
  ColorTrackReport<float> report;
  CHECK(allocations_in([&] { report = tracker.track(second.view()); }) == 0);
  CHECK(report.state == TrackingState::Tracking);
  CHECK(allocations_in([&] { report = tracker.track(blank.view()); }) == 0);   // Lost
  CHECK(allocations_in([&] { report = tracker.track(second.view()); }) == 0);  // the whole-frame search
  CHECK(report.searched);
  // The RGB histogram, weighed by the posterior and adapted on every Tracking frame.
  ColorTracker<RgbHistogram<4>>::Options options;
  options.background_rule = BackgroundWeighting::Posterior;
  options.histogram_rate = 0.2f;
  ColorTracker<RgbHistogram<4>> adaptive(RgbHistogram<4>{}, options);
  REQUIRE(adaptive.start(first.view(), PixelBox{35, 45, 65, 75}));
  CHECK(allocations_in([&] { report = adaptive.track(second.view()); }) == 0);
  CHECK(report.state == TrackingState::Tracking);
}

TEST_CASE("the RGB-D window tracker allocates nothing after its first frames", "[alloc][track2d]") {
  using namespace posekit::track2d;
  posekit_test::TabletopScene<float> scene;
  Image<Rgb8> colour;
  Image<float> depth;
  float centroid[2];
  PixelBox silhouette;
  scene.render(0, colour, depth, centroid, &silhouette);
  RgbdWindowTracker<RgbHistogram<4>, float>::Options options;
  options.colour.background_rule = BackgroundWeighting::Contrast;
  options.colour.histogram_rate = 0.2f;
  RgbdWindowTracker<RgbHistogram<4>, float> tracker(RgbHistogram<4>{}, options);
  REQUIRE(tracker.start(scene.camera(), colour.view(), depth.view(), silhouette));
  for (int k = 1; k <= 3; ++k) {  // the surface list and the hull reach their size
    scene.render(k, colour, depth, centroid);
    REQUIRE(tracker.track(colour.view(), depth.view()).delineated);
  }
  for (int k = 4; k <= 6; ++k) {
    scene.render(k, colour, depth, centroid);
    RgbdWindowReport<float> r;
    CHECK(allocations_in([&] { r = tracker.track(colour.view(), depth.view()); }) == 0);
    CHECK(r.delineated);
  }
}

TEST_CASE("kd-tree queries allocate nothing", "[alloc]") {
  std::mt19937 rng(52);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Vector3<float>> cloud(5000);
  for (auto& p : cloud) p = posekit_test::draw3<float>(u, rng);
  const geometry::KdTree<float> tree(geometry::make_view(cloud));
  std::size_t idx[10];
  float d2[10];
  geometry::Neighbor<float> nn;
  int found = 0;
  CHECK(allocations_in([&] {
          for (int i = 0; i < 1000; ++i) {
            const Vector3<float> q = posekit_test::draw3<float>(u, rng);
            found += tree.nearest(q, 0.05f, nn) ? 1 : 0;
            tree.k_nearest(q, 10, idx, d2);
          }
        }) == 0);
  CHECK(found > 0);
}

namespace {
/// A second align() on a source no larger than the first allocates nothing: the driver keeps
/// its pairs, residuals and chunk accumulators, the Report its cost history.
template <typename IcpType, typename S>
void check_icp_steady_state(IcpType& icp, const posekit_test::BlobPair<S>& pair, const Isometry3<S>& start) {
  icp.set_target(pair.target.view());
  icp::Report<S> report;
  Isometry3<S> T = start;
  icp.align(pair.source.view(), T, report);  // warm-up
  REQUIRE(report.usable());
  Isometry3<S> T2 = start;
  CHECK(allocations_in([&] { icp.align(pair.source.view(), T2, report); }) == 0);
  CHECK(report.usable());
  CHECK(report.iterations > 1);
}
}  // namespace

TEMPLATE_TEST_CASE("a second ICP align() allocates nothing", "[alloc][icp]", float, double) {
  using S = TestType;
  std::mt19937 rng(53);
  Vector6<S> xi;
  xi << S(0.01), S(-0.005), S(0.01), S(0.1), S(-0.05), S(0.08);
  auto pair = posekit_test::make_blob_pair<S>(rng, se3::exp(xi), 3000, 2000);
  for (icp::Cloud<S>* c : {&pair.source, &pair.target}) {
    geometry::KdTree<S> tree(geometry::make_view(c->points));
    icp::PrepareOptions o;
    o.covariances = true;
    icp::prepare_cloud(*c, tree, o);
  }
  Vector6<S> d;
  d << S(0.005), S(0), S(0), S(0.05), S(0.03), S(0);
  const Isometry3<S> start = se3::exp(d) * pair.T_true;
  const typename icp::KdTreeAssociation<S>::Options within_2cm{S(0.02), 10};
  SECTION("point-to-plane, Gauss-Newton, trimmed (a quantile scale) with normal-angle rejection") {
    icp::Icp<icp::PointToPlane<S>, icp::KdTreeAssociation<S>, robust::Truncated<S>, solve::GaussNewton<S>,
             icp::NormalAngleRejector>
        icp(icp::KdTreeAssociation<S>(within_2cm), robust::Truncated<S>(S(1)));
    icp.options().schedule.estimate = icp::KernelSchedule<S>::Estimate::Quantile;
    check_icp_steady_state(icp, pair, start);
  }
  SECTION("point-to-plane, Tukey with a MAD scale, annealed") {
    icp::Icp<icp::PointToPlane<S>, icp::KdTreeAssociation<S>, robust::Tukey<S>> icp{icp::KdTreeAssociation<S>(within_2cm)};
    icp.options().schedule.estimate = icp::KernelSchedule<S>::Estimate::Mad;
    icp.options().schedule.min_scale = S(0.0005);
    icp.options().schedule.anneal_factor = S(4);
    icp.options().schedule.anneal_iterations = 5;
    check_icp_steady_state(icp, pair, start);
  }
  SECTION("symmetric, Levenberg-Marquardt") {
    icp::Icp<icp::Symmetric<S>, icp::KdTreeAssociation<S>, robust::Huber<S>, solve::LevenbergMarquardt<S>> icp{
        icp::KdTreeAssociation<S>(within_2cm)};
    check_icp_steady_state(icp, pair, start);
  }
  SECTION("GICP, a kernel chosen at run time") {
    icp::Icp<icp::Gicp<S>, icp::KdTreeAssociation<S>, robust::RuntimeKernel<S>> icp{
        icp::KdTreeAssociation<S>(within_2cm), robust::RuntimeKernel<S>(robust::KernelShape::Cauchy)};
    check_icp_steady_state(icp, pair, start);
  }
  SECTION("point-to-point") {
    icp::Icp<icp::PointToPoint<S>, icp::KdTreeAssociation<S>> icp{icp::KdTreeAssociation<S>(within_2cm)};
    check_icp_steady_state(icp, pair, start);
  }
}

TEST_CASE("rendering and depth tracking allocate nothing after the first frame", "[alloc][depth]") {
  using S = float;
  depth::SyntheticSequence<S>::Options so;
  so.frames = 40;
  depth::SyntheticSequence<S> seq(so);
  std::vector<Image<S>> frames(6);
  Isometry3<S> T_gt;
  for (int k = 0; k < 6; ++k) REQUIRE(seq.frame(12 + k, frames[std::size_t(k)], T_gt));  // the occluder is in view
  render::Renderer<S> renderer;
  render::RenderMaps<S> maps;
  REQUIRE(renderer.render(seq.model().view(), seq.camera().projection(), seq.pose(12), maps));
  CHECK(allocations_in([&] { renderer.render(seq.model().view(), seq.camera().projection(), seq.pose(13), maps); }) == 0);

  depth::DepthTracker<camera::PinholeCamera<S>> tracker(seq.camera());
  REQUIRE(tracker.set_model(seq.model().view()));
  REQUIRE(tracker.reset(seq.pose(12)));
  depth::FrameReport<S> report;
  REQUIRE(tracker.track(frames[0].view(), report));
  for (std::size_t k = 1; k < frames.size(); ++k) {
    CHECK(allocations_in([&] { tracker.track(frames[k].view(), report); }) == 0);
    CHECK(report.state == depth::TrackingState::Tracking);
  }

  // Frame-to-frame odometry over the same frames (the part moves against the wall, so the
  // scene is not rigid; what matters here is that processing them allocates nothing).
  depth::FrameToFrameTracker<camera::PinholeCamera<S>> odometry(seq.camera());
  REQUIRE(odometry.reset());
  depth::OdometryReport<S> odo;
  REQUIRE(odometry.track(frames[0].view(), odo));
  REQUIRE(odometry.track(frames[1].view(), odo));
  for (std::size_t k = 2; k < frames.size(); ++k) CHECK(allocations_in([&] { odometry.track(frames[k].view(), odo); }) == 0);

  // The tracker skeleton with the dense-depth modality.
  using Dense = depth::DenseDepth<camera::PinholeCamera<S>>;
  Dense dense(seq.camera());
  REQUIRE(dense.set_model(seq.model().view()));
  track::Tracker<track::ConstantVelocity<S>, Dense> skeleton(std::make_tuple(dense));
  REQUIRE(skeleton.reset(seq.pose(12)));
  decltype(skeleton)::Report skeleton_report;
  track::RgbdFrame<S> frame;
  frame.depth = ImageView<const S>(frames[0].view());
  REQUIRE(skeleton.track(frame, skeleton_report));
  for (std::size_t k = 1; k < frames.size(); ++k) {
    frame.depth = ImageView<const S>(frames[k].view());
    CHECK(allocations_in([&] { skeleton.track(frame, skeleton_report); }) == 0);
    CHECK(skeleton_report.state == TrackingState::Tracking);
  }
}

TEST_CASE("a second start from a window allocates nothing", "[alloc][depth][init]") {
  using S = float;
  depth::SyntheticSequence<S> seq;
  Image<S> depth_a, depth_b;
  Isometry3<S> T_a, T_b;
  REQUIRE(seq.frame(20, depth_a, T_a));
  REQUIRE(seq.frame(21, depth_b, T_b));
  using Tracker = depth::DepthTracker<camera::PinholeCamera<S>>;
  Tracker tracker(seq.camera());
  REQUIRE(tracker.set_model(seq.model().view()));
  depth::WindowInitializer<Tracker> init;
  depth::WindowInitReport<S> report;
  const PixelBox window{220, 140, 420, 340};
  REQUIRE(init.initialise(tracker, depth_a.view(), window, report));  // sizes every buffer
  CHECK(allocations_in([&] { init.initialise(tracker, depth_b.view(), window, report); }) == 0);
  CHECK(report.status);
  // And with no window, from the whole frame's proposals, once its buffers have held both
  // frames' (frame b has more surfaces than frame a, so its first call grows them).
  depth::WindowInitializer<Tracker> automatic;
  REQUIRE(automatic.initialise_auto(tracker, depth_a.view(), report));
  REQUIRE(automatic.initialise_auto(tracker, depth_b.view(), report));
  REQUIRE(automatic.initialise_auto(tracker, depth_a.view(), report));
  CHECK(allocations_in([&] { automatic.initialise_auto(tracker, depth_b.view(), report); }) == 0);
  CHECK(report.status);
}

namespace {
struct NearOrigin {  // log p(z | x) of a pose 1 cm / 0.01 rad about (0, 0, 0.5)
  using State = filter::PoseParticle<float>;
  float log_likelihood(const State& x) const {
    return -0.5f * ((x.T.translation() - Vector3<float>(0, 0, 0.5f)).squaredNorm() / 1e-4f +
                    std::pow(se3::rotation_distance(x.T, Isometry3<float>::Identity()), 2.0f) / 1e-4f);
  }
};
}  // namespace

TEST_CASE("a particle filter frame allocates nothing after construction", "[alloc][filter]") {
  filter::PoseParticleFilter<float> pf;
  filter::PoseParticle<float> start;
  start.T.translation() = Vector3<float>(0.02f, 0, 0.5f);
  REQUIRE(pf.reset(start));
  filter::Se3Diffusion<float> motion;
  motion.velocity_gain = 0.5f;
  motion.zoom_sigma = 0.005f;
  filter::AnnealOptions<float> options;
  options.recursions = 3;
  Isometry3<float> mean;
  Matrix6<float> C;
  CHECK(allocations_in([&] {
          filter::anneal(pf, motion, NearOrigin{}, options);
          filter::karcher_mean(pf.particles().data(), pf.weights().data(), pf.size(), mean, &C);
          pf.resample();
        }) == 0);
  // With the depth likelihood on the synthetic part: prepared once, weighing allocates nothing.
  depth::SyntheticSequence<float> seq;
  Image<float> frame;
  Isometry3<float> truth;
  REQUIRE(seq.frame(4, frame, truth));
  filter::DepthLikelihood<camera::PinholeCamera<float>> likelihood(seq.camera());
  REQUIRE(likelihood.prepare(frame.view(), seq.model().view(), truth));
  start.T = truth;
  REQUIRE(pf.reset(start));
  CHECK(allocations_in([&] { filter::anneal(pf, motion, likelihood, options); }) == 0);
}

TEST_CASE("the particle tracker with the edge likelihood allocates nothing after its first frame", "[alloc][filter]") {
  using S = float;
  const render::Mesh<S> mesh = render::make_bracket<S>();
  const camera::Pinhole<S> cam(S(600), S(600), S(320), S(240), 640, 480);
  Isometry3<S> T = Isometry3<S>::Identity();
  T.linear() = Matrix3<S>(Eigen::AngleAxis<S>(S(2.3), Vector3<S>::UnitX()) * Eigen::AngleAxis<S>(S(0.5), Vector3<S>::UnitZ()));
  T.translation() = Vector3<S>(S(0.01), S(-0.01), S(0.45));
  Image<std::uint8_t> frames[2];
  for (int k = 0; k < 2; ++k) {
    edge::SceneOptions<S> scene;
    scene.seed = unsigned(k + 1);
    REQUIRE(edge::render_scene(mesh.view(), cam, T, scene, frames[k]));
  }
  filter::ParticleTrackerOptions<S> o;
  o.filter.particles = 200;
  o.anneal.refine = 2;
  filter::ParticleTracker<S> pf(o);
  filter::EdgeLikelihood<camera::Pinhole<S>> likelihood(cam);
  edge::EdgeTracker<camera::Pinhole<S>> refining(cam);
  REQUIRE(likelihood.set_model(mesh.view()));
  REQUIRE(refining.set_model(mesh.view()));
  REQUIRE(refining.reset(T));
  REQUIRE(pf.reset(T));
  bool ok = true;
  auto frame = [&](int k) {
    const ImageView<const std::uint8_t> view(frames[k].view());
    ok = ok && likelihood.prepare(view, pf.reference_pose()) && refining.prepare_hypotheses(view);
    filter::EdgeRefiner<edge::EdgeTracker<camera::Pinhole<S>>> refiner{&refining, view, 2, S(0.3)};
    ok = ok && pf.track(likelihood, &refiner).status && pf.track(likelihood, &refiner).refined > 0;
  };
  frame(0);
  CHECK(allocations_in([&] { frame(1); }) == 0);
  CHECK(ok);
}

TEST_CASE("two objects' particle trackers sharing a refining tracker allocate nothing after the first frame", "[alloc][filter]") {
  using S = float;
  posekit_test::TwoObjectScene<S> scene;
  Image<S> frames[2];
  for (int k = 0; k < 2; ++k) scene.frame(k, frames[k]);
  filter::MultiObjectOptions<S> o;
  o.tracker.filter.particles = 100;
  o.tracker.anneal.refine = 2;
  filter::MultiObjectTracker<camera::PinholeCamera<S>> tracker(camera::PinholeCamera<S>(scene.pinhole), o);
  REQUIRE(tracker.add(scene.part.view(), scene.pose(0, 0)));
  REQUIRE(tracker.add(scene.block.view(), scene.pose(1, 0)));
  REQUIRE(tracker.track(frames[0].view()));
  bool ok = true;
  CHECK(allocations_in([&] { ok = tracker.track(frames[1].view()).is_ok(); }) == 0);
  CHECK(ok);
  CHECK(tracker.report(0).refined + tracker.report(1).refined > 0);
}

TEST_CASE("the colour likelihood allocates nothing after its first frame", "[alloc][filter]") {
  using S = float;
  const render::Mesh<S> mesh = render::make_bracket<S>();
  const camera::Pinhole<S> cam(S(600), S(600), S(320), S(240), 640, 480);
  Isometry3<S> T = Isometry3<S>::Identity();
  T.linear() = Matrix3<S>(Eigen::AngleAxis<S>(S(2.3), Vector3<S>::UnitX()));
  T.translation() = Vector3<S>(S(0.01), S(-0.01), S(0.45));
  render::Renderer<S> renderer;
  render::RenderMaps<S> maps;
  REQUIRE(renderer.render(mesh.view(), cam, T, maps));
  Image<track2d::Rgb8> image(640, 480, track2d::Rgb8{40, 60, 200});
  for (int y = 0; y < 480; ++y)
    for (int x = 0; x < 640; ++x)
      if (maps.face(x, y) >= 0) image(x, y) = track2d::Rgb8{220, 100, 30};
  const ImageView<const track2d::Rgb8> view(image.view());
  filter::ColorLikelihood<camera::PinholeCamera<S>> likelihood{camera::PinholeCamera<S>(cam)};
  REQUIRE(likelihood.learn(view, mesh.view(), T));
  filter::ParticleTrackerOptions<S> o;
  o.filter.particles = 200;
  filter::ParticleTracker<S> pf(o);
  REQUIRE(pf.reset(T));
  bool ok = likelihood.prepare(view, mesh.view(), pf.reference_pose()) && pf.track(likelihood).status;
  CHECK(allocations_in(
            [&] { ok = ok && likelihood.prepare(view, mesh.view(), pf.reference_pose()) && pf.track(likelihood).status; }) == 0);
  CHECK(ok);
}

TEST_CASE("edge tracking allocates nothing after the first frame", "[alloc][edge]") {
  using S = float;
  const camera::Pinhole<S> cam(S(600), S(600), S(319.5), S(239.5), 640, 480);
  const auto mesh = render::make_bracket<S>();
  Isometry3<S> T = Isometry3<S>::Identity();
  T.linear() = so3::exp(Vector3<S>(S(-2.2), S(0.5), S(0.3)));
  T.translation() = Vector3<S>(S(0.005), S(0.01), S(0.45));
  std::vector<Image<std::uint8_t>> frames(4);
  edge::SceneOptions<S> scene;
  for (std::size_t k = 0; k < frames.size(); ++k) {
    Isometry3<S> Tk = T;
    Tk.translation().x() += S(0.002) * S(k);  // the part slides 2 mm per frame
    scene.seed = unsigned(k + 1);
    REQUIRE(edge::render_scene(mesh.view(), cam, Tk, scene, frames[k]));
  }
  edge::EdgeTracker<camera::Pinhole<S>> tracker(cam);
  REQUIRE(tracker.set_model(mesh.view()));
  REQUIRE(tracker.reset(T));
  edge::EdgeFrameReport<S> report;
  REQUIRE(tracker.track(ImageView<const std::uint8_t>(frames[0].view()), report));
  for (std::size_t k = 1; k < frames.size(); ++k) {
    CHECK(allocations_in([&] { tracker.track(ImageView<const std::uint8_t>(frames[k].view()), report); }) == 0);
    CHECK(report.state == TrackingState::Tracking);
  }

  // The joint tracker skeleton: the edge modality with the dense depth of the same frames.
  using Edges = edge::EdgeModality<camera::PinholeCamera<S>>;
  using Dense = depth::DenseDepth<camera::PinholeCamera<S>>;
  const camera::PinholeCamera<S> camera(cam);
  Edges edges(camera);
  Dense dense(camera);
  REQUIRE(edges.set_model(mesh.view()));
  REQUIRE(dense.set_model(mesh.view()));
  track::Tracker<track::ConstantVelocity<S>, Edges, Dense> joint(std::make_tuple(edges, dense));
  REQUIRE(joint.reset(T));
  std::vector<Image<S>> depths(frames.size());
  render::Renderer<S> renderer;
  render::RenderMaps<S> maps;
  for (std::size_t k = 0; k < frames.size(); ++k) {
    Isometry3<S> Tk = T;
    Tk.translation().x() += S(0.002) * S(k);
    REQUIRE(renderer.render(mesh.view(), cam, Tk, maps));
    depths[k] = maps.depth;
    for (std::size_t i = 0; i < depths[k].size(); ++i)
      if (!std::isfinite(depths[k].data()[i])) depths[k].data()[i] = S(0);
  }
  decltype(joint)::Report joint_report;
  const auto frame = [&](std::size_t k) {
    return track::RgbdFrame<S>{ImageView<const std::uint8_t>(frames[k].view()), ImageView<const S>(depths[k].view())};
  };
  REQUIRE(joint.track(frame(0), joint_report));
  for (std::size_t k = 1; k < frames.size(); ++k) {
    const track::RgbdFrame<S> f = frame(k);
    CHECK(allocations_in([&] { joint.track(f, joint_report); }) == 0);
    CHECK(joint_report.state == TrackingState::Tracking);
  }

  // Edges, the projective depth and the texture cue together.
  using Projective = depth::ProjectiveDepth<camera::PinholeCamera<S>>;
  using Texture = edge::TextureModality<camera::PinholeCamera<S>>;
  Projective projective(camera);
  Texture texture(camera);
  REQUIRE(projective.set_model(mesh.view()));
  REQUIRE(texture.set_model(mesh.view()));
  track::Tracker<track::ConstantVelocity<S>, Edges, Projective, Texture> three(std::make_tuple(edges, projective, texture));
  REQUIRE(three.reset(T));
  decltype(three)::Report three_report;
  REQUIRE(three.track(frame(0), three_report));
  for (std::size_t k = 1; k < frames.size(); ++k) {
    const track::RgbdFrame<S> f = frame(k);
    CHECK(allocations_in([&] { three.track(f, three_report); }) == 0);
    CHECK(three_report.state == TrackingState::Tracking);
  }
}

TEST_CASE("edge tracking with the texture cue allocates nothing after the first frames", "[alloc][edge]") {
  using S = float;
  const camera::Pinhole<S> cam(S(600), S(600), S(319.5), S(239.5), 640, 480);
  const auto mesh = render::make_box<S>(Vector3<S>(S(0.1), S(0.07), S(0.05)));
  Isometry3<S> T = Isometry3<S>::Identity();
  T.linear() = so3::exp(Vector3<S>(S(0.5), S(-0.6), S(0.2)));
  T.translation() = Vector3<S>(S(0.01), S(-0.005), S(0.4));
  std::vector<Image<std::uint8_t>> frames(5);
  edge::SceneOptions<S> scene;
  scene.texture_contrast = S(60);
  scene.texture_period = S(0.025);
  for (std::size_t k = 0; k < frames.size(); ++k) {
    Isometry3<S> Tk = T;
    Tk.translation().x() += S(0.001) * S(k);
    scene.seed = unsigned(k + 1);
    REQUIRE(edge::render_scene(mesh.view(), cam, Tk, scene, frames[k]));
  }
  edge::EdgeTrackerOptions<S> options;
  options.texture.enabled = true;
  options.texture.refresh_angle = 0;  // resampled every frame: the sampling is in the steady state too
  edge::EdgeTracker<camera::Pinhole<S>> tracker(cam, options);
  REQUIRE(tracker.set_model(mesh.view()));
  REQUIRE(tracker.reset(T));
  edge::EdgeFrameReport<S> report;
  // The first frame samples the texture, the second is the first to use it.
  REQUIRE(tracker.track(ImageView<const std::uint8_t>(frames[0].view()), report));
  REQUIRE(tracker.track(ImageView<const std::uint8_t>(frames[1].view()), report));
  for (std::size_t k = 2; k < frames.size(); ++k) {
    CHECK(allocations_in([&] { tracker.track(ImageView<const std::uint8_t>(frames[k].view()), report); }) == 0);
    CHECK(report.state == TrackingState::Tracking);
  }
}

TEST_CASE("the allocation counter sees allocations", "[alloc]") {
  // The check above could pass vacuously if the counter were broken.
  CHECK(allocations_in([] {
          std::vector<int> v(100);
          (void)v;
        }) == 1);
}
