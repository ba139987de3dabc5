#pragma once
/// \file
/// Perspective-n-Point refinement: the pose T_camera_object that minimises the robust
/// reprojection error of known 3D object points against their observed pixels,
///
///     r_i = pi(T_camera_object * X_i) - u_i                                      (2-vector, pixels)
///     J_i = J_pixel_point(T X_i) * [I_3, -hat(T X_i)]                            (2x6, left increment)
///
/// minimising 0.5 sum_i rho(|r_i|^2) (Hartley & Zisserman, ch. 7 "geometric error"; the camera
/// model's Jacobian from camera/camera.hpp). `ReprojectionProblem` meets the (scaled-)Problem contract
/// of solve/problem.hpp, so any solver and solve::irls drive it; `refine_pnp` is the one-call
/// common case (Tukey + Levenberg-Marquardt + MAD-scaled IRLS). This refines a pose from an
/// initial guess; it is not a minimal solver.

#include <posekit/camera/camera.hpp>
#include <posekit/core/se3.hpp>
#include <posekit/robust/kernels.hpp>
#include <posekit/robust/scale.hpp>
#include <posekit/solve/irls.hpp>
#include <posekit/solve/levenberg_marquardt.hpp>

#include <cstddef>
#include <vector>

namespace posekit {
namespace pose {

template <typename CameraModel, typename Kernel = robust::Tukey<typename CameraModel::Scalar>>
class ReprojectionProblem {
 public:
  using Scalar = typename CameraModel::Scalar;
  static_assert(robust::is_kernel_v<Kernel>,
                "posekit::pose::ReprojectionProblem: Kernel must provide Scalar, "
                "rho(s), weight(s) and d2rho(s) (see robust/kernels.hpp)");
  static_assert(std::is_same_v<typename Kernel::Scalar, Scalar>,
                "posekit::pose::ReprojectionProblem: the Kernel's Scalar must match the camera's");

  /// Views `n` object points and their `n` observed pixels (not copied: they must outlive the
  /// problem). Allocates its scale scratch once, here.
  ReprojectionProblem(const CameraModel& camera, const Vector3<Scalar>* points_object, const Vector2<Scalar>* pixels,
                      std::size_t n, const Kernel& kernel = Kernel{})
      : camera_(camera), points_(points_object), pixels_(pixels), n_(n), kernel_(kernel) {
    residuals_.resize(2 * n_);
    scale_scratch_.resize(2 * n_);
  }

  /// Views another `n` points and pixels instead (they must outlive the problem); allocates
  /// only when n exceeds every earlier size. Validated again on the next call.
  void set_points(const Vector3<Scalar>* points_object, const Vector2<Scalar>* pixels, std::size_t n) {
    points_ = points_object;
    pixels_ = pixels;
    n_ = n;
    if (residuals_.size() < 2 * n_) {
      residuals_.resize(2 * n_);
      scale_scratch_.resize(2 * n_);
    }
    validated_ = false;
  }

  const Kernel& kernel() const { return kernel_; }
  Kernel& kernel() { return kernel_; }
  void set_scale(Scalar sigma) { kernel_.scale = sigma; }

  /// Ok, or EmptyInput (no points), TooFewCorrespondences (< 3), NonFinite, or the camera's
  /// InvalidArgument. Checked once and remembered.
  Status validate() {
    if (validated_) return validation_;
    validated_ = true;
    validation_ = check_inputs();
    return validation_;
  }

  /// Problem contract: normal equations of the reprojection error at T_camera_object.
  /// Points at or behind the camera at this pose contribute nothing; BehindCamera if fewer
  /// than 3 remain.
  Status linearize(const Isometry3<Scalar>& T_camera_object, solve::NormalEquations<Scalar, 6>& ne) {
    const Status s = validate();
    if (!s) return s;
    Matrix23<Scalar> J_pixel_point;
    Matrix36<Scalar> J_point_pose;
    Vector2<Scalar> pixel;
    std::size_t in_front = 0;
    for (std::size_t i = 0; i < n_; ++i) {
      const Vector3<Scalar> p_camera = se3::transform_point(T_camera_object, points_[i], &J_point_pose);
      if (!camera_.project_unbounded(p_camera, pixel, &J_pixel_point)) continue;
      ++in_front;
      const Vector2<Scalar> r = pixel - pixels_[i];
      const Matrix26<Scalar> J = J_pixel_point * J_point_pose;
      ne.add_robust(kernel_, J, r);
    }
    if (in_front < 3) return Status(StatusCode::BehindCamera, "fewer than 3 points in front of the camera");
    return Status::ok();
  }

  /// Scaled-problem contract: 1.4826 * median |r_ij| over both pixel components of every point
  /// in front of the camera (residuals centred at zero). No allocation.
  Result<Scalar> estimate_scale(const Isometry3<Scalar>& T_camera_object) {
    const Status s = validate();
    if (!s) return s;
    std::size_t m = 0;
    Vector2<Scalar> pixel;
    for (std::size_t i = 0; i < n_; ++i) {
      if (!camera_.project_unbounded(T_camera_object * points_[i], pixel)) continue;
      residuals_[m++] = pixel.x() - pixels_[i].x();
      residuals_[m++] = pixel.y() - pixels_[i].y();
    }
    if (m < 6) return Status(StatusCode::BehindCamera, "fewer than 3 points in front of the camera");
    return robust::mad_scale(residuals_.data(), m, scale_scratch_, robust::Center::Zero);
  }

 private:
  Status check_inputs() const {
    if (n_ == 0 || points_ == nullptr || pixels_ == nullptr) return Status(StatusCode::EmptyInput, "PnP: no points");
    if (n_ < 3) return Status(StatusCode::TooFewCorrespondences, "PnP needs at least 3 points");
    const Status c = camera_.validate();
    if (!c) return c;
    for (std::size_t i = 0; i < n_; ++i)
      if (!points_[i].allFinite() || !pixels_[i].allFinite())
        return Status(StatusCode::NonFinite, "PnP: a point or pixel is NaN or Inf");
    return Status::ok();
  }

  CameraModel camera_;
  const Vector3<Scalar>* points_;
  const Vector2<Scalar>* pixels_;
  std::size_t n_;
  Kernel kernel_;
  std::vector<Scalar> residuals_;
  std::vector<Scalar> scale_scratch_;
  bool validated_ = false;
  Status validation_;
};

template <typename Scalar>
struct PnpOptions {
  /// A PnP pose with an unobservable direction is not a pose: refine_pnp refuses it
  /// (StatusCode::Degenerate, pose unchanged) rather than return an arbitrary one.
  solve::Options<Scalar> solver = [] {
    solve::Options<Scalar> o;
    o.degeneracy = solve::DegeneracyPolicy::Refuse;
    return o;
  }();
  solve::IrlsOptions<Scalar> irls{10, Scalar(0.5), Scalar(0.01)};  ///< min_scale 0.5 px
};

/// Refines T_camera_object from an initial guess: Tukey kernel (95% efficiency constant),
/// Levenberg-Marquardt, IRLS rounds with the MAD scale; degenerate geometry is refused. The
/// pose is written back only when the result is usable; see solve::IrlsSummary.
template <typename CameraModel, typename Scalar = typename CameraModel::Scalar>
solve::IrlsSummary<Scalar> refine_pnp(const CameraModel& camera, const Vector3<Scalar>* points_object,
                                      const Vector2<Scalar>* pixels, std::size_t n, Isometry3<Scalar>& T_camera_object,
                                      const PnpOptions<Scalar>& options = PnpOptions<Scalar>{}) {
  // Bad input surfaces through irls: estimate_scale() returns the problem's validate() Status.
  ReprojectionProblem<CameraModel, robust::Tukey<Scalar>> problem(camera, points_object, pixels, n);
  return solve::irls(solve::LevenbergMarquardt<Scalar>(options.solver), problem, T_camera_object, options.irls);
}

}  // namespace pose
}  // namespace posekit
