#pragma once
/// \file
/// The **Problem contract**: what a solver sees of a pose-estimation problem.
///
///     struct MyProblem {
///       using Scalar = double;                                   // float or double
///       // Fill `ne` (it arrives zeroed) with the normal equations of the problem linearised
///       // at T, residual Jacobians taken w.r.t. a LEFT increment delta = (rho, phi),
///       // T' = exp(delta) * T (core/se3.hpp). Return Ok, or the Status naming what is wrong
///       // (EmptyInput, NonFinite, TooFewCorrespondences, ...).
///       posekit::Status linearize(const posekit::Isometry3<Scalar>& T,
///                                 posekit::solve::NormalEquations<Scalar, 6>& ne);
///     };
///
/// A problem may re-find its correspondences or re-weight its residuals at every call (ICP,
/// IRLS); solvers call it once per iteration (and once per rejected Levenberg-Marquardt trial)
/// and never between. Robust problems put 0.5 * rho(s) in `ne.cost` so the solvers compare the
/// robust cost.
///
/// **Scaled-problem contract** (for solve::irls): additionally
///
///     posekit::Result<Scalar> estimate_scale(const posekit::Isometry3<Scalar>& T);  // e.g. MAD of the residuals
///     void set_scale(Scalar sigma);                                                // kernel scale to use

#include <posekit/core/status.hpp>
#include <posekit/core/traits.hpp>
#include <posekit/core/types.hpp>
#include <posekit/solve/normal_equations.hpp>

namespace posekit {
namespace solve {
namespace detail {
template <typename P>
using problem_ops = decltype(Status(std::declval<P&>().linearize(std::declval<const Isometry3<typename P::Scalar>&>(),
                                                                 std::declval<NormalEquations<typename P::Scalar, 6>&>())));
template <typename P>
using scaled_problem_ops =
    decltype(Result<typename P::Scalar>(std::declval<P&>().estimate_scale(std::declval<const Isometry3<typename P::Scalar>&>())),
             std::declval<P&>().set_scale(typename P::Scalar{}));
}  // namespace detail

/// True when P meets the Problem contract above.
template <typename P>
inline constexpr bool is_problem_v = traits::is_detected_v<detail::problem_ops, P>;
/// True when P also meets the scaled-problem contract (solve::irls).
template <typename P>
inline constexpr bool is_scaled_problem_v = (is_problem_v<P> && traits::is_detected_v<detail::scaled_problem_ops, P>);

}  // namespace solve
}  // namespace posekit
