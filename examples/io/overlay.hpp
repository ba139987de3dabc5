#pragma once
// Overlays for the tracking examples: an RGB canvas over a frame, the model's visible edges at
// a pose drawn in the tracking state's colour (green Tracking, yellow Uncertain, red Lost), and
// marks for each cue's matches. Written as PNG through stb (Debian's libstb).

#include <posekit/core/tracking_state.hpp>
#include <posekit/edge/control_points.hpp>
#include <posekit/edge/model.hpp>
#include <posekit/edge/problem.hpp>
#include <posekit/render/renderer.hpp>

#include <stb/stb_image_write.h>

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

namespace posekit_examples {

struct Rgb {
  unsigned char r, g, b;
};

/// The colour of a tracking state: green Tracking, yellow Uncertain, red Lost.
inline Rgb state_colour(posekit::TrackingState state) {
  switch (state) {
    case posekit::TrackingState::Tracking: return {40, 230, 40};
    case posekit::TrackingState::Uncertain: return {250, 210, 30};
    case posekit::TrackingState::Lost: break;
  }
  return {240, 40, 40};
}

/// An 8-bit RGB image to draw on.
struct Canvas {
  std::vector<unsigned char> rgb;
  int width = 0, height = 0;

  /// The grey image as RGB.
  void from_grey(const posekit::Image<std::uint8_t>& grey) {
    width = grey.width();
    height = grey.height();
    rgb.resize(static_cast<std::size_t>(width) * static_cast<std::size_t>(height) * 3);
    for (std::size_t i = 0; i < grey.size(); ++i) rgb[3 * i] = rgb[3 * i + 1] = rgb[3 * i + 2] = grey.data()[i];
  }

  /// A square of side 2 radius + 1 centred on the pixel nearest q (clipped to the image).
  template <typename Scalar>
  void put(const posekit::Vector2<Scalar>& q, Rgb c, int radius = 0) {
    if (!q.allFinite()) return;
    const long x0 = std::lround(double(q.x())), y0 = std::lround(double(q.y()));
    for (long y = y0 - radius; y <= y0 + radius; ++y)
      for (long x = x0 - radius; x <= x0 + radius; ++x) {
        if (x < 0 || y < 0 || x >= width || y >= height) continue;
        unsigned char* p = &rgb[static_cast<std::size_t>(3 * (y * width + x))];
        p[0] = c.r;
        p[1] = c.g;
        p[2] = c.b;
      }
  }

  /// Writes the canvas as a PNG; false when the file cannot be written.
  bool write_png(const std::string& path) const {
    return stbi_write_png(path.c_str(), width, height, 3, rgb.data(), width * 3) != 0;
  }
};

/// Each control point's matched edge (the hypothesis nearest the model at T, within
/// match_distance pixels) as a blue square.
template <typename Camera, typename Points, typename Measurements, typename Scalar>
void draw_edge_matches(Canvas& canvas, const Camera& camera, const Points& points, const Measurements& measurements,
                       const posekit::Isometry3<Scalar>& T, Scalar match_distance) {
  for (const auto& m : measurements) {
    const auto& cp = points[static_cast<std::size_t>(m.point)];
    Scalar base = 0;
    if (!posekit::edge::edge_residual(camera, cp, T, Scalar(0), base)) continue;
    const int best = posekit::edge::nearest_hypothesis(m, base);
    if (std::abs(base - m.offset[std::size_t(best)]) > match_distance) continue;
    canvas.put(posekit::Vector2<Scalar>(cp.pixel + m.offset[std::size_t(best)] * cp.normal), {40, 120, 255}, 1);
  }
}

/// The particle filter's spread: each particle's model origin, projected, as an orange dot.
/// `T_view_particle` takes the particles' camera frame to the drawing camera's.
template <typename Camera, typename Filter>
void draw_particles(Canvas& canvas, const Camera& camera, const Filter& filter,
                    const posekit::Isometry3<typename Camera::Scalar>& T_view_particle =
                        posekit::Isometry3<typename Camera::Scalar>::Identity()) {
  for (const auto& p : filter.particles()) {
    posekit::Vector2<typename Camera::Scalar> q;
    if (camera.project(posekit::Vector3<typename Camera::Scalar>(T_view_particle * p.T.translation()), q))
      canvas.put(q, Rgb{255, 140, 0});
  }
}

/// The model's visible edges (silhouette and creases, hidden ones removed by the z-buffer) at a
/// pose, sampled every pixel, for drawing.
template <typename Scalar>
struct ModelOutline {
  posekit::edge::EdgeModel<Scalar> model;
  posekit::render::Renderer<Scalar> renderer;
  posekit::render::RenderMaps<Scalar> maps;
  std::vector<posekit::edge::ControlPoint<Scalar>> dense;

  posekit::Status build(const posekit::render::MeshView<Scalar>& mesh) { return model.build(mesh); }

  /// Draws the visible edges of `mesh` (the mesh the outline was built from) at T_camera_object.
  void draw(Canvas& canvas, const posekit::render::MeshView<Scalar>& mesh, const posekit::camera::Pinhole<Scalar>& camera,
            const posekit::Isometry3<Scalar>& T_camera_object, Rgb colour) {
    model.classify(T_camera_object);
    if (!renderer.render(mesh, camera, T_camera_object, maps)) return;
    posekit::edge::ControlPointOptions<Scalar> options;
    options.step = 1;
    options.border = 0;
    options.max_points = 200000;
    if (!posekit::edge::sample_control_points(model, camera, T_camera_object, maps, options, dense)) return;
    for (const auto& p : dense) canvas.put(p.pixel, colour);
  }
};

}  // namespace posekit_examples
