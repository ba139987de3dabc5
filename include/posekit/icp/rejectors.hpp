#pragma once
/// \file
/// Rejectors (Rusinkiewicz & Levoy, "Efficient variants of the ICP algorithm", 3DIM 2001,
/// sec. 5: distance and normal compatibility): a gate each pair passes or not, applied as the
/// pair is found, so association, rejection and accumulation are one pass.
///
/// **Rejector contract** (checked by `is_rejector_v`; static_assert in icp::Icp):
///
///     struct MyRejector {
///       // Ok, or a Status saying what the clouds lack (e.g. normals). Called once per align.
///       template <typename S> posekit::Status check(const CloudView<S>& source, const CloudView<S>& target) const;
///       // A predicate bool(const Correspondence<S>&) for the pairs of one linearisation
///       // (what does not change per pair, e.g. a cosine, computed once here). No allocation;
///       // the predicate is called from several threads when OpenMP is on.
///       template <typename S> auto gate(const PairContext<S>& context) const;
///     };
///
/// `Rejectors<A, B, ...>` applies several in order; `get<A>()` reaches a part. Trimming the
/// worst x% of the pairs (Chetverikov et al., ICPR 2002) needs all of them first: it is the
/// kernel schedule's `Quantile` estimate with a Truncated kernel (icp/schedule.hpp).

#include <posekit/core/status.hpp>
#include <posekit/core/traits.hpp>
#include <posekit/icp/pairs.hpp>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <tuple>
#include <type_traits>
#include <utility>

namespace posekit {
namespace icp {

/// Keeps every pair.
struct NoRejection {
  template <typename S>
  Status check(const CloudView<S>&, const CloudView<S>&) const {
    return Status::ok();
  }
  template <typename S>
  auto gate(const PairContext<S>&) const {
    return [](const Correspondence<S>&) { return true; };
  }
};

/// Drops pairs farther apart than max_distance (on top of the association's own bound, e.g.
/// a tighter gate than a kd-tree's search radius).
struct MaxDistanceRejector {
  double max_distance = 0.05;  ///< the clouds' unit; > 0
  template <typename S>
  Status check(const CloudView<S>&, const CloudView<S>&) const {
    return max_distance > 0 ? Status::ok() : Status(StatusCode::InvalidArgument, "MaxDistanceRejector::max_distance must be > 0");
  }
  template <typename S>
  auto gate(const PairContext<S>&) const {
    return [bound2 = S(max_distance * max_distance)](const Correspondence<S>& c) { return c.squared_distance <= bound2; };
  }
};

/// Drops pairs whose normals (the source normal rotated into the target frame) differ by
/// more than max_angle; with `unoriented`, n and -n count as the same normal. Pairs with a
/// NaN normal are dropped.
struct NormalAngleRejector {
  double max_angle = 0.5236;  ///< radians (30 degrees); > 0
  bool unoriented = false;
  template <typename S>
  Status check(const CloudView<S>& source, const CloudView<S>& target) const {
    if (!(max_angle > 0)) return Status(StatusCode::InvalidArgument, "NormalAngleRejector::max_angle must be > 0");
    if (!source.has_normals() || !target.has_normals())
      return Status(StatusCode::InvalidArgument, "NormalAngleRejector needs source and target normals");
    return Status::ok();
  }
  template <typename S>
  auto gate(const PairContext<S>& ctx) const {
    return [R = ctx.R, &source = ctx.source, &target = ctx.target, min_cos = S(std::cos(std::min(max_angle, 3.14159265358979))),
            unoriented = unoriented](const Correspondence<S>& c) {
      const Vector3<S> np = R * Vector3<S>(source.normals[c.source]);
      const S cosine = np.dot(target.normals[c.target]);
      if (!std::isfinite(cosine)) return false;
      return (unoriented ? std::abs(cosine) : cosine) >= min_cos;
    };
  }
};

/// Several rejectors applied in order: a pair is kept when every part keeps it.
template <typename... Rs>
struct Rejectors {
  std::tuple<Rs...> parts;
  Rejectors() = default;
  explicit Rejectors(Rs... rs) : parts(std::move(rs)...) {}

  /// The part of type R.
  template <typename R>
  R& get() {
    return std::get<R>(parts);
  }
  template <typename R>
  const R& get() const {
    return std::get<R>(parts);
  }

  template <typename S>
  Status check(const CloudView<S>& source, const CloudView<S>& target) const {
    Status result = Status::ok();
    std::apply([&](const auto&... r) { (void)((result = r.check(source, target), bool(result)) && ...); }, parts);
    return result;
  }
  template <typename S>
  auto gate(const PairContext<S>& ctx) const {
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
using rejector_ops =
    decltype(Status(std::declval<const R&>().check(std::declval<const CloudView<S>&>(), std::declval<const CloudView<S>&>())),
             bool(
                 std::declval<const R&>().gate(std::declval<const PairContext<S>&>())(std::declval<const Correspondence<S>&>())));
}  // namespace detail

/// True when R meets the rejector contract for Scalar S.
template <typename R, typename S>
inline constexpr bool is_rejector_v = traits::is_detected_v<detail::rejector_ops, R, S>;

}  // namespace icp
}  // namespace posekit
