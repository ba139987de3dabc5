#pragma once
/// \file
/// `Reduction<Metric, Association, Rejector>`: the one pass of an ICP linearisation, and the
/// owner of the three parts it runs. Every
/// source point is moved by T_target_source, matched (Association::locate_block, find_block), gated
/// (Rejector::gate), evaluated (Metric::evaluate) and accumulated through the kernel, in
/// chunks:
///
///     pass(T) = sum over chunks k (in order) of  sum over the pairs of chunk k of  w J^T J, w J^T r, rho
///
/// Chunks are fixed by the point count (at most 32, of at least 512 points), so with OpenMP
/// threads the result is bitwise the one of a single thread. Within a chunk, blocks of kBlock
/// points are moved and matched one block ahead of the block being evaluated, so the target
/// reads of one block overlap the arithmetic of the other; the rows are summed in blocks
/// (solve::BlockedNormalEquations).
///
/// A kernel schedule that needs the residuals first (icp/schedule.hpp) stores the pairs of an
/// association (`collect`, the same matching) and linearises over them (`linearize_stored`);
/// both linearisations go through the same per-pair code. Buffers are sized once by reserve().

#include <posekit/core/prefetch.hpp>
#include <posekit/icp/pairs.hpp>
#include <posekit/solve/normal_equations.hpp>

#include <algorithm>
#include <array>
#include <cstddef>
#include <utility>
#include <vector>

#if defined(_OPENMP)
#include <omp.h>
#endif

namespace posekit {
namespace icp {

/// One pass's sums.
template <typename Scalar>
struct PassResult {
  solve::NormalEquations<Scalar, 6> ne;
  std::size_t pairs = 0;               ///< pairs the rejector kept
  double inlier_squared_distance = 0;  ///< sum of |Tp - q|^2 over the pairs with a positive weight

  PassResult& operator+=(const PassResult& o) {
    ne += o.ne;
    pairs += o.pairs;
    inlier_squared_distance += o.inlier_squared_distance;
    return *this;
  }
};

namespace detail {
inline constexpr std::ptrdiff_t kMaxChunks = 32;
/// How many pairs ahead a pass over stored pairs prefetches their target reads.
inline constexpr std::size_t kPrefetchDistance = 16;

inline int resolve_threads(int requested) {
#if defined(_OPENMP)
  return requested == 0 ? omp_get_max_threads() : requested;
#else
  (void)requested;
  return 1;
#endif
}

inline std::ptrdiff_t chunk_count(std::ptrdiff_t n) { return std::clamp<std::ptrdiff_t>(n / 512, 1, kMaxChunks); }

/// body(k, begin, end) for the fixed chunks of [0, n), on `threads` threads.
template <typename Body>
void for_chunks(std::ptrdiff_t n, int threads, Body&& body) {
  const std::ptrdiff_t chunks = chunk_count(n);
#if defined(_OPENMP)
#pragma omp parallel for schedule(static) num_threads(threads) if (threads > 1)
#endif
  for (std::ptrdiff_t k = 0; k < chunks; ++k) body(k, k * n / chunks, (k + 1) * n / chunks);
  (void)threads;
}
}  // namespace detail

template <typename Metric, typename Association, typename Rejector>
class Reduction {
 public:
  using Scalar = typename Metric::Scalar;
  static constexpr int M = Metric::kResidualDim;

  Reduction(Metric metric, Association association, Rejector rejector)
      : metric_(std::move(metric)), association_(std::move(association)), rejector_(std::move(rejector)) {}

  Metric& metric() { return metric_; }
  const Metric& metric() const { return metric_; }
  Association& association() { return association_; }
  const Association& association() const { return association_; }
  Rejector& rejector() { return rejector_; }
  const Rejector& rejector() const { return rejector_; }

  /// Sizes the stored-pair buffers for sources of up to n points.
  void reserve(std::size_t n) {
    if (pairs_.size() < n) {
      pairs_.resize(n);
      residuals_.resize(n);
    }
  }

  /// Every source point of ctx.source matched, gated, evaluated and accumulated with `kernel`.
  template <typename Kernel>
  PassResult<Scalar> linearize(const PairContext<Scalar>& ctx, const Kernel& kernel, int threads) {
    const auto gate = rejector_.gate(ctx);
    const auto n = static_cast<std::ptrdiff_t>(ctx.source.size());
    detail::for_chunks(n, threads, [&](std::ptrdiff_t k, std::ptrdiff_t begin, std::ptrdiff_t end) {
      const PairContext<Scalar> c = ctx;  // a chunk's own copy: no store in the loop can alias the pose
      const Kernel kernel_copy = kernel;
      Accumulator<Kernel> acc(metric_, c, kernel_copy);
      for_each_match(c, begin, end, [&](std::size_t i, const Vector3<Scalar>& p, const geometry::Neighbor<Scalar>& nb) {
        if (gate(Correspondence<Scalar>{i, nb.index, nb.squared_distance})) acc.add(i, p, nb.index, nb.squared_distance);
      });
      partial_[static_cast<std::size_t>(k)] = acc.finish();
    });
    return sum(n);
  }

  /// The pairs of one association, stored, with their residual norms |r| (residual_norms());
  /// returns their count. Needs reserve(ctx.source.size()).
  std::size_t collect(const PairContext<Scalar>& ctx, int threads) {
    const auto gate = rejector_.gate(ctx);
    const auto n = static_cast<std::ptrdiff_t>(ctx.source.size());
    Correspondence<Scalar>* pairs = pairs_.data();
    Scalar* norms = residuals_.data();
    detail::for_chunks(n, threads, [&](std::ptrdiff_t, std::ptrdiff_t begin, std::ptrdiff_t end) {
      const PairContext<Scalar> c = ctx;  // a chunk's own copy: no store in the loop can alias the pose
      Eigen::Matrix<Scalar, M, 1> r;
      for (std::ptrdiff_t i = begin; i < end; ++i) pairs[i].source = kNoMatch;
      for_each_match(c, begin, end, [&](std::size_t i, const Vector3<Scalar>& p, const geometry::Neighbor<Scalar>& nb) {
        const Correspondence<Scalar> pair{i, nb.index, nb.squared_distance};
        if (!gate(pair) || !metric_.evaluate(c, i, p, nb.index, r, nullptr)) return;
        pairs[i] = pair;
        norms[i] = r.norm();
      });
    });
    stored_ = 0;  // compacted in order, so the stored pairs do not depend on the threads
    for (std::ptrdiff_t i = 0; i < n; ++i) {
      if (pairs[i].source == kNoMatch) continue;
      pairs[stored_] = pairs[i];
      norms[stored_++] = norms[i];
    }
    return stored_;
  }

  /// The residual norms of the stored pairs (in any order after a schedule has read them).
  Scalar* residual_norms() { return residuals_.data(); }

  /// The stored pairs evaluated and accumulated with `kernel`.
  template <typename Kernel>
  PassResult<Scalar> linearize_stored(const PairContext<Scalar>& ctx, const Kernel& kernel, int threads) {
    const auto n = static_cast<std::ptrdiff_t>(stored_);
    const Correspondence<Scalar>* pairs = pairs_.data();
    detail::for_chunks(n, threads, [&](std::ptrdiff_t k, std::ptrdiff_t begin, std::ptrdiff_t end) {
      const PairContext<Scalar> c = ctx;  // a chunk's own copy: no store in the loop can alias the pose
      const Kernel kernel_copy = kernel;
      Accumulator<Kernel> acc(metric_, c, kernel_copy);
      for (std::ptrdiff_t t = begin; t < end; ++t) {
        if (t + std::ptrdiff_t(detail::kPrefetchDistance) < end) c.target.prefetch(pairs[t + detail::kPrefetchDistance].target);
        const Correspondence<Scalar>& pair = pairs[t];
        acc.add(pair.source, c.R * c.source.points[pair.source] + c.t, pair.target, pair.squared_distance);
      }
      partial_[static_cast<std::size_t>(k)] = acc.finish();
    });
    return sum(n);
  }

 private:
  /// One chunk's sums: each pair's residual through the kernel into blocked normal equations,
  /// and the squared distance of the pairs with a positive weight.
  template <typename Kernel>
  struct Accumulator {
    const Metric& metric;
    const PairContext<Scalar>& ctx;
    const Kernel& kernel;
    solve::BlockedNormalEquations<Scalar, 6> rows;
    std::size_t pairs = 0;
    double squared_distance = 0;
    Eigen::Matrix<Scalar, M, 1> r;
    Eigen::Matrix<Scalar, M, 6> J;

    Accumulator(const Metric& m, const PairContext<Scalar>& c, const Kernel& k) : metric(m), ctx(c), kernel(k) {
      rows.set_zero();
    }

    /// Pair (i, j) at squared point distance d2, p = T p_i.
    POSEKIT_ALWAYS_INLINE void add(std::size_t i, const Vector3<Scalar>& p, std::size_t j, Scalar d2) {
      ++pairs;
      if (!metric.evaluate(ctx, i, p, j, r, &J)) return;
      const Scalar s = r.squaredNorm();
      const Scalar w = kernel.weight(s);
      rows.add_with_cost(J, r, w, kernel.rho(s));
      if (w > Scalar(0)) squared_distance += double(d2);
    }
    PassResult<Scalar> finish() { return PassResult<Scalar>{rows.finish(), pairs, squared_distance}; }
  };

  /// visit(i, p, neighbour) for the source points [begin, end) that found a target point, p the
  /// point moved into the target frame. Blocks of kBlock points, in a ring of two: block b + 1
  /// is moved and located (its target reads prefetched) before block b is found and visited.
  template <typename Visit>
  POSEKIT_ALWAYS_INLINE void for_each_match(const PairContext<Scalar>& ctx, std::ptrdiff_t begin, std::ptrdiff_t end,
                                            Visit&& visit) const {
    constexpr auto kB = static_cast<std::ptrdiff_t>(kBlock);
    std::array<Vector3<Scalar>, 2 * kBlock> moved;
    std::array<std::size_t, 2 * kBlock> slots;
    std::array<geometry::Neighbor<Scalar>, kBlock> found;
    const auto stage = [&](std::ptrdiff_t b, std::size_t half) {
      const auto m = static_cast<std::size_t>(std::min(end - b, kB));
      for (std::size_t k = 0; k < m; ++k)
        moved[half + k] = ctx.R * ctx.source.points[static_cast<std::size_t>(b) + k] + ctx.t;  // NaN in, NaN out
      association_.locate_block(moved.data() + half, m, slots.data() + half);
      return m;
    };
    std::size_t half = 0, m = begin < end ? stage(begin, 0) : 0;
    for (std::ptrdiff_t b = begin; b < end; b += kB, half ^= kBlock) {
      const std::size_t m_next = b + kB < end ? stage(b + kB, half ^ kBlock) : 0;
      association_.find_block(moved.data() + half, slots.data() + half, m, found.data());
      for (std::size_t k = 0; k < m; ++k)
        if (found[k].index != kNoMatch) visit(static_cast<std::size_t>(b) + k, moved[half + k], found[k]);
      m = m_next;
    }
  }

  PassResult<Scalar> sum(std::ptrdiff_t n) const {
    PassResult<Scalar> total;
    for (std::ptrdiff_t k = 0; k < detail::chunk_count(n); ++k) total += partial_[static_cast<std::size_t>(k)];
    return total;
  }

  Metric metric_;
  Association association_;
  Rejector rejector_;
  std::vector<Correspondence<Scalar>> pairs_;
  std::vector<Scalar> residuals_;
  std::size_t stored_ = 0;
  std::array<PassResult<Scalar>, detail::kMaxChunks> partial_{};
};

}  // namespace icp
}  // namespace posekit
