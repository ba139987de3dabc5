#pragma once
// A synthetic depth frame of two objects (the bracket and a block) before a wall, for the
// multi-object tracker's tests.
#include <posekit/core/so3.hpp>
#include <posekit/render/mesh.hpp>
#include <posekit/render/renderer.hpp>

#include <catch2/catch.hpp>

namespace posekit_test {
/// Two objects before a wall, moving 1 mm and 0.6 deg per frame: the depth frame (no noise;
/// NaN where nothing is seen) and their true poses.
template <typename S>
struct TwoObjectScene {
  posekit::camera::Pinhole<S> pinhole{S(525), S(525), S(319.5), S(239.5), 640, 480};
  posekit::render::Mesh<S> part = posekit::render::make_bracket<S>();
  posekit::render::Mesh<S> block = posekit::render::make_box<S>(posekit::Vector3<S>(S(0.08), S(0.05), S(0.03)));
  posekit::render::Mesh<S> wall = posekit::render::make_box<S>(posekit::Vector3<S>(S(4), S(3), S(0.02)));
  posekit::render::Renderer<S> renderer;
  posekit::render::RenderMaps<S> maps;

  posekit::Isometry3<S> pose(int object, int k) const {
    const double side = object == 0 ? -1 : 1;
    posekit::Isometry3<S> T = posekit::Isometry3<S>::Identity();
    T.linear() = posekit::so3::exp(posekit::Vector3<S>(S(2.2 + 0.01 * k), S(0.4 * side), S(0.3)));
    T.translation() = posekit::Vector3<S>(S(side * 0.09 + 0.001 * k), S(0.01 * side), S(0.55));
    return T;
  }
  void frame(int k, posekit::Image<S>& depth) {
    posekit::render::RenderOptions<S> more;
    more.clear = false;
    more.cull_back_faces = false;
    REQUIRE(renderer.render(part.view(), pinhole, pose(0, k), maps));
    REQUIRE(renderer.render(block.view(), pinhole, pose(1, k), maps, more));
    posekit::Isometry3<S> T_wall = posekit::Isometry3<S>::Identity();
    T_wall.translation().z() = S(0.9);
    REQUIRE(renderer.render(wall.view(), pinhole, T_wall, maps, more));
    depth = maps.depth;
  }
};
}  // namespace posekit_test
