#pragma once
/// \file
/// Robust M-estimator kernels as value types over the squared residual s = r^2.
///
/// Convention (Ceres `loss_function.h`): a kernel maps s = |r|^2 to rho(s) with rho(s) ~= s near
/// 0; a residual contributes `0.5 * rho(s)` to the cost, so the L2 kernel gives ordinary least
/// squares. Every kernel provides
///
///     Scalar rho(Scalar s) const;      // rho(s)
///     Scalar weight(Scalar s) const;   // rho'(s) = psi(r) / r : the IRLS weight
///     Scalar d2rho(Scalar s) const;    // rho''(s)
///     Scalar threshold() const;        // the scaled tuning constant a = c * scale
///
/// In the classical notation of the survey literature (rho(r), psi(r) = rho'(r),
/// w(r) = psi(r)/r; Zhang, "Parameter estimation techniques", 1997; Huber 1981):
/// `0.5 * rho_here(r^2) == rho_classical(r)` and `weight(r^2) == w(r)`.
///
/// Each kernel has a tuning constant `c` in units of the residual's standard deviation and a
/// `scale` (sigma, default 1) so that a = c * scale; set `scale` from robust::mad_scale to make
/// a kernel adaptive. The default constants give 95% asymptotic efficiency at the Gaussian
/// (efficiency = E[x psi(x)]^2 / E[psi(x)^2] for x ~ N(0, 1), checked in tests/test_robust.cpp):
///
///     Huber 1.345   Tukey 4.6851   Cauchy 2.3849   Geman-McClure 3.7874   Welsch 2.9846
///     Truncated 2.7954
///
/// The formulas of the edge-tracking survey (S1) map as: truncated quadratic (eq. 7) ->
/// Truncated; Tukey's biweight rho and weight (eq. 8, 9) -> Tukey.

#include <posekit/core/traits.hpp>
#include <posekit/core/types.hpp>

#include <cmath>

namespace posekit {
namespace robust {

/// Value and derivatives of a kernel at one s (for solvers that use the second-order
/// correction of Triggs et al., "Bundle adjustment - a modern synthesis", 1999).
template <typename Scalar>
struct KernelValue {
  Scalar rho;
  Scalar weight;  ///< rho'(s)
  Scalar d2rho;   ///< rho''(s)
};

namespace detail {
/// CRTP base: threshold() and evaluate() in terms of the derived kernel.
template <typename Derived, typename Scalar_>
struct KernelBase {
  using Scalar = Scalar_;
  static_assert(is_supported_scalar_v<Scalar>, "posekit::robust kernels: Scalar must be float or double");
  Scalar c;          ///< tuning constant, in units of `scale`
  Scalar scale = 1;  ///< residual standard deviation (e.g. from mad_scale)

  constexpr explicit KernelBase(Scalar c_) : c(c_) {}
  Scalar threshold() const { return c * scale; }
  KernelValue<Scalar> evaluate(Scalar s) const {
    const auto& k = static_cast<const Derived&>(*this);
    return {k.rho(s), k.weight(s), k.d2rho(s)};
  }
  /// A copy with another scale (the tuning constant kept).
  Derived with_scale(Scalar sigma) const {
    Derived k = static_cast<const Derived&>(*this);
    k.scale = sigma;
    return k;
  }
};
}  // namespace detail

/// Ordinary least squares: rho(s) = s, weight 1.
template <typename Scalar_>
struct L2 : detail::KernelBase<L2<Scalar_>, Scalar_> {
  using Scalar = Scalar_;
  constexpr L2() : detail::KernelBase<L2, Scalar>(Scalar(1)) {}
  Scalar rho(Scalar s) const { return s; }
  Scalar weight(Scalar) const { return Scalar(1); }
  Scalar d2rho(Scalar) const { return Scalar(0); }
};

/// Huber (1964): rho(s) = s for s <= a^2, 2 a sqrt(s) - a^2 beyond; weight min(1, a/|r|).
template <typename Scalar_>
struct Huber : detail::KernelBase<Huber<Scalar_>, Scalar_> {
  using Scalar = Scalar_;
  constexpr explicit Huber(Scalar c_ = Scalar(1.345)) : detail::KernelBase<Huber, Scalar>(c_) {}
  Scalar rho(Scalar s) const {
    const Scalar a = this->threshold();
    return s <= a * a ? s : Scalar(2) * a * std::sqrt(s) - a * a;
  }
  Scalar weight(Scalar s) const {
    const Scalar a = this->threshold();
    return s <= a * a ? Scalar(1) : a / std::sqrt(s);
  }
  Scalar d2rho(Scalar s) const {
    const Scalar a = this->threshold();
    return s <= a * a ? Scalar(0) : -a / (Scalar(2) * s * std::sqrt(s));
  }
};

/// Tukey's biweight (S1 eq. 8-9): with t = 1 - s/a^2, rho(s) = (a^2/3)(1 - t^3) for s <= a^2 and
/// a^2/3 beyond; weight t^2 inside, 0 beyond (residuals past a are rejected outright).
template <typename Scalar_>
struct Tukey : detail::KernelBase<Tukey<Scalar_>, Scalar_> {
  using Scalar = Scalar_;
  constexpr explicit Tukey(Scalar c_ = Scalar(4.6851)) : detail::KernelBase<Tukey, Scalar>(c_) {}
  Scalar rho(Scalar s) const {
    const Scalar a2 = this->threshold() * this->threshold();
    if (s >= a2) return a2 / Scalar(3);
    const Scalar t = Scalar(1) - s / a2;
    return a2 / Scalar(3) * (Scalar(1) - t * t * t);
  }
  Scalar weight(Scalar s) const {
    const Scalar a2 = this->threshold() * this->threshold();
    if (s >= a2) return Scalar(0);
    const Scalar t = Scalar(1) - s / a2;
    return t * t;
  }
  Scalar d2rho(Scalar s) const {
    const Scalar a2 = this->threshold() * this->threshold();
    if (s >= a2) return Scalar(0);
    return -Scalar(2) * (Scalar(1) - s / a2) / a2;
  }
};

/// Cauchy / Lorentzian: rho(s) = a^2 log(1 + s/a^2); weight 1/(1 + s/a^2).
template <typename Scalar_>
struct Cauchy : detail::KernelBase<Cauchy<Scalar_>, Scalar_> {
  using Scalar = Scalar_;
  constexpr explicit Cauchy(Scalar c_ = Scalar(2.3849)) : detail::KernelBase<Cauchy, Scalar>(c_) {}
  Scalar rho(Scalar s) const {
    const Scalar a2 = this->threshold() * this->threshold();
    return a2 * std::log1p(s / a2);
  }
  Scalar weight(Scalar s) const {
    const Scalar a2 = this->threshold() * this->threshold();
    return Scalar(1) / (Scalar(1) + s / a2);
  }
  Scalar d2rho(Scalar s) const {
    const Scalar a2 = this->threshold() * this->threshold();
    const Scalar d = Scalar(1) + s / a2;
    return -Scalar(1) / (a2 * d * d);
  }
};

/// Geman-McClure: rho(s) = s / (1 + s/a^2) (classical (r^2/2)/(1 + r^2/a^2)); weight 1/(1 + s/a^2)^2.
template <typename Scalar_>
struct GemanMcClure : detail::KernelBase<GemanMcClure<Scalar_>, Scalar_> {
  using Scalar = Scalar_;
  constexpr explicit GemanMcClure(Scalar c_ = Scalar(3.7874)) : detail::KernelBase<GemanMcClure, Scalar>(c_) {}
  Scalar rho(Scalar s) const {
    const Scalar a2 = this->threshold() * this->threshold();
    return s / (Scalar(1) + s / a2);
  }
  Scalar weight(Scalar s) const {
    const Scalar a2 = this->threshold() * this->threshold();
    const Scalar d = Scalar(1) + s / a2;
    return Scalar(1) / (d * d);
  }
  Scalar d2rho(Scalar s) const {
    const Scalar a2 = this->threshold() * this->threshold();
    const Scalar d = Scalar(1) + s / a2;
    return -Scalar(2) / (a2 * d * d * d);
  }
};

/// Welsch / Leclerc: rho(s) = a^2 (1 - exp(-s/a^2)); weight exp(-s/a^2).
template <typename Scalar_>
struct Welsch : detail::KernelBase<Welsch<Scalar_>, Scalar_> {
  using Scalar = Scalar_;
  constexpr explicit Welsch(Scalar c_ = Scalar(2.9846)) : detail::KernelBase<Welsch, Scalar>(c_) {}
  Scalar rho(Scalar s) const {
    const Scalar a2 = this->threshold() * this->threshold();
    return -a2 * std::expm1(-s / a2);
  }
  Scalar weight(Scalar s) const {
    const Scalar a2 = this->threshold() * this->threshold();
    return std::exp(-s / a2);
  }
  Scalar d2rho(Scalar s) const {
    const Scalar a2 = this->threshold() * this->threshold();
    return -std::exp(-s / a2) / a2;
  }
};

/// Truncated quadratic (S1 eq. 7): rho(s) = min(s, a^2); weight 1 inside, 0 beyond.
template <typename Scalar_>
struct Truncated : detail::KernelBase<Truncated<Scalar_>, Scalar_> {
  using Scalar = Scalar_;
  constexpr explicit Truncated(Scalar c_ = Scalar(2.7954)) : detail::KernelBase<Truncated, Scalar>(c_) {}
  Scalar rho(Scalar s) const {
    const Scalar a2 = this->threshold() * this->threshold();
    return s <= a2 ? s : a2;
  }
  Scalar weight(Scalar s) const {
    const Scalar a2 = this->threshold() * this->threshold();
    return s <= a2 ? Scalar(1) : Scalar(0);
  }
  Scalar d2rho(Scalar) const { return Scalar(0); }
};

/// The kernels above by name, for a kernel chosen at run time (RuntimeKernel).
enum class KernelShape { L2, Huber, Tukey, Cauchy, GemanMcClure, Welsch, Truncated };

constexpr const char* to_string(KernelShape k) noexcept {
  switch (k) {
    case KernelShape::L2: return "l2";
    case KernelShape::Huber: return "huber";
    case KernelShape::Tukey: return "tukey";
    case KernelShape::Cauchy: return "cauchy";
    case KernelShape::GemanMcClure: return "geman_mcclure";
    case KernelShape::Welsch: return "welsch";
    case KernelShape::Truncated: return "truncated";
  }
  return "unknown";
}

/// One kernel type whose shape is data: a code that chooses its kernel at run time (a
/// command-line flag, a configuration) compiles its solver once instead of once per kernel.
/// The formulas are the typed kernels' above (a switch per call, which the branch predictor
/// makes nearly free in a loop over residuals).
///
///     robust::RuntimeKernel<float> kernel(robust::KernelShape::Tukey);   // c = 4.6851, scale 1
template <typename Scalar_>
struct RuntimeKernel {
  using Scalar = Scalar_;
  static_assert(is_supported_scalar_v<Scalar>, "posekit::robust kernels: Scalar must be float or double");
  KernelShape shape = KernelShape::L2;
  Scalar c = Scalar(1);  ///< tuning constant, in units of `scale`
  Scalar scale = 1;      ///< residual standard deviation

  constexpr RuntimeKernel() = default;
  /// The shape with its default tuning constant (95% Gaussian efficiency, as the typed kernels).
  explicit RuntimeKernel(KernelShape s) : shape(s), c(default_c(s)) {}
  RuntimeKernel(KernelShape s, Scalar c_) : shape(s), c(c_) {}

  Scalar rho(Scalar s) const {
    return visit([s](const auto& k) { return k.rho(s); });
  }
  Scalar weight(Scalar s) const {
    return visit([s](const auto& k) { return k.weight(s); });
  }
  Scalar d2rho(Scalar s) const {
    return visit([s](const auto& k) { return k.d2rho(s); });
  }
  Scalar threshold() const { return c * scale; }
  KernelValue<Scalar> evaluate(Scalar s) const { return {rho(s), weight(s), d2rho(s)}; }
  RuntimeKernel with_scale(Scalar sigma) const {
    RuntimeKernel k = *this;
    k.scale = sigma;
    return k;
  }

  /// f(kernel) with the typed kernel of this shape, tuning constant and scale.
  template <typename F>
  POSEKIT_ALWAYS_INLINE auto visit(F&& f) const {
    switch (shape) {
      case KernelShape::Huber: return f(Huber<Scalar>(c).with_scale(scale));
      case KernelShape::Tukey: return f(Tukey<Scalar>(c).with_scale(scale));
      case KernelShape::Cauchy: return f(Cauchy<Scalar>(c).with_scale(scale));
      case KernelShape::GemanMcClure: return f(GemanMcClure<Scalar>(c).with_scale(scale));
      case KernelShape::Welsch: return f(Welsch<Scalar>(c).with_scale(scale));
      case KernelShape::Truncated: return f(Truncated<Scalar>(c).with_scale(scale));
      case KernelShape::L2: break;
    }
    return f(L2<Scalar>{});
  }

  static Scalar default_c(KernelShape s) {
    switch (s) {
      case KernelShape::Huber: return Huber<Scalar>().c;
      case KernelShape::Tukey: return Tukey<Scalar>().c;
      case KernelShape::Cauchy: return Cauchy<Scalar>().c;
      case KernelShape::GemanMcClure: return GemanMcClure<Scalar>().c;
      case KernelShape::Welsch: return Welsch<Scalar>().c;
      case KernelShape::Truncated: return Truncated<Scalar>().c;
      case KernelShape::L2: break;
    }
    return Scalar(1);
  }
};

namespace detail {
template <typename K>
using kernel_ops =
    decltype(std::declval<const K&>().rho(typename K::Scalar{}), std::declval<const K&>().weight(typename K::Scalar{}),
             std::declval<const K&>().d2rho(typename K::Scalar{}));
}  // namespace detail

/// True when K meets the kernel contract: `Scalar`, and `rho(s)`, `weight(s)`, `d2rho(s)`.
template <typename K>
inline constexpr bool is_kernel_v = traits::is_detected_v<detail::kernel_ops, K>;

namespace detail {
template <typename K>
using scalable_kernel_ops =
    decltype(typename K::Scalar(std::declval<const K&>().scale), K(std::declval<const K&>().with_scale(typename K::Scalar{})));
}  // namespace detail

/// True when K is a kernel with a `scale` member and `K with_scale(Scalar) const` (every
/// kernel here): what a driver that sets the scale per iteration (ICP, IRLS) needs.
template <typename K>
inline constexpr bool is_scalable_kernel_v = (is_kernel_v<K> && traits::is_detected_v<detail::scalable_kernel_ops, K>);

}  // namespace robust
}  // namespace posekit
