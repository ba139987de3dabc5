#pragma once
/// \file
/// The pinhole projection: intrinsics (fx, fy, cx, cy) and the image size.
///
///     u = fx * X / Z + cx,   v = fy * Y / Z + cy                       (Hartley & Zisserman, sec. 6.1)
///
///     d(u, v)/d(X, Y, Z) = [[fx / Z, 0, -fx X / Z^2],
///                           [0, fy / Z, -fy Y / Z^2]]
///
/// Pixel convention: pixel (x, y) has its centre at integer coordinates (as OpenCV); a
/// projection is inside the image when u in [-0.5, width - 0.5) and v in [-0.5, height - 0.5).
/// `Pinhole` is usable on its own and is the Projection policy of `Camera<Projection,
/// Distortion>` (camera.hpp), which inserts a lens distortion between the normalised plane and
/// the pixel.

#include <posekit/core/status.hpp>
#include <posekit/core/types.hpp>

#include <cmath>

namespace posekit {
namespace camera {
namespace detail {
/// `project` of every camera model: its `project_unbounded` plus the image-bounds test,
/// writing the pixel and Jacobian only on Ok.
template <typename Model, typename Scalar>
POSEKIT_ALWAYS_INLINE Status project_in_image(const Model& model, const Vector3<Scalar>& p_camera, Vector2<Scalar>& pixel,
                                              Matrix23<Scalar>* J_pixel_point) {
  Vector2<Scalar> u;
  Matrix23<Scalar> J;
  const Status s = model.project_unbounded(p_camera, u, J_pixel_point ? &J : nullptr);
  if (!s) return s;
  if (!model.in_image(u)) return StatusCode::OutOfImage;
  if (J_pixel_point) *J_pixel_point = J;
  pixel = u;
  return Status::ok();
}
}  // namespace detail

template <typename Scalar_>
struct Pinhole {
  using Scalar = Scalar_;
  static_assert(is_supported_scalar_v<Scalar>, "posekit::camera::Pinhole<Scalar>: Scalar must be float or double");

  Scalar fx = 1, fy = 1, cx = 0, cy = 0;
  int width = 0, height = 0;
  /// Points with Z <= min_depth (camera frame, same unit as the points) are BehindCamera.
  Scalar min_depth = Scalar(1e-6);

  Pinhole() = default;
  Pinhole(Scalar fx_, Scalar fy_, Scalar cx_, Scalar cy_, int width_, int height_)
      : fx(fx_), fy(fy_), cx(cx_), cy(cy_), width(width_), height(height_) {}

  /// Ok, or InvalidArgument for non-positive/non-finite focal lengths, non-finite centre or a
  /// non-positive image size.
  Status validate() const {
    if (!(std::isfinite(fx) && std::isfinite(fy) && std::isfinite(cx) && std::isfinite(cy)))
      return Status(StatusCode::InvalidArgument, "pinhole intrinsics are not finite");
    if (!(fx > 0 && fy > 0)) return Status(StatusCode::InvalidArgument, "pinhole focal lengths must be positive");
    if (width <= 0 || height <= 0) return Status(StatusCode::InvalidArgument, "pinhole image size must be positive");
    if (!(min_depth >= 0)) return Status(StatusCode::InvalidArgument, "pinhole min_depth must be >= 0");
    return Status::ok();
  }

  /// True when the pixel lies inside the image (see the pixel convention above).
  POSEKIT_ALWAYS_INLINE bool in_image(const Vector2<Scalar>& pixel) const {
    return pixel.x() >= Scalar(-0.5) && pixel.y() >= Scalar(-0.5) && pixel.x() < Scalar(width) - Scalar(0.5) &&
           pixel.y() < Scalar(height) - Scalar(0.5);
  }

  /// Normalised-plane point m = (X/Z, Y/Z) -> pixel, with the 2x2 Jacobian diag(fx, fy).
  Vector2<Scalar> normalized_to_pixel(const Vector2<Scalar>& m, Matrix2<Scalar>* J_pixel_normalized = nullptr) const {
    if (J_pixel_normalized) *J_pixel_normalized << fx, Scalar(0), Scalar(0), fy;
    return Vector2<Scalar>(fx * m.x() + cx, fy * m.y() + cy);
  }

  /// Pixel -> normalised-plane point (the inverse of normalized_to_pixel).
  Vector2<Scalar> pixel_to_normalized(const Vector2<Scalar>& pixel) const {
    return Vector2<Scalar>((pixel.x() - cx) / fx, (pixel.y() - cy) / fy);
  }

  /// Projects a camera-frame point. Writes `pixel` (and the 2x3 Jacobian d pixel / d point)
  /// only on Ok; otherwise NonFinite, BehindCamera (Z <= min_depth) or OutOfImage.
  POSEKIT_ALWAYS_INLINE Status project(const Vector3<Scalar>& p_camera, Vector2<Scalar>& pixel,
                                       Matrix23<Scalar>* J_pixel_point = nullptr) const {
    return detail::project_in_image(*this, p_camera, pixel, J_pixel_point);
  }

  /// As project, without the image-bounds test: for solvers, whose iterates may pass outside
  /// the image on their way to the solution. NonFinite or BehindCamera only.
  POSEKIT_ALWAYS_INLINE Status project_unbounded(const Vector3<Scalar>& p_camera, Vector2<Scalar>& pixel,
                                                 Matrix23<Scalar>* J_pixel_point = nullptr) const {
    if (!all_finite(p_camera)) return StatusCode::NonFinite;
    const Scalar z = p_camera.z();
    if (!(z > min_depth)) return StatusCode::BehindCamera;
    const Scalar inv_z = Scalar(1) / z;
    const Vector2<Scalar> u(fx * p_camera.x() * inv_z + cx, fy * p_camera.y() * inv_z + cy);
    if (J_pixel_point) {
      *J_pixel_point << fx * inv_z, Scalar(0), -fx * p_camera.x() * inv_z * inv_z, Scalar(0), fy * inv_z,
          -fy * p_camera.y() * inv_z * inv_z;
    }
    pixel = u;
    return Status::ok();
  }

  /// Back-projects a pixel at depth Z (along the optical axis, not along the ray):
  /// P = Z * ((u - cx)/fx, (v - cy)/fy, 1). Writes `p_camera` only on Ok; NonFinite for a
  /// non-finite input, BehindCamera for Z <= min_depth.
  Status unproject(const Vector2<Scalar>& pixel, Scalar depth, Vector3<Scalar>& p_camera) const {
    if (!pixel.allFinite() || !std::isfinite(depth)) return StatusCode::NonFinite;
    if (!(depth > min_depth)) return StatusCode::BehindCamera;
    const Vector2<Scalar> m = pixel_to_normalized(pixel);
    p_camera = Vector3<Scalar>(m.x() * depth, m.y() * depth, depth);
    return Status::ok();
  }

  /// The unit-depth ray (m_x, m_y, 1) through a pixel; writes `ray` only on Ok.
  Status ray(const Vector2<Scalar>& pixel, Vector3<Scalar>& ray_camera) const { return unproject(pixel, Scalar(1), ray_camera); }
};

}  // namespace camera
}  // namespace posekit
