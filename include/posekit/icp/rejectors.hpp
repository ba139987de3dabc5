#pragma once
/// \file
/// Correspondences and rejectors (Rusinkiewicz & Levoy, "Efficient variants of the ICP
/// algorithm", 3DIM 2001, sec. 5: distance, normal compatibility, worst-x% trimming).
///
/// **Rejector contract** (checked by `is_rejector_v`; static_assert in icp::Icp):
///
///     struct MyRejector {
///       // Ok, or a Status saying what the clouds lack (e.g. normals). Called once per align.
///       template <typename S> posekit::Status check(const CloudView<S>& source, const CloudView<S>& target) const;
///       // Compacts pairs[0, n) in place to the kept ones and returns how many; must not allocate.
///       template <typename S> std::size_t apply(const RejectionContext<S>& context, Correspondence<S>* pairs,
///                                               std::size_t n) const;
///     };
///
/// A rejector that judges each pair on its own may also define
///
///       // A predicate bool(const Correspondence<S>&) for the pairs of one association (what
///       // does not change per pair, e.g. a cosine, computed once here); no allocation.
///       template <typename S> auto gate(const RejectionContext<S>& context) const;
///
/// with an apply() that compacts by it (`return detail::compact(pairs, n, gate(context));`),
/// or derive from `PointwiseRejector<Self>`, which writes that apply(). ICP then applies the
/// gate inside its one-pass iteration (association, gate and accumulation together) instead
/// of on a stored list of pairs. `Rejectors<A, B, ...>` applies several in order (e.g. normal
/// angle, then trimming); it is pointwise when all its parts are.

#include <posekit/core/status.hpp>
#include <posekit/core/traits.hpp>
#include <posekit/icp/cloud.hpp>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <tuple>
#include <type_traits>
#include <utility>

namespace posekit {
namespace icp {

/// A source point i and its target point j at squared distance (in the target frame).
template <typename Scalar>
struct Correspondence {
  std::size_t source = 0;
  std::size_t target = 0;
  Scalar squared_distance = Scalar(0);
};

/// What a rejector may look at.
template <typename Scalar>
struct RejectionContext {
  const CloudView<Scalar>& source;
  const CloudView<Scalar>& target;
  const Isometry3<Scalar>& T_target_source;
};

namespace detail {
template <typename R, typename S>
using rejector_gate_op = decltype(bool(std::declval<const R&>().gate(std::declval<const RejectionContext<S>&>())(
    std::declval<const Correspondence<S>&>())));
}  // namespace detail

/// True when R judges pairs one at a time (the optional gate(context)).
template <typename R, typename S>
inline constexpr bool is_pointwise_rejector_v = traits::is_detected_v<detail::rejector_gate_op, R, S>;

namespace detail {
/// Keeps the pairs for which keep(pair) holds, in order; returns their count.
template <typename Scalar, typename Keep>
std::size_t compact(Correspondence<Scalar>* pairs, std::size_t n, Keep keep) {
  std::size_t kept = 0;
  for (std::size_t k = 0; k < n; ++k)
    if (keep(pairs[k])) pairs[kept++] = pairs[k];
  return kept;
}
}  // namespace detail

/// Mixin: apply() of the rejector contract from a pointwise gate(context).
template <typename Derived>
struct PointwiseRejector {
  template <typename S>
  std::size_t apply(const RejectionContext<S>& context, Correspondence<S>* pairs, std::size_t n) const {
    return detail::compact(pairs, n, static_cast<const Derived&>(*this).gate(context));
  }
};

/// Keeps every pair.
struct NoRejection {
  template <typename S>
  Status check(const CloudView<S>&, const CloudView<S>&) const {
    return Status::ok();
  }
  template <typename S>
  std::size_t apply(const RejectionContext<S>&, Correspondence<S>*, std::size_t n) const {
    return n;
  }
  template <typename S>
  auto gate(const RejectionContext<S>&) const {
    return [](const Correspondence<S>&) { return true; };
  }
};

/// Drops pairs farther apart than max_distance (on top of the association's own bound, e.g.
/// for projective association, or a tighter gate than the search radius).
struct MaxDistanceRejector {
  double max_distance = 0.05;
  template <typename S>
  Status check(const CloudView<S>&, const CloudView<S>&) const {
    return max_distance > 0 ? Status::ok() : Status(StatusCode::InvalidArgument, "MaxDistanceRejector::max_distance must be > 0");
  }
  template <typename S>
  std::size_t apply(const RejectionContext<S>& context, Correspondence<S>* pairs, std::size_t n) const {
    return detail::compact(pairs, n, gate(context));
  }
  template <typename S>
  auto gate(const RejectionContext<S>&) const {
    return [bound2 = S(max_distance * max_distance)](const Correspondence<S>& c) { return c.squared_distance <= bound2; };
  }
};

/// Drops pairs whose normals (the source normal rotated into the target frame) differ by
/// more than max_angle radians; with `unoriented`, n and -n count as the same normal. Pairs
/// with a NaN normal are dropped.
struct NormalAngleRejector {
  double max_angle = 0.5236;  ///< 30 degrees
  bool unoriented = false;
  template <typename S>
  Status check(const CloudView<S>& source, const CloudView<S>& target) const {
    if (!(max_angle > 0)) return Status(StatusCode::InvalidArgument, "NormalAngleRejector::max_angle must be > 0");
    if (!source.has_normals() || !target.has_normals())
      return Status(StatusCode::InvalidArgument, "NormalAngleRejector needs source and target normals");
    return Status::ok();
  }
  template <typename S>
  std::size_t apply(const RejectionContext<S>& context, Correspondence<S>* pairs, std::size_t n) const {
    return detail::compact(pairs, n, gate(context));
  }
  template <typename S>
  auto gate(const RejectionContext<S>& ctx) const {
    return [R = Matrix3<S>(ctx.T_target_source.linear()), &source = ctx.source, &target = ctx.target,
            min_cos = S(std::cos(std::min(max_angle, 3.14159265358979))), unoriented = unoriented](const Correspondence<S>& c) {
      const Vector3<S> np = R * Vector3<S>(source.normals[c.source]);
      const S cosine = np.dot(target.normals[c.target]);
      if (!std::isfinite(cosine)) return false;
      return (unoriented ? std::abs(cosine) : cosine) >= min_cos;
    };
  }
};

/// Keeps the keep_fraction of pairs with the smallest distances (trimmed ICP; Chetverikov et
/// al., ICPR 2002). O(n) by nth_element; reorders the pairs.
struct TrimmedRejector {
  double keep_fraction = 0.9;
  template <typename S>
  Status check(const CloudView<S>&, const CloudView<S>&) const {
    return keep_fraction > 0 && keep_fraction <= 1 ? Status::ok()
                                                   : Status(StatusCode::InvalidArgument, "TrimmedRejector::keep_fraction must be in (0, 1]");
  }
  template <typename S>
  std::size_t apply(const RejectionContext<S>&, Correspondence<S>* pairs, std::size_t n) const {
    const std::size_t keep = std::min(n, static_cast<std::size_t>(std::ceil(keep_fraction * double(n))));
    if (keep == n || keep == 0) return keep;
    std::nth_element(pairs, pairs + keep, pairs + n, [](const Correspondence<S>& a, const Correspondence<S>& b) {
      return a.squared_distance < b.squared_distance || (a.squared_distance == b.squared_distance && a.source < b.source);
    });
    return keep;
  }
};

/// Several rejectors applied in order.
template <typename... Rs>
struct Rejectors {
  std::tuple<Rs...> parts;
  Rejectors() = default;
  explicit Rejectors(Rs... rs) : parts(std::move(rs)...) {}

  template <typename S>
  Status check(const CloudView<S>& source, const CloudView<S>& target) const {
    Status result = Status::ok();
    std::apply([&](const auto&... r) { (void)((result = r.check(source, target), bool(result)) && ...); }, parts);
    return result;
  }
  template <typename S>
  std::size_t apply(const RejectionContext<S>& ctx, Correspondence<S>* pairs, std::size_t n) const {
    std::apply([&](const auto&... r) { ((n = r.apply(ctx, pairs, n)), ...); }, parts);
    return n;
  }
  /// Pointwise when every part is (SFINAE: absent otherwise): all the parts' gates in order.
  template <typename S, std::enable_if_t<(is_pointwise_rejector_v<Rs, S> && ...), int> = 0>
  auto gate(const RejectionContext<S>& ctx) const {
    return std::apply(
        [&](const auto&... r) {
          return [gates = std::make_tuple(r.gate(ctx)...)](const Correspondence<S>& c) {
            return std::apply([&](const auto&... g) { return (g(c) && ...); }, gates);
          };
        },
        parts);
  }
};

namespace detail {
template <typename R, typename S>
using rejector_ops = decltype(Status(std::declval<const R&>().check(std::declval<const CloudView<S>&>(), std::declval<const CloudView<S>&>())),
                              std::size_t(std::declval<const R&>().apply(std::declval<const RejectionContext<S>&>(),
                                                                         static_cast<Correspondence<S>*>(nullptr), std::size_t{})));
}  // namespace detail

/// True when R meets the rejector contract for Scalar S.
template <typename R, typename S>
inline constexpr bool is_rejector_v = traits::is_detected_v<detail::rejector_ops, R, S>;


}  // namespace icp
}  // namespace posekit
