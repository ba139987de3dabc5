#pragma once
// A synthetic RGB-D tabletop, ray-cast exactly: a box standing on a floor before a wall, seen by
// a camera looking down at it. The box is red above and floor-white in its lower third, so its colour's
// centroid lies above its silhouette's. Depth in metres with Gaussian noise; the box's true
// silhouette centroid per frame.
#include <posekit/camera/camera.hpp>
#include <posekit/core/image.hpp>
#include <posekit/core/random.hpp>
#include <posekit/track2d/histogram.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

namespace posekit_test {

template <typename S>
struct TabletopScene {
  static constexpr int kWidth = 320, kHeight = 240;
  S pitch = S(0.6);     // radians the camera looks down by
  S floor_y = S(0.55);  // the floor: y = floor_y (world: the camera's frame unpitched, y down)
  S wall_z = S(1.4);    // the wall: z = wall_z
  S half_width = S(0.06), height = S(0.12), near_z = S(0.7), depth = S(0.12);  // the box
  S noise = S(0.001);                                                          // metres, the depth's Gaussian noise
  posekit::track2d::Rgb8 red{200, 40, 40}, white{230, 230, 230}, wall{120, 140, 170};

  posekit::camera::PinholeCamera<S> camera() const {
    return posekit::camera::PinholeCamera<S>(posekit::camera::Pinhole<S>(S(300), S(300), S(159.5), S(119.5), kWidth, kHeight));
  }
  /// The box's centre in x for frame k: it slides 1 cm a frame.
  S box_x(int k) const { return S(-0.1) + S(0.01) * S(k); }

  /// Renders frame k; returns the box's silhouette centroid (pixels) in `centroid` and its
  /// pixels' box in `silhouette`.
  void render(int k, posekit::Image<posekit::track2d::Rgb8>& colour, posekit::Image<S>& depth_image, S centroid[2],
              posekit::PixelBox* silhouette = nullptr, std::uint64_t seed = 1) const {
    if (silhouette) *silhouette = posekit::PixelBox{};
    colour = posekit::Image<posekit::track2d::Rgb8>(kWidth, kHeight);
    depth_image = posekit::Image<S>(kWidth, kHeight, S(0));
    posekit::Random random(seed + std::uint64_t(k));
    const S bx = box_x(k);
    double sx = 0, sy = 0, n = 0;
    for (int y = 0; y < kHeight; ++y)
      for (int x = 0; x < kWidth; ++x) {
        // The camera's ray (u, v, 1) in the world: t along it is the camera's depth z.
        const S u = (S(x) - S(159.5)) / S(300), v = (S(y) - S(119.5)) / S(300);
        const S rx = u, ry = v * std::cos(pitch) + std::sin(pitch), rz = -v * std::sin(pitch) + std::cos(pitch);
        S z = rz > 0 ? wall_z / rz : std::numeric_limits<S>::infinity();
        posekit::track2d::Rgb8 c = wall;
        if (ry > 0 && floor_y / ry < z) z = floor_y / ry, c = white;
        // The box's slab intersection along t = z.
        S t0 = 0, t1 = std::numeric_limits<S>::infinity();
        const auto slab = [&](S r, S lo, S hi) {
          if (std::abs(r) < S(1e-9)) {
            if (0 < lo || 0 > hi) t0 = std::numeric_limits<S>::infinity();
            return;
          }
          S a = lo / r, b = hi / r;
          if (a > b) std::swap(a, b);
          t0 = std::max(t0, a), t1 = std::min(t1, b);
        };
        slab(rx, bx - half_width, bx + half_width);
        slab(ry, floor_y - height, floor_y);
        slab(rz, near_z, near_z + depth);
        if (t0 <= t1 && t0 < z) {
          z = t0;
          const S y_hit = ry * t0;
          c = y_hit > floor_y - height / 3 ? white : red;
          sx += x, sy += y, n += 1;
          if (silhouette) silhouette->add(x, y);
        }
        colour(x, y) = c;
        depth_image(x, y) = z + noise * S(random.normal());
      }
    centroid[0] = S(sx / n), centroid[1] = S(sy / n);
  }
};

}  // namespace posekit_test
