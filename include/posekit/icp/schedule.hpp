#pragma once
/// \file
/// `KernelSchedule`: how ICP sets its kernel's scale at each linearisation.
///
///     scale_k = max(estimate, min_scale) * anneal_factor^(1 - k / anneal_iterations)   (k < anneal_iterations)
///     scale_k = max(estimate, min_scale)                                              (after)
///
/// where the estimate is the kernel's own scale (Fixed), 1.4826 times the median |r| of the
/// current pairs (Mad: the normalised median absolute deviation about zero, robust/scale.hpp),
/// or the `quantile` fraction's |r| (Quantile: with a Truncated kernel of c = 1 this is trimmed
/// ICP, Chetverikov et al., ICPR 2002: the worst 1 - quantile of the pairs get weight 0).
/// Mad and Quantile need every pair's residual before the linearisation, so ICP then stores
/// the pairs of each association; Fixed needs nothing and ICP does one pass.
/// Annealing starts a redescending kernel wide, so far-off pairs still pull at first.

#include <posekit/core/status.hpp>
#include <posekit/robust/scale.hpp>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>

namespace posekit {
namespace icp {

template <typename Scalar>
struct KernelSchedule {
  enum class Estimate {
    Fixed,     ///< the kernel's own scale
    Mad,       ///< 1.4826 * median |r| of the current pairs
    Quantile,  ///< the `quantile` fraction's |r| of the current pairs
  };
  Estimate estimate = Estimate::Fixed;
  Scalar min_scale = Scalar(0);      ///< floor of Mad and Quantile (the sensor noise; the residual's unit)
  Scalar quantile = Scalar(0.9);     ///< Quantile: the fraction of pairs within the scale, in (0, 1]
  Scalar anneal_factor = Scalar(1);  ///< >= 1: the scale's multiplier at the first linearisation ...
  int anneal_iterations = 0;         ///< ... decaying geometrically to 1 over this many

  /// True when the estimate needs the residuals of the current pairs.
  bool needs_residuals() const { return estimate != Estimate::Fixed; }

  /// The scale for linearisation k from the kernel's own scale and, for Mad and Quantile,
  /// the n residual norms |r| (reordered in place; n > 0).
  Scalar scale(Scalar kernel_scale, Scalar* residual_norms, std::size_t n, int k) const {
    Scalar s = kernel_scale;
    if (needs_residuals() && n > 0) {
      if (estimate == Estimate::Mad) {
        s = Scalar(robust::kMadToSigma) * robust::detail::median_in_place(residual_norms, n);
      } else {
        const std::size_t q = std::min(n - 1, static_cast<std::size_t>(std::ceil(double(quantile) * double(n))) - 1);
        std::nth_element(residual_norms, residual_norms + q, residual_norms + n);
        s = residual_norms[q];
      }
      s = std::max(s, min_scale);
      if (!(s > 0)) s = std::max(min_scale, std::numeric_limits<Scalar>::epsilon());
    }
    if (anneal_iterations > 0 && k < anneal_iterations)
      s *= std::pow(anneal_factor, Scalar(1) - Scalar(k) / Scalar(anneal_iterations));
    return s;
  }
};

/// Ok, or InvalidArgument naming the first out-of-range field.
template <typename Scalar>
Status validate(const KernelSchedule<Scalar>& o) {
  if (!(o.min_scale >= 0)) return Status(StatusCode::InvalidArgument, "icp::KernelSchedule::min_scale must be >= 0");
  if (!(o.quantile > 0 && o.quantile <= 1))
    return Status(StatusCode::InvalidArgument, "icp::KernelSchedule::quantile must be in (0, 1]");
  if (!(o.anneal_factor >= 1) || !std::isfinite(o.anneal_factor) || o.anneal_iterations < 0)
    return Status(StatusCode::InvalidArgument,
                  "icp::KernelSchedule: anneal_factor must be finite and >= 1, anneal_iterations >= 0");
  return Status::ok();
}

}  // namespace icp
}  // namespace posekit
