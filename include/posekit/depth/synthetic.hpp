#pragma once
/// \file
/// A synthetic RGB-D-like depth sequence with known ground truth, so the depth tracker can be
/// run, tested and demonstrated with nothing but the repository: a mechanical part
/// (render::make_bracket) moves in front of a wall, a bar-shaped occluder sweeps across it,
/// and each frame is rendered (render/renderer.hpp) and corrupted like a structured-light
/// sensor:
/// - axial noise with sigma(z) = 0.0012 + 0.0019 (z - 0.4)^2 metres (Nguyen, Izadi & Lovell,
///   "Modeling Kinect sensor noise", 3DIMPVT 2012, eq. 5, for view angles below 60 degrees),
/// - depth quantised to 1 mm (a 16-bit millimetre PNG),
/// - dropouts: a fraction of random pixels, pixels seen at grazing angles, and pixels next to
///   depth discontinuities (the projector's shadow), all set to 0 (no measurement).
///
///     depth::SyntheticSequence<float> seq;                 // 640x480, 120 frames, seed 1
///     Image<float> depth;  Isometry3f T_gt;
///     seq.frame(k, depth, T_gt);                           // metres, 0 = no measurement
///
/// Deterministic for a given seed (std::mt19937); the noise is drawn per frame from seed + k.

#include <posekit/camera/camera.hpp>
#include <posekit/core/se3.hpp>
#include <posekit/render/renderer.hpp>

#include <cmath>
#include <cstdint>
#include <random>

namespace posekit {
namespace depth {

template <typename Scalar_>
class SyntheticSequence {
 public:
  using Scalar = Scalar_;
  struct Options {
    int width = 640, height = 480;
    Scalar fx = Scalar(525), fy = Scalar(525), cx = Scalar(319.5), cy = Scalar(239.5);  ///< Kinect v1-like
    int frames = 120;
    Scalar distance = Scalar(0.55);      ///< metres from the camera to the part's centre
    Scalar wall_distance = Scalar(0.9);  ///< metres; the wall behind (0: none)
    bool noise = true;
    Scalar dropout_fraction = Scalar(0.02);   ///< random pixels with no measurement
    Scalar grazing_cosine = Scalar(0.2);      ///< |cos(view angle)| below this: dropped
    Scalar shadow_jump = Scalar(0.02);        ///< metres; pixels next to a larger jump are dropped ...
    Scalar shadow_probability = Scalar(0.5);  ///< ... with this probability
    bool occluder = true;                     ///< a bar sweeping across frames [1/3, 2/3] of the sequence
    std::uint32_t seed = 1;
  };

  SyntheticSequence() : SyntheticSequence(Options()) {}
  explicit SyntheticSequence(const Options& options)
      : options_(options),
        model_(render::make_bracket<Scalar>()),
        wall_(render::make_box<Scalar>(Vector3<Scalar>(Scalar(4), Scalar(3), Scalar(0.02)))),
        bar_(render::make_box<Scalar>(Vector3<Scalar>(Scalar(0.035), Scalar(0.6), Scalar(0.035)))) {}

  const Options& options() const { return options_; }
  int frames() const { return options_.frames; }
  /// The tracked part (metres); its frame is the mesh's.
  const render::Mesh<Scalar>& model() const { return model_; }
  camera::PinholeCamera<Scalar> camera() const {
    return camera::PinholeCamera<Scalar>(
        camera::Pinhole<Scalar>(options_.fx, options_.fy, options_.cx, options_.cy, options_.width, options_.height));
  }

  /// Ground truth T_camera_object of frame k: a smooth tumble (up to ~25 degrees about each
  /// axis) and sway (+-6 cm) around a point `distance` in front of the camera.
  Isometry3<Scalar> pose(int k) const {
    const Scalar t = Scalar(2 * kPi) * Scalar(k) / Scalar(options_.frames > 1 ? options_.frames : 1);
    Vector6<Scalar> xi;  // translation first, rotation second (core/se3.hpp)
    xi << Scalar(0.06) * std::sin(t), Scalar(0.04) * std::sin(2 * t), Scalar(0.05) * std::sin(t + Scalar(1)),
        Scalar(0.35) * std::sin(t + Scalar(0.5)), Scalar(0.45) * std::sin(t), Scalar(0.3) * std::sin(2 * t);
    // The part faces the camera (its z axis toward it, tilted 35 degrees so its top shows);
    // it tumbles about its own middle, which sways around the point `distance` ahead.
    Isometry3<Scalar> T = Isometry3<Scalar>::Identity();
    T.linear() =
        so3::exp(Vector3<Scalar>(xi.template tail<3>())) * (Eigen::AngleAxis<Scalar>(Scalar(kPi), Vector3<Scalar>::UnitX()) *
                                                            Eigen::AngleAxis<Scalar>(Scalar(-0.6), Vector3<Scalar>::UnitX()))
                                                               .toRotationMatrix();
    T.translation() = Vector3<Scalar>(0, 0, options_.distance) + xi.template head<3>();
    Isometry3<Scalar> centre = Isometry3<Scalar>::Identity();
    centre.translation() = Vector3<Scalar>(0, 0, Scalar(-0.03));
    return Isometry3<Scalar>(T * centre);
  }

  /// Renders frame k: depth (metres, 0 = no measurement) at the camera's size and its ground
  /// truth pose. InvalidArgument for k outside [0, frames).
  Status frame(int k, Image<Scalar>& depth, Isometry3<Scalar>& T_camera_object) {
    if (k < 0 || k >= options_.frames) return Status(StatusCode::InvalidArgument, "SyntheticSequence: frame out of range");
    const camera::Pinhole<Scalar> K = camera().projection();
    const Isometry3<Scalar> T = pose(k);
    if (Status s = renderer_.render(model_.view(), K, T, maps_); !s) return s;
    render::RenderOptions<Scalar> more;
    more.clear = false;
    more.cull_back_faces = false;
    if (options_.wall_distance > 0) {
      Isometry3<Scalar> T_wall = Isometry3<Scalar>::Identity();
      T_wall.translation() = Vector3<Scalar>(0, 0, options_.wall_distance);
      more.face_id_offset = kWallFaces;
      if (Status s = renderer_.render(wall_.view(), K, T_wall, maps_, more); !s) return s;
    }
    if (options_.occluder) {
      const Scalar a = Scalar(k) / Scalar(options_.frames);
      if (a > Scalar(1) / 3 && a < Scalar(2) / 3) {
        const Scalar s = (a - Scalar(1) / 3) * 3;  // 0 -> 1 across the part
        Isometry3<Scalar> T_bar = Isometry3<Scalar>::Identity();
        T_bar.linear() = Eigen::AngleAxis<Scalar>(Scalar(0.3), Vector3<Scalar>::UnitZ()).toRotationMatrix();
        T_bar.translation() = Vector3<Scalar>(Scalar(-0.12) + Scalar(0.24) * s, 0, options_.distance - Scalar(0.15));
        more.face_id_offset = kBarFaces;
        if (Status st = renderer_.render(bar_.view(), K, T_bar, maps_, more); !st) return st;
      }
    }
    depth.resize(options_.width, options_.height);
    std::mt19937 rng(options_.seed * 7919u + static_cast<std::uint32_t>(k));
    std::normal_distribution<Scalar> gauss(Scalar(0), Scalar(1));
    std::uniform_real_distribution<Scalar> uniform(Scalar(0), Scalar(1));
    for (int y = 0; y < options_.height; ++y)
      for (int x = 0; x < options_.width; ++x) {
        const Scalar z = maps_.depth(x, y);
        Scalar& out = depth(x, y);
        out = std::isnan(z) ? Scalar(0) : z;
        if (!options_.noise || std::isnan(z)) continue;
        const Vector3<Scalar>& v = maps_.vertex(x, y);
        const Scalar cosine = std::abs(maps_.normal(x, y).dot(v)) / v.norm();
        bool drop = uniform(rng) < options_.dropout_fraction || cosine < options_.grazing_cosine;
        if (!drop && options_.shadow_jump > 0 && next_to_jump(x, y, z) && uniform(rng) < options_.shadow_probability) drop = true;
        if (drop) {
          out = 0;
          continue;
        }
        const Scalar sigma = Scalar(0.0012) + Scalar(0.0019) * (z - Scalar(0.4)) * (z - Scalar(0.4));
        out = std::round((z + sigma * gauss(rng)) * Scalar(1000)) / Scalar(1000);
      }
    T_camera_object = T;
    return Status::ok();
  }

  /// The renderer's maps of the last frame (face ids: model triangles from 0, wall from
  /// kWallFaces, occluder from kBarFaces), e.g. to measure occlusion.
  const render::RenderMaps<Scalar>& last_render() const { return maps_; }
  static constexpr std::int32_t kWallFaces = 1000000;
  static constexpr std::int32_t kBarFaces = 2000000;

 private:
  bool next_to_jump(int x, int y, Scalar z) const {
    const int dx[4] = {-1, 1, 0, 0}, dy[4] = {0, 0, -1, 1};
    for (int k = 0; k < 4; ++k) {
      const int u = x + dx[k], v = y + dy[k];
      if (!maps_.depth.view().contains(u, v)) continue;
      const Scalar d = maps_.depth(u, v);
      if (std::isnan(d) || std::abs(d - z) > options_.shadow_jump) return true;
    }
    return false;
  }

  Options options_;
  render::Mesh<Scalar> model_, wall_, bar_;
  render::Renderer<Scalar> renderer_;
  render::RenderMaps<Scalar> maps_;
};

}  // namespace depth
}  // namespace posekit
