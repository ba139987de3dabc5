// filter/color_likelihood.hpp: the colour likelihood learns the object's colours under its
// silhouette, peaks where the object is in the image, moves a particle tracker onto it from a
// lateral offset, and refuses bad input.
#include "support.hpp"

#include <posekit/camera/camera.hpp>
#include <posekit/filter/color_likelihood.hpp>
#include <posekit/filter/particle_tracker.hpp>
#include <posekit/render/mesh.hpp>

#include <catch2/catch.hpp>

#include <cstdint>

using namespace posekit;
using namespace posekit::filter;

namespace {
/// The bracket in red-orange (each face a different shade of the same hue) before a
/// background of blue, green and grey blocks, 0.45 m from a 640x480 camera.
template <typename S>
struct ColorScene {
  camera::Pinhole<S> pinhole{S(600), S(600), S(320), S(240), 640, 480};
  render::Mesh<S> part = render::make_bracket<S>();
  render::Renderer<S> renderer;
  render::RenderMaps<S> maps;

  Isometry3<S> pose(S x = 0) const {
    Isometry3<S> T = Isometry3<S>::Identity();
    T.linear() =
        (Eigen::AngleAxis<S>(S(2.3), Vector3<S>::UnitX()) * Eigen::AngleAxis<S>(S(0.5), Vector3<S>::UnitZ())).toRotationMatrix();
    T.translation() = Vector3<S>(S(0.01) + x, S(-0.01), S(0.45));
    return T;
  }
  Image<track2d::Rgb8> frame(const Isometry3<S>& T) {
    REQUIRE(renderer.render(part.view(), pinhole, T, maps));
    Image<track2d::Rgb8> image(640, 480);
    const track2d::Rgb8 background[3] = {{40, 60, 200}, {50, 170, 60}, {128, 128, 128}};
    for (int y = 0; y < 480; ++y)
      for (int x = 0; x < 640; ++x) {
        const int f = maps.face(x, y);
        if (f >= 0) {
          const int shade = 150 + (f * 37) % 100;
          image(x, y) = track2d::Rgb8{std::uint8_t(shade), std::uint8_t(shade * 45 / 100), std::uint8_t(shade / 8)};
        } else {
          image(x, y) = background[((x / 40) + (y / 40)) % 3];
        }
      }
    return image;
  }
};

template <typename S>
PoseParticle<S> at(const Isometry3<S>& T) {
  PoseParticle<S> p;
  p.T = T;
  return p;
}

/// The scene's frame at its pose, and a likelihood that learnt the part's colours there.
template <typename S>
struct Learnt {
  ColorScene<S> scene;
  Isometry3<S> truth = scene.pose();
  Image<track2d::Rgb8> image = scene.frame(truth);
  ImageView<const track2d::Rgb8> view{image.view()};
  ColorLikelihood<camera::PinholeCamera<S>> likelihood{camera::PinholeCamera<S>(scene.pinhole)};
  Learnt() { REQUIRE(likelihood.learn(view, scene.part.view(), truth)); }
};
}  // namespace

TEMPLATE_TEST_CASE("ColorLikelihood: the learnt colours peak where the object is in the image", "[filter][color_likelihood]",
                   float, double) {
  using S = TestType;
  Learnt<S> l;
  auto& likelihood = l.likelihood;
  const auto& scene = l.scene;
  const Isometry3<S>& truth = l.truth;
  REQUIRE(likelihood.prepare(l.view, scene.part.view(), scene.pose(S(0.01))));  // prepared 1 cm off
  const S x_truth = likelihood.evidence(at(truth));
  CHECK(x_truth > S(0.95));
  for (S dx : {S(0.02), S(-0.02)}) {  // 2 cm aside of the 12 cm part: a quarter of the points leave its colours
    const S x_aside = likelihood.evidence(at(scene.pose(dx)));
    CHECK(x_aside < x_truth - S(0.2));
    CHECK(likelihood.log_likelihood(at(scene.pose(dx))) < likelihood.log_likelihood(at(truth)));
  }
  Isometry3<S> far = truth;
  far.translation().x() += S(0.2);  // off the object: background colours only
  CHECK(likelihood.evidence(at(far)) < S(0.05));
  CHECK(likelihood.log_likelihood(at(truth)) == Approx(-likelihood.options().sharpness * (1 - x_truth)));
}

TEST_CASE("ColorLikelihood: a particle tracker moves onto the object from 2 cm aside", "[filter][color_likelihood]") {
  using S = float;
  Learnt<S> l;
  auto& likelihood = l.likelihood;
  const auto& scene = l.scene;
  const Isometry3<S>& truth = l.truth;
  const ImageView<const track2d::Rgb8>& view = l.view;
  ParticleTrackerOptions<S> o;
  o.filter.particles = 300;
  o.motion.sigma << S(0.005), S(0.005), S(0), S(0), S(0), S(0);  // in the image plane only: colour does not fix depth
  ParticleTracker<S> tracker(o);
  REQUIRE(tracker.reset(scene.pose(S(0.02))));
  for (int k = 0; k < 6; ++k) {
    REQUIRE(likelihood.prepare(view, scene.part.view(), tracker.reference_pose()));
    REQUIRE(tracker.track(likelihood).status);
  }
  const double mm = double((tracker.reference_pose().translation() - truth.translation()).norm()) * 1000;
  INFO("the colour-only filter " << mm << " mm from the truth after 6 frames from 20 mm aside");
  CHECK(mm < 4);
  CHECK(likelihood.evidence(at(tracker.reference_pose())) > S(0.9));
}

TEST_CASE("ColorLikelihood: bad input gives its Status with the histogram unchanged", "[filter][color_likelihood]") {
  using S = float;
  ColorScene<S> scene;
  const Isometry3<S> truth = scene.pose();
  const Image<track2d::Rgb8> image = scene.frame(truth);
  const ImageView<const track2d::Rgb8> view(image.view());
  using Likelihood = ColorLikelihood<camera::PinholeCamera<S>>;
  Likelihood likelihood{camera::PinholeCamera<S>(scene.pinhole)};
  CHECK(likelihood.prepare(view, scene.part.view(), truth).code() == StatusCode::InvalidArgument);  // no histogram yet
  CHECK(likelihood.log_likelihood(at(truth)) == -std::numeric_limits<S>::infinity());
  CHECK(likelihood.set_histogram(Likelihood::Histogram{}).code() == StatusCode::InvalidArgument);
  Image<track2d::Rgb8> black(640, 480, track2d::Rgb8{0, 0, 0});
  CHECK(likelihood.learn(black.view(), scene.part.view(), truth).code() == StatusCode::Degenerate);  // every pixel masked
  CHECK(!likelihood.histogram().ready());
  REQUIRE(likelihood.learn(view, scene.part.view(), truth));
  const auto bins = likelihood.histogram().bins();
  Image<track2d::Rgb8> small(320, 240, track2d::Rgb8{200, 90, 20});
  CHECK(likelihood.learn(small.view(), scene.part.view(), truth).code() == StatusCode::SizeMismatch);
  CHECK(likelihood.prepare(small.view(), scene.part.view(), truth).code() == StatusCode::SizeMismatch);
  Isometry3<S> behind = truth;
  behind.translation().z() = S(-0.5);
  CHECK(likelihood.learn(view, scene.part.view(), behind).code() == StatusCode::TooFewCorrespondences);
  CHECK(likelihood.histogram().bins() == bins);
  const S learnt_level = likelihood.level();
  CHECK(likelihood.set_histogram(likelihood.histogram(), S(0)).code() == StatusCode::InvalidArgument);
  CHECK(likelihood.level() == learnt_level);
  CHECK(likelihood.prepare(view, scene.part.view(), behind).code() == StatusCode::TooFewCorrespondences);
  CHECK(likelihood.evidence(at(truth)) == 0);  // a failed prepare leaves nothing to weigh
  ColorLikelihoodOptions<S> bad;
  bad.quantile = 1;
  Likelihood refused(camera::PinholeCamera<S>(scene.pinhole), bad);
  CHECK(refused.learn(view, scene.part.view(), truth).code() == StatusCode::InvalidArgument);
}
