#pragma once
/// \file
/// The rank-revealing 6x6 step shared by Gauss-Newton and Levenberg-Marquardt.
///
/// H is first Jacobi-scaled, Hs = D H D with D = diag(H)^{-1/2} (so rotations in radians and
/// translations in metres or millimetres are compared on equal terms), then eigen-decomposed,
/// Hs = V diag(lambda) V^T. Directions with lambda_i <= threshold * lambda_max (or a zero
/// diagonal entry) are unobservable. The step, with LM damping mu (0 for Gauss-Newton), is
///
///     delta = -D sum_{i observable} v_i (v_i^T D g) / (lambda_i + mu)
///
/// i.e. the minimum-norm solution restricted to the observable subspace (in scaled units).
/// One decomposition serves every damping value of an LM iteration. Fixed-size: no allocation.

#include <posekit/core/status.hpp>
#include <posekit/solve/normal_equations.hpp>
#include <posekit/solve/options.hpp>

#include <Eigen/Eigenvalues>

#include <cmath>

namespace posekit {
namespace solve {
namespace detail {

template <typename Scalar>
class ScaledSystem {
 public:
  /// Decomposes ne.H. Ok, NonFinite (H or g not finite) or NumericalFailure (eigen solver).
  Status decompose(const NormalEquations<Scalar, 6>& ne, Scalar threshold) {
    if (!ne.H.allFinite() || !ne.g.allFinite())
      return Status(StatusCode::NumericalFailure, "normal equations are not finite");
    for (int i = 0; i < 6; ++i) {
      const Scalar h = ne.H(i, i);
      d_(i) = h > Scalar(0) ? Scalar(1) / std::sqrt(h) : Scalar(0);
    }
    const Matrix6<Scalar> Hs = d_.asDiagonal() * ne.H * d_.asDiagonal();
    eigen_.compute(Hs);
    if (eigen_.info() != Eigen::Success) return Status(StatusCode::NumericalFailure, "eigen-decomposition failed");
    gs_ = d_.cwiseProduct(ne.g);
    const Scalar lambda_max = eigen_.eigenvalues()(5);
    rank_ = 0;
    for (int i = 0; i < 6; ++i) {
      observable_[i] = lambda_max > Scalar(0) && eigen_.eigenvalues()(i) > threshold * lambda_max;
      rank_ += observable_[i] ? 1 : 0;
    }
    return Status::ok();
  }

  int rank() const { return rank_; }
  Vector6<Scalar> eigenvalues() const { return eigen_.eigenvalues(); }

  /// The damped step restricted to the observable subspace (see the file comment).
  Vector6<Scalar> step(Scalar mu) const {
    Vector6<Scalar> y = Vector6<Scalar>::Zero();
    const auto& V = eigen_.eigenvectors();
    for (int i = 0; i < 6; ++i) {
      if (!observable_[i]) continue;
      y -= V.col(i) * (V.col(i).dot(gs_) / (eigen_.eigenvalues()(i) + mu));
    }
    return d_.cwiseProduct(y);
  }

 private:
  Vector6<Scalar> d_ = Vector6<Scalar>::Zero();
  Vector6<Scalar> gs_ = Vector6<Scalar>::Zero();
  Eigen::SelfAdjointEigenSolver<Matrix6<Scalar>> eigen_;
  bool observable_[6] = {false, false, false, false, false, false};
  int rank_ = 0;
};

}  // namespace detail
}  // namespace solve
}  // namespace posekit
