#pragma once
/// \file
/// The rank-revealing 6x6 step shared by Gauss-Newton and Levenberg-Marquardt.
///
/// H is first Jacobi-scaled, Hs = D H D with D = diag(H)^{-1/2} (so rotations in radians and
/// translations in metres or millimetres are compared on equal terms). A direction is
/// unobservable when its eigenvalue of Hs = V diag(lambda) V^T is at most threshold *
/// lambda_max (or its diagonal entry is zero). The step, with LM damping mu (0 for
/// Gauss-Newton), is the minimum-norm solution restricted to the observable subspace:
///
///     delta = -D sum_{i observable} v_i (v_i^T D g) / (lambda_i + mu)
///
/// When every direction is observable for certain, this is delta = -D (Hs + mu I)^-1 D g, which
/// a Cholesky factorisation gives without the eigen-decomposition: Hs is positive definite
/// and, with Gershgorin's bound lambda_max <= max_i sum_j |Hs_ij| and
/// lambda_min >= 1 / |Hs^-1|_F, lambda_min > threshold * lambda_max holds. Otherwise (a weak or
/// missing direction, or when the eigenvalues are asked for) Hs is eigen-decomposed
/// (core/symmetric_eigen.hpp). Fixed-size: no allocation.

#include <posekit/core/status.hpp>
#include <posekit/core/symmetric_eigen.hpp>
#include <posekit/solve/normal_equations.hpp>

#include <Eigen/Cholesky>

#include <cmath>

namespace posekit {
namespace solve {
namespace detail {

template <typename Scalar>
class ScaledSystem {
 public:
  /// Decomposes ne.H: by Cholesky when it is full rank for certain, unless `eigenvalues` asks
  /// for the eigen-decomposition. Ok, or NumericalFailure (H or g not finite, or the
  /// eigen-decomposition failed).
  Status decompose(const NormalEquations<Scalar, 6>& ne, Scalar threshold, bool eigenvalues = false) {
    if (!ne.H.allFinite() || !ne.g.allFinite()) return Status(StatusCode::NumericalFailure, "normal equations are not finite");
    for (int i = 0; i < 6; ++i) {
      const Scalar h = ne.H(i, i);
      d_(i) = h > Scalar(0) ? Scalar(1) / std::sqrt(h) : Scalar(0);
    }
    Hs_ = d_.asDiagonal() * ne.H * d_.asDiagonal();
    gs_ = d_.cwiseProduct(ne.g);
    full_rank_ = !eigenvalues && surely_full_rank(threshold);
    if (full_rank_) {
      rank_ = 6;
      return Status::ok();
    }
    if (Status s = eigen_.compute(Hs_); !s) return s;
    const Scalar lambda_max = eigen_.eigenvalues()(5);
    rank_ = 0;
    for (int i = 0; i < 6; ++i) {
      observable_[i] = lambda_max > Scalar(0) && eigen_.eigenvalues()(i) > threshold * lambda_max;
      rank_ += observable_[i] ? 1 : 0;
    }
    return Status::ok();
  }

  int rank() const { return rank_; }
  /// Eigenvalues of Hs, ascending, when they were computed (NaN after a Cholesky-only decompose).
  Vector6<Scalar> eigenvalues() const {
    return full_rank_ ? Vector6<Scalar>::Constant(std::numeric_limits<Scalar>::quiet_NaN()) : eigen_.eigenvalues();
  }

  /// The damped step restricted to the observable subspace (see the file comment).
  Vector6<Scalar> step(Scalar mu) const {
    if (full_rank_) {
      if (mu == Scalar(0)) return -d_.cwiseProduct(llt_.solve(gs_));
      const Eigen::LLT<Matrix6<Scalar>> damped(Hs_ + mu * Matrix6<Scalar>::Identity());
      return -d_.cwiseProduct(damped.solve(gs_));
    }
    Vector6<Scalar> y = Vector6<Scalar>::Zero();
    const auto& V = eigen_.eigenvectors();
    for (int i = 0; i < 6; ++i) {
      if (!observable_[i]) continue;
      y -= V.col(i) * (V.col(i).dot(gs_) / (eigen_.eigenvalues()(i) + mu));
    }
    return d_.cwiseProduct(y);
  }

 private:
  /// Hs positive definite with lambda_min > threshold * lambda_max by the bounds of the file
  /// comment (leaves the factorisation in llt_).
  bool surely_full_rank(Scalar threshold) {
    if (!(d_.minCoeff() > Scalar(0))) return false;  // a zero diagonal: that direction is unobservable
    llt_.compute(Hs_);
    if (llt_.info() != Eigen::Success) return false;
    const Scalar inverse_norm = llt_.solve(Matrix6<Scalar>::Identity()).norm();
    const Scalar lambda_max_bound = Hs_.cwiseAbs().rowwise().sum().maxCoeff();
    return std::isfinite(inverse_norm) && Scalar(1) > threshold * lambda_max_bound * inverse_norm;
  }

  Vector6<Scalar> d_ = Vector6<Scalar>::Zero();
  Vector6<Scalar> gs_ = Vector6<Scalar>::Zero();
  Matrix6<Scalar> Hs_ = Matrix6<Scalar>::Zero();
  Eigen::LLT<Matrix6<Scalar>> llt_;
  SymmetricEigen<Scalar, 6> eigen_;
  bool full_rank_ = false;
  bool observable_[6] = {false, false, false, false, false, false};
  int rank_ = 0;
};

}  // namespace detail
}  // namespace solve
}  // namespace posekit
