// edge/: model edges (creases, silhouettes, welding), hidden-edge removal, the 1D search,
// the edge residual's Jacobian against finite differences, the tracker's convergence on
// synthetic frames, multi-hypothesis Tukey against RAPiD with a distractor, and bad input.
#include "edge_scene.hpp"
#include "support.hpp"

#include <posekit/camera/camera.hpp>
#include <posekit/camera/distortion.hpp>
#include <posekit/edge/control_points.hpp>
#include <posekit/edge/model.hpp>
#include <posekit/edge/primitives.hpp>
#include <posekit/edge/problem.hpp>
#include <posekit/edge/search.hpp>
#include <posekit/edge/synthetic.hpp>
#include <posekit/edge/tracker.hpp>
#include <posekit/render/mesh.hpp>

#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <random>
#include <type_traits>

using namespace posekit;
using namespace posekit::edge;
using namespace posekit_test;

namespace {
/// A 10 x 7 x 5 cm box seen at 40 cm with three faces visible.
template <typename S>
Isometry3<S> box_pose() {
  return look_pose<S>(Vector3<S>(S(0.5), S(-0.6), S(0.2)), Vector3<S>(S(0.01), S(-0.005), S(0.4)));
}

/// The box with every face's vertices repeated (as an OBJ with per-face normals gives it).
template <typename S>
render::Mesh<S> unwelded(const render::Mesh<S>& m) {
  render::Mesh<S> out;
  for (const auto& t : m.triangles) {
    const auto base = static_cast<std::int32_t>(out.vertices.size());
    for (int k = 0; k < 3; ++k) out.vertices.push_back(m.vertices[static_cast<std::size_t>(t[k])]);
    out.triangles.emplace_back(base, base + 1, base + 2);
  }
  return out;
}
}  // namespace

TEMPLATE_TEST_CASE("edge model: a box has 12 creases, 9 of them candidates with three faces in view", "[edge]", float, double) {
  using S = TestType;
  const auto box = render::make_box<S>(Vector3<S>(S(0.1), S(0.07), S(0.05)));
  for (const auto& mesh : {box, unwelded(box)}) {
    EdgeModel<S> model;
    REQUIRE(model.build(mesh.view()));
    CHECK(model.vertices().size() == 8);  // welded
    CHECK(model.edges().size() == 18);    // 12 creases + 6 face diagonals
    CHECK(model.crease_count() == 12);
    CHECK(model.classify(box_pose<S>()) == 9);
    // Face-on, one face visible: only its 4 edges.
    CHECK(model.classify(look_pose<S>(Vector3<S>::Zero(), Vector3<S>(0, 0, S(0.4)))) == 4);
  }
}

TEMPLATE_TEST_CASE("edge model: a tessellated box's collinear crease segments are one edge each", "[edge]", float, double) {
  // Each face a k x k grid of quads with its own vertices (as an OBJ with texture seams): 8 k
  // segments on every box edge, each shorter than a control point step at 0.4 m. Merged, the
  // model has the box's 12 creases at full length, and samples them as the plain box does.
  using S = TestType;
  const Vector3<S> size(S(0.1), S(0.07), S(0.05));
  constexpr int k = 8;
  render::Mesh<S> grid;
  for (int axis = 0; axis < 3; ++axis)
    for (const S side : {S(-0.5), S(0.5)}) {
      const int u = (axis + 1) % 3, v = (axis + 2) % 3;
      const auto base = static_cast<std::int32_t>(grid.vertices.size());
      for (int i = 0; i <= k; ++i)
        for (int j = 0; j <= k; ++j) {
          Vector3<S> p;
          p[axis] = side;
          p[u] = S(i) / k - S(0.5);
          p[v] = S(j) / k - S(0.5);
          grid.vertices.push_back(p.cwiseProduct(size));
        }
      const auto at = [&](int i, int j) { return base + std::int32_t(i * (k + 1) + j); };
      for (int i = 0; i < k; ++i)
        for (int j = 0; j < k; ++j) {
          const bool outward = side > 0;  // (u, v, axis) is right-handed: counter-clockwise seen from outside at +side
          if (outward) {
            grid.triangles.emplace_back(at(i, j), at(i + 1, j), at(i + 1, j + 1));
            grid.triangles.emplace_back(at(i, j), at(i + 1, j + 1), at(i, j + 1));
          } else {
            grid.triangles.emplace_back(at(i, j), at(i + 1, j + 1), at(i + 1, j));
            grid.triangles.emplace_back(at(i, j), at(i, j + 1), at(i + 1, j + 1));
          }
        }
    }
  EdgeModel<S> model;
  REQUIRE(model.build(grid.view()));
  CHECK(model.crease_count() == 12);
  std::vector<double> lengths;
  for (const ModelEdge& e : model.edges())
    if (e.crease) lengths.push_back(double((model.vertices()[std::size_t(e.a)] - model.vertices()[std::size_t(e.b)]).norm()));
  std::sort(lengths.begin(), lengths.end());
  REQUIRE(lengths.size() == 12);
  CHECK(lengths.front() == Approx(0.05).margin(1e-6));
  CHECK(lengths.back() == Approx(0.1).margin(1e-6));
  EdgeModel<S> box;
  REQUIRE(box.build(render::make_box<S>(size).view()));
  CHECK(model.classify(box_pose<S>()) == box.classify(box_pose<S>()));  // the same 9 in view
}

TEMPLATE_TEST_CASE("edge model: a face near the grazing limit keeps its last facing (appear/disappear hysteresis)", "[edge]",
                   float, double) {
  using S = TestType;
  const auto box = render::make_box<S>(Vector3<S>(S(0.1), S(0.1), S(0.1)));
  // 1 m in front, turned by `deg` about y: the -z face is seen face-on and the side face at
  // about 90 - deg degrees (a few degrees either way across its vertices).
  auto at = [](double deg) { return look_pose<S>(Vector3<S>(0, S(deg * 3.14159265358979 / 180.0), 0), Vector3<S>(0, 0, S(1))); };
  EdgeModelOptions<S> options;
  options.max_face_angle = S(85 * 3.14159265358979 / 180.0);
  options.appear_face_angle = S(70 * 3.14159265358979 / 180.0);
  EdgeModel<S> model;
  REQUIRE(model.build(box.view(), options));
  CHECK(model.classify(at(30)) == 7);  // two faces: 4 + 3 edges
  CHECK(model.classify(at(12)) == 7);  // side at ~78 deg: it was in view and stays
  CHECK(model.classify(at(1)) == 4);   // ~89 deg: gone
  CHECK(model.classify(at(12)) == 4);  // ~78 deg: not back until under 70 deg
  CHECK(model.classify(at(25)) == 7);  // ~65 deg: back
  model.reset_visibility();
  CHECK(model.classify(at(12)) == 7);  // a fresh start uses the disappear angle
  options.appear_face_angle = S(1.6);
  CHECK(EdgeModel<S>().build(box.view(), options).code() == StatusCode::InvalidArgument);  // above max_face_angle
}

TEMPLATE_TEST_CASE("edge model: a cylinder's sides show only on its silhouette", "[edge]", float, double) {
  using S = TestType;
  const int segments = 32;
  const auto cylinder = render::make_cylinder<S>(S(0.03), S(0.08), segments);
  EdgeModel<S> model;
  REQUIRE(model.build(cylinder.view()));
  CHECK(model.crease_count() == std::size_t(2 * segments));  // the two rims; facets are smooth
  // Seen from the side (camera on -y of the object, axis z vertical in the image): both rims
  // face front/back once each, and exactly 2 side edges are on the contour generator.
  // Tilted 20 deg so that one cap is in view: its whole rim (32) and the near half of the other (16).
  const Isometry3<S> T = look_pose<S>(Vector3<S>(S(-1.2217), 0, 0), Vector3<S>(0, 0, S(0.4)));
  model.classify(T);
  std::size_t side = 0, rim = 0;
  for (std::size_t i = 0; i < model.edges().size(); ++i) {
    if (!model.candidate(i)) continue;
    (model.edges()[i].crease ? rim : side) += 1;
  }
  CHECK(side == 2);
  CHECK(rim == std::size_t(segments + segments / 2));
}

TEMPLATE_TEST_CASE("edge model: bad meshes give a Status", "[edge]", float, double) {
  using S = TestType;
  EdgeModel<S> model;
  CHECK(model.build(render::MeshView<S>{}).code() == StatusCode::EmptyInput);
  render::Mesh<S> flat;
  flat.vertices = {Vector3<S>::Zero(), Vector3<S>::Zero(), Vector3<S>::Zero()};
  flat.triangles = {render::Triangle(0, 1, 2)};
  CHECK(model.build(flat.view()).code() == StatusCode::Degenerate);
  CHECK(model.empty());
}

TEMPLATE_TEST_CASE("control points: evenly spaced, on the projected edges, normals perpendicular", "[edge]", float, double) {
  using S = TestType;
  const auto cam = edge_camera<S>();
  const auto box = render::make_box<S>(Vector3<S>(S(0.1), S(0.07), S(0.05)));
  EdgeModel<S> model;
  REQUIRE(model.build(box.view()));
  const Isometry3<S> T = box_pose<S>();
  model.classify(T);
  render::Renderer<S> renderer;
  render::RenderMaps<S> maps;
  REQUIRE(renderer.render(box.view(), cam, T, maps));
  ControlPointOptions<S> options;
  std::vector<ControlPoint<S>> points;
  REQUIRE(sample_control_points(model, cam, T, maps, options, points));
  REQUIRE(points.size() > 100);
  for (const auto& p : points) {
    const auto& e = model.edges()[static_cast<std::size_t>(p.edge)];
    Vector2<S> a = Vector2<S>::Zero(), b = Vector2<S>::Zero(), u = Vector2<S>::Zero();
    REQUIRE(cam.project(T * model.vertices()[static_cast<std::size_t>(e.a)], a));
    REQUIRE(cam.project(T * model.vertices()[static_cast<std::size_t>(e.b)], b));
    REQUIRE(cam.project(T * p.point_object, u));
    CHECK((u - p.pixel).norm() < S(1e-3));
    const Vector3<S>& A = model.vertices()[static_cast<std::size_t>(e.a)];
    const Vector3<S>& B = model.vertices()[static_cast<std::size_t>(e.b)];
    CHECK(p.edge_t >= S(0));
    CHECK(p.edge_t <= S(1));
    CHECK((A + p.edge_t * (B - A) - p.point_object).norm() < S(1e-5));  // where on its edge
    const Vector2<S> d = (b - a).normalized();
    CHECK(std::abs(d.dot(p.normal)) < S(1e-3));        // normal perpendicular to the edge
    CHECK(std::abs((u - a).dot(p.normal)) < S(2e-3));  // on the projected line
  }
  // Consecutive points of one edge are `step` pixels apart (up to the rounding of n).
  for (std::size_t i = 1; i < points.size(); ++i)
    if (points[i].edge == points[i - 1].edge) {
      const S gap = (points[i].pixel - points[i - 1].pixel).norm();
      CHECK(gap >= options.step * S(0.85));
      CHECK(gap <= options.step * S(1.25));
    }
}

TEMPLATE_TEST_CASE("control points: edges hidden by another part of the model are removed (z-buffer)", "[edge]", float, double) {
  using S = TestType;
  const auto cam = edge_camera<S>();
  // Two parts: a large plate behind, a small box in front of its centre. The plate's edges are
  // all visible; the small box hides the middle of nothing... so put a tall wall in front of
  // the plate's lower half instead: the plate's lower edge is hidden behind it.
  render::Mesh<S> scene;
  Isometry3<S> at = Isometry3<S>::Identity();
  at.translation() = Vector3<S>(0, 0, S(0.05));
  scene.append(render::make_box<S>(Vector3<S>(S(0.12), S(0.10), S(0.01))), at);  // plate, 5 cm behind the origin
  at.translation() = Vector3<S>(0, S(0.04), S(-0.02));
  scene.append(render::make_box<S>(Vector3<S>(S(0.2), S(0.06), S(0.01))), at);  // wall, covering y in [0.01, 0.07]
  EdgeModel<S> model;
  REQUIRE(model.build(scene.view()));
  const Isometry3<S> T = look_pose<S>(Vector3<S>::Zero(), Vector3<S>(0, 0, S(0.4)));
  model.classify(T);
  render::Renderer<S> renderer;
  render::RenderMaps<S> maps;
  REQUIRE(renderer.render(scene.view(), cam, T, maps));
  std::vector<ControlPoint<S>> points;
  REQUIRE(sample_control_points(model, cam, T, maps, ControlPointOptions<S>(), points));
  std::size_t plate_points = 0;
  for (const auto& p : points) {
    const Vector3<S>& X = p.point_object;
    if (X.z() < S(0.04)) continue;  // the wall's own edges
    ++plate_points;
    // A plate point is visible only outside the wall's image (its front face at Z = 0.375 m),
    // with 1 px of slack.
    const S v_top = cam.cy + cam.fy * S(0.01) / S(0.375), u_half = cam.fx * S(0.1) / S(0.375);
    const bool behind_wall = p.pixel.y() > v_top + 1 && std::abs(p.pixel.x() - cam.cx) < u_half - 1;
    INFO("plate point " << X.transpose() << " at pixel " << p.pixel.transpose());
    CHECK_FALSE(behind_wall);
  }
  // The plate's top edge (y = -0.05) and the upper parts of its sides remain.
  CHECK(plate_points > 40);
  // Without the z-buffer (an empty render), the hidden points would come back.
  render::RenderMaps<S> empty;
  empty.reset(cam.width, cam.height);
  std::vector<ControlPoint<S>> all;
  REQUIRE(sample_control_points(model, cam, T, empty, ControlPointOptions<S>(), all));
  CHECK(all.size() > points.size() + 20);
}

TEMPLATE_TEST_CASE("free lines: candidates at every pose, hidden by the model's faces, tracked", "[edge]", float, double) {
  using S = TestType;
  const auto cam = edge_camera<S>();
  const auto box = render::make_box<S>(Vector3<S>(S(0.1), S(0.07), S(0.05)));
  // A painted line across the front face (z = -0.025, facing the camera below), and a wire
  // across the back face (z = +0.025), which the box hides.
  const std::vector<ModelLine<S>> lines = {{Vector3<S>(S(-0.04), S(-0.02), S(-0.025)), Vector3<S>(S(0.04), S(0.02), S(-0.025))},
                                           {Vector3<S>(S(-0.04), S(0.02), S(0.025)), Vector3<S>(S(0.04), S(-0.02), S(0.025))}};
  EdgeModel<S> model;
  REQUIRE(model.build(box.view(), EdgeModelOptions<S>(), lines));
  CHECK(model.free_line_count() == 2);
  CHECK(model.crease_count() == 12);
  CHECK_FALSE(model.convex());  // the faces may hide a free line: the z-buffer is needed
  const std::size_t front_line = model.edges().size() - 2, back_line = model.edges().size() - 1;
  CHECK(model.edges()[front_line].free_line);
  const Isometry3<S> T = look_pose<S>(Vector3<S>(S(0.2), S(-0.3), 0), Vector3<S>(0, 0, S(0.4)));
  model.classify(T);
  CHECK(model.candidate(front_line));
  CHECK(model.candidate(back_line));  // a candidate; the z-buffer decides
  render::Renderer<S> renderer;
  render::RenderMaps<S> maps;
  REQUIRE(renderer.render(box.view(), cam, T, maps));
  std::vector<ControlPoint<S>> points;
  REQUIRE(sample_control_points(model, cam, T, maps, ControlPointOptions<S>(), points));
  std::size_t on_front = 0, on_back = 0;
  for (const auto& p : points) {
    on_front += static_cast<std::size_t>(p.edge) == front_line ? 1 : 0;
    on_back += static_cast<std::size_t>(p.edge) == back_line ? 1 : 0;
  }
  CHECK(on_front >= 10);
  CHECK(on_back == 0);
  // Bad lines give a Status and leave the model as it was.
  CHECK(model.build(box.view(), EdgeModelOptions<S>(), {{Vector3<S>::Zero(), Vector3<S>::Zero()}}).code() ==
        StatusCode::InvalidArgument);
  CHECK(model.free_line_count() == 2);

  // Tracked: the box with a wire sticking out of a corner converges with the wire's control
  // points matched. The wire is drawn as a dark line on the background, where it projects
  // (checked: the box covers none of it).
  const std::vector<ModelLine<S>> wire = {{Vector3<S>(S(0.05), S(-0.035), S(-0.025)), Vector3<S>(S(0.12), S(-0.07), S(-0.03))}};
  const Isometry3<S> T_true = box_pose<S>();
  SceneOptions<S> scene;
  scene.checker = 0;
  Vector2<S> a = Vector2<S>::Zero(), b = Vector2<S>::Zero();
  REQUIRE(cam.project(T_true * wire[0].a, a));
  REQUIRE(cam.project(T_true * wire[0].b, b));
  REQUIRE(renderer.render(box.view(), cam, T_true, maps));
  for (int i = 2; i <= 20; ++i) {
    const Vector2<S> q = a + (b - a) * (S(i) / S(20));
    REQUIRE_FALSE(std::isfinite(maps.depth(int(std::lround(q.x())), int(std::lround(q.y())))));
  }
  scene.lines.push_back(SceneLine<S>{a, b, S(3), S(20)});
  Image<std::uint8_t> frame;
  REQUIRE(render_scene(box.view(), cam, T_true, scene, frame));
  EdgeTracker<camera::Pinhole<S>> tracker(cam);
  REQUIRE(tracker.set_model(box.view(), wire));
  const std::size_t wire_edge = tracker.model().edges().size() - 1;
  REQUIRE(tracker.model().edges()[wire_edge].free_line);
  Vector6<S> delta;
  delta << S(0.003), S(-0.002), S(0.002), S(0.02), S(-0.015), S(0.01);
  REQUIRE(tracker.reset(se3::exp(delta) * T_true));
  EdgeFrameReport<S> report;
  for (int k = 0; k < 3; ++k) REQUIRE(tracker.track(ImageView<const std::uint8_t>(frame.view()), report));
  const Isometry3<S> error = report.T_camera_object * T_true.inverse();
  CHECK(so3::angle(so3::log(Matrix3<S>(error.linear()))) < S(0.5 * kPi / 180));
  CHECK((error * T_true.translation() - T_true.translation()).norm() < S(0.002));
  std::size_t wire_points = 0, wire_matched = 0;
  for (const auto& m : tracker.measurements()) {
    const auto& cp = tracker.control_points()[static_cast<std::size_t>(m.point)];
    if (static_cast<std::size_t>(cp.edge) != wire_edge) continue;
    ++wire_points;
    S base = 0;
    REQUIRE(edge_residual(cam, cp, report.T_camera_object, S(0), base));
    wire_matched += std::abs(base - m.offset[static_cast<std::size_t>(nearest_hypothesis(m, base))]) < S(1) ? 1 : 0;
  }
  CHECK(wire_points >= 8);
  CHECK(wire_matched >= wire_points * 8 / 10);
}

TEMPLATE_TEST_CASE("edge residual: analytic Jacobian matches finite differences", "[edge]", float, double) {
  using S = TestType;
  std::mt19937 rng(7);
  ControlPoint<S> cp;
  cp.point_object = Vector3<S>(S(0.03), S(-0.02), S(0.01));
  cp.pixel = Vector2<S>(S(330), S(250));
  cp.normal = Vector2<S>(S(0.6), S(0.8));
  const auto pinhole = edge_camera<S>();
  const camera::Camera<camera::Pinhole<S>, camera::BrownConrady<S>> distorted(
      pinhole, camera::BrownConrady<S>(S(-0.2), S(0.05), S(0.001), S(-0.002), S(0)));
  for (int trial = 0; trial < 5; ++trial) {
    Isometry3<S> T = random_pose<S>(rng, 0.5, 0.05);
    T.translation().z() += S(0.4);
    auto check = [&](const auto& cam) {
      S r = 0;
      Eigen::Matrix<S, 1, 6> J;
      REQUIRE(edge_residual(cam, cp, T, S(1.5), r, &J));
      const auto numeric = numeric_pose_jacobian<1, S>(
          [&](const Isometry3<S>& Tp) {
            S rp = 0;
            edge_residual(cam, cp, Tp, S(1.5), rp);
            return Eigen::Matrix<S, 1, 1>(rp);
          },
          T);
      CHECK(relative_error(J, numeric) < 20 * Tol<S>::jacobian);
    };
    check(pinhole);
    check(distorted);
  }
  Isometry3<S> behind = Isometry3<S>::Identity();
  behind.translation().z() = S(-1);
  S r = 0;
  CHECK(edge_residual(pinhole, cp, behind, S(0), r).code() == StatusCode::BehindCamera);
}

TEMPLATE_TEST_CASE("edge problem: the geometry kept for the last pose follows set() and set_camera()", "[edge]", float, double) {
  using S = TestType;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  const auto pinhole = edge_camera<S>();
  const Isometry3<S> T = box_pose<S>();
  std::vector<ControlPoint<S>> points(40);
  std::vector<EdgeMeasurement<S>> measurements(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    ControlPoint<S>& cp = points[i];
    cp.point_object = Vector3<S>(S(0.05 * u(rng)), S(0.035 * u(rng)), S(0.025 * u(rng)));
    Vector2<S> pixel = Vector2<S>::Zero();
    REQUIRE(pinhole.project(T * cp.point_object, pixel));
    const double a = 3.14159 * u(rng);
    cp.normal = Vector2<S>(S(std::cos(a)), S(std::sin(a)));
    cp.pixel = pixel + Vector2<S>(S(u(rng)), S(u(rng)));
    EdgeMeasurement<S>& m = measurements[i];
    m.point = static_cast<std::int32_t>(i);
    m.count = 2;
    m.offset = {S(2 * u(rng)), S(2 * u(rng)), S(0), S(0)};
  }
  // The normal equations and scale of a problem made fresh for the data at T.
  const auto fresh = [&](const auto& camera) {
    EdgeProblem<std::decay_t<decltype(camera)>> problem(camera);
    problem.set(points, measurements);
    problem.set_scale(S(2));
    solve::NormalEquations<S, 6> ne;
    REQUIRE(problem.linearize(T, ne));
    const Result<S> scale = problem.estimate_scale(T);
    REQUIRE(scale);
    return std::make_pair(ne, *scale);
  };
  EdgeProblem<camera::Pinhole<S>> kept(pinhole);
  kept.set(points, measurements);
  kept.set_scale(S(2));
  const auto linearize = [&](auto& problem) {
    solve::NormalEquations<S, 6> ne;
    REQUIRE(problem.linearize(T, ne));
    const Result<S> scale = problem.estimate_scale(T);  // at the pose just linearised
    REQUIRE(scale);
    return std::make_pair(ne, *scale);
  };
  const auto same = [](const auto& a, const auto& b) {
    return a.first.H == b.first.H && a.first.g == b.first.g && a.first.cost == b.first.cost && a.second == b.second;
  };
  const auto before = linearize(kept);
  CHECK(same(before, fresh(pinhole)));

  for (auto& m : measurements) m.offset[0] += S(0.5);  // new measurements
  kept.set(points, measurements);
  const auto moved = linearize(kept);
  CHECK(same(moved, fresh(pinhole)));
  CHECK(!same(moved, before));

  for (auto& cp : points) cp.pixel.x() += S(0.25);  // new control points
  kept.set(points, measurements);
  CHECK(same(linearize(kept), fresh(pinhole)));

  camera::Pinhole<S> zoomed = pinhole;  // another camera
  zoomed.fx *= S(1.01);
  kept.set_camera(zoomed);
  CHECK(same(linearize(kept), fresh(zoomed)));
}

TEMPLATE_TEST_CASE("search: sub-pixel edge, nearest vs strongest hypotheses, direction check", "[edge]", float, double) {
  using S = TestType;
  // Vertical steps: 200 -> 40 at x = 100.8 (anti-aliased), and a weaker 150 -> 200 at x = 94.5.
  Image<std::uint8_t> img(200, 100);
  for (int y = 0; y < 100; ++y)
    for (int x = 0; x < 200; ++x) {
      // pixel 101 covers [100.5, 101.5]: 30% of it is left of the edge at 100.8
      const double v = x < 95 ? 150.0 : x <= 100 ? 200.0 : x == 101 ? 0.3 * 200.0 + 0.7 * 40.0 : 40.0;
      img(x, y) = static_cast<std::uint8_t>(std::lround(v));
    }
  GradientImage<S> gradient;
  REQUIRE(gradient.reset(ImageView<const std::uint8_t>(img.view())));
  gradient.ensure(ImageView<const std::uint8_t>(img.view()), PixelBox::whole(200, 100));
  ControlPoint<S> cp;
  cp.pixel = Vector2<S>(S(98), S(50));
  cp.normal = Vector2<S>(S(1), S(0));
  std::vector<ControlPoint<S>> points{cp};
  std::vector<EdgeMeasurement<S>> found;
  SearchOptions<S> options;
  REQUIRE(search_edges(gradient, points, options, found));
  REQUIRE(found.size() == 1);
  REQUIRE(found[0].count == 2);
  CHECK(found[0].offset[0] == Approx(2.8).margin(0.2));   // strongest first: the 160 step at 100.8
  CHECK(found[0].offset[1] == Approx(-3.5).margin(0.2));  // the 50 step at 94.5
  options.max_hypotheses = 1;                             // RAPiD: the nearest maximum
  cp.pixel.x() = S(96);
  points = {cp};
  REQUIRE(search_edges(gradient, points, options, found));
  REQUIRE(found.size() == 1);
  CHECK(found[0].count == 1);
  CHECK(found[0].offset[0] == Approx(-1.5).margin(0.2));
  // With the normal at 60 deg to the gradient, the direction check rejects both edges.
  options.max_hypotheses = 4;
  points[0].normal = Vector2<S>(S(0.5), S(0.8660254));
  REQUIRE(search_edges(gradient, points, options, found));
  CHECK(found.empty());
  options.max_direction_angle = S(2);  // disabled
  REQUIRE(search_edges(gradient, points, options, found));
  CHECK(found.size() == 1);
  options.range = 0;
  CHECK(search_edges(gradient, points, options, found).code() == StatusCode::InvalidArgument);
}

TEMPLATE_TEST_CASE("search: the contrast memory is kept per site along an edge (sign and strength)", "[edge]", float, double) {
  using S = TestType;
  // One vertical edge at x = 100 whose contrast flips halfway down: bright -> dark in the
  // top half (g_x < 0), dark -> bright in the bottom half (g_x > 0), as a crease between two
  // printed faces can.
  Image<std::uint8_t> img(200, 100);
  for (int y = 0; y < 100; ++y)
    for (int x = 0; x < 200; ++x) img(x, y) = static_cast<std::uint8_t>((x < 100) == (y < 50) ? 200 : 40);
  GradientImage<S> gradient;
  REQUIRE(gradient.reset(ImageView<const std::uint8_t>(img.view())));
  gradient.ensure(ImageView<const std::uint8_t>(img.view()), PixelBox::whole(200, 100));
  // Model edge 0 runs down the image; two control points at a quarter and three quarters.
  ControlPoint<S> top, bottom;
  top.pixel = Vector2<S>(S(98), S(25));
  bottom.pixel = Vector2<S>(S(98), S(75));
  top.normal = bottom.normal = Vector2<S>(S(1), S(0));
  top.edge = bottom.edge = 0;
  top.edge_t = S(0.25);
  bottom.edge_t = S(0.75);
  const std::vector<ControlPoint<S>> points{top, bottom};
  EdgeAppearance<S> appearance;
  appearance.reset(1);
  REQUIRE(appearance.site(top) >= 0);
  REQUIRE(appearance.site(top) != appearance.site(bottom));
  CHECK(appearance.site(ControlPoint<S>()) == -1);  // no edge: no site
  SearchOptions<S> options;
  std::vector<EdgeMeasurement<S>> found;
  REQUIRE(search_edges(gradient, points, options, found, &appearance));  // nothing known: both found
  REQUIRE(found.size() == 2);
  CHECK(found[0].sign[0] == -1);
  CHECK(found[1].sign[0] == 1);
  const S strength = found[0].strength[0];
  // The memory learnt (one sign per site): both still found. A single sign per edge could
  // keep only one of them.
  appearance.sign[std::size_t(appearance.site(top))] = -1;
  appearance.sign[std::size_t(appearance.site(bottom))] = 1;
  REQUIRE(search_edges(gradient, points, options, found, &appearance));
  CHECK(found.size() == 2);
  // Swapped: each site now expects the other polarity and finds nothing.
  appearance.sign[std::size_t(appearance.site(top))] = 1;
  appearance.sign[std::size_t(appearance.site(bottom))] = -1;
  REQUIRE(search_edges(gradient, points, options, found, &appearance));
  CHECK(found.empty());
  // Strength: with contrast_tolerance 0.5, a site that remembers 3x the contrast rejects it.
  appearance.forget();
  options.contrast_tolerance = S(0.5);
  appearance.strength[std::size_t(appearance.site(top))] = strength;
  appearance.strength[std::size_t(appearance.site(bottom))] = S(3) * strength;
  REQUIRE(search_edges(gradient, points, options, found, &appearance));
  REQUIRE(found.size() == 1);
  CHECK(found[0].point == 0);
}

namespace {
/// The starts of posekit_test::track_starts (edge_scene.hpp) that converged, each checked to
/// have sampled the model (more than 150 control points) and each failure reported.
template <typename Tracker, typename S = typename Tracker::Scalar>
int converged_starts(const EdgeScene<S>& scene, const EdgeTrackerOptions<S>& options, double degrees, double metres, int trials,
                     unsigned seed) {
  int converged = 0, trial = 0;
  for (const StartOutcome& o : track_starts<Tracker>(scene, options, degrees, metres, trials, seed)) {
    REQUIRE(o.status);
    CHECK(o.points > 150);
    if (o.converged())
      ++converged;
    else
      WARN("start " << trial << " (" << degrees << " deg, " << metres * 1000 << " mm): ended " << o.rotation_deg << " deg, "
                    << o.translation_mm << " mm, " << to_string(o.state) << ", fitness " << o.fitness);
    ++trial;
  }
  return converged;
}

template <typename S>
EdgeScene<S> rendered_cluttered_scene() {
  EdgeScene<S> scene = cluttered_scene<S>();
  REQUIRE(scene.render());
  return scene;
}

template <typename S>
EdgeTrackerOptions<S> static_frame_options() {
  EdgeTrackerOptions<S> options;
  options.motion.enabled = false;  // the same frame again is no motion
  return options;
}
}  // namespace

TEMPLATE_TEST_CASE("edge tracker: converges to under 0.5 deg / 2 mm on cluttered, occluded synthetic frames", "[edge][tracker]",
                   float, double) {
  using S = TestType;
  const EdgeScene<S> scene = rendered_cluttered_scene<S>();
  using Tracker = EdgeTracker<camera::Pinhole<S>>;
  // Every start: 3 deg / 5 mm (about 7 px of image motion) and 5 deg / 1 cm (up to ~20 px;
  // docs/edge.md has 40 starts of each, all converged).
  CHECK(converged_starts<Tracker>(scene, static_frame_options<S>(), 3.0, 0.005, 8, 11) == 8);
  CHECK(converged_starts<Tracker>(scene, static_frame_options<S>(), 5.0, 0.01, 16, 12) == 16);
}

TEMPLATE_TEST_CASE(
    "edge tracker: a small distant box turned about the camera's vertical axis is turned back (the weak direction)",
    "[edge][tracker]", float, double) {
  using S = TestType;
  // An 84 mm box 0.65 m away, seen face-on from 25 deg above (visp_mbt_cube's geometry): a
  // turn about the camera's vertical axis through its centre changes the outline by a pixel
  // or two. In increments about the camera that turn is a rotation traded against a sideways
  // translation, with a Jacobi-scaled eigenvalue of 1e-4 to 3.5e-4 of the largest; about the
  // box's centre (the tracker's pivot) it is one direction of its own. Either way it must be
  // turned back, at the default threshold and at sqrt(eps) (3.5e-4 in float), where a float
  // solver stepping about the camera kept the whole 3 deg (docs/edge.md, "The weak direction").
  EdgeScene<S> scene;
  scene.camera = camera::Pinhole<S>(S(548), S(542), S(339), S(235), 640, 480);
  scene.mesh = render::make_box<S>(Vector3<S>(S(0.084), S(0.084), S(0.084)));
  scene.T_true = look_pose<S>(Vector3<S>(S(25 * kPi / 180), S(0), S(0)), Vector3<S>(S(0), S(0), S(0.65)));
  REQUIRE(scene.render());
  const Vector3<S> centre = scene.T_true.translation();  // make_box is centred on its origin
  const auto track_from = [&](double degrees, const EdgeTrackerOptions<S>& options) {
    Isometry3<S> turn = Isometry3<S>::Identity();
    turn.linear() = so3::exp(Vector3<S>(S(0), S(degrees * kPi / 180), S(0)));
    turn.translation() = centre - turn.linear() * centre;
    EdgeTracker<camera::Pinhole<S>> tracker(scene.camera, options);
    REQUIRE(tracker.set_model(scene.mesh.view()));
    Isometry3<S> prior = turn * scene.T_true;
    REQUIRE(tracker.reset(prior));
    EdgeFrameReport<S> report;
    for (int k = 0; k < 4; ++k) {
      REQUIRE(tracker.track(ImageView<const std::uint8_t>(scene.frame.view()), report, &prior));
      prior = tracker.pose();
    }
    return rotation_error_deg(tracker.pose(), scene.T_true);
  };
  const EdgeTrackerOptions<S> defaults;
  CHECK(defaults.solver.degeneracy_threshold == solve::default_degeneracy_threshold<S>());
  EdgeTrackerOptions<S> coarse;
  coarse.solver.degeneracy_threshold = std::sqrt(std::numeric_limits<S>::epsilon());
  for (const double degrees : {3.0, -3.0}) {
    CAPTURE(degrees);
    CHECK(track_from(degrees, defaults) < 0.5);
    CHECK(track_from(degrees, coarse) < 0.5);
  }
}

TEMPLATE_TEST_CASE("edge tracker: the shift search brings 2 cm lateral starts into the coarse search's reach", "[edge][tracker]",
                   float, double) {
  using S = TestType;
  const EdgeScene<S> scene = rendered_cluttered_scene<S>();
  using Tracker = EdgeTracker<camera::Pinhole<S>>;
  EdgeTrackerOptions<S> with = static_frame_options<S>(), without = with;
  without.shift_search_radius = 0;
  const int shifted = converged_starts<Tracker>(scene, with, 5.0, 0.02, 12, 9);
  const int plain = converged_starts<Tracker>(scene, without, 5.0, 0.02, 12, 9);
  INFO("5 deg / 2 cm: " << shifted << " of 12 with the shift search, " << plain << " without");
  CHECK(shifted == 12);
  CHECK(plain < shifted);
}

TEMPLATE_TEST_CASE("edge tracker: multi-hypothesis Tukey succeeds where RAPiD is pulled by distractor edges", "[edge][tracker]",
                   float, double) {
  using S = TestType;
  EdgeScene<S> scene;
  // Distractors: a dark line parallel to two of the visible outline edges, 4 px outside them
  // (a shadow, a printed border). For points predicted outside the object the nearest edge is
  // then the distractor; the other edges have none, so no single pose explains all of them.
  REQUIRE(scene.render());
  const Image<std::uint8_t> clean = scene.frame;
  {
    EdgeModel<S> model;
    REQUIRE(model.build(scene.mesh.view()));
    model.classify(scene.T_true);
    render::Renderer<S> renderer;
    render::RenderMaps<S> maps;
    REQUIRE(renderer.render(scene.mesh.view(), scene.camera, scene.T_true, maps));
    for (std::size_t i = 0; i < model.edges().size(); ++i) {
      const ModelEdge& e = model.edges()[i];
      if (!model.candidate(i) || !e.crease) continue;
      Vector2<S> a = Vector2<S>::Zero(), b = Vector2<S>::Zero();
      if (!scene.camera.project(scene.T_true * model.vertices()[static_cast<std::size_t>(e.a)], a) ||
          !scene.camera.project(scene.T_true * model.vertices()[static_cast<std::size_t>(e.b)], b))
        continue;
      const Vector2<S> d = (b - a).normalized(), n(-d.y(), d.x());
      for (const S side : {S(1), S(-1)}) {
        const Vector2<S> probe = S(0.5) * (a + b) + side * S(5) * n;
        const int x = static_cast<int>(std::lround(probe.x())), y = static_cast<int>(std::lround(probe.y()));
        if (x < 0 || y < 0 || x >= scene.camera.width || y >= scene.camera.height || std::isfinite(maps.depth(x, y))) continue;
        if (scene.options.lines.size() < 2 && (b - a).norm() > S(60))
          scene.options.lines.push_back({a + side * S(4) * n, b + side * S(4) * n, S(2), S(20)});  // outside: on the background
      }
    }
  }
  REQUIRE(scene.options.lines.size() == 2);
  REQUIRE(scene.render());
  CHECK(scene.frame.data()[0] == clean.data()[0]);  // same noise seed: only the lines differ
  using Robust = EdgeTracker<camera::Pinhole<S>>;
  using Rapid = EdgeTracker<camera::Pinhole<S>, robust::L2<S>>;
  EdgeTrackerOptions<S> rapid = rapid_options<S>();
  rapid.motion.enabled = false;
  const int robust_ok = converged_starts<Robust>(scene, static_frame_options<S>(), 3.0, 0.005, 8, 21);
  const int rapid_ok = converged_starts<Rapid>(scene, rapid, 3.0, 0.005, 8, 21);
  INFO("multi-hypothesis Tukey " << robust_ok << "/8, RAPiD " << rapid_ok << "/8");
  // Measured: Tukey 8/8, RAPiD 3/8 (float and double).
  CHECK(robust_ok == 8);
  CHECK(rapid_ok <= 4);
}

TEMPLATE_TEST_CASE("edge tracker: coarse levels run only when full resolution matches too little", "[edge][tracker]", float,
                   double) {
  using S = TestType;
  EdgeScene<S> scene = rendered_cluttered_scene<S>();
  const EdgeTrackerOptions<S> options = static_frame_options<S>();  // 3 levels, 2 full-resolution searches
  EdgeTracker<camera::Pinhole<S>> tracker(scene.camera, options);
  REQUIRE(tracker.set_model(scene.mesh.view()));
  REQUIRE(tracker.reset(scene.T_true));
  EdgeFrameReport<S> report;
  REQUIRE(tracker.track(ImageView<const std::uint8_t>(scene.frame.view()), report));
  CHECK(report.searches == 4);  // after reset(): always coarse-to-fine (2 coarse + 2 full)
  REQUIRE(tracker.track(ImageView<const std::uint8_t>(scene.frame.view()), report));
  CHECK(report.searches == 2);  // well matched at full resolution: no coarse pass
  CHECK(report.state == TrackingState::Tracking);
  // The object jumps ~2 cm sideways (~27 px, beyond the full-resolution reach of 8 px): the
  // full-resolution pass matches little, the coarse-to-fine pass from the same prediction
  // finds it.
  const Isometry3<S> before = scene.T_true;
  scene.T_true.translation().x() += S(0.02);
  REQUIRE(scene.render());
  EdgeTracker<camera::Pinhole<S>> fine_only(scene.camera, [&] {
    EdgeTrackerOptions<S> o = options;
    o.levels = 1;
    return o;
  }());
  REQUIRE(fine_only.set_model(scene.mesh.view()));
  REQUIRE(fine_only.reset(before));
  EdgeFrameReport<S> fine_report;
  REQUIRE(fine_only.track(ImageView<const std::uint8_t>(scene.frame.view()), fine_report));
  CHECK(translation_error_mm(fine_only.pose(), scene.T_true) > 5.0);  // out of reach at full resolution
  REQUIRE(tracker.track(ImageView<const std::uint8_t>(scene.frame.view()), report));
  CHECK(report.searches == 2 + 4);
  CHECK(rotation_error_deg(tracker.pose(), scene.T_true) < 0.5);
  CHECK(translation_error_mm(tracker.pose(), scene.T_true) < 2.0);
  CHECK(report.state == TrackingState::Tracking);
}

TEMPLATE_TEST_CASE("edge tracker: bad input gives a Status and leaves the pose unchanged", "[edge][tracker]", float, double) {
  using S = TestType;
  EdgeScene<S> scene;
  REQUIRE(scene.render());
  const ImageView<const std::uint8_t> frame(scene.frame.view());
  EdgeTracker<camera::Pinhole<S>> tracker(scene.camera);
  EdgeFrameReport<S> report;
  CHECK(tracker.track(frame, report).code() == StatusCode::InvalidArgument);  // no model
  REQUIRE(tracker.set_model(scene.mesh.view()));
  CHECK(tracker.track(frame, report).code() == StatusCode::InvalidArgument);  // no pose
  Isometry3<S> behind = scene.T_true;
  behind.translation().z() = S(-0.4);
  CHECK(tracker.reset(behind).code() == StatusCode::BehindCamera);
  Isometry3<S> nan_pose = scene.T_true;
  nan_pose.translation().x() = std::numeric_limits<S>::quiet_NaN();
  CHECK(tracker.reset(nan_pose).code() == StatusCode::NonFinite);
  REQUIRE(tracker.reset(scene.T_true));
  CHECK(tracker.track(ImageView<const std::uint8_t>(), report).code() == StatusCode::EmptyInput);
  Image<std::uint8_t> small(320, 240);
  CHECK(tracker.track(ImageView<const std::uint8_t>(small.view()), report).code() == StatusCode::SizeMismatch);
  CHECK(tracker.pose().isApprox(se3::normalized(scene.T_true)));
  // The model entirely outside the image: processed, Lost, pose kept.
  Isometry3<S> away = scene.T_true;
  away.translation().x() = S(2);
  REQUIRE(tracker.reset(away));
  REQUIRE(tracker.track(frame, report));
  CHECK(report.state == TrackingState::Lost);
  CHECK(report.points == 0);
  CHECK(report.reason.code() == StatusCode::TooFewCorrespondences);
  CHECK(tracker.pose().isApprox(se3::normalized(away)));
  // A blank image: no edges, Lost, pose kept.
  Image<std::uint8_t> blank(640, 480, 128);
  REQUIRE(tracker.reset(scene.T_true));
  REQUIRE(tracker.track(ImageView<const std::uint8_t>(blank.view()), report));
  CHECK(report.state == TrackingState::Lost);
  CHECK(tracker.pose().isApprox(se3::normalized(scene.T_true)));
  // Bad options: the tracker says so.
  EdgeTrackerOptions<S> bad;
  bad.search.range = 0;
  EdgeTracker<camera::Pinhole<S>> broken(scene.camera, bad);
  CHECK(broken.status().code() == StatusCode::InvalidArgument);
  CHECK(broken.set_model(scene.mesh.view()).code() == StatusCode::InvalidArgument);
}

TEMPLATE_TEST_CASE("edge primitives: RANSAC keeps each edge's collinear hypotheses and drops edges no line explains", "[edge]",
                   float, double) {
  using S = TestType;
  std::vector<ControlPoint<S>> points;
  std::vector<EdgeMeasurement<S>> found;
  auto add = [&](std::int32_t edge, const Vector2<S>& pixel, const Vector2<S>& normal, std::initializer_list<S> offsets) {
    ControlPoint<S> cp;
    cp.pixel = pixel;
    cp.normal = normal;
    cp.edge = edge;
    points.push_back(cp);
    EdgeMeasurement<S> m;
    m.point = std::int32_t(points.size() - 1);
    for (const S d : offsets) {
      m.offset[std::size_t(m.count)] = d;
      m.strength[std::size_t(m.count)] = S(20);
      m.sign[std::size_t(m.count)] = 1;
      ++m.count;
    }
    found.push_back(m);
  };
  // Edge 0: 16 points on y = 100, the image edge at y = 102 (offset 2); most also see a
  // distractor at a varying offset; 3 see only the distractor.
  for (int i = 0; i < 16; ++i) {
    const Vector2<S> p(S(100 + 6 * i), S(100));
    if (i % 5 == 4)
      add(0, p, Vector2<S>(0, 1), {S(-4) - S(i % 3)});
    else
      add(0, p, Vector2<S>(0, 1), {S(-3) + S(i % 4), S(2) + S(0.1) * S(i % 3 - 1)});
  }
  // Edge 1: 8 points whose matches scatter (texture): no line explains half of them.
  const S scatter[8] = {S(-6), S(5), S(-1), S(7), S(-7), S(3), S(-4), S(6)};
  for (int i = 0; i < 8; ++i) add(1, Vector2<S>(S(300), S(100 + 7 * i)), Vector2<S>(1, 0), {scatter[i]});
  // Edge 2: 3 points, fewer than min_points: left as they are.
  for (int i = 0; i < 3; ++i) add(2, Vector2<S>(S(400 + 6 * i), S(300)), Vector2<S>(0, 1), {S(1), S(-5)});

  const auto dropped = fit_edge_primitives(points, found, PrimitiveOptions<S>());
  REQUIRE(dropped);
  CHECK(*dropped == 1);
  std::size_t edge0 = 0, edge2 = 0;
  for (const auto& m : found) {
    const auto& cp = points[std::size_t(m.point)];
    CHECK(cp.edge != 1);
    if (cp.edge == 0) {
      ++edge0;
      REQUIRE(m.count == 1);
      CHECK(std::abs(m.offset[0] - S(2)) < S(0.2));  // the hypothesis on the line
    }
    if (cp.edge == 2) {
      ++edge2;
      CHECK(m.count == 2);
    }
  }
  CHECK(edge0 == 13);  // the 3 distractor-only points lost their measurement
  CHECK(edge2 == 3);
  PrimitiveOptions<S> bad;
  bad.inlier_distance = 0;
  CHECK(fit_edge_primitives(points, found, bad).status().code() == StatusCode::InvalidArgument);
}

TEMPLATE_TEST_CASE("gradient by tiles: the eager gradient's values on the tiles asked for, the same box readable", "[edge]",
                   float, double) {
  using S = TestType;
  Image<std::uint8_t> img(203, 101);  // sizes that are not multiples of the 16-pixel tile
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> grey(0, 255);
  for (int y = 0; y < img.height(); ++y)
    for (int x = 0; x < img.width(); ++x) img(x, y) = static_cast<std::uint8_t>(grey(rng));
  const ImageView<const std::uint8_t> view(img.view());
  GradientImage<S> eager, tiled;
  REQUIRE(eager.reset(view));
  REQUIRE(tiled.reset(view, /*by_tiles=*/true));
  PixelBox box;
  box.add(10, 5);
  box.add(190, 95);
  eager.ensure(view, box);
  tiled.ensure(view, box);
  CHECK(tiled.computed().x0 == eager.computed().x0);  // the same pixels readable
  CHECK(tiled.computed().y1 == eager.computed().y1);
  PixelBox asked;  // touches tiles (0..1, 0) and the image's edge
  asked.add(-3, 0);
  asked.add(17, 9);
  tiled.ensure_tiles(view, asked);
  PixelBox far;  // the last row and column of tiles
  far.add(200, 97);
  far.add(202, 100);
  tiled.ensure_tiles(view, far);
  eager.ensure(view, PixelBox::whole(203, 101));
  for (int y = 1; y < 16; ++y)
    for (int x = 1; x < 32; ++x) {
      CAPTURE(x, y);
      REQUIRE(tiled.image()(x, y) == eager.image()(x, y));  // the same Sobel, bit for bit
    }
  for (int y = 96; y <= 99; ++y)
    for (int x = 192; x <= 201; ++x) {
      CAPTURE(x, y);
      REQUIRE(tiled.image()(x, y) == eager.image()(x, y));
    }
  CHECK(tiled.at(S(20.5), S(7.25)) == eager.at(S(20.5), S(7.25)));
  // A second frame forgets the tiles: an asked tile is recomputed from the new image.
  for (int y = 0; y < img.height(); ++y)
    for (int x = 0; x < img.width(); ++x) img(x, y) = static_cast<std::uint8_t>(x);
  REQUIRE(tiled.reset(view, true));
  tiled.ensure(view, box);
  tiled.ensure_tiles(view, asked);
  CHECK(tiled.image()(12, 8).x() == Approx(1.0));  // d(x)/dx = 1 grey level per pixel
  CHECK(tiled.image()(12, 8).y() == Approx(0.0));
}
