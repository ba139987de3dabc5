#pragma once
/// \file
/// `Options`, `Summary` and `Termination` of the SE(3) solvers (Ceres tiny_solver style): one
/// Options for the iteration (criteria) and the step, one Summary holding one Status and the
/// one test that ended the iteration.

#include <posekit/core/status.hpp>
#include <posekit/core/types.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace posekit {
namespace solve {

/// Which test ended a solve. The Summary's Status is Ok for the four convergence tests,
/// NotConverged for MaxIterations, and names the failure for Failed.
enum class Termination {
  StepTolerance,  ///< converged: a step below rotation_tolerance and translation_tolerance
  CostTolerance,  ///< converged: the cost changed by at most relative_cost_tolerance of itself
  Stalled,        ///< converged: no new best cost for stall_iterations iterations
  ExactFit,       ///< converged: the cost reached 0
  MaxIterations,  ///< the iteration limit came first; the pose is the last iterate (usable)
  Failed,         ///< the Status says why; the caller's pose is unchanged
};

constexpr const char* to_string(Termination t) noexcept {
  switch (t) {
    case Termination::StepTolerance: return "StepTolerance";
    case Termination::CostTolerance: return "CostTolerance";
    case Termination::Stalled: return "Stalled";
    case Termination::ExactFit: return "ExactFit";
    case Termination::MaxIterations: return "MaxIterations";
    case Termination::Failed: return "Failed";
  }
  return "Unknown";
}

/// What a solver does when the normal equations are rank-deficient (e.g. point-to-plane ICP
/// on a single plane: two translations and the rotation about the normal are unobservable).
enum class DegeneracyPolicy {
  /// Step only in the observable subspace (a truncated eigen-decomposition of the
  /// Jacobi-scaled H; the unobservable directions keep their current value) and report the
  /// rank in the Summary. The default: the observable part of the pose is still refined.
  ObservableSubspace,
  /// Refuse: fail with StatusCode::Degenerate, pose unchanged.
  Refuse,
};

/// The default degeneracy threshold: min(sqrt(epsilon), 1e-5), i.e. 1.5e-8 in double and
/// 1e-5 in float (a relative eigenvalue of the Jacobi-scaled H; docs/solve.md, "The degeneracy
/// threshold").
template <typename Scalar>
Scalar default_degeneracy_threshold() {
  return std::min(std::sqrt(std::numeric_limits<Scalar>::epsilon()), Scalar(1e-5));
}

template <typename Scalar>
struct Options {
  int max_iterations = 50;  ///< steps (Levenberg-Marquardt: trials, accepted or not)
  /// Converged when an accepted step changes the cost by at most this fraction of it.
  Scalar relative_cost_tolerance = Scalar(std::pow(std::numeric_limits<Scalar>::epsilon(), Scalar(0.75)));
  /// Converged when a step rotates less than this (radians) ...
  Scalar rotation_tolerance = Scalar(std::pow(std::numeric_limits<Scalar>::epsilon(), Scalar(0.75)));
  /// ... and translates less than this (the problem's length unit).
  Scalar translation_tolerance = Scalar(std::pow(std::numeric_limits<Scalar>::epsilon(), Scalar(0.75)));
  /// Converged when the cost has not gone below its best (by relative_cost_tolerance) for this
  /// many accepted steps; 0: off. For problems whose residual set changes between
  /// linearisations (ICP's pairs), whose cost can cycle instead of settling.
  int stall_iterations = 0;
  /// A direction is unobservable when its eigenvalue of the Jacobi-scaled H (unit diagonal,
  /// so eigenvalues lie in [0, 6]) is at most this fraction of the largest.
  Scalar degeneracy_threshold = default_degeneracy_threshold<Scalar>();
  DegeneracyPolicy degeneracy = DegeneracyPolicy::ObservableSubspace;
  /// Failed (Diverged) when an accepted cost exceeds this multiple of the initial cost.
  Scalar divergence_factor = Scalar(1e6);
  /// Levenberg-Marquardt: initial damping mu = tau * max(diag(scaled H)) (Nielsen 1999).
  Scalar initial_damping_tau = Scalar(1e-4);
  /// Levenberg-Marquardt: consecutive rejected trials before failing (Diverged).
  int max_rejections = 20;
  /// Keep the cost after each accepted step in Summary::cost_history (reserved up front).
  bool record_cost_history = true;
};

/// Ok, or InvalidArgument naming the first out-of-range field (NaN counts as out of range).
template <typename Scalar>
Status validate(const Options<Scalar>& o) {
  if (o.max_iterations < 0) return Status(StatusCode::InvalidArgument, "solve::Options::max_iterations must be >= 0");
  if (!(o.relative_cost_tolerance >= 0) || !(o.rotation_tolerance >= 0) || !(o.translation_tolerance >= 0))
    return Status(StatusCode::InvalidArgument, "solve::Options tolerances must be >= 0");
  if (o.stall_iterations < 0) return Status(StatusCode::InvalidArgument, "solve::Options::stall_iterations must be >= 0");
  if (!(o.degeneracy_threshold >= 0 && o.degeneracy_threshold < 1))
    return Status(StatusCode::InvalidArgument, "solve::Options::degeneracy_threshold must be in [0, 1)");
  if (!(o.divergence_factor > 1)) return Status(StatusCode::InvalidArgument, "solve::Options::divergence_factor must be > 1");
  if (!(o.initial_damping_tau > 0)) return Status(StatusCode::InvalidArgument, "solve::Options::initial_damping_tau must be > 0");
  if (o.max_rejections < 0) return Status(StatusCode::InvalidArgument, "solve::Options::max_rejections must be >= 0");
  return Status::ok();
}

template <typename Scalar>
struct Summary {
  /// Ok when converged, NotConverged at the iteration limit, otherwise why the solve failed
  /// (InvalidArgument, NonFinite, Degenerate, NumericalFailure, Diverged, or the problem's own).
  Status status = Status(StatusCode::NotConverged, "solver not run");
  Termination termination = Termination::Failed;
  int iterations = 0;      ///< steps taken (Levenberg-Marquardt: trials)
  int rejected_steps = 0;  ///< Levenberg-Marquardt trials whose cost did not decrease
  Scalar initial_cost = 0;
  Scalar final_cost = 0;
  std::vector<Scalar> cost_history;  ///< cost at the start and after each accepted step
  int rank = 0;                      ///< rank of the final normal equations (6 = fully observable)
  bool degenerate = false;           ///< some step saw rank < 6
  /// Eigenvalues of the final Jacobi-scaled H (unit diagonal, so in [0, 6]), ascending: a
  /// value near 0 is a direction the residuals do not constrain.
  Vector6<Scalar> normalized_eigenvalues = Vector6<Scalar>::Zero();
  Matrix6<Scalar> information = Matrix6<Scalar>::Zero();  ///< H at the final pose (J^T W J)
  int count = 0;                                          ///< residual blocks at the final pose
  int inliers = 0;                                        ///< of which with a positive weight

  /// Converged, or stopped at the iteration limit with the last pose.
  bool usable() const { return termination != Termination::Failed; }
  bool converged() const { return usable() && termination != Termination::MaxIterations; }
};

}  // namespace solve
}  // namespace posekit
