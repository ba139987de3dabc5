// render/: the software z-buffer against analytic ray-plane intersections, coverage rules,
// near-plane clipping, image borders, procedural meshes and bad input.
#include "support.hpp"

#include <posekit/render/mesh.hpp>
#include <posekit/render/renderer.hpp>

#include <catch2/catch.hpp>

#include <cmath>

using namespace posekit;
using namespace posekit::render;
using namespace posekit_test;

namespace {
template <typename S>
camera::Pinhole<S> test_camera(int w = 160, int h = 120) {
  return camera::Pinhole<S>(S(150), S(140), S(79.5), S(59.5), w, h);
}

/// A square of side `size` in the object's z = 0 plane, facing -z (toward a camera on -z),
/// two triangles sharing the diagonal.
template <typename S>
Mesh<S> make_square(S size) {
  Mesh<S> m;
  const S h = size / 2;
  m.vertices = {Vector3<S>(-h, -h, 0), Vector3<S>(h, -h, 0), Vector3<S>(h, h, 0), Vector3<S>(-h, h, 0)};
  // (b - a) x (c - a) = +z for (0,1,2); the square faces -z: reverse the winding.
  m.triangles = {Triangle(0, 2, 1), Triangle(0, 3, 2)};
  return m;
}

template <typename S>
Isometry3<S> pose_at(const Vector3<S>& t, const Matrix3<S>& R = Matrix3<S>::Identity()) {
  Isometry3<S> T = Isometry3<S>::Identity();
  T.linear() = R;
  T.translation() = t;
  return T;
}
}  // namespace

TEMPLATE_TEST_CASE("render: a tilted plane's depth, vertices and normal are the ray-plane intersection", "[render]", float,
                   double) {
  using S = TestType;
  const auto K = test_camera<S>();
  const Mesh<S> square = make_square<S>(S(2));
  const Matrix3<S> R =
      (Eigen::AngleAxis<S>(S(0.5), Vector3<S>::UnitY()) * Eigen::AngleAxis<S>(S(-0.3), Vector3<S>::UnitX())).toRotationMatrix();
  const Isometry3<S> T = pose_at<S>(Vector3<S>(S(0.05), S(-0.02), S(1.5)), R);
  Renderer<S> renderer;
  RenderMaps<S> maps;
  REQUIRE(renderer.render(square.view(), K, T, maps));
  REQUIRE(maps.covered > 1000);
  // The plane: n . X = d in the camera frame.
  const Vector3<S> n = R * Vector3<S>(0, 0, -1);
  const S d = n.dot(T.translation());
  std::size_t checked = 0;
  for (int y = 0; y < K.height; ++y)
    for (int x = 0; x < K.width; ++x) {
      if (maps.face(x, y) < 0) {
        CHECK(std::isnan(maps.depth(x, y)));
        continue;
      }
      REQUIRE(maps.bounds.contains(x, y));
      const Vector3<S> ray((S(x) - K.cx) / K.fx, (S(y) - K.cy) / K.fy, S(1));
      const S z = d / n.dot(ray);
      CHECK(std::abs(maps.depth(x, y) - z) <= S(20) * Tol<S>::tight * z + S(1e-9));
      CHECK((maps.vertex(x, y) - ray * z).norm() <= S(40) * Tol<S>::tight);
      CHECK((maps.normal(x, y) - n).norm() <= S(10) * Tol<S>::tight);
      ++checked;
    }
  CHECK(checked == maps.covered);
}

TEMPLATE_TEST_CASE("render: two triangles sharing an edge cover each pixel centre inside once, none outside", "[render]", float,
                   double) {
  using S = TestType;
  // A fronto-parallel square whose corners project to non-integer pixels: the covered set must
  // be exactly the pixel centres inside the projected square (no holes along the diagonal).
  const auto K = test_camera<S>();
  const Mesh<S> square = make_square<S>(S(0.5));
  const Isometry3<S> T = pose_at<S>(Vector3<S>(S(0.013), S(0.007), S(1)));
  Renderer<S> renderer;
  RenderMaps<S> maps;
  REQUIRE(renderer.render(square.view(), K, T, maps));
  const S x_lo = K.fx * (S(0.013) - S(0.25)) + K.cx, x_hi = K.fx * (S(0.013) + S(0.25)) + K.cx;
  const S y_lo = K.fy * (S(0.007) - S(0.25)) + K.cy, y_hi = K.fy * (S(0.007) + S(0.25)) + K.cy;
  std::size_t expected = 0;
  for (int y = 0; y < K.height; ++y)
    for (int x = 0; x < K.width; ++x) {
      const bool inside = S(x) > x_lo && S(x) < x_hi && S(y) > y_lo && S(y) < y_hi;
      expected += inside;
      CHECK((maps.face(x, y) >= 0) == inside);
    }
  CHECK(maps.covered == expected);
}

TEMPLATE_TEST_CASE("render: back faces are culled, and the z-buffer keeps the nearest surface", "[render]", float, double) {
  using S = TestType;
  const auto K = test_camera<S>();
  const Mesh<S> box = make_box<S>(Vector3<S>(S(0.2), S(0.2), S(0.2)));
  const Isometry3<S> T =
      pose_at<S>(Vector3<S>(0, 0, S(1)), Eigen::AngleAxis<S>(S(0.4), Vector3<S>(1, 1, 0).normalized()).toRotationMatrix());
  Renderer<S> renderer;
  RenderMaps<S> culled, both;
  REQUIRE(renderer.render(box.view(), K, T, culled));
  RenderOptions<S> two_sided;
  two_sided.cull_back_faces = false;
  REQUIRE(renderer.render(box.view(), K, T, both, two_sided));
  REQUIRE(culled.covered > 100);
  CHECK(culled.covered == both.covered);
  for (int y = 0; y < K.height; ++y)
    for (int x = 0; x < K.width; ++x) {
      if (culled.face(x, y) < 0) continue;
      CHECK(std::abs(culled.depth(x, y) - both.depth(x, y)) <= S(1e-5));
      CHECK(culled.normal(x, y).dot(culled.vertex(x, y)) < 0);  // faces the camera
    }
  // Seen from inside (camera at the box centre), only back faces exist: culled sees nothing.
  RenderMaps<S> inside;
  REQUIRE(renderer.render(box.view(), K, pose_at<S>(Vector3<S>::Zero()), inside));
  CHECK(inside.covered == 0);
  REQUIRE(renderer.render(box.view(), K, pose_at<S>(Vector3<S>::Zero()), inside, two_sided));
  CHECK(inside.covered == static_cast<std::size_t>(K.width * K.height));  // the walls, all around
}

TEMPLATE_TEST_CASE("render: triangles crossing the near plane are clipped, not dropped or wrapped", "[render]", float, double) {
  using S = TestType;
  const auto K = test_camera<S>();
  // A long floor strip from behind the camera to 3 m ahead, below the optical axis.
  Mesh<S> floor;
  floor.vertices = {Vector3<S>(-1, S(0.2), S(-1)), Vector3<S>(1, S(0.2), S(-1)), Vector3<S>(1, S(0.2), S(3)),
                    Vector3<S>(-1, S(0.2), S(3))};
  floor.triangles = {Triangle(0, 1, 2), Triangle(0, 2, 3)};
  Renderer<S> renderer;
  RenderMaps<S> maps;
  RenderOptions<S> o;
  o.cull_back_faces = false;
  o.near_plane = S(0.05);
  REQUIRE(renderer.render(floor.view(), K, Isometry3<S>::Identity(), maps, o));
  REQUIRE(maps.covered > 0);
  for (int y = 0; y < K.height; ++y)
    for (int x = 0; x < K.width; ++x) {
      // Rows whose floor point is nearer than 1.8 m see the strip (|X| <= 1) across the image.
      const bool full_row = S(y) > K.cy + S(0.2) * K.fy / S(1.8);
      if (maps.face(x, y) < 0) {
        CHECK_FALSE(full_row);
        continue;
      }
      CHECK(S(y) > K.cy);                         // the floor is below the axis: no wrap-around above
      CHECK(maps.depth(x, y) >= o.near_plane);    // nothing nearer than the clip plane
      const S z = S(0.2) * K.fy / (S(y) - K.cy);  // ray-plane intersection with Y = 0.2
      CHECK(std::abs(maps.depth(x, y) - z) <= S(2e-4) * z);
    }
}

TEMPLATE_TEST_CASE("render: a mesh across the image border renders exactly its visible part", "[render]", float, double) {
  using S = TestType;
  // The same scene in a large image and in a window of it (principal point shifted): the
  // window's pixels must equal the large image's.
  const camera::Pinhole<S> big(S(150), S(150), S(99.5), S(79.5), 200, 160);
  const camera::Pinhole<S> window(S(150), S(150), S(99.5 - 60), S(79.5 - 50), 40, 30);
  const Mesh<S> part = make_bracket<S>(24);
  const Isometry3<S> T = pose_at<S>(Vector3<S>(S(-0.01), S(0.0), S(0.45)),
                                    Eigen::AngleAxis<S>(S(2.5), Vector3<S>(1, S(0.3), 0).normalized()).toRotationMatrix());
  Renderer<S> renderer;
  RenderMaps<S> a, b;
  REQUIRE(renderer.render(part.view(), big, T, a));
  REQUIRE(renderer.render(part.view(), window, T, b));
  REQUIRE(b.covered > 0);
  REQUIRE(b.covered < a.covered);  // the part crosses the window's border
  // Pixel coordinates differ by an integer offset, so a centre lying within rounding of an
  // edge may fall either way: allow a couple of such pixels.
  int differ = 0;
  for (int y = 0; y < window.height; ++y)
    for (int x = 0; x < window.width; ++x) {
      differ += a.face(x + 60, y + 50) != b.face(x, y);
      if (b.face(x, y) >= 0 && a.face(x + 60, y + 50) == b.face(x, y))
        CHECK(std::abs(a.depth(x + 60, y + 50) - b.depth(x, y)) <= S(1e-4));
    }
  CHECK(differ <= 2);
}

TEMPLATE_TEST_CASE("render: meshes compose into one scene with clear = false, and reset clears the last bounds", "[render]",
                   float, double) {
  using S = TestType;
  const auto K = test_camera<S>();
  const Mesh<S> near_box = make_box<S>(Vector3<S>(S(0.1), S(0.1), S(0.1)));
  const Mesh<S> wall = make_box<S>(Vector3<S>(S(5), S(5), S(0.01)));
  Renderer<S> renderer;
  RenderMaps<S> maps;
  REQUIRE(renderer.render(near_box.view(), K, pose_at<S>(Vector3<S>(0, 0, S(0.8))), maps));
  const std::size_t box_pixels = maps.covered;
  RenderOptions<S> more;
  more.clear = false;
  more.face_id_offset = 100;
  REQUIRE(renderer.render(wall.view(), K, pose_at<S>(Vector3<S>(0, 0, S(2))), maps, more));
  CHECK(maps.covered == static_cast<std::size_t>(K.width * K.height));
  std::size_t box_left = 0;
  for (int y = 0; y < K.height; ++y)
    for (int x = 0; x < K.width; ++x) box_left += maps.face(x, y) < 100;
  CHECK(box_left == box_pixels);  // the wall behind did not overwrite the box
  // A new render clears what the last one covered.
  REQUIRE(renderer.render(near_box.view(), K, pose_at<S>(Vector3<S>(S(0.3), 0, S(0.8))), maps));
  std::size_t covered = 0;
  for (int y = 0; y < K.height; ++y)
    for (int x = 0; x < K.width; ++x) covered += maps.face(x, y) >= 0;
  CHECK(covered == maps.covered);
}

TEMPLATE_TEST_CASE("render: depth_only draws the same depth and leaves the other maps empty", "[render]", float, double) {
  using S = TestType;
  const auto K = test_camera<S>();
  const Mesh<S> part = make_bracket<S>();
  Isometry3<S> T = pose_at<S>(Vector3<S>(S(0.01), 0, S(0.5)), so3::exp(Vector3<S>(S(-2.2), S(0.5), S(0.3))));
  Renderer<S> renderer;
  RenderMaps<S> full, depth;
  REQUIRE(renderer.render(part.view(), K, T, full));
  RenderOptions<S> depth_only;
  depth_only.depth_only = true;
  for (int pass = 0; pass < 2; ++pass) {  // the second pass reuses the maps (clears only the last bounds)
    T.translation().x() += S(0.005) * S(pass);
    REQUIRE(renderer.render(part.view(), K, T, full));
    REQUIRE(renderer.render(part.view(), K, T, depth, depth_only));
    CHECK(depth.covered == full.covered);
    CHECK(depth.vertex.empty());
    CHECK(depth.normal.empty());
    CHECK(depth.face.empty());
    std::size_t differ = 0;
    for (int y = 0; y < K.height; ++y)
      for (int x = 0; x < K.width; ++x) {
        const S a = full.depth(x, y), b = depth.depth(x, y);
        differ += (std::isnan(a) != std::isnan(b)) || (!std::isnan(a) && a != b);
      }
    CHECK(differ == 0);
  }
  // Drawing a full render over depth-only maps is refused, not half-done.
  RenderOptions<S> over;
  over.clear = false;
  CHECK(renderer.render(part.view(), K, T, depth, over).code() == StatusCode::SizeMismatch);
}

TEST_CASE("render: procedural meshes are closed and wound outward", "[render]") {
  for (const Mesh<double>& m :
       {make_box<double>(Vector3<double>(1, 2, 3)), make_cylinder<double>(0.5, 1.0, 16), make_bracket<double>()}) {
    REQUIRE(m.view().validate());
    // Closed and outward: the divergence theorem gives a positive volume.
    double volume = 0;
    for (const Triangle& t : m.triangles)
      volume += m.vertices[std::size_t(t[0])].dot(m.vertices[std::size_t(t[1])].cross(m.vertices[std::size_t(t[2])])) / 6;
    CHECK(volume > 0);
  }
  const Mesh<double> box = make_box<double>(Vector3<double>(1, 2, 3));
  double v = 0;
  for (const Triangle& t : box.triangles)
    v += box.vertices[std::size_t(t[0])].dot(box.vertices[std::size_t(t[1])].cross(box.vertices[std::size_t(t[2])])) / 6;
  CHECK(v == Approx(6.0));
}

TEST_CASE("render: bad input gives a Status and leaves the maps untouched", "[render]") {
  using S = float;
  const auto K = test_camera<S>();
  const Mesh<S> box = make_box<S>(Vector3<S>(S(0.1), S(0.1), S(0.1)));
  Renderer<S> renderer;
  RenderMaps<S> maps;
  REQUIRE(renderer.render(box.view(), K, pose_at<S>(Vector3<S>(0, 0, 1)), maps));
  const std::size_t before = maps.covered;
  CHECK(renderer.render(MeshView<S>{}, K, Isometry3<S>::Identity(), maps).code() == StatusCode::EmptyInput);
  Mesh<S> broken = box;
  broken.triangles[3][1] = 99;
  CHECK(renderer.render(broken.view(), K, Isometry3<S>::Identity(), maps).code() == StatusCode::InvalidArgument);
  broken = box;
  broken.vertices[2].x() = std::nanf("");
  CHECK(renderer.render(broken.view(), K, Isometry3<S>::Identity(), maps).code() == StatusCode::NonFinite);
  Isometry3<S> bad = Isometry3<S>::Identity();
  bad.translation().x() = std::numeric_limits<S>::infinity();
  CHECK(renderer.render(box.view(), K, bad, maps).code() == StatusCode::NonFinite);
  camera::Pinhole<S> bad_camera = K;
  bad_camera.fx = -1;
  CHECK(renderer.render(box.view(), bad_camera, Isometry3<S>::Identity(), maps).code() == StatusCode::InvalidArgument);
  RenderOptions<S> o;
  o.near_plane = 0;
  CHECK(renderer.render(box.view(), K, Isometry3<S>::Identity(), maps, o).code() == StatusCode::InvalidArgument);
  CHECK(maps.covered == before);
}

TEMPLATE_TEST_CASE("cluster_vertices: a coarser mesh within a cell of the original, rendered alike", "[render]", float, double) {
  using S = TestType;
  const Mesh<S> fine = make_cylinder<S>(S(0.04), S(0.08), 256);  // 2 mm between rim vertices
  const S cell = S(0.006);
  Mesh<S> coarse;
  REQUIRE(cluster_vertices(fine.view(), cell, coarse));
  REQUIRE(coarse.view().validate());
  CHECK(coarse.triangles.size() * 3 < fine.triangles.size());
  // Every merged vertex is the mean of originals in one cube: within its diagonal of one.
  for (const Vector3<S>& v : coarse.vertices) {
    S nearest = S(1);
    for (const Vector3<S>& u : fine.vertices) nearest = std::min(nearest, (u - v).norm());
    CHECK(nearest <= std::sqrt(S(3)) * cell);
  }
  // Seen from 0.5 m by a 160 x 120 camera (3.3 mm pixels) the two silhouettes nearly agree.
  const camera::Pinhole<S> camera(S(150), S(150), S(79.5), S(59.5), 160, 120);
  Isometry3<S> T = Isometry3<S>::Identity();
  T.linear() = Eigen::AngleAxis<S>(S(1.1), Vector3<S>(1, 0.3, 0).normalized()).toRotationMatrix();
  T.translation() = Vector3<S>(0, 0, S(0.5));
  Renderer<S> renderer;
  RenderMaps<S> a, b;
  REQUIRE(renderer.render(fine.view(), camera, T, a));
  REQUIRE(renderer.render(coarse.view(), camera, T, b));
  int both = 0, either = 0;
  for (int y = 0; y < 120; ++y)
    for (int x = 0; x < 160; ++x) {
      both += a.face(x, y) >= 0 && b.face(x, y) >= 0;
      either += a.face(x, y) >= 0 || b.face(x, y) >= 0;
    }
  CHECK(double(both) / double(either) > 0.9);
  // Bad input: the output is left as it was.
  const std::size_t before = coarse.triangles.size();
  CHECK(cluster_vertices(fine.view(), S(0), coarse).code() == StatusCode::InvalidArgument);
  CHECK(cluster_vertices(fine.view(), S(1), coarse).code() == StatusCode::InvalidArgument);  // one cube holds it all
  CHECK(cluster_vertices(MeshView<S>{}, cell, coarse).code() == StatusCode::EmptyInput);
  CHECK(coarse.triangles.size() == before);
}
