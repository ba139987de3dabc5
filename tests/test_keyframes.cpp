// Re-detection from keyframes (pose/keyframes.hpp): features on a box's visible faces are
// lifted to the object frame exactly (against the points they were projected from), a frame at
// another pose with 30 % unrelated features and a few flipped descriptor bits gives that pose
// back, the keyframe policy (spacing, the first view kept when full), and a Status with the
// keyframes unchanged for bad input; float and double.
#include "support.hpp"

#include <posekit/pose/keyframes.hpp>
#include <posekit/render/mesh.hpp>

#include <catch2/catch.hpp>

using namespace posekit;
using namespace posekit_test;

namespace {

using Descriptor = pose::BinaryDescriptor<32>;

Descriptor random_descriptor(std::mt19937& rng) {
  Descriptor d;
  for (auto& b : d.bits) b = static_cast<std::uint8_t>(rng() & 0xFFu);
  return d;
}

/// `n` points on the faces of a box of `size` centred at the origin, each at least `margin`
/// (a fraction of the face) from the face's border.
template <typename S>
std::vector<Vector3<S>> points_on_box(std::mt19937& rng, const Vector3<S>& size, int n, double margin) {
  std::uniform_real_distribution<double> u(-0.5 + margin, 0.5 - margin);
  std::uniform_int_distribution<int> face(0, 5);
  std::vector<Vector3<S>> points;
  for (int i = 0; i < n; ++i) {
    const int f = face(rng), axis = f / 2;
    Vector3<S> p(S(u(rng)), S(u(rng)), S(u(rng)));
    p[axis] = f % 2 ? S(0.5) : S(-0.5);
    points.push_back(p.cwiseProduct(size));
  }
  return points;
}

template <typename S>
struct BoxScene {
  camera::PinholeCamera<S> camera{camera::Pinhole<S>(S(600), S(600), S(320), S(240), 640, 480)};
  Vector3<S> size{S(0.2), S(0.15), S(0.1)};
  render::Mesh<S> mesh = render::make_box<S>(size);
  Isometry3<S> T0 = pose_at(Vector3<S>(S(0.01), S(-0.02), S(0.6)), Vector3<S>(S(0.5), S(0.4), S(0.1)));

  /// The object at t (camera frame, metres) turned by exp(w).
  static Isometry3<S> pose_at(const Vector3<S>& t, const Vector3<S>& w) {
    Isometry3<S> T = Isometry3<S>::Identity();
    T.linear() = so3::exp(w);
    T.translation() = t;
    return T;
  }
};

/// The pixels and descriptors of the points seen at T (the faces turned towards the camera).
template <typename S>
void view(const BoxScene<S>& scene, const Isometry3<S>& T, const std::vector<Vector3<S>>& points,
          const std::vector<Descriptor>& descriptors, std::vector<Vector2<S>>& pixels, std::vector<Descriptor>& out,
          std::vector<Vector3<S>>* seen = nullptr) {
  pixels.clear();
  out.clear();
  for (std::size_t i = 0; i < points.size(); ++i) {
    Vector3<S> normal = Vector3<S>::Zero();
    for (int a = 0; a < 3; ++a)
      if (std::abs(std::abs(points[i][a]) - scene.size[a] / 2) < S(1e-6)) normal[a] = points[i][a] > 0 ? S(1) : S(-1);
    const Vector3<S> X = T * points[i];
    if ((T.linear() * normal).dot(X) >= 0) continue;  // a back face
    Vector2<S> u;
    if (!scene.camera.project(X, u)) continue;
    pixels.push_back(u);
    out.push_back(descriptors[i]);
    if (seen) seen->push_back(points[i]);
  }
}

}  // namespace

TEST_CASE("BinaryDescriptor: the Hamming distance counts differing bits", "[keyframes]") {
  Descriptor a, b;
  CHECK(distance(a, b) == 0);
  b.bits[0] = 0xFF;
  b.bits[31] = 0x01;
  b.bits[9] = 0x10;
  CHECK(distance(a, b) == 10);
  a.bits.fill(0xFF);
  CHECK(distance(a, b) == 256 - 10);
  STATIC_REQUIRE(pose::is_descriptor_v<Descriptor>);
  STATIC_REQUIRE(pose::is_descriptor_v<pose::BinaryDescriptor<61>>);
  STATIC_REQUIRE_FALSE(pose::is_descriptor_v<int*>);
}

TEMPLATE_TEST_CASE("KeyframeDetector: features lifted exactly, the pose of another view found among 30 % unrelated features",
                   "[keyframes]", float, double) {
  using S = TestType;
  const double tol = std::is_same_v<S, float> ? 2e-4 : 1e-7;
  std::mt19937 rng(5);
  BoxScene<S> scene;
  const std::vector<Vector3<S>> points = points_on_box<S>(rng, scene.size, 600, 0.08);
  std::vector<Descriptor> descriptors;
  for (std::size_t i = 0; i < points.size(); ++i) descriptors.push_back(random_descriptor(rng));

  pose::KeyframeDetector<camera::PinholeCamera<S>, Descriptor> detector(scene.camera);
  REQUIRE(detector.status());
  REQUIRE(detector.set_model(scene.mesh.view()));
  std::vector<Vector2<S>> pixels;
  std::vector<Descriptor> seen_descriptors;
  std::vector<Vector3<S>> seen;
  view(scene, scene.T0, points, descriptors, pixels, seen_descriptors, &seen);
  REQUIRE(pixels.size() > 150);
  std::size_t lifted = 0;
  REQUIRE(detector.add_keyframe(scene.T0, pixels.data(), seen_descriptors.data(), pixels.size(), &lifted));
  // All but the few within `border` pixels of the silhouette, each at its true object point.
  CHECK(lifted > pixels.size() * 9 / 10);
  const auto& k = detector.keyframe(0);
  std::size_t j = 0;
  for (std::size_t i = 0; i < seen.size() && j < k.descriptors.size(); ++i) {
    if (distance(k.descriptors[j], seen_descriptors[i]) != 0) continue;  // this one was not lifted
    CHECK(double((k.points_object[j] - seen[i]).norm()) < tol);
    ++j;
  }
  CHECK(j == lifted);

  // Another view: 25 deg and 8 cm away, 0-4 bits flipped per descriptor, 30 % unrelated features.
  const Isometry3<S> T1 = BoxScene<S>::pose_at(Vector3<S>(S(0.06), S(0.01), S(0.64)), Vector3<S>(S(0.75), S(0.15), S(0.2)));
  INFO("T0 to T1: " << so3::angular_distance(scene.T0.linear(), T1.linear()) * 180 / kPi << " deg");
  view(scene, T1, points, descriptors, pixels, seen_descriptors);
  std::uniform_int_distribution<int> bit(0, 255), flips(0, 4);
  for (Descriptor& d : seen_descriptors)
    for (int f = flips(rng); f > 0; --f) {
      const int b = bit(rng);
      d.bits[std::size_t(b / 8)] ^= std::uint8_t(1u << (b % 8));
    }
  const std::size_t true_features = pixels.size();
  std::uniform_real_distribution<double> x(0, 639), y(0, 479);
  while (pixels.size() < true_features * 10 / 7) {
    pixels.emplace_back(S(x(rng)), S(y(rng)));
    seen_descriptors.push_back(random_descriptor(rng));
  }
  const pose::Redetection<S> found = detector.detect(pixels.data(), seen_descriptors.data(), pixels.size());
  INFO(found.status.message() << ": " << found.matches << " matches, " << found.inliers << " inliers");
  REQUIRE(found.status);
  CHECK(found.features == pixels.size());
  CHECK(found.keyframe == 0);
  // The view's features that were lifted at T0 are on the faces both views see: every one
  // is matched and agrees; unrelated features are 100+ bits from any keyframe descriptor.
  CHECK(found.matches >= found.inliers);
  CHECK(found.inliers > true_features / 2);
  CHECK(found.inliers <= true_features);
  CHECK(double(found.rms_error) < 1e-2);
  CHECK(double(so3::angular_distance(found.T_camera_object.linear(), T1.linear())) < 10 * tol);
  CHECK(double((found.T_camera_object.translation() - T1.translation()).norm()) < 10 * tol);
}

TEMPLATE_TEST_CASE("KeyframeDetector: keyframes spaced by angle, the first kept when full, and bad input refused", "[keyframes]",
                   float, double) {
  using S = TestType;
  std::mt19937 rng(9);
  BoxScene<S> scene;
  const std::vector<Vector3<S>> points = points_on_box<S>(rng, scene.size, 400, 0.08);
  std::vector<Descriptor> descriptors;
  for (std::size_t i = 0; i < points.size(); ++i) descriptors.push_back(random_descriptor(rng));
  pose::KeyframeOptions<S> options;
  options.max_keyframes = 3;
  options.min_keyframe_angle = S(0.2);
  pose::KeyframeDetector<camera::PinholeCamera<S>, Descriptor> detector(scene.camera, options);
  std::vector<Vector2<S>> pixels;
  std::vector<Descriptor> seen;

  // Before set_model and before any keyframe: refused.
  view(scene, scene.T0, points, descriptors, pixels, seen);
  CHECK(detector.add_keyframe(scene.T0, pixels.data(), seen.data(), pixels.size()) == StatusCode::InvalidArgument);
  REQUIRE(detector.set_model(scene.mesh.view()));
  CHECK(detector.detect(pixels.data(), seen.data(), pixels.size()).status == StatusCode::InvalidArgument);
  render::Mesh<S> bad = scene.mesh;
  bad.vertices[0].x() = std::numeric_limits<S>::quiet_NaN();
  CHECK(detector.set_model(bad.view()) == StatusCode::NonFinite);

  REQUIRE(detector.wants_keyframe(scene.T0));
  REQUIRE(detector.add_keyframe(scene.T0, pixels.data(), seen.data(), pixels.size()));
  const Isometry3<S> T0_again = BoxScene<S>::pose_at(scene.T0.translation(), Vector3<S>(S(0.55), S(0.45), S(0.1)));
  CHECK_FALSE(detector.wants_keyframe(T0_again));  // 0.07 rad from the first
  // Five views 0.22 rad apart into three slots: the first stays, the last two fill the others.
  std::vector<Isometry3<S>> poses;
  for (int v = 1; v <= 5; ++v) {
    poses.push_back(BoxScene<S>::pose_at(scene.T0.translation(), Vector3<S>(S(0.5) - S(0.22) * S(v), S(0.4), S(0.1))));
    REQUIRE(detector.wants_keyframe(poses.back()));
    view(scene, poses.back(), points, descriptors, pixels, seen);
    REQUIRE(detector.add_keyframe(poses.back(), pixels.data(), seen.data(), pixels.size()));
  }
  REQUIRE(detector.size() == 3);
  const auto same = [](const Isometry3<S>& a, const Isometry3<S>& b) { return (a.matrix() - b.matrix()).norm() < S(1e-6); };
  CHECK(same(detector.keyframe(0).T_camera_object, scene.T0));
  CHECK((same(detector.keyframe(1).T_camera_object, poses[4]) || same(detector.keyframe(2).T_camera_object, poses[4])));
  CHECK((same(detector.keyframe(1).T_camera_object, poses[3]) || same(detector.keyframe(2).T_camera_object, poses[3])));

  // A view with the object out of sight lifts nothing: refused, the keyframes unchanged.
  const Isometry3<S> away = Isometry3<S>(Eigen::Translation<S, 3>(S(5), 0, S(0.6)));
  std::size_t lifted = 99;
  CHECK(detector.add_keyframe(away, pixels.data(), seen.data(), pixels.size(), &lifted) == StatusCode::TooFewCorrespondences);
  CHECK(lifted == 0);
  CHECK(detector.size() == 3);
  CHECK(same(detector.keyframe(0).T_camera_object, scene.T0));

  // Detection: no features, a NaN pixel, too few matches.
  CHECK(detector.detect(pixels.data(), seen.data(), 0).status == StatusCode::EmptyInput);
  std::vector<Vector2<S>> nan_pixels = pixels;
  nan_pixels[3].x() = std::numeric_limits<S>::quiet_NaN();
  CHECK(detector.detect(nan_pixels.data(), seen.data(), pixels.size()).status == StatusCode::NonFinite);
  std::vector<Descriptor> strangers;
  for (std::size_t i = 0; i < 50; ++i) strangers.push_back(random_descriptor(rng));
  const pose::Redetection<S> none = detector.detect(pixels.data(), strangers.data(), strangers.size());
  CHECK(none.status == StatusCode::TooFewCorrespondences);
  CHECK(none.matches < options.min_inliers);

  pose::KeyframeOptions<S> wrong;
  wrong.min_inliers = 3;
  CHECK(pose::KeyframeDetector<camera::PinholeCamera<S>, Descriptor>(scene.camera, wrong).status() ==
        StatusCode::InvalidArgument);
  wrong = pose::KeyframeOptions<S>();
  wrong.ratio = S(1.5);
  CHECK(pose::KeyframeDetector<camera::PinholeCamera<S>, Descriptor>(scene.camera, wrong).status() ==
        StatusCode::InvalidArgument);
}
