#pragma once
/// \file
/// Lens distortion policies acting on the normalised image plane m = (X/Z, Y/Z).
///
/// **Distortion policy contract** (checked by `camera::is_distortion_v`, see camera.hpp):
///
///     using Scalar = ...;
///     Vector2<Scalar> distort(const Vector2<Scalar>& m, Matrix2<Scalar>* J_distorted_normalized) const;
///     Status undistort(const Vector2<Scalar>& m_distorted, Vector2<Scalar>& m) const;  // writes m only on Ok
///     Status validate() const;
///
/// A model defined on the normalised plane plugs in here: Brown-Conrady below, or e.g.
/// Kannala-Brandt (theta = atan|m|, m_d = theta_d(theta) m / |m|) without touching the rest.

#include <posekit/core/status.hpp>
#include <posekit/core/types.hpp>

#include <cmath>
#include <limits>

namespace posekit {
namespace camera {

/// The identity distortion: an ideal pinhole.
template <typename Scalar_>
struct NoDistortion {
  using Scalar = Scalar_;
  Vector2<Scalar> distort(const Vector2<Scalar>& m, Matrix2<Scalar>* J_distorted_normalized = nullptr) const {
    if (J_distorted_normalized) J_distorted_normalized->setIdentity();
    return m;
  }
  Status undistort(const Vector2<Scalar>& m_distorted, Vector2<Scalar>& m) const {
    if (!m_distorted.allFinite()) return StatusCode::NonFinite;
    m = m_distorted;
    return Status::ok();
  }
  Status validate() const { return Status::ok(); }
};

/// Brown-Conrady radial-tangential distortion, the model of OpenCV and of most calibration
/// tools (Brown, "Decentering distortion of lenses", 1966; Conrady 1919):
///
///     r^2 = x^2 + y^2,   k(r) = 1 + k1 r^2 + k2 r^4 + k3 r^6
///     x_d = x k(r) + 2 p1 x y + p2 (r^2 + 2 x^2)
///     y_d = y k(r) + p1 (r^2 + 2 y^2) + 2 p2 x y
///
/// `undistort` inverts it by Newton's method on m with the analytic 2x2 Jacobian, starting at
/// m = m_d. It reports NotConverged when the residual |distort(m) - m_d| does not reach
/// `undistort_tolerance` within `undistort_max_iterations`, or when the solution lies beyond
/// the fold of the model (det J <= 0: the polynomial is not invertible there).
template <typename Scalar_>
struct BrownConrady {
  using Scalar = Scalar_;
  Scalar k1 = 0, k2 = 0, p1 = 0, p2 = 0, k3 = 0;
  int undistort_max_iterations = 20;
  Scalar undistort_tolerance = Scalar(100) * std::numeric_limits<Scalar>::epsilon();

  BrownConrady() = default;
  BrownConrady(Scalar k1_, Scalar k2_, Scalar p1_, Scalar p2_, Scalar k3_ = 0) : k1(k1_), k2(k2_), p1(p1_), p2(p2_), k3(k3_) {}

  Status validate() const {
    if (!(std::isfinite(k1) && std::isfinite(k2) && std::isfinite(p1) && std::isfinite(p2) && std::isfinite(k3)))
      return Status(StatusCode::InvalidArgument, "Brown-Conrady coefficients are not finite");
    if (undistort_max_iterations < 1 || !(undistort_tolerance > 0))
      return Status(StatusCode::InvalidArgument, "Brown-Conrady undistortion settings must be positive");
    return Status::ok();
  }

  Vector2<Scalar> distort(const Vector2<Scalar>& m, Matrix2<Scalar>* J_distorted_normalized = nullptr) const {
    const Scalar x = m.x(), y = m.y();
    const Scalar x2 = x * x, y2 = y * y, xy = x * y, r2 = x2 + y2;
    const Scalar radial = Scalar(1) + r2 * (k1 + r2 * (k2 + r2 * k3));
    if (J_distorted_normalized) {
      // d radial / d(r^2), so d radial / dx = 2 x dradial.
      const Scalar dradial = k1 + r2 * (Scalar(2) * k2 + Scalar(3) * k3 * r2);
      auto& J = *J_distorted_normalized;
      J(0, 0) = radial + Scalar(2) * x2 * dradial + Scalar(2) * p1 * y + Scalar(6) * p2 * x;
      J(0, 1) = Scalar(2) * xy * dradial + Scalar(2) * p1 * x + Scalar(2) * p2 * y;
      J(1, 0) = J(0, 1);
      J(1, 1) = radial + Scalar(2) * y2 * dradial + Scalar(6) * p1 * y + Scalar(2) * p2 * x;
    }
    return Vector2<Scalar>(x * radial + Scalar(2) * p1 * xy + p2 * (r2 + Scalar(2) * x2),
                           y * radial + p1 * (r2 + Scalar(2) * y2) + Scalar(2) * p2 * xy);
  }

  Status undistort(const Vector2<Scalar>& m_distorted, Vector2<Scalar>& m) const {
    if (!m_distorted.allFinite()) return StatusCode::NonFinite;
    return solve_distort(m_distorted, m_distorted, m);
  }

  /// Newton's method for the m with distort(m) = m_distorted, from `estimate`; writes m (and
  /// J_distorted_normalized at m) only on Ok. NotConverged as for undistort.
  Status solve_distort(const Vector2<Scalar>& m_distorted, Vector2<Scalar> estimate, Vector2<Scalar>& m,
                       Matrix2<Scalar>* J_distorted_normalized = nullptr) const {
    Matrix2<Scalar> J;
    for (int it = 0; it < undistort_max_iterations; ++it) {
      const Vector2<Scalar> residual = distort(estimate, &J) - m_distorted;
      const Scalar det = J.determinant();
      if (residual.norm() <= undistort_tolerance * (Scalar(1) + m_distorted.norm())) {
        if (!(det > 0)) return Status(StatusCode::NotConverged, "undistortion landed beyond the distortion model's fold");
        m = estimate;
        if (J_distorted_normalized) *J_distorted_normalized = J;
        return Status::ok();
      }
      if (!(std::abs(det) > std::numeric_limits<Scalar>::min()) || !std::isfinite(det))
        return Status(StatusCode::NotConverged, "undistortion hit a singular distortion Jacobian");
      // Newton step with the closed-form 2x2 inverse.
      const Vector2<Scalar> step((J(1, 1) * residual.x() - J(0, 1) * residual.y()) / det,
                                 (-J(1, 0) * residual.x() + J(0, 0) * residual.y()) / det);
      estimate -= step;
      if (!estimate.allFinite()) return Status(StatusCode::NotConverged, "undistortion diverged");
    }
    return Status(StatusCode::NotConverged, "undistortion did not converge within its iteration limit");
  }
};

/// Inverse Brown-Conrady, the model of Intel RealSense depth cameras
/// (librealsense's RS2_DISTORTION_INVERSE_BROWN_CONRADY, also ViSP's deprojection in
/// mbtGenericTrackingDepth): the Brown-Conrady polynomial P above maps the *distorted*
/// normalised point to the undistorted one, m = P(m_d). So deprojection (`undistort`) is the
/// closed-form polynomial, and projection (`distort`) inverts it by Newton's method (the
/// polynomial's undistort_max_iterations and undistort_tolerance); its Jacobian is
/// J_P(m_d)^-1. When the inversion fails `distort` returns NaN, which Camera::project reports
/// as NonFinite.
template <typename Scalar_>
struct InverseBrownConrady {
  using Scalar = Scalar_;
  BrownConrady<Scalar> polynomial;  ///< m = polynomial.distort(m_d)

  InverseBrownConrady() = default;
  InverseBrownConrady(Scalar k1, Scalar k2, Scalar p1, Scalar p2, Scalar k3 = 0) : polynomial(k1, k2, p1, p2, k3) {}

  Status validate() const { return polynomial.validate(); }

  Vector2<Scalar> distort(const Vector2<Scalar>& m, Matrix2<Scalar>* J_distorted_normalized = nullptr) const {
    const Vector2<Scalar> nan = Vector2<Scalar>::Constant(std::numeric_limits<Scalar>::quiet_NaN());
    if (J_distorted_normalized) J_distorted_normalized->setConstant(std::numeric_limits<Scalar>::quiet_NaN());
    if (!m.allFinite()) return nan;
    // Newton on P(m_d) = m from m_d = 2 m - P(m), exact to second order in the distortion (a
    // step fewer than starting at m); the Jacobian at the solution gives the inverse's.
    Vector2<Scalar> m_d;
    Matrix2<Scalar> J = Matrix2<Scalar>::Identity();
    if (!polynomial.solve_distort(m, Scalar(2) * m - polynomial.distort(m), m_d, &J)) return nan;
    if (J_distorted_normalized) {  // J_P(m_d)^-1, closed form (det > 0 at a solution)
      const Scalar det = J.determinant();
      *J_distorted_normalized << J(1, 1) / det, -J(0, 1) / det, -J(1, 0) / det, J(0, 0) / det;
    }
    return m_d;
  }

  Status undistort(const Vector2<Scalar>& m_distorted, Vector2<Scalar>& m) const {
    if (!m_distorted.allFinite()) return StatusCode::NonFinite;
    m = polynomial.distort(m_distorted);
    return Status::ok();
  }
};

}  // namespace camera
}  // namespace posekit
