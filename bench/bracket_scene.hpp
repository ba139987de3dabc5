// The grey-image benchmarks' scene: the synthetic bracket (render/mesh.hpp) 45 cm from a
// 640x480 camera, sliding 2 mm per frame over 16 frames (edge/synthetic.hpp: flat shading,
// clutter, noise), with its exact poses.
#pragma once

#include <posekit/edge/synthetic.hpp>
#include <posekit/render/mesh.hpp>

#include <cstdint>
#include <vector>

namespace posekit_bench {

struct BracketScene {
  using S = float;
  posekit::camera::Pinhole<S> camera{S(600), S(600), S(319.5), S(239.5), 640, 480};
  posekit::render::Mesh<S> mesh = posekit::render::make_bracket<S>();
  std::vector<posekit::Image<std::uint8_t>> frames;
  std::vector<posekit::Isometry3<S>> poses;
  BracketScene() {
    posekit::Isometry3<S> T = posekit::Isometry3<S>::Identity();
    T.linear() = posekit::so3::exp(posekit::Vector3<S>(S(-2.2), S(0.5), S(0.3)));
    T.translation() = posekit::Vector3<S>(S(-0.01), S(0.01), S(0.45));
    posekit::edge::SceneOptions<S> options;
    for (int k = 0; k < 16; ++k) {
      posekit::Isometry3<S> Tk = T;
      Tk.translation().x() += S(0.002) * S(k);
      options.seed = unsigned(k + 1);
      frames.emplace_back();
      posekit::edge::render_scene(mesh.view(), camera, Tk, options, frames.back());
      poses.push_back(Tk);
    }
  }
};

/// The scene, built once.
inline const BracketScene& bracket_scene() {
  static const BracketScene s;
  return s;
}

}  // namespace posekit_bench
