#pragma once
/// \file
/// Vacchetti's multi-hypothesis robust estimator (Vacchetti, Lepetit & Fua, "Combining edge and
/// texture information for real-time accurate 3D camera tracking", ISMAR 2004; S1 eq. 10-12).
///
/// A measurement i with several candidate residuals r_i1 .. r_iK (e.g. several gradient maxima
/// found along one edge normal) contributes
///
///     rho*(r_i1, ..., r_iK) = min_j rho(r_ij^2)                                    (eq. 11)
///
/// and, since the minimum is attained by one candidate j*, its gradient (and IRLS weight) is
/// that of the chosen candidate alone: weight = rho'(r_ij*^2), residual r_ij*        (eq. 12).
/// Any kernel from kernels.hpp works; with Tukey it is the "multi-hypothesis Tukey" of S1.

#include <posekit/core/status.hpp>
#include <posekit/robust/kernels.hpp>

#include <cmath>
#include <cstddef>

namespace posekit {
namespace robust {

/// The candidate chosen by select_hypothesis.
template <typename Scalar>
struct Hypothesis {
  int index = -1;       ///< which candidate, in [0, n)
  Scalar residual = 0;  ///< its residual r_ij*
  Scalar rho = 0;       ///< rho*(...) = rho(r_ij*^2)
  Scalar weight = 0;    ///< rho'(r_ij*^2), the IRLS weight of the measurement
};

/// Picks the candidate with the smallest kernel value (eq. 11-12); among equal values the one
/// with the smallest |r|, then the first.
/// Non-finite candidates are skipped. EmptyInput for n == 0, NonFinite if no candidate is finite.
template <typename Kernel, typename Scalar = typename Kernel::Scalar>
Result<Hypothesis<Scalar>> select_hypothesis(const Kernel& kernel, const Scalar* residuals, std::size_t n) {
  static_assert(is_kernel_v<Kernel>,
                "posekit::robust::select_hypothesis: Kernel must provide Scalar, rho(s), "
                "weight(s) and d2rho(s) (see robust/kernels.hpp)");
  if (residuals == nullptr || n == 0) return Status(StatusCode::EmptyInput, "no candidate residuals");
  Hypothesis<Scalar> best;
  for (std::size_t j = 0; j < n; ++j) {
    const Scalar r = residuals[j];
    if (!std::isfinite(r)) continue;
    const Scalar rho = kernel.rho(r * r);
    // Prefer the smaller |r| among equal rho (beyond a redescending kernel's threshold every
    // candidate has the same rho; the nearest is the one a later iteration can pull in).
    if (best.index < 0 || rho < best.rho || (rho == best.rho && std::abs(r) < std::abs(best.residual))) {
      best.index = static_cast<int>(j);
      best.residual = r;
      best.rho = rho;
    }
  }
  if (best.index < 0) return Status(StatusCode::NonFinite, "every candidate residual is NaN or Inf");
  best.weight = kernel.weight(best.residual * best.residual);
  return best;
}

}  // namespace robust
}  // namespace posekit
