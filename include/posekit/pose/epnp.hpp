#pragma once
/// \file
/// EPnP ("Lepetit et al. 2009" in docs/references.md): T_camera_object from n >= 4
/// bearings y_i and object points X_i in O(n), planar and non-planar. Each point is a weighted
/// sum of Nc control points, X_i = sum_j alpha_ij c_j (sum_j alpha_ij = 1; Nc = 4 at the
/// centroid and along the principal axes, Nc = 3 in the plane of a planar scene). Its projection
/// gives two equations linear in the control points' camera coordinates (eq. 7),
///
///     sum_j alpha_ij (c_j^x - u_i c_j^z) = 0,   sum_j alpha_ij (c_j^y - v_i c_j^z) = 0,
///     (u_i, v_i) = (y_x / y_z, y_y / y_z)
///
/// so the camera control points lie near the null space of M^T M (3 Nc x 3 Nc, accumulated
/// directly: nothing of size n is stored): x = sum_k beta_k v_k over its N smallest
/// eigenvectors (eq. 8). The betas come from the control points' distances, which the motion
/// keeps, |sum_k beta_k (v_k^[i] - v_k^[j])|^2 = |c_i - c_j|^2 (eq. 10-13): three linearised
/// approximations (N = 1, 2, 3 in the paper's sec. 3.3) each polished by Gauss-Newton on all
/// the betas (sec. 3.4); the pose is the rigid motion object -> camera of the reconstructed
/// points (Kabsch), and the one with the least reprojection error is returned. With exactly four
/// points the null space is four-dimensional and the linearisations can miss, so P3P's
/// solutions for the first three points (pose/p3p.hpp), told apart by the fourth, compete.
/// Computed in double for either Scalar; no allocation.

#include <posekit/core/se3.hpp>
#include <posekit/core/status.hpp>
#include <posekit/core/types.hpp>
#include <posekit/geometry/alignment.hpp>
#include <posekit/pose/p3p.hpp>

#include <Eigen/Eigenvalues>
#include <Eigen/QR>

#include <array>
#include <cmath>
#include <cstddef>
#include <limits>

namespace posekit::pose {

namespace detail {

/// Sum over the points of the squared distance between T X_i and its ray on the z = 1 plane
/// (infinite when a point is at or behind the camera).
template <typename Scalar>
double plane_reprojection_error(const Isometry3<double>& T, const Vector3<Scalar>* y, const Vector3<Scalar>* X, std::size_t n) {
  double e = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d p = T * X[i].template cast<double>();
    if (!(p.z() > 0)) return std::numeric_limits<double>::infinity();
    const Eigen::Vector2d m(double(y[i].x()) / double(y[i].z()), double(y[i].y()) / double(y[i].z()));
    e += (p.template head<2>() / p.z() - m).squaredNorm();
  }
  return e;
}

/// The EPnP solve for Nc control points (4, or 3 for a planar scene).
template <int Nc, typename Scalar>
class EpnpSolver {
  static constexpr int D = 3 * Nc;             // unknowns: the camera control points
  static constexpr int N = Nc;                 // null-space vectors used
  static constexpr int P = Nc * (Nc - 1) / 2;  // control-point pairs (distance constraints)
  using MatD = Eigen::Matrix<double, D, D>;
  using VecN = Eigen::Matrix<double, N, 1>;

 public:
  EpnpSolver(const Vector3<Scalar>* y, const Vector3<Scalar>* X, std::size_t n, const Eigen::Vector3d& centroid,
             const Eigen::Matrix3d& axes, const Eigen::Vector3d& spread)
      : y_(y), X_(X), n_(n) {
    c_[0] = centroid;
    for (int j = 1; j < Nc; ++j) {
      // Principal axes, largest first; their lengths only condition the alphas.
      c_[std::size_t(j)] = centroid + std::sqrt(spread[3 - j]) * axes.col(3 - j);
      basis_.col(j - 1) = (c_[std::size_t(j)] - centroid) / spread[3 - j];
    }
  }

  /// The pose of least reprojection error over the approximations; false when none is finite.
  bool solve(Isometry3<double>& T) {
    MatD MtM = MatD::Zero();
    for (std::size_t i = 0; i < n_; ++i) {
      const std::array<double, Nc> a = alphas(i);
      const double u = double(y_[i].x()) / double(y_[i].z()), v = double(y_[i].y()) / double(y_[i].z());
      Eigen::Matrix<double, 1, D> r1 = Eigen::Matrix<double, 1, D>::Zero(), r2 = r1;
      for (int j = 0; j < Nc; ++j) {
        r1(3 * j) = a[std::size_t(j)];
        r1(3 * j + 2) = -a[std::size_t(j)] * u;
        r2(3 * j + 1) = a[std::size_t(j)];
        r2(3 * j + 2) = -a[std::size_t(j)] * v;
      }
      MtM.noalias() += r1.transpose() * r1 + r2.transpose() * r2;
    }
    const Eigen::SelfAdjointEigenSolver<MatD> eig(MtM);
    if (eig.info() != Eigen::Success) return false;
    for (int k = 0; k < N; ++k) v_[std::size_t(k)] = eig.eigenvectors().col(k);  // smallest first
    // G_p(k, l) = dv_k . dv_l for each pair p of control points; rho_p their squared distance.
    int p = 0;
    for (int i = 0; i < Nc; ++i)
      for (int j = i + 1; j < Nc; ++j, ++p) {
        rho_[p] = (c_[std::size_t(i)] - c_[std::size_t(j)]).squaredNorm();
        for (int k = 0; k < N; ++k)
          for (int l = 0; l < N; ++l)
            G_[std::size_t(p)](k, l) =
                (v_[std::size_t(k)].template segment<3>(3 * i) - v_[std::size_t(k)].template segment<3>(3 * j))
                    .dot(v_[std::size_t(l)].template segment<3>(3 * i) - v_[std::size_t(l)].template segment<3>(3 * j));
      }
    double best = std::numeric_limits<double>::infinity();
    for (int approximation = 1; approximation <= std::min(3, N - 1); ++approximation) {
      VecN beta = initial_betas(approximation);
      refine(beta);
      Isometry3<double> candidate;
      if (!pose_from(beta, candidate)) continue;
      const double e = reprojection_error(candidate);
      if (e < best) {
        best = e;
        T = candidate;
      }
    }
    return std::isfinite(best);
  }

 private:
  std::array<double, Nc> alphas(std::size_t i) const {
    const Eigen::Vector3d d = X_[i].template cast<double>() - c_[0];
    std::array<double, Nc> a{};
    double sum = 0;
    for (int j = 1; j < Nc; ++j) sum += a[std::size_t(j)] = basis_.col(j - 1).dot(d);
    a[0] = 1 - sum;
    return a;
  }

  /// The paper's linearised approximations: the products beta_k beta_l of a subset as unknowns.
  VecN initial_betas(int approximation) const {
    // Unknown products (k, l): 1 -> (00 01 02 [03]); 2 -> (00 01 11); 3 -> (00 01 11 02 12).
    std::array<std::pair<int, int>, 5> terms{};
    int m = 0;
    if (approximation == 1)
      for (int l = 0; l < N; ++l) terms[std::size_t(m++)] = {0, l};
    else {
      terms[0] = {0, 0}, terms[1] = {0, 1}, terms[2] = {1, 1}, m = 3;
      if (approximation == 3) terms[3] = {0, 2}, terms[4] = {1, 2}, m = 5;
    }
    Eigen::Matrix<double, P, Eigen::Dynamic, 0, P, 5> L(P, m);
    Eigen::Matrix<double, P, 1> rho;
    for (int p = 0; p < P; ++p) {
      rho[p] = rho_[p];
      for (int t = 0; t < m; ++t) {
        const auto [k, l] = terms[std::size_t(t)];
        L(p, t) = (k == l ? 1 : 2) * G_[std::size_t(p)](k, l);
      }
    }
    const Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 5, 1> b = L.colPivHouseholderQr().solve(rho);
    VecN beta = VecN::Zero();
    if (approximation == 1) {
      const double sign = b[0] < 0 ? -1 : 1;
      beta[0] = std::sqrt(std::abs(b[0]));
      for (int l = 1; l < N; ++l) beta[l] = beta[0] > 0 ? sign * b[l] / beta[0] : 0;
    } else {
      const double sign = b[0] < 0 ? -1 : 1;  // the products' common sign
      beta[0] = std::sqrt(std::abs(b[0]));
      beta[1] = sign * b[2] > 0 ? std::sqrt(std::abs(b[2])) : 0;
      if (sign * b[1] < 0) beta[0] = -beta[0];
      if (approximation == 3 && beta[0] != 0) beta[2] = sign * b[3] / beta[0];
    }
    return beta;
  }

  /// Gauss-Newton on r_p(beta) = beta^T G_p beta - rho_p, J_p = 2 beta^T G_p.
  void refine(VecN& beta) const {
    for (int it = 0; it < 5; ++it) {
      Eigen::Matrix<double, P, N> J;
      Eigen::Matrix<double, P, 1> r;
      for (int p = 0; p < P; ++p) {
        r[p] = beta.dot(G_[std::size_t(p)] * beta) - rho_[p];
        J.row(p) = 2 * (G_[std::size_t(p)] * beta).transpose();
      }
      const VecN step = (J.transpose() * J).ldlt().solve(-J.transpose() * r);
      if (!step.allFinite()) return;
      beta += step;
    }
  }

  /// The camera control points for beta, the points through them, and the rigid motion.
  bool pose_from(const VecN& beta, Isometry3<double>& T) const {
    Eigen::Matrix<double, D, 1> x = Eigen::Matrix<double, D, 1>::Zero();
    for (int k = 0; k < N; ++k) x += beta[k] * v_[std::size_t(k)];
    // The points in front: the sign of x is free.
    const auto camera_point = [&](std::size_t i) {
      const std::array<double, Nc> a = alphas(i);
      Eigen::Vector3d p = Eigen::Vector3d::Zero();
      for (int j = 0; j < Nc; ++j) p += a[std::size_t(j)] * x.template segment<3>(3 * j);
      return p;
    };
    double z = 0;
    for (std::size_t i = 0; i < n_; ++i) z += camera_point(i).z();
    if (z < 0) x = -x;
    Eigen::Vector3d cx = Eigen::Vector3d::Zero(), cp = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < n_; ++i) {
      cx += X_[i].template cast<double>();
      cp += camera_point(i);
    }
    cx /= double(n_), cp /= double(n_);
    Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
    for (std::size_t i = 0; i < n_; ++i) H += (camera_point(i) - cp) * (X_[i].template cast<double>() - cx).transpose();
    T = Isometry3<double>::Identity();
    T.linear() = geometry::nearest_rotation(H);
    T.translation() = cp - T.linear() * cx;
    return T.matrix().allFinite();
  }

  double reprojection_error(const Isometry3<double>& T) const { return plane_reprojection_error(T, y_, X_, n_); }

  const Vector3<Scalar>* y_;
  const Vector3<Scalar>* X_;
  std::size_t n_;
  std::array<Eigen::Vector3d, Nc> c_;
  Eigen::Matrix<double, 3, Nc - 1> basis_;
  std::array<Eigen::Matrix<double, D, 1>, N> v_;
  std::array<Eigen::Matrix<double, N, N>, P> G_;
  std::array<double, P> rho_{};
};

}  // namespace detail

/// T_camera_object from n >= 4 bearings (camera frame, z > 0, any length) and their object
/// points. Ok with T written; TooFewCorrespondences (n < 4), NonFinite, InvalidArgument (a
/// bearing at or behind the image plane), Degenerate (points coincident or collinear),
/// NumericalFailure (no finite pose); T unchanged unless Ok.
template <typename Scalar>
Status epnp(const Vector3<Scalar>* bearings_camera, const Vector3<Scalar>* points_object, std::size_t n,
            Isometry3<Scalar>& T_camera_object) {
  if (n < 4 || bearings_camera == nullptr || points_object == nullptr)
    return Status(StatusCode::TooFewCorrespondences, "pose::epnp needs at least 4 points");
  for (std::size_t i = 0; i < n; ++i) {
    if (!bearings_camera[i].allFinite() || !points_object[i].allFinite())
      return Status(StatusCode::NonFinite, "pose::epnp: a bearing or point is not finite");
    if (!(bearings_camera[i].z() > 0))
      return Status(StatusCode::InvalidArgument, "pose::epnp: a bearing is at or behind the image plane");
  }
  Eigen::Vector3d centroid;
  const Eigen::Matrix3d A = geometry::centred_scatter(points_object, n, centroid);
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> pca(A / double(n));
  const Eigen::Vector3d spread = pca.eigenvalues();  // ascending
  if (pca.info() != Eigen::Success || !(spread[1] > 1e-12 * spread[2]) || !(spread[2] > 0))
    return Status(StatusCode::Degenerate, "pose::epnp: the object points are coincident or collinear");
  Isometry3<double> T;
  bool ok = false;
  if (spread[0] < 1e-8 * spread[2]) {  // planar: three control points in the plane
    detail::EpnpSolver<3, Scalar> solver(bearings_camera, points_object, n, centroid, pca.eigenvectors(), spread);
    ok = solver.solve(T);
  } else {
    detail::EpnpSolver<4, Scalar> solver(bearings_camera, points_object, n, centroid, pca.eigenvectors(), spread);
    ok = solver.solve(T);
  }
  if (n == 4) {
    // Four points leave EPnP's null space exactly four-dimensional, where its linearisations
    // can miss: P3P's solutions for the first three, told apart by the fourth, compete.
    const std::array<Vector3<Scalar>, 3> y3{bearings_camera[0], bearings_camera[1], bearings_camera[2]};
    const std::array<Vector3<Scalar>, 3> X3{points_object[0], points_object[1], points_object[2]};
    P3PSolutions<Scalar> solutions;
    double best =
        ok ? detail::plane_reprojection_error(T, bearings_camera, points_object, n) : std::numeric_limits<double>::infinity();
    if (p3p(y3, X3, solutions))
      for (int k = 0; k < solutions.count; ++k) {
        const Isometry3<double> candidate = solutions.T_camera_object[std::size_t(k)].template cast<double>();
        const double e = detail::plane_reprojection_error(candidate, bearings_camera, points_object, n);
        if (e < best) best = e, T = candidate, ok = true;
      }
  }
  if (!ok) return Status(StatusCode::NumericalFailure, "pose::epnp: no finite pose");
  T_camera_object = T.cast<Scalar>();
  return Status::ok();
}

}  // namespace posekit::pose
