#pragma once
/// \file
/// P3P: every pose T_camera_object that puts three object points X_i on three camera rays
/// (unit bearings y_i), after Persson & Nordberg's Lambda Twist (ECCV 2018; "Persson &
/// Nordberg 2018" in docs/references.md). The unknown depths lambda_i (p_i = lambda_i y_i) satisfy
///
///     lambda_i^2 + lambda_j^2 + b_ij lambda_i lambda_j = a_ij,   b_ij = -2 y_i.y_j,  a_ij = |X_i - X_j|^2
///
/// three quadrics lambda^T M_ij lambda = a_ij. D1 = a23 M12 - a12 M23 and D2 = a23 M13 - a13 M23
/// vanish on every solution, so does each D0 = D1 + gamma D2 (eq. 6); for a root gamma of
/// the cubic det(D0) = 0 (eq. 8), D0 has rank 2 and lambda^T D0 lambda = 0 is a pair of planes
/// through the origin, (e1 -+ s e2)^T lambda = 0 with D0 = sigma1 e1 e1^T + sigma2 e2 e2^T and
/// s = sqrt(-sigma2 / sigma1) (eqs. 10-12). On each plane lambda = alpha u + beta w; D1 (or D2)
/// = 0 gives the ratio alpha / beta from a quadratic and the a23 equation the scale; a
/// solution needs every lambda_i > 0. The depths are polished by Gauss-Newton on the three
/// equations (sec. 3.5), and the pose is the rigid motion X_i -> lambda_i y_i
/// (Kabsch). Computed in double for either Scalar. Up to four solutions; no allocation.
///
/// Differences from the paper's derivation, for robustness rather than speed: the cubic's
/// coefficients come from the column expansion of det(D1 + gamma D2), every real root is tried
/// and the one whose D0 is most clearly indefinite is used, and the planes are parameterised
/// by an orthonormal basis instead of solving for lambda_1 (no pivot on a small entry).

#include <posekit/core/se3.hpp>
#include <posekit/core/status.hpp>
#include <posekit/core/types.hpp>
#include <posekit/geometry/alignment.hpp>

#include <Eigen/Eigenvalues>

#include <array>
#include <cmath>

namespace posekit::pose {

/// Up to four poses; `count` of them are valid, in no particular order.
template <typename Scalar>
struct P3PSolutions {
  std::array<Isometry3<Scalar>, 4> T_camera_object;
  int count = 0;
};

namespace detail {

/// The real roots of c3 x^3 + c2 x^2 + c1 x + c0 (a quadratic or linear one when the leading
/// coefficients vanish), each polished by two Newton steps; returns their number.
inline int real_cubic_roots(double c3, double c2, double c1, double c0, std::array<double, 3>& roots) {
  const double scale = std::max({std::abs(c3), std::abs(c2), std::abs(c1), std::abs(c0)});
  if (!(scale > 0) || !std::isfinite(scale)) return 0;
  c3 /= scale, c2 /= scale, c1 /= scale, c0 /= scale;
  int n = 0;
  if (std::abs(c3) < 1e-12) {
    if (std::abs(c2) < 1e-12) {
      if (std::abs(c1) < 1e-12) return 0;
      roots[n++] = -c0 / c1;
    } else {
      const double disc = c1 * c1 - 4 * c2 * c0;
      if (disc < 0) return 0;
      const double q = -0.5 * (c1 + std::copysign(std::sqrt(disc), c1));
      roots[n++] = q / c2;
      if (q != 0) roots[n++] = c0 / q;
    }
  } else {  // x^3 + a x^2 + b x + c; depressed t^3 + p t + q with x = t - a/3
    const double a = c2 / c3, b = c1 / c3, c = c0 / c3;
    const double p = b - a * a / 3, q = 2 * a * a * a / 27 - a * b / 3 + c;
    const double disc = q * q / 4 + p * p * p / 27;
    if (disc > 0) {
      const double r = std::sqrt(disc);
      roots[n++] = std::cbrt(-q / 2 + r) + std::cbrt(-q / 2 - r) - a / 3;
    } else {  // three real roots (trigonometric form)
      const double m = 2 * std::sqrt(std::max(0.0, -p / 3));
      const double arg = m > 0 ? std::clamp(3 * q / (p * m), -1.0, 1.0) : 0.0;
      const double theta = std::acos(arg) / 3;
      for (int k = 0; k < 3; ++k) roots[n++] = m * std::cos(theta - 2 * kPi * k / 3) - a / 3;
    }
  }
  for (int k = 0; k < n; ++k)
    for (int it = 0; it < 2; ++it) {
      const double x = roots[k];
      const double f = ((c3 * x + c2) * x + c1) * x + c0, df = (3 * c3 * x + 2 * c2) * x + c1;
      if (df != 0 && std::isfinite(f / df)) roots[k] = x - f / df;
    }
  return n;
}

/// det(A + g B) = c3 g^3 + c2 g^2 + c1 g + c0, by multilinearity in the columns.
inline void pencil_determinant(const Eigen::Matrix3d& A, const Eigen::Matrix3d& B, double c[4]) {
  const auto det3 = [](const Eigen::Vector3d& x, const Eigen::Vector3d& y, const Eigen::Vector3d& z) {
    return x.dot(y.cross(z));
  };
  c[0] = A.determinant();
  c[1] = det3(B.col(0), A.col(1), A.col(2)) + det3(A.col(0), B.col(1), A.col(2)) + det3(A.col(0), A.col(1), B.col(2));
  c[2] = det3(A.col(0), B.col(1), B.col(2)) + det3(B.col(0), A.col(1), B.col(2)) + det3(B.col(0), B.col(1), A.col(2));
  c[3] = B.determinant();
}

/// Polishes the depths on the three distance equations (Gauss-Newton, a few steps).
inline void refine_depths(Eigen::Vector3d& l, const double a[3], const double b[3]) {
  // equations (i, j): (0,1) -> a12, (0,2) -> a13, (1,2) -> a23
  constexpr int I[3] = {0, 0, 1}, J[3] = {1, 2, 2};
  for (int it = 0; it < 5; ++it) {
    Eigen::Vector3d r;
    Eigen::Matrix3d Jm = Eigen::Matrix3d::Zero();
    for (int e = 0; e < 3; ++e) {
      const double li = l[I[e]], lj = l[J[e]];
      r[e] = li * li + lj * lj + b[e] * li * lj - a[e];
      Jm(e, I[e]) = 2 * li + b[e] * lj;
      Jm(e, J[e]) = 2 * lj + b[e] * li;
    }
    if (r.norm() < 1e-15 * (a[0] + a[1] + a[2])) return;
    const Eigen::Vector3d step = Jm.partialPivLu().solve(r);
    if (!step.allFinite()) return;
    l -= step;
  }
}

/// The real root gamma of det(D1 + gamma D2) whose D0 = D1 + gamma D2 is most clearly
/// indefinite, and D0's eigenvectors e1 (positive), e2 (negative) and s = sqrt(-sigma2 /
/// sigma1); false when no root gives a real pair of planes.
inline bool split_pencil(const Eigen::Matrix3d& D1, const Eigen::Matrix3d& D2, double& gamma, Eigen::Vector3d& e1,
                         Eigen::Vector3d& e2, double& s_plane) {
  double c[4];
  pencil_determinant(D1, D2, c);
  std::array<double, 3> roots{};
  const int n_roots = real_cubic_roots(c[3], c[2], c[1], c[0], roots);
  double best_ratio = 0;
  for (int k = 0; k < n_roots; ++k) {
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(D1 + roots[std::size_t(k)] * D2);
    if (eig.info() != Eigen::Success) continue;
    // The eigenvalue nearest zero is dropped; the other two must differ in sign.
    const Eigen::Vector3d v = eig.eigenvalues();  // ascending
    int zero = 0;
    for (int i = 1; i < 3; ++i)
      if (std::abs(v[i]) < std::abs(v[zero])) zero = i;
    const int i1 = zero == 2 ? 1 : 2, i2 = zero == 0 ? 1 : 0;  // the largest, the smallest
    if (!(v[i1] > 0 && v[i2] < 0)) continue;
    const double ratio = std::min(-v[i2], v[i1]) / std::max(-v[i2], v[i1]);
    if (ratio > best_ratio) {
      best_ratio = ratio;
      gamma = roots[std::size_t(k)];
      e1 = eig.eigenvectors().col(i1);
      e2 = eig.eigenvectors().col(i2);
      s_plane = std::sqrt(-v[i2] / v[i1]);
    }
  }
  return best_ratio > 0;
}

/// The rigid motion taking x_i to p_i (Kabsch on the three pairs).
inline Isometry3<double> rigid_motion(const std::array<Eigen::Vector3d, 3>& x, const std::array<Eigen::Vector3d, 3>& p) {
  const Eigen::Vector3d cx = (x[0] + x[1] + x[2]) / 3, cp = (p[0] + p[1] + p[2]) / 3;
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  for (int i = 0; i < 3; ++i) H += (p[std::size_t(i)] - cp) * (x[std::size_t(i)] - cx).transpose();
  Isometry3<double> T = Isometry3<double>::Identity();
  T.linear() = geometry::nearest_rotation(H);
  T.translation() = cp - T.linear() * cx;
  return T;
}

}  // namespace detail

/// Every pose with T_camera_object X_i on the ray of bearing y_i (i = 0, 1, 2), in front of
/// the camera. Bearings need not be unit (they are normalised). Ok with out.count in [0, 4]
/// (0: no pose fits); NonFinite for a non-finite input, InvalidArgument for a zero bearing,
/// Degenerate when the object points are collinear or coincident, or two bearings coincide.
template <typename Scalar>
Status p3p(const std::array<Vector3<Scalar>, 3>& bearings_camera, const std::array<Vector3<Scalar>, 3>& points_object,
           P3PSolutions<Scalar>& out) {
  out.count = 0;
  std::array<Eigen::Vector3d, 3> y, x;
  for (int i = 0; i < 3; ++i) {
    if (!bearings_camera[i].allFinite() || !points_object[i].allFinite())
      return Status(StatusCode::NonFinite, "pose::p3p: a bearing or point is not finite");
    y[i] = bearings_camera[i].template cast<double>();
    x[i] = points_object[i].template cast<double>();
    if (!(y[i].norm() > 0)) return Status(StatusCode::InvalidArgument, "pose::p3p: a bearing is zero");
    y[i].normalize();
  }
  const Eigen::Vector3d d12 = x[0] - x[1], d13 = x[0] - x[2], d23 = x[1] - x[2];
  const double a12 = d12.squaredNorm(), a13 = d13.squaredNorm(), a23 = d23.squaredNorm();
  const double extent = std::max({a12, a13, a23});
  if (!(d12.cross(d13).squaredNorm() > 1e-20 * extent * extent))
    return Status(StatusCode::Degenerate, "pose::p3p: the object points are collinear or coincident");
  if (!(y[0].cross(y[1]).norm() > 1e-12 && y[0].cross(y[2]).norm() > 1e-12 && y[1].cross(y[2]).norm() > 1e-12))
    return Status(StatusCode::Degenerate, "pose::p3p: two bearings coincide");
  const double b12 = -2 * y[0].dot(y[1]), b13 = -2 * y[0].dot(y[2]), b23 = -2 * y[1].dot(y[2]);

  Eigen::Matrix3d M12, M13, M23;
  M12 << 1, b12 / 2, 0, b12 / 2, 1, 0, 0, 0, 0;
  M13 << 1, 0, b13 / 2, 0, 0, 0, b13 / 2, 0, 1;
  M23 << 0, 0, 0, 0, 1, b23 / 2, 0, b23 / 2, 1;
  const Eigen::Matrix3d D1 = a23 * M12 - a12 * M23, D2 = a23 * M13 - a13 * M23;

  double gamma = 0, s_plane = 0;
  Eigen::Vector3d e1 = Eigen::Vector3d::Zero(), e2 = Eigen::Vector3d::Zero();
  if (!detail::split_pencil(D1, D2, gamma, e1, e2, s_plane)) return Status::ok();  // no real pair of planes: no pose

  // The quadric imposed on each plane: D1 unless gamma is small (then D0 ~ D1 vanishes there).
  const Eigen::Matrix3d& D = std::abs(gamma) >= 1 ? D1 : D2;
  const double a[3] = {a12, a13, a23}, b[3] = {b12, b13, b23};
  for (const double sign : {1.0, -1.0}) {
    const Eigen::Vector3d n = e1 - sign * s_plane * e2;
    // An orthonormal basis (u, w) of the plane n^T lambda = 0.
    const Eigen::Vector3d u = n.unitOrthogonal(), w = n.cross(u).normalized();
    const double A = u.dot(D * u), B = 2 * u.dot(D * w), C = w.dot(D * w);
    std::array<Eigen::Vector3d, 2> directions;
    int n_dir = 0;
    const double disc = B * B - 4 * A * C;
    if (disc < 0) continue;
    const double q = -0.5 * (B + std::copysign(std::sqrt(disc), B));
    // Roots of A t^2 + B t + C = 0 as directions t u + w, written without dividing by a small A.
    if (q != 0) directions[n_dir++] = (C / q) * u + w;          // t = C / q
    if (A != 0 || q != 0) directions[n_dir++] = q * u + A * w;  // t = q / A, scaled by A
    for (int k = 0; k < n_dir; ++k) {
      const Eigen::Vector3d& l_dir = directions[k];
      const double q23 = l_dir.dot(M23 * l_dir);
      if (!(q23 > 0)) continue;
      Eigen::Vector3d l = std::sqrt(a23 / q23) * l_dir;
      if (l.sum() < 0) l = -l;
      if (!(l.minCoeff() > 0)) continue;
      detail::refine_depths(l, a, b);
      if (!(l.minCoeff() > 0) || !l.allFinite() || out.count == 4) continue;
      std::array<Eigen::Vector3d, 3> p;
      for (int i = 0; i < 3; ++i) p[std::size_t(i)] = l[i] * y[std::size_t(i)];
      const Isometry3<double> T = detail::rigid_motion(x, p);
      // Two planes can meet the conic in the same point (a double root): keep it once.
      bool repeated = false;
      for (int j = 0; j < out.count; ++j)
        repeated = repeated || (out.T_camera_object[j].matrix().template cast<double>() - T.matrix()).norm() <
                                   1e-9 * (1 + T.translation().norm());
      if (!repeated) out.T_camera_object[out.count++] = T.cast<Scalar>();
    }
  }
  return Status::ok();
}

}  // namespace posekit::pose
