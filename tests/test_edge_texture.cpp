// edge/texture.hpp: the photometric residual's Jacobian against finite differences, texture
// sampling on the model's faces, photometric alignment alone recovering a known motion, the
// tracker with the texture cue on a textured synthetic sequence, the texture modality on the
// tracker skeleton (alone and with the edges), and bad input.
#include "edge_scene.hpp"

#include <posekit/edge/synthetic.hpp>
#include <posekit/edge/modality.hpp>
#include <posekit/edge/texture.hpp>
#include <posekit/edge/texture_modality.hpp>
#include <posekit/edge/tracker.hpp>
#include <posekit/render/mesh.hpp>
#include <posekit/solve/gauss_newton.hpp>
#include <posekit/solve/irls.hpp>
#include <posekit/track/tracker.hpp>

#include <catch2/catch.hpp>

#include <cmath>

using namespace posekit;
using namespace posekit::edge;
using namespace posekit_test;

namespace {
template <typename S>
const Vector3<S> kBoxSize(S(0.1), S(0.07), S(0.05));

/// A 10 x 7 x 5 cm box with three faces in view at 40 cm.
template <typename S>
Isometry3<S> textured_box_pose() {
  return look_pose<S>(Vector3<S>(S(0.5), S(-0.6), S(0.2)), Vector3<S>(S(0.01), S(-0.005), S(0.4)));
}

template <typename S>
SceneOptions<S> textured_scene() {
  SceneOptions<S> scene;
  scene.texture_contrast = S(60);
  scene.texture_period = S(0.025);
  scene.noise_sigma = S(1);
  return scene;
}

/// The frame's gradient everywhere and its grey levels as S.
template <typename S>
struct Frame {
  Image<std::uint8_t> grey;
  Image<S> values;
  GradientImage<S> gradient;
  void prepare() {
    values.resize(grey.width(), grey.height());
    for (int y = 0; y < grey.height(); ++y)
      for (int x = 0; x < grey.width(); ++x) values(x, y) = S(grey(x, y));
    REQUIRE(gradient.reset(ImageView<const std::uint8_t>(grey.view())));
    gradient.ensure(ImageView<const std::uint8_t>(grey.view()), PixelBox::whole(grey.width(), grey.height()));
  }
};

/// Texture points of the box at T sampled from `frame`.
template <typename S>
std::vector<TexturePoint<S>> sample_box(const render::Mesh<S>& mesh, const camera::Pinhole<S>& cam, const Isometry3<S>& T,
                                        const Frame<S>& frame, const TextureOptions<S>& options) {
  render::Renderer<S> renderer;
  render::RenderMaps<S> maps;
  REQUIRE(renderer.render(mesh.view(), cam, T, maps));
  std::vector<TexturePoint<S>> points;
  REQUIRE(sample_texture(maps, cam, T, ImageView<const std::uint8_t>(frame.grey.view()), frame.gradient, options, points));
  return points;
}
}  // namespace

TEMPLATE_TEST_CASE("texture residual: analytic Jacobian matches finite differences", "[edge][texture]", float, double) {
  using S = TestType;
  const camera::Pinhole<S> cam(S(500), S(500), S(320), S(240), 640, 480);
  // A smooth image, so that the Sobel gradient is the derivative of the bilinear image.
  Image<S> image;
  image.resize(640, 480);
  for (int y = 0; y < 480; ++y)
    for (int x = 0; x < 640; ++x) image(x, y) = S(128 + 50 * std::sin(0.05 * x) * std::cos(0.07 * y));
  const ImageView<const S> view(image.view());
  GradientImage<S> gradient;
  REQUIRE(gradient.reset(view));
  gradient.ensure(view, PixelBox::whole(640, 480));
  const Isometry3<S> T = look_pose<S>(Vector3<S>(S(0.1), S(0.2), S(0.3)), Vector3<S>(S(0.01), S(-0.02), S(0.5)));
  const PixelBox all = PixelBox::whole(640, 480);
  for (const Vector3<S>& X : {Vector3<S>(S(0.03), S(0.02), S(-0.01)), Vector3<S>(S(-0.05), S(0.04), S(0.02))}) {
    // Its surface faces the camera.
    const TexturePoint<S> point{X, -(T.linear().transpose() * (T * X)).normalized(), S(100), 0};
    S r = 0;
    Eigen::Matrix<S, 1, 6> J;
    REQUIRE(texture_residual(cam, view, gradient, all, point, T, r, &J));
    Eigen::Matrix<S, 1, 6> J_numeric;
    const S h = std::is_same_v<S, float> ? S(1e-3) : S(1e-4);
    for (int k = 0; k < 6; ++k) {
      Vector6<S> d = Vector6<S>::Zero();
      d[k] = h;
      S rp = 0, rm = 0;
      REQUIRE(texture_residual(cam, view, gradient, all, point, se3::exp(d) * T, rp));
      REQUIRE(texture_residual(cam, view, gradient, all, point, se3::exp(Vector6<S>(-d)) * T, rm));
      J_numeric[k] = (rp - rm) / (2 * h);
    }
    // The Sobel gradient approximates the interpolated image's slope to a few percent.
    CHECK((J - J_numeric).norm() <= S(0.05) * J_numeric.norm());
  }
  // A point whose face has turned away, or outside the valid box, gives no residual.
  const TexturePoint<S> away{Vector3<S>(S(0.03), S(0.02), S(-0.01)),
                             (T.linear().transpose() * (T * Vector3<S>(S(0.03), S(0.02), S(-0.01)))).normalized(), S(0), 0};
  S r = 0;
  CHECK_FALSE(texture_residual(cam, view, gradient, all, away, T, r));
  const TexturePoint<S> facing{away.point_object, -away.normal_object, S(0), 0};
  CHECK(texture_residual(cam, view, gradient, all, facing, T, r));
  CHECK_FALSE(texture_residual(cam, view, gradient, PixelBox{0, 0, 10, 10}, facing, T, r));
}

TEMPLATE_TEST_CASE("texture sampling: points on the model's faces, off its edges, with the frame's grey levels",
                   "[edge][texture]", float, double) {
  using S = TestType;
  const camera::Pinhole<S> cam(S(600), S(600), S(319.5), S(239.5), 640, 480);
  const auto mesh = render::make_box<S>(kBoxSize<S>);
  const Isometry3<S> T = textured_box_pose<S>();
  Frame<S> frame;
  REQUIRE(render_scene(mesh.view(), cam, T, textured_scene<S>(), frame.grey));
  frame.prepare();
  TextureOptions<S> options;
  options.max_points = 300;
  const auto points = sample_box(mesh, cam, T, frame, options);
  REQUIRE(points.size() >= 100);
  CHECK(points.size() <= options.max_points);
  const Vector3<S> half = kBoxSize<S> / S(2);
  for (const TexturePoint<S>& p : points) {
    // On a face: one coordinate at +-half, the others inside by the margin (3 px ~ 2 mm here).
    const Vector3<S> a = p.point_object.cwiseAbs();
    const Vector3<S> gap = half - a;
    int on = 0;
    for (int k = 0; k < 3; ++k) on += std::abs(gap[k]) < S(1e-4) ? 1 : 0;
    CHECK(on == 1);
    CHECK(gap.maxCoeff() > S(0));
    CHECK((gap.array() > S(-1e-4)).all());
    CHECK(std::abs(p.normal_object.norm() - 1) < S(1e-3));
    // Its grey level is the frame's at its projection.
    Vector2<S> pixel = Vector2<S>::Zero();
    REQUIRE(cam.project(T * p.point_object, pixel));
    S v = 0;
    REQUIRE(bilinear(ImageView<const S>(frame.values.view()), pixel.x(), pixel.y(), v));
    CHECK(std::abs(v - p.intensity) < S(1e-2));
  }
  // Depth-only maps cannot be sampled.
  render::Renderer<S> renderer;
  render::RenderMaps<S> depth_only;
  render::RenderOptions<S> ro;
  ro.depth_only = true;
  REQUIRE(renderer.render(mesh.view(), cam, T, depth_only, ro));
  std::vector<TexturePoint<S>> out(3);
  CHECK(
      sample_texture(depth_only, cam, T, ImageView<const std::uint8_t>(frame.grey.view()), frame.gradient, options, out).code() ==
      StatusCode::InvalidArgument);
  CHECK(out.empty());
}

TEMPLATE_TEST_CASE("texture term: photometric alignment alone recovers a known motion", "[edge][texture]", float, double) {
  using S = TestType;
  const camera::Pinhole<S> cam(S(600), S(600), S(319.5), S(239.5), 640, 480);
  const auto mesh = render::make_box<S>(kBoxSize<S>);
  const Isometry3<S> T0 = textured_box_pose<S>();
  // The next frame: turned 0.3 deg and moved 0.7 mm, 1-2 px of image motion (a direct method's
  // basin is a fraction of the texture's period, 37 px here; the edges bring larger motions
  // within it in the tracker).
  Vector6<S> motion;
  motion << S(0.0006), S(-0.0003), S(0.0003), S(0.003), S(-0.0036), S(0.0024);
  const Isometry3<S> T1 = se3::exp(motion) * T0;
  Frame<S> f0, f1;
  auto scene = textured_scene<S>();
  REQUIRE(render_scene(mesh.view(), cam, T0, scene, f0.grey));
  scene.seed = 2;
  REQUIRE(render_scene(mesh.view(), cam, T1, scene, f1.grey));
  f0.prepare();
  f1.prepare();
  const auto points = sample_box(mesh, cam, T0, f0, TextureOptions<S>());
  TextureTerm<camera::Pinhole<S>> term(cam);
  // No points: a Status, not a pose.
  CHECK(term.estimate_scale(T0).status().code() == StatusCode::EmptyInput);
  term.set(points, ImageView<const S>(f1.values.view()), f1.gradient, PixelBox::whole(640, 480));
  solve::Options<S> so;
  so.max_iterations = 20;
  solve::GaussNewton<S> gn(so);
  Isometry3<S> T = T0;
  const auto summary = solve::irls(gn, term, T, solve::IrlsOptions<S>{4, S(1), S(0.01)});
  REQUIRE(summary.usable());
  // The box's corners land within a quarter pixel of where they are in the next frame (they
  // start 1-2 px away; measured: 0.18 px in float, under 0.1 px in double).
  auto corner_error = [&](const Isometry3<S>& A) {
    S sum = 0;
    for (int c = 0; c < 8; ++c) {
      const Vector3<S> X((c & 1 ? S(0.5) : S(-0.5)) * kBoxSize<S>.x(), (c & 2 ? S(0.5) : S(-0.5)) * kBoxSize<S>.y(),
                         (c & 4 ? S(0.5) : S(-0.5)) * kBoxSize<S>.z());
      Vector2<S> a = Vector2<S>::Zero(), b = Vector2<S>::Zero();
      REQUIRE(cam.project_unbounded(A * X, a));
      REQUIRE(cam.project_unbounded(T1 * X, b));
      sum += (a - b).norm();
    }
    return sum / 8;
  };
  CHECK(corner_error(T0) > S(1));
  INFO("from " << corner_error(T0) << " px");
  CHECK(corner_error(T) < S(0.25));
}

TEMPLATE_TEST_CASE("edge tracker with the texture cue: tracks a textured box to under 0.5 deg / 2 mm", "[edge][texture][tracker]",
                   float, double) {
  using S = TestType;
  const camera::Pinhole<S> cam(S(600), S(600), S(319.5), S(239.5), 640, 480);
  const auto mesh = render::make_box<S>(kBoxSize<S>);
  EdgeTrackerOptions<S> options;
  options.texture.enabled = true;
  options.texture.weight = S(0.05);
  EdgeTracker<camera::Pinhole<S>> tracker(cam, options);
  REQUIRE(tracker.status());
  REQUIRE(tracker.set_model(mesh.view()));
  const Isometry3<S> T0 = textured_box_pose<S>();
  REQUIRE(tracker.reset(T0));
  auto scene = textured_scene<S>();
  Vector6<S> motion;
  motion << S(0.0015), S(0.001), S(-0.001), S(0.008), S(0.006), S(-0.01);  // per frame
  Isometry3<S> T_true = T0;
  EdgeFrameReport<S> report;
  Image<std::uint8_t> frame;
  for (int k = 0; k < 12; ++k) {
    scene.seed = unsigned(k + 1);
    REQUIRE(render_scene(mesh.view(), cam, T_true, scene, frame));
    REQUIRE(tracker.track(ImageView<const std::uint8_t>(frame.view()), report));
    INFO("frame " << k);
    CHECK(report.state == TrackingState::Tracking);
    const Isometry3<S> error = report.T_camera_object * T_true.inverse();
    CHECK(so3::angle(so3::log(Matrix3<S>(error.linear()))) < S(0.5 * kPi / 180));
    CHECK((error * T_true.translation() - T_true.translation()).norm() < S(0.002));
    T_true = se3::exp(motion) * T_true;
  }
}

TEMPLATE_TEST_CASE("texture options: bad values give a Status", "[edge][texture]", float, double) {
  using S = TestType;
  const camera::Pinhole<S> cam(S(600), S(600), S(319.5), S(239.5), 640, 480);
  for (int bad = 0; bad < 4; ++bad) {
    EdgeTrackerOptions<S> options;
    options.texture.enabled = true;
    if (bad == 0) options.texture.step = 0;
    if (bad == 1) options.texture.min_scale = 0;
    if (bad == 2) options.texture.weight = S(-1);
    if (bad == 3) options.texture.max_points = 2;
    EdgeTracker<camera::Pinhole<S>> tracker(cam, options);
    CHECK(tracker.status().code() == StatusCode::InvalidArgument);
  }
}

TEMPLATE_TEST_CASE("binomial blur: the [1 4 6 4 1] / 16 kernel inside the box, the rest left alone", "[edge][texture]", float,
                   double) {
  using S = TestType;
  Image<std::uint8_t> in;
  in.resize(20, 16);
  in.fill(10);
  in(8, 7) = 170;  // an impulse of 160 over the level 10
  Image<S> out, tmp;
  out.resize(20, 16);
  out.fill(S(-1));
  const PixelBox box{2, 2, 15, 12};
  binomial_blur(ImageView<const std::uint8_t>(in.view()), box, 1, out, tmp);
  const S w[5] = {S(1) / 16, S(4) / 16, S(6) / 16, S(4) / 16, S(1) / 16};
  for (int y = 0; y < 16; ++y)
    for (int x = 0; x < 20; ++x) {
      if (!box.contains(x, y)) {
        CHECK(out(x, y) == S(-1));
        continue;
      }
      const int dx = x - 8, dy = y - 7;
      const S expected = S(10) + (std::abs(dx) <= 2 && std::abs(dy) <= 2 ? S(160) * w[dx + 2] * w[dy + 2] : S(0));
      CHECK(std::abs(out(x, y) - expected) < S(1e-4));
    }
  // More passes keep a constant image constant, up to the box's clamped border.
  in.fill(40);
  binomial_blur(ImageView<const std::uint8_t>(in.view()), box, 3, out, tmp);
  for (int y = box.y0; y <= box.y1; ++y)
    for (int x = box.x0; x <= box.x1; ++x) CHECK(std::abs(out(x, y) - S(40)) < S(1e-4));
}

TEMPLATE_TEST_CASE("texture modality on the tracker skeleton: alone and with the edges it tracks the textured box, and bad input",
                   "[edge][texture][track]", float, double) {
  using S = TestType;
  using Camera = camera::PinholeCamera<S>;
  using Motion = track::ConstantVelocity<S>;
  const camera::Pinhole<S> cam(S(600), S(600), S(319.5), S(239.5), 640, 480);
  const auto mesh = render::make_box<S>(kBoxSize<S>);
  TextureModality<Camera> texture{Camera(cam)};
  EdgeModality<Camera> edges{Camera(cam)};
  REQUIRE(texture.status());
  // No model yet: prepare() says so.
  {
    track::Tracker<Motion, TextureModality<Camera>> bare(std::make_tuple(texture));
    REQUIRE(bare.reset(textured_box_pose<S>()));
    Image<std::uint8_t> grey(640, 480);
    track::RgbdFrame<S> frame;
    frame.grey = ImageView<const std::uint8_t>(grey.view());
    typename decltype(bare)::Report report;
    CHECK(bare.track(frame, report).code() == StatusCode::InvalidArgument);
  }
  REQUIRE(texture.set_model(mesh.view()));
  REQUIRE(edges.set_model(mesh.view()));
  auto scene = textured_scene<S>();
  Vector6<S> motion;
  motion << S(0.0008), S(0.0005), S(-0.0005), S(0.004), S(0.003), S(-0.005);  // per frame: 0.07 deg, 7 mm (about 6 px)
  const auto run = [&](auto tracker, const char* who) {
    const Isometry3<S> T0 = textured_box_pose<S>();
    REQUIRE(tracker.reset(T0));
    Isometry3<S> T_true = T0;
    typename decltype(tracker)::Report report;
    Image<std::uint8_t> grey;
    for (int k = 0; k < 12; ++k) {
      scene.seed = unsigned(k + 1);
      REQUIRE(render_scene(mesh.view(), cam, T_true, scene, grey));
      track::RgbdFrame<S> frame;
      frame.grey = ImageView<const std::uint8_t>(grey.view());
      REQUIRE(tracker.track(frame, report));
      INFO(who << ", frame " << k);
      CHECK(report.state == TrackingState::Tracking);
      const Isometry3<S> error = report.T_camera_object * T_true.inverse();
      CHECK(so3::angle(so3::log(Matrix3<S>(error.linear()))) < S(0.5 * kPi / 180));
      CHECK((error * T_true.translation() - T_true.translation()).norm() < S(0.002));
      // (The speed changes every frame, so constant velocity alone would be 2-4 mm off.)
      T_true = se3::exp(Vector6<S>(motion * S(k % 2 == 0 ? 0.5 : 1.0))) * T_true;
    }
    // A frame of another size: SizeMismatch, the pose unchanged.
    const Isometry3<S> before = tracker.pose();
    Image<std::uint8_t> small(320, 240);
    track::RgbdFrame<S> bad;
    bad.grey = ImageView<const std::uint8_t>(small.view());
    CHECK(tracker.track(bad, report).code() == StatusCode::SizeMismatch);
    CHECK(tracker.pose().matrix() == before.matrix());
  };
  run(track::Tracker<Motion, TextureModality<Camera>>(std::make_tuple(texture)), "texture alone");
  run(track::Tracker<Motion, EdgeModality<Camera>, TextureModality<Camera>>(std::make_tuple(edges, texture)), "edges + texture");
}
