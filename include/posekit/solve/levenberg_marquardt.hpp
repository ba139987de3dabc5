#pragma once
/// \file
/// Levenberg-Marquardt over an SE(3) pose with the left exp retraction and Nielsen's damping
/// update (H. B. Nielsen, "Damping parameter in Marquardt's method", IMM-REP-1999-05; Madsen,
/// Nielsen & Tingleff, "Methods for non-linear least squares problems", 2004, Alg. 3.16):
///
///     (Hs + mu I) y = -D g,  delta = D y          (damping in Jacobi-scaled units: Marquardt-like)
///     gain ratio  varrho = (F(T) - F(exp(delta) T)) / (-(delta^T g + 0.5 delta^T H delta))
///     varrho > 0: accept, mu *= max(1/3, 1 - (2 varrho - 1)^3), nu = 2
///     otherwise : reject, mu *= nu, nu *= 2
///
/// with mu_0 = tau * max(diag(Hs)) = tau. Each step is one trial; a trial pose at which the
/// problem cannot be linearised (e.g. every point behind the camera) is a rejected trial, and
/// more than max_rejections in a row fail the solve (Diverged). Generic over any Problem
/// (solve/problem.hpp); the pose is written back only when the result is usable. Nothing is
/// allocated inside the iterations.

#include <posekit/solve/detail/iterate.hpp>

#include <algorithm>

namespace posekit {
namespace solve {

template <typename Scalar_>
class LevenbergMarquardt : public detail::SolverBase<LevenbergMarquardt<Scalar_>, Scalar_> {
  using Base = detail::SolverBase<LevenbergMarquardt<Scalar_>, Scalar_>;

 public:
  using Scalar = Scalar_;
  using Base::Base;

  void reset() {
    mu_ = this->options_.initial_damping_tau;
    nu_ = Scalar(2);
    rejections_ = 0;
  }

  /// One damped trial from T: accepted (T, ne moved to the trial) when the cost decreases.
  template <typename Evaluate>
  Status step(NormalEquations<Scalar, 6>& ne, Isometry3<Scalar>& T, Evaluate&& evaluate, Step<Scalar>& step) {
    const Options<Scalar>& o = this->options_;
    detail::ScaledSystem<Scalar> system;
    if (Status s = detail::decompose_for_step(ne, o, system, step); !s) return s;
    step.delta = system.step(mu_);
    if (!step.delta.allFinite()) return Status(StatusCode::NumericalFailure, "the Levenberg-Marquardt step is not finite");
    const Scalar predicted = -(step.delta.dot(ne.g) + Scalar(0.5) * step.delta.dot(ne.H * step.delta));
    const Isometry3<Scalar> T_trial = se3::retract(T, step.delta);
    const bool trial_ok = static_cast<bool>(evaluate(T_trial, trial_));
    const Scalar actual = trial_ok ? ne.cost - trial_.cost : Scalar(0);
    if (trial_ok && predicted > Scalar(0) && actual > Scalar(0)) {
      const Scalar r = Scalar(2) * (actual / predicted) - Scalar(1);
      mu_ *= std::max(Scalar(1) / Scalar(3), Scalar(1) - r * r * r);
      nu_ = Scalar(2);
      rejections_ = 0;
      T = T_trial;
      ne = trial_;
      step.accepted = step.evaluated = true;
      return Status::ok();
    }
    // A rejected step below the tolerances ends the solve (the loop's test) before this limit.
    if (!detail::step_is_small(step.delta, o) && ++rejections_ > o.max_rejections)
      return Status(StatusCode::Diverged, "Levenberg-Marquardt could not decrease the cost");
    mu_ *= nu_;
    nu_ *= Scalar(2);
    return Status::ok();
  }

 private:
  NormalEquations<Scalar, 6> trial_;
  Scalar mu_ = Scalar(1e-4);
  Scalar nu_ = Scalar(2);
  int rejections_ = 0;
};

}  // namespace solve
}  // namespace posekit
