#pragma once
/// \file
/// Synthetic grey frames for edge tracking, with a known pose: the model drawn by the software
/// renderer with flat Lambertian shading over a cluttered background, optional distractor
/// lines, a partial occluder and sensor noise. Tests and benchmarks use it so that nothing
/// needs a video; it is also a small worked example of composing render/ for images.
///
///     edge::SceneOptions<double> scene;                        // 2x2 supersampled, noise 2 grey levels
///     Image<std::uint8_t> frame;
///     edge::render_scene(mesh.view(), pinhole, T_camera_object, scene, frame);
///
/// Shading: I = ambient + diffuse * max(0, -n_c . l) per face (n_c the face normal in the camera
/// frame, l the light direction), so faces meeting at a crease differ in brightness, plus an
/// optional printed texture (a sum of sines of the object point). The
/// background is a smooth ramp plus a checker of `checker` pixels (texture that is not the
/// model). Rendering is 2x2 supersampled (pixel (x, y) averages the high-resolution samples
/// at (x -+ 1/4, y -+ 1/4)), so edges are anti-aliased and locatable to sub-pixel accuracy.

#include <posekit/camera/pinhole.hpp>
#include <posekit/core/image.hpp>
#include <posekit/core/status.hpp>
#include <posekit/render/renderer.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

namespace posekit {
namespace edge {

template <typename Scalar>
struct SceneLine {
  Vector2<Scalar> a, b;  ///< end points, pixels
  Scalar width = Scalar(2);
  Scalar intensity = Scalar(30);
};

template <typename Scalar>
struct SceneOptions {
  Scalar ambient = Scalar(50);
  Scalar diffuse = Scalar(170);
  Vector3<Scalar> light = Vector3<Scalar>(Scalar(0.4), Scalar(0.5), Scalar(1)).normalized();  ///< toward the scene
  Scalar background = Scalar(110);                                                            ///< mean background grey level
  Scalar background_ramp = Scalar(30);                                                        ///< left-to-right brightness change
  Scalar checker_contrast = Scalar(12);      ///< +- grey levels of the background checker
  int checker = 24;                          ///< checker cell, pixels (0: none)
  std::vector<SceneLine<Scalar>> lines;      ///< distractors drawn on the background (under the model)
  std::vector<SceneLine<Scalar>> occluders;  ///< drawn over everything
  Scalar noise_sigma = Scalar(2);            ///< Gaussian noise, grey levels
  /// Printed texture on the model's faces: + texture_contrast / 3 (sin k x + sin k y + sin k z)
  /// at the object point (x, y, z), k = 2 pi / texture_period. 0: flat shading only.
  Scalar texture_contrast = Scalar(0);
  Scalar texture_period = Scalar(0.02);  ///< model units
  unsigned seed = 1;
};

namespace detail {
template <typename Scalar>
Scalar distance_to_segment(const Vector2<Scalar>& p, const Vector2<Scalar>& a, const Vector2<Scalar>& b) {
  const Vector2<Scalar> ab = b - a;
  const Scalar t = std::clamp((p - a).dot(ab) / std::max(ab.squaredNorm(), Scalar(1e-12)), Scalar(0), Scalar(1));
  return (a + t * ab - p).norm();
}
}  // namespace detail

/// Renders one frame of the model at T_camera_object into `out` (resized to the camera's size).
/// Ok, or the renderer's Status for a bad mesh, camera or pose.
template <typename Scalar>
Status render_scene(const render::MeshView<Scalar>& mesh, const camera::Pinhole<Scalar>& camera,
                    const Isometry3<Scalar>& T_camera_object, const SceneOptions<Scalar>& options, Image<std::uint8_t>& out) {
  camera::Pinhole<Scalar> hi(Scalar(2) * camera.fx, Scalar(2) * camera.fy, Scalar(2) * camera.cx + Scalar(0.5),
                             Scalar(2) * camera.cy + Scalar(0.5), 2 * camera.width, 2 * camera.height);
  render::Renderer<Scalar> renderer;
  render::RenderMaps<Scalar> maps;
  if (const Status s = renderer.render(mesh, hi, T_camera_object, maps); !s) return s;
  const Isometry3<Scalar> T_object_camera = T_camera_object.inverse();
  const Scalar k = Scalar(2 * kPi) / options.texture_period;
  std::mt19937 rng(options.seed);
  std::normal_distribution<double> noise(0.0, static_cast<double>(options.noise_sigma));
  out.resize(camera.width, camera.height);
  auto shade_background = [&](Scalar u, Scalar v) {
    Scalar g = options.background + options.background_ramp * (u / Scalar(camera.width) - Scalar(0.5));
    if (options.checker > 0) {
      const int cu = static_cast<int>(std::floor(u / Scalar(options.checker)));
      const int cv = static_cast<int>(std::floor(v / Scalar(options.checker)));
      g += ((cu + cv) & 1) ? options.checker_contrast : -options.checker_contrast;
    }
    for (const auto& line : options.lines)
      if (detail::distance_to_segment(Vector2<Scalar>(u, v), line.a, line.b) <= line.width / 2) g = line.intensity;
    return g;
  };
  for (int y = 0; y < camera.height; ++y)
    for (int x = 0; x < camera.width; ++x) {
      Scalar sum = 0;
      for (int sy = 0; sy < 2; ++sy)
        for (int sx = 0; sx < 2; ++sx) {
          const int X = 2 * x + sx, Y = 2 * y + sy;
          const Scalar u = Scalar(x) + (sx ? Scalar(0.25) : Scalar(-0.25));
          const Scalar v = Scalar(y) + (sy ? Scalar(0.25) : Scalar(-0.25));
          Scalar g;
          if (std::isfinite(maps.depth(X, Y))) {
            const Scalar lambert = std::max(Scalar(0), -maps.normal(X, Y).dot(options.light));
            g = options.ambient + options.diffuse * lambert;
            if (options.texture_contrast != 0) {
              const Vector3<Scalar> P = T_object_camera * maps.vertex(X, Y);
              g += options.texture_contrast / Scalar(3) * (std::sin(k * P.x()) + std::sin(k * P.y()) + std::sin(k * P.z()));
            }
          } else {
            g = shade_background(u, v);
          }
          for (const auto& line : options.occluders)
            if (detail::distance_to_segment(Vector2<Scalar>(u, v), line.a, line.b) <= line.width / 2) g = line.intensity;
          sum += g;
        }
      const double value = static_cast<double>(sum) / 4.0 + noise(rng);
      out(x, y) = static_cast<std::uint8_t>(std::clamp(std::lround(value), 0L, 255L));
    }
  return Status::ok();
}

}  // namespace edge
}  // namespace posekit
