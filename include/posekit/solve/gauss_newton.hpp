#pragma once
/// \file
/// Gauss-Newton over an SE(3) pose with the left exp retraction, generic over any Problem
/// (solve/problem.hpp). With a robust problem (weights rho'(s) recomputed at every
/// linearisation) this is IRLS (Holland & Welsch 1977; Zhang 1997).
///
///     H delta = -g  (observable subspace, see detail/scaled_system.hpp),   T <- exp(delta) T
///
///     posekit::solve::GaussNewton<double> gn;          // Options default
///     auto summary = gn.solve(problem, T_camera_object);
///     if (!summary.usable()) { /* summary.status says why; the pose is unchanged */ }
///
/// The pose is written back only when the result is usable (converged or at the iteration
/// limit). Nothing is allocated inside the iterations (the cost history is reserved first).
/// As a Solver policy (solve/detail/iterate.hpp) its step never evaluates the problem: the
/// loop's next linearisation, at the new pose, is the next iteration's.

#include <posekit/solve/detail/iterate.hpp>

namespace posekit {
namespace solve {

template <typename Scalar_>
class GaussNewton : public detail::SolverBase<GaussNewton<Scalar_>, Scalar_> {
  using Base = detail::SolverBase<GaussNewton<Scalar_>, Scalar_>;

 public:
  using Scalar = Scalar_;
  using Base::Base;

  void reset() {}

  /// The Gauss-Newton step of `ne` in its observable subspace, applied to T.
  template <typename Evaluate>
  Status step(NormalEquations<Scalar, 6>& ne, Isometry3<Scalar>& T, Evaluate&&, Step<Scalar>& step) {
    detail::ScaledSystem<Scalar> system;
    if (Status s = detail::decompose_for_step(ne, this->options_, system, step); !s) return s;
    step.delta = system.step(Scalar(0));
    if (!step.delta.allFinite()) return Status(StatusCode::NumericalFailure, "the Gauss-Newton step is not finite");
    T = se3::retract(T, step.delta);
    step.accepted = true;
    return Status::ok();
  }
};

}  // namespace solve
}  // namespace posekit
