#pragma once
/// \file
/// `Camera<Projection, Distortion>`: a camera composed from a projection policy (the pinhole
/// intrinsics and image size) and a distortion policy on the normalised plane.
///
///     P = (X, Y, Z) --perspective--> m = (X/Z, Y/Z) --Distortion--> m_d --Projection--> pixel
///
///     J_pixel_point = J_pixel_distorted (2x2) * J_distorted_normalized (2x2) * J_normalized_point (2x3)
///
/// **Projection policy contract** (checked by `is_projection_v`): `Scalar`; `validate()`;
/// `in_image(pixel)`; `normalized_to_pixel(m, Matrix2* J)`; `pixel_to_normalized(pixel)`;
/// a public `min_depth`. `Pinhole` is the one posekit ships.
/// **Distortion policy contract**: see distortion.hpp.
///
/// Points at or behind `min_depth` return BehindCamera, projections outside the image
/// OutOfImage; outputs are written only on Ok, so no caller ever sees a garbage pixel.

#include <posekit/camera/distortion.hpp>
#include <posekit/camera/pinhole.hpp>
#include <posekit/core/traits.hpp>

namespace posekit {
namespace camera {
namespace detail {
template <typename P>
using projection_ops = decltype(std::declval<const P&>().validate(),
                                std::declval<const P&>().in_image(std::declval<const Vector2<typename P::Scalar>&>()),
                                std::declval<const P&>().normalized_to_pixel(std::declval<const Vector2<typename P::Scalar>&>(),
                                                                             std::declval<Matrix2<typename P::Scalar>*>()),
                                std::declval<const P&>().pixel_to_normalized(std::declval<const Vector2<typename P::Scalar>&>()),
                                std::declval<const P&>().min_depth);
template <typename D>
using distortion_ops = decltype(std::declval<const D&>().validate(),
                                std::declval<const D&>().distort(std::declval<const Vector2<typename D::Scalar>&>(),
                                                                 std::declval<Matrix2<typename D::Scalar>*>()),
                                std::declval<const D&>().undistort(std::declval<const Vector2<typename D::Scalar>&>(),
                                                                   std::declval<Vector2<typename D::Scalar>&>()));
}  // namespace detail

/// True when P meets the Projection policy contract.
template <typename P>
inline constexpr bool is_projection_v = traits::is_detected_v<detail::projection_ops, P>;
/// True when D meets the Distortion policy contract.
template <typename D>
inline constexpr bool is_distortion_v = traits::is_detected_v<detail::distortion_ops, D>;

template <typename Projection, typename Distortion = NoDistortion<typename Projection::Scalar>>
class Camera {
  static_assert(is_projection_v<Projection>,
                "posekit::camera::Camera: the Projection policy needs Scalar, validate(), in_image(pixel), "
                "normalized_to_pixel(m, Matrix2* J), pixel_to_normalized(pixel) and min_depth (see camera.hpp)");
  static_assert(is_distortion_v<Distortion>,
                "posekit::camera::Camera: the Distortion policy needs Scalar, validate(), distort(m, Matrix2* J) "
                "and Status undistort(m_distorted, m&) (see distortion.hpp)");
  static_assert(std::is_same_v<typename Projection::Scalar, typename Distortion::Scalar>,
                "posekit::camera::Camera: Projection and Distortion must use the same Scalar");

 public:
  using Scalar = typename Projection::Scalar;

  Camera() = default;
  explicit Camera(const Projection& projection, const Distortion& distortion = Distortion{})
      : projection_(projection), distortion_(distortion) {}

  const Projection& projection() const noexcept { return projection_; }
  const Distortion& distortion() const noexcept { return distortion_; }
  Projection& projection() noexcept { return projection_; }
  Distortion& distortion() noexcept { return distortion_; }
  int width() const noexcept { return projection_.width; }
  int height() const noexcept { return projection_.height; }

  Status validate() const {
    const Status s = projection_.validate();
    return s ? distortion_.validate() : s;
  }

  /// Camera-frame point -> pixel, with the optional 2x3 Jacobian d pixel / d point.
  /// Writes outputs only on Ok; NonFinite, BehindCamera or OutOfImage otherwise.
  POSEKIT_ALWAYS_INLINE Status project(const Vector3<Scalar>& p_camera, Vector2<Scalar>& pixel,
                                       Matrix23<Scalar>* J_pixel_point = nullptr) const {
    return detail::project_in_image(*this, p_camera, pixel, J_pixel_point);
  }

  /// True when the pixel lies inside the image (the projection's convention).
  POSEKIT_ALWAYS_INLINE bool in_image(const Vector2<Scalar>& pixel) const { return projection_.in_image(pixel); }

  /// As project, without the image-bounds test: for solvers, whose iterates may pass outside
  /// the image on their way to the solution. NonFinite or BehindCamera only.
  POSEKIT_ALWAYS_INLINE Status project_unbounded(const Vector3<Scalar>& p_camera, Vector2<Scalar>& pixel,
                                                 Matrix23<Scalar>* J_pixel_point = nullptr) const {
    Vector2<Scalar> m;
    Matrix23<Scalar> J_normalized_point;
    if (const Status s = normalize(p_camera, m, J_pixel_point ? &J_normalized_point : nullptr); !s) return s;
    Matrix2<Scalar> J_distorted_normalized, J_pixel_distorted;
    Matrix2<Scalar>* Jd = J_pixel_point ? &J_distorted_normalized : nullptr;
    Matrix2<Scalar>* Jk = J_pixel_point ? &J_pixel_distorted : nullptr;
    const Vector2<Scalar> u = projection_.normalized_to_pixel(distortion_.distort(m, Jd), Jk);
    if (!all_finite(u)) return StatusCode::NonFinite;
    if (J_pixel_point) J_pixel_point->noalias() = J_pixel_distorted * J_distorted_normalized * J_normalized_point;
    pixel = u;
    return Status::ok();
  }

  /// Camera-frame point -> its normalised point m = (x / z, y / z), before distortion, with the
  /// optional 2x3 Jacobian d m / d point = [1/z 0 -x/z^2; 0 1/z -y/z^2]. Writes outputs only on
  /// Ok; NonFinite, or BehindCamera for z <= the projection's min_depth.
  POSEKIT_ALWAYS_INLINE Status normalize(const Vector3<Scalar>& p_camera, Vector2<Scalar>& m,
                                         Matrix23<Scalar>* J_normalized_point = nullptr) const {
    if (!all_finite(p_camera)) return StatusCode::NonFinite;
    const Scalar z = p_camera.z();
    if (!(z > projection_.min_depth)) return StatusCode::BehindCamera;
    const Scalar inv_z = Scalar(1) / z;
    m = Vector2<Scalar>(p_camera.x() * inv_z, p_camera.y() * inv_z);
    if (J_normalized_point) *J_normalized_point << inv_z, Scalar(0), -m.x() * inv_z, Scalar(0), inv_z, -m.y() * inv_z;
    return Status::ok();
  }

  /// Pixel + depth (along the optical axis) -> camera-frame point, undistorting the pixel.
  /// Writes `p_camera` only on Ok; NonFinite, BehindCamera, or the distortion's NotConverged.
  Status unproject(const Vector2<Scalar>& pixel, Scalar depth, Vector3<Scalar>& p_camera) const {
    if (!pixel.allFinite() || !std::isfinite(depth)) return StatusCode::NonFinite;
    if (!(depth > projection_.min_depth)) return StatusCode::BehindCamera;
    Vector2<Scalar> m;
    const Status s = distortion_.undistort(projection_.pixel_to_normalized(pixel), m);
    if (!s) return s;
    p_camera = Vector3<Scalar>(m.x() * depth, m.y() * depth, depth);
    return Status::ok();
  }

  /// The unit-depth ray (m_x, m_y, 1) through a pixel; writes `ray` only on Ok.
  Status ray(const Vector2<Scalar>& pixel, Vector3<Scalar>& ray_camera) const { return unproject(pixel, Scalar(1), ray_camera); }

 private:
  Projection projection_{};
  Distortion distortion_{};
};

/// The pinhole a camera model renders through (render/ rasterises through a pinhole; a
/// distorted camera's images are rendered undistorted): a Pinhole itself, or a Camera<>'s
/// projection.
template <typename Scalar>
const Pinhole<Scalar>& pinhole_of(const Pinhole<Scalar>& c) {
  return c;
}
template <typename Projection, typename Distortion>
const Projection& pinhole_of(const Camera<Projection, Distortion>& c) {
  return c.projection();
}

template <typename Scalar>
using PinholeCamera = Camera<Pinhole<Scalar>, NoDistortion<Scalar>>;
template <typename Scalar>
using BrownConradyCamera = Camera<Pinhole<Scalar>, BrownConrady<Scalar>>;
/// A RealSense-style depth camera (inverse Brown-Conrady, see distortion.hpp).
template <typename Scalar>
using InverseBrownConradyCamera = Camera<Pinhole<Scalar>, InverseBrownConrady<Scalar>>;

/// The pinhole of image-pyramid level `level` (half resolution per level): focal lengths
/// halve and the centre maps as c' = (c + 0.5) / 2 - 0.5 (pixel centres at integers, so level-l
/// pixel x averages level-(l-1) pixels 2x and 2x + 1). Image size halves, rounded down.
template <typename Scalar>
Pinhole<Scalar> pyramid_camera(Pinhole<Scalar> p, int level) {
  for (int l = 0; l < level; ++l) {
    p.fx /= Scalar(2);
    p.fy /= Scalar(2);
    p.cx = (p.cx + Scalar(0.5)) / Scalar(2) - Scalar(0.5);
    p.cy = (p.cy + Scalar(0.5)) / Scalar(2) - Scalar(0.5);
    p.width /= 2;
    p.height /= 2;
  }
  return p;
}

/// The same for a composed camera: the projection scales, the distortion (on normalised
/// coordinates) is unchanged.
template <typename Projection, typename Distortion>
Camera<Projection, Distortion> pyramid_camera(const Camera<Projection, Distortion>& camera, int level) {
  return Camera<Projection, Distortion>(pyramid_camera(camera.projection(), level), camera.distortion());
}

}  // namespace camera
}  // namespace posekit
