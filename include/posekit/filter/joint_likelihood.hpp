#pragma once
/// \file
/// Likelihoods combined for the particle filter: independent cues multiply, so their
/// log-likelihoods add,
///
///     l(x) = sum_k w_k l_k(x),      evidence(x) = sum_k w_k e_k(x) / sum_k w_k
///
/// over the parts that are on (w_k > 0), e.g. the edges of a colour camera and the depth of a
/// depth camera (EdgeLikelihood and DepthLikelihood with its sensor pose). Each part is
/// prepared by the caller; `begin_recursion(r, R)` is passed to the parts that have it.

#include <posekit/core/status.hpp>
#include <posekit/filter/particle_filter.hpp>

#include <array>
#include <cstddef>
#include <initializer_list>
#include <limits>
#include <tuple>
#include <type_traits>
#include <utility>

namespace posekit {
namespace filter {

template <typename... Likelihoods>
class JointLikelihood {
  static_assert(sizeof...(Likelihoods) >= 1, "posekit::filter::JointLikelihood: give at least one likelihood");

 public:
  using First = std::tuple_element_t<0, std::tuple<Likelihoods...>>;
  using State = typename First::State;
  using Scalar = typename First::Scalar;
  static constexpr std::size_t kParts = sizeof...(Likelihoods);

  explicit JointLikelihood(Likelihoods... parts) : parts_(std::move(parts)...) { weights_.fill(Scalar(1)); }

  template <std::size_t I>
  auto& part() {
    return std::get<I>(parts_);
  }
  template <std::size_t I>
  const auto& part() const {
    return std::get<I>(parts_);
  }

  /// w_k: 0 turns part k off. InvalidArgument (weights unchanged) for a negative or non-finite
  /// weight, or none positive.
  Status set_weights(const std::array<Scalar, kParts>& weights) {
    bool any = false;
    for (Scalar w : weights) {
      if (!(w >= 0) || !(w < std::numeric_limits<Scalar>::infinity()))
        return Status(StatusCode::InvalidArgument, "JointLikelihood::set_weights: weights must be finite and >= 0");
      any = any || w > 0;
    }
    if (!any) return Status(StatusCode::InvalidArgument, "JointLikelihood::set_weights: at least one weight must be > 0");
    weights_ = weights;
    return Status::ok();
  }
  const std::array<Scalar, kParts>& weights() const { return weights_; }

  Scalar log_likelihood(const State& x) const {
    return sum([&](const auto& l) { return l.log_likelihood(x); });
  }

  Scalar evidence(const State& x) const {
    Scalar total = 0;
    for (Scalar w : weights_) total += w;
    return sum([&](const auto& l) { return l.evidence(x); }) / total;
  }

  void begin_recursion(int r, int R) {
    std::apply([&](auto&... l) { (void)std::initializer_list<int>{(recursion(l, r, R), 0)...}; }, parts_);
  }

 private:
  template <typename L>
  static void recursion(L& l, int r, int R) {
    if constexpr (detail::has_begin_recursion<L>::value) l.begin_recursion(r, R);
  }

  /// sum_k w_k f(part_k) over the parts with w_k > 0.
  template <typename F>
  Scalar sum(F&& f) const {
    Scalar total = 0;
    std::size_t k = 0;
    std::apply(
        [&](const auto&... l) {
          (void)std::initializer_list<int>{(total += weights_[k] > 0 ? weights_[k] * f(l) : Scalar(0), ++k, 0)...};
        },
        parts_);
    return total;
  }

  std::tuple<Likelihoods...> parts_;
  std::array<Scalar, kParts> weights_;
};

}  // namespace filter
}  // namespace posekit
