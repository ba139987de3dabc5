#pragma once
/// \file
/// The one iteration loop of posekit's solvers: `iterate(solver, problem, T, summary)` runs a
/// Solver policy's steps on a Problem (solve/problem.hpp) under the Options' criteria. The
/// generic solve() of GaussNewton and LevenbergMarquardt is this loop, and so is ICP's
/// (icp/icp.hpp), whose problem re-associates its pairs at every linearisation.
///
/// **Solver contract** (checked by `is_solver_v`):
///
///     struct MySolver {
///       using Scalar = double;
///       const posekit::solve::Options<Scalar>& options() const;  // the loop's criteria too
///       void reset();                                             // before the first step of a solve
///       // One step from T, where `ne` is the problem linearised at T: moves T (accepted), or
///       // leaves T and ne as they are (a rejected trial). `evaluate(T_trial, ne_trial)`
///       // linearises the problem at a trial pose, for a solver that tests a step before
///       // taking it; when it hands back that linearisation in `ne`, it sets step.evaluated.
///       // A non-Ok Status (Degenerate, NumericalFailure, Diverged) ends the solve.
///       template <typename Evaluate>
///       posekit::Status step(posekit::solve::NormalEquations<Scalar, 6>& ne, posekit::Isometry3<Scalar>& T,
///                            Evaluate&& evaluate, posekit::solve::Step<Scalar>& step);
///     };

#include <posekit/core/se3.hpp>
#include <posekit/core/traits.hpp>
#include <posekit/solve/detail/scaled_system.hpp>
#include <posekit/solve/options.hpp>
#include <posekit/solve/problem.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

namespace posekit {
namespace solve {

/// What one step did (filled by the Solver's step()).
template <typename Scalar>
struct Step {
  Vector6<Scalar> delta = Vector6<Scalar>::Zero();  ///< the increment tried, (rho, phi)
  bool accepted = false;                            ///< T was moved by delta
  bool evaluated = false;                           ///< ne now holds the problem linearised at the new T
  int rank = 6;                                     ///< of the normal equations the step was solved from
  /// Of their Jacobi-scaled H, ascending, when the step needed them (rank < 6); else NaN.
  Vector6<Scalar> normalized_eigenvalues = Vector6<Scalar>::Zero();
};

namespace detail {

/// Linearises at T into a zeroed `ne`, and checks what every solver needs of the result.
template <typename Problem, typename Scalar>
Status linearize_checked(Problem& problem, const Isometry3<Scalar>& T, NormalEquations<Scalar, 6>& ne) {
  ne.set_zero();
  const Status s = problem.linearize(T, ne);
  if (!s) return s;
  if (!std::isfinite(ne.cost) || !ne.H.allFinite() || !ne.g.allFinite())
    return Status(StatusCode::NonFinite, "the problem's normal equations are not finite");
  if (ne.inliers == 0) return Status(StatusCode::TooFewCorrespondences, "no residual with a positive weight");
  return Status::ok();
}

template <typename Scalar>
bool step_is_small(const Vector6<Scalar>& delta, const Options<Scalar>& o) {
  return delta.template head<3>().norm() <= o.translation_tolerance && delta.template tail<3>().norm() <= o.rotation_tolerance;
}

/// Decomposes `ne` into `system` and applies the degeneracy policy; records the rank in `step`.
template <typename Scalar>
Status decompose_for_step(const NormalEquations<Scalar, 6>& ne, const Options<Scalar>& o, ScaledSystem<Scalar>& system,
                          Step<Scalar>& step) {
  if (Status s = system.decompose(ne, o.degeneracy_threshold); !s) return s;
  step.rank = system.rank();
  step.normalized_eigenvalues = system.eigenvalues();
  if (system.rank() == 0) return Status(StatusCode::Degenerate, "the normal equations have no observable direction");
  if (system.rank() < 6 && o.degeneracy == DegeneracyPolicy::Refuse)
    return Status(StatusCode::Degenerate, "the normal equations are rank-deficient (DegeneracyPolicy::Refuse)");
  return Status::ok();
}

/// The convergence tests of an accepted step, in order: step size, cost change, stall.
template <typename Scalar>
class Criteria {
 public:
  Criteria(const Options<Scalar>& options, Scalar initial_cost) : options_(options), best_(initial_cost) {}

  /// True when the step from cost `before` to `after` by `delta` ends the solve (`why` says which test).
  bool converged(Scalar before, Scalar after, const Vector6<Scalar>& delta, Termination& why) {
    why = step_is_small(delta, options_)                                          ? Termination::StepTolerance
          : std::abs(before - after) <= options_.relative_cost_tolerance * before ? Termination::CostTolerance
          : stalled(after)                                                        ? Termination::Stalled
                                                                                  : Termination::MaxIterations;
    return why != Termination::MaxIterations;
  }

 private:
  /// Counts the steps since the last new best cost (by relative_cost_tolerance); true at stall_iterations.
  bool stalled(Scalar cost) {
    if (options_.stall_iterations == 0) return false;
    if (cost < best_ * (Scalar(1) - options_.relative_cost_tolerance)) {
      best_ = cost;
      stalled_ = 0;
      return false;
    }
    return ++stalled_ >= options_.stall_iterations;
  }

  const Options<Scalar>& options_;
  Scalar best_;
  int stalled_ = 0;
};

template <typename Scalar>
void begin(Summary<Scalar>& summary, const Options<Scalar>& options) {
  std::vector<Scalar> history = std::move(summary.cost_history);  // keep its capacity
  history.clear();
  summary = Summary<Scalar>{};
  summary.cost_history = std::move(history);
  if (options.record_cost_history)
    summary.cost_history.reserve(static_cast<std::size_t>(std::max(options.max_iterations, 0)) + 1);
}

template <typename Scalar>
void record_cost(Summary<Scalar>& summary, const Options<Scalar>& options, Scalar cost) {
  if (options.record_cost_history && summary.cost_history.size() < summary.cost_history.capacity())
    summary.cost_history.push_back(cost);
}

template <typename Scalar>
void fail(Summary<Scalar>& summary, const Status& status) {
  summary.termination = Termination::Failed;
  summary.status = status;
}

/// The figures of the final linearisation `ne`: cost, information, counts, rank, eigenvalues.
template <typename Scalar>
void describe_final(Summary<Scalar>& summary, const NormalEquations<Scalar, 6>& ne, const Options<Scalar>& options) {
  summary.final_cost = ne.cost;
  summary.information = ne.H;
  summary.count = ne.count;
  summary.inliers = ne.inliers;
  ScaledSystem<Scalar> final_system;
  if (final_system.decompose(ne, options.degeneracy_threshold, true)) {
    summary.rank = final_system.rank();
    summary.normalized_eigenvalues = final_system.eigenvalues();
    summary.degenerate = summary.degenerate || summary.rank < 6;
  }
}

/// A usable end: the Status, the final linearisation's figures, and T written back.
template <typename Scalar>
void finish(Summary<Scalar>& summary, Termination termination, const NormalEquations<Scalar, 6>& ne,
            const Options<Scalar>& options, const Isometry3<Scalar>& T, Isometry3<Scalar>& T_out) {
  summary.termination = termination;
  summary.status =
      termination == Termination::MaxIterations ? Status(StatusCode::NotConverged, "iteration limit reached") : Status::ok();
  describe_final(summary, ne, options);
  T_out = T;
}

template <typename S>
using solver_ops = decltype(std::declval<const S&>().options(), std::declval<S&>().reset());
}  // namespace detail

/// True when S has the Solver contract's options() and reset() (step() is checked where it is
/// called, with the problem's evaluate).
template <typename S>
inline constexpr bool is_solver_v = traits::is_detected_v<detail::solver_ops, S>;

namespace detail {

/// A non-owning handle to any Problem's linearize(): the loop below is compiled once per
/// Solver and Scalar, not once per problem type (a linearisation is a pass over residuals, so
/// the one indirect call it costs is nothing).
template <typename Scalar>
class ProblemRef {
 public:
  template <typename Problem>
  explicit ProblemRef(Problem& problem) : problem_(&problem), linearize_(&call<Problem>) {}
  Status linearize(const Isometry3<Scalar>& T, NormalEquations<Scalar, 6>& ne) const { return linearize_(problem_, T, ne); }

 private:
  template <typename Problem>
  static Status call(void* problem, const Isometry3<Scalar>& T, NormalEquations<Scalar, 6>& ne) {
    return static_cast<Problem*>(problem)->linearize(T, ne);
  }
  void* problem_;
  Status (*linearize_)(void*, const Isometry3<Scalar>&, NormalEquations<Scalar, 6>&);
};

/// Runs `solver` on `problem` from T_inout under solver.options(); writes T_inout only when the
/// Summary is usable().
template <typename Solver, typename Scalar>
void iterate(Solver& solver, ProblemRef<Scalar> problem, Isometry3<Scalar>& T_inout, Summary<Scalar>& summary) {
  const Options<Scalar>& o = solver.options();
  begin(summary, o);
  NormalEquations<Scalar, 6> ne;
  if (Status s = validate(o); !s) return fail(summary, s);
  if (!all_finite(T_inout)) return fail(summary, Status(StatusCode::NonFinite, "the initial pose is not finite"));
  if (Status s = linearize_checked(problem, T_inout, ne); !s) return fail(summary, s);
  summary.initial_cost = ne.cost;
  record_cost(summary, o, ne.cost);
  solver.reset();
  const auto evaluate = [problem](const Isometry3<Scalar>& T, NormalEquations<Scalar, 6>& out) {
    return linearize_checked(problem, T, out);
  };
  Criteria<Scalar> criteria(o, ne.cost);
  Isometry3<Scalar> T = T_inout;
  Step<Scalar> step;
  Termination why = Termination::MaxIterations;
  for (int it = 0; it < o.max_iterations; ++it) {
    if (ne.cost <= Scalar(0)) return finish(summary, Termination::ExactFit, ne, o, T, T_inout);
    const Scalar before = ne.cost;
    step = Step<Scalar>{};
    const Status stepped = solver.step(ne, T, evaluate, step);
    summary.rank = step.rank;
    if (step.rank < 6) summary.normalized_eigenvalues = step.normalized_eigenvalues;  // (computed only then)
    if (!stepped) return fail(summary, stepped);
    ++summary.iterations;
    summary.degenerate = summary.degenerate || step.rank < 6;
    if (!step.accepted) {
      ++summary.rejected_steps;
      // No decrease from a step below the tolerances: the minimum to working precision.
      if (step_is_small(step.delta, o)) return finish(summary, Termination::StepTolerance, ne, o, T, T_inout);
      continue;
    }
    if (!step.evaluated)
      if (Status s = linearize_checked(problem, T, ne); !s) return fail(summary, s);
    if (ne.cost > o.divergence_factor * std::max(summary.initial_cost, std::numeric_limits<Scalar>::min()))
      return fail(summary, Status(StatusCode::Diverged, "the cost grew past divergence_factor times the initial cost"));
    record_cost(summary, o, ne.cost);
    if (criteria.converged(before, ne.cost, step.delta, why)) return finish(summary, why, ne, o, T, T_inout);
  }
  finish(summary, Termination::MaxIterations, ne, o, T, T_inout);
}

/// iterate() for any Problem (wrapped in a ProblemRef).
template <typename Solver, typename Problem, typename Scalar>
void iterate(Solver& solver, Problem& problem, Isometry3<Scalar>& T_inout, Summary<Scalar>& summary) {
  iterate(solver, ProblemRef<Scalar>(problem), T_inout, summary);
}

/// What GaussNewton and LevenbergMarquardt share: options, the two solve() overloads (the loop
/// above) and the contract checks.
template <typename Derived, typename Scalar_>
class SolverBase {
 public:
  using Scalar = Scalar_;
  static_assert(is_supported_scalar_v<Scalar>, "posekit::solve solvers: Scalar must be float or double");

  SolverBase() = default;
  explicit SolverBase(const Options<Scalar>& options) : options_(options) {}
  const Options<Scalar>& options() const { return options_; }
  Options<Scalar>& options() { return options_; }

  /// Solves from T_inout; writes the pose back only when the Summary is usable().
  template <typename Problem>
  Summary<Scalar> solve(Problem& problem, Isometry3<Scalar>& T_inout) {
    Summary<Scalar> summary;
    solve(problem, T_inout, summary);
    return summary;
  }

  /// As above, reusing `summary`'s storage (no allocation once its history has capacity).
  template <typename Problem>
  void solve(Problem& problem, Isometry3<Scalar>& T_inout, Summary<Scalar>& summary) {
    static_assert(is_problem_v<Problem>,
                  "posekit solver: the Problem must provide `using Scalar = float|double;` and "
                  "`Status linearize(const Isometry3<Scalar>& T, NormalEquations<Scalar, 6>& ne)` (see solve/problem.hpp)");
    static_assert(std::is_same_v<typename Problem::Scalar, Scalar>,
                  "posekit solver: the Problem's Scalar must match the solver's");
    iterate(static_cast<Derived&>(*this), problem, T_inout, summary);
  }

 protected:
  Options<Scalar> options_{};
};

}  // namespace detail
}  // namespace solve
}  // namespace posekit
