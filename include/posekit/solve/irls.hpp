#pragma once
/// \file
/// IRLS with a re-estimated kernel scale: rounds of (sigma <- estimate_scale(T), clamped to a
/// floor; solve with the kernel scale fixed at sigma) until sigma settles.
///
/// Every posekit solver is already IRLS for a fixed kernel scale (the weights rho'(s) are
/// recomputed at each linearisation). What this driver adds is the *scale*: a redescending
/// kernel such as Tukey with a threshold of a few pixels cannot pull in residuals of hundreds
/// of pixels from a distant start; started from the MAD of the initial residuals it includes
/// most inliers, and the scale then shrinks with them round by round (the classical
/// "re-descending M-estimator with a preliminary scale", Huber 1981; Zhang 1997).
/// Keeping the scale fixed inside a round keeps the cost comparable between iterations, which
/// Levenberg-Marquardt's gain ratio needs.
///
///     posekit::solve::IrlsOptions<double> irls_options;
///     irls_options.min_scale = 0.5;                             // noise floor, pixels
///     auto report = posekit::solve::irls(lm, problem, T, irls_options);

#include <posekit/solve/options.hpp>
#include <posekit/solve/problem.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

namespace posekit {
namespace solve {

template <typename Scalar>
struct IrlsOptions {
  int max_rounds = 10;
  /// Lower bound of the scale (the measurement noise you expect at the solution).
  Scalar min_scale = Scalar(0);
  /// Stop when the scale changes by at most this fraction between rounds.
  Scalar scale_tolerance = Scalar(0.01);
  /// Upper bound of the scale: a far-off start or a pose drifting onto clutter inflates the
  /// MAD scale, and with it the kernel's reach; this caps it. Default: no bound.
  Scalar max_scale = std::numeric_limits<Scalar>::infinity();
};

template <typename Scalar>
struct IrlsSummary {
  int rounds = 0;
  Scalar initial_scale = 0;
  Scalar final_scale = 0;
  /// Ok when the scale settled, NotConverged when it was still moving after max_rounds (the pose
  /// is the last round's): both write the pose back; otherwise why not (the pose is unchanged).
  Status status = Status(StatusCode::EmptyInput, "IRLS not run");
  Summary<Scalar> last;  ///< the solver summary of the last round
  bool usable() const { return status.is_ok() || status == StatusCode::NotConverged; }
};

/// Runs IRLS rounds with `solver` (GaussNewton or LevenbergMarquardt) on a problem that meets
/// the scaled-problem contract (solve/problem.hpp). The pose is written back only when the
/// result is usable; otherwise `status` names the failure and T is unchanged.
template <typename Solver, typename Problem, typename Scalar = typename Problem::Scalar>
IrlsSummary<Scalar> irls(Solver&& solver, Problem& problem, Isometry3<Scalar>& T_inout,
                         const IrlsOptions<Scalar>& options = IrlsOptions<Scalar>{}) {
  static_assert(is_scaled_problem_v<Problem>,
                "posekit::solve::irls: the Problem must provide linearize(T, ne), "
                "Result<Scalar> estimate_scale(T) and set_scale(Scalar) (see solve/problem.hpp)");
  IrlsSummary<Scalar> report;
  if (!(options.max_scale >= options.min_scale) || !(options.min_scale >= 0)) {
    report.status = Status(StatusCode::InvalidArgument, "IrlsOptions: need 0 <= min_scale <= max_scale");
    return report;
  }
  Isometry3<Scalar> T = T_inout;
  Scalar previous = 0;
  for (int round = 0; round < options.max_rounds; ++round) {
    const Result<Scalar> estimated = problem.estimate_scale(T);
    if (!estimated) {
      report.status = estimated.status();
      return report;
    }
    const Scalar sigma = std::min(std::max(*estimated, options.min_scale), options.max_scale);
    if (!(sigma > Scalar(0)) || !std::isfinite(sigma)) {
      report.status = Status(StatusCode::Degenerate, "IRLS scale is zero; set IrlsOptions::min_scale");
      return report;
    }
    if (round == 0) report.initial_scale = sigma;
    problem.set_scale(sigma);
    solver.solve(problem, T, report.last);
    ++report.rounds;
    report.final_scale = sigma;
    if (!report.last.usable()) {
      report.status = report.last.status;
      return report;
    }
    if (round > 0 && std::abs(sigma - previous) <= options.scale_tolerance * previous) {
      report.status = Status::ok();
      T_inout = T;
      return report;
    }
    previous = sigma;
  }
  // Scale still moving after max_rounds: the pose is the last round's, flagged NotConverged.
  report.status = Status(StatusCode::NotConverged, "IRLS scale did not settle within max_rounds");
  T_inout = T;
  return report;
}

}  // namespace solve
}  // namespace posekit
