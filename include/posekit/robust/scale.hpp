#pragma once
/// \file
/// Robust scale estimation: sigma = 1.4826 * median(|r_i - median(r)|) (the normalised median
/// absolute deviation; 1.4826 = 1 / Phi^{-1}(3/4) makes it consistent for Gaussian noise;
/// Rousseeuw & Croux, JASA 1993). Breakdown point 50%.
///
/// Use it to set a kernel's `scale` adaptively, once per IRLS round:
///
///     std::vector<double> scratch;                      // owned by the caller, reused
///     auto sigma = robust::mad_scale(residuals.data(), residuals.size(), scratch);
///     if (sigma) kernel.scale = std::max(*sigma, sigma_floor);
///
/// Registration residuals are centred at zero by construction (a point-to-plane distance, a
/// reprojection error); `Center::Zero` gives 1.4826 * median(|r_i|) for them.

#include <posekit/core/status.hpp>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

namespace posekit {
namespace robust {

/// Where deviations are measured from.
enum class Center {
  Median,  ///< |r_i - median(r)|: the classical MAD
  Zero,    ///< |r_i|: for residuals whose true centre is 0
};

/// The Gaussian consistency constant of the MAD.
inline constexpr double kMadToSigma = 1.4826;

namespace detail {
/// Median of v[0, n) by nth_element (reorders v). Precondition: n > 0.
template <typename Scalar>
Scalar median_in_place(Scalar* v, std::size_t n) {
  const std::size_t mid = n / 2;
  std::nth_element(v, v + mid, v + n);
  const Scalar upper = v[mid];
  if (n % 2 == 1) return upper;
  const Scalar lower = *std::max_element(v, v + mid);
  return (lower + upper) / Scalar(2);
}
}  // namespace detail

/// Median of n values, reordering them in place. EmptyInput for n == 0, NonFinite for a NaN/Inf.
template <typename Scalar>
Result<Scalar> median_in_place(Scalar* values, std::size_t n) {
  if (values == nullptr || n == 0) return Status(StatusCode::EmptyInput, "median of no values");
  for (std::size_t i = 0; i < n; ++i)
    if (!std::isfinite(values[i])) return Status(StatusCode::NonFinite, "median input has a NaN or Inf");
  return detail::median_in_place(values, n);
}

/// 1.4826 * MAD of n values, copying them into `scratch` (resized only when it is too small,
/// so a caller that keeps `scratch` allocates once). EmptyInput for n == 0, NonFinite for a
/// NaN/Inf. A result of 0 (more than half the values identical) is returned as is: callers
/// clamp it to their noise floor.
template <typename Scalar>
Result<Scalar> mad_scale(const Scalar* values, std::size_t n, std::vector<Scalar>& scratch, Center center = Center::Median) {
  if (values == nullptr || n == 0) return Status(StatusCode::EmptyInput, "MAD scale of no values");
  if (scratch.size() < n) scratch.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(values[i])) return Status(StatusCode::NonFinite, "MAD input has a NaN or Inf");
    scratch[i] = values[i];
  }
  Scalar* v = scratch.data();
  const Scalar m = center == Center::Median ? detail::median_in_place(v, n) : Scalar(0);
  for (std::size_t i = 0; i < n; ++i) v[i] = std::abs(v[i] - m);
  return Scalar(kMadToSigma) * detail::median_in_place(v, n);
}

/// Convenience overload for a contiguous container (std::vector, Eigen vector, ...).
template <typename Container, typename Scalar = std::decay_t<decltype(*std::declval<const Container&>().data())>>
Result<Scalar> mad_scale(const Container& values, std::vector<Scalar>& scratch, Center center = Center::Median) {
  return mad_scale(values.data(), static_cast<std::size_t>(values.size()), scratch, center);
}

}  // namespace robust
}  // namespace posekit
