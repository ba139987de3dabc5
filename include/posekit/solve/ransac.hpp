#pragma once
/// \file
/// RANSAC (Fischler & Bolles 1981 in docs/references.md) as a generic part: minimal
/// samples drawn by a seeded portable source (core/random.hpp), every hypothesis of the minimal
/// solver scored by MSAC's truncated cost (Torr & Zisserman 2000)
///
///     C(h) = sum_i min(e_i(h)^2, t^2),                 t = Options::threshold (the problem's unit)
///
/// the iteration count adapted to the best inlier ratio w so far,
///
///     N = log(1 - p) / log(1 - w^k),                    p = Options::confidence, k = sample size
///
/// each new best hypothesis locally optimised on its inliers when the problem can refine
/// (LO-RANSAC, Chum et al. 2003: one refinement per new best, and one more of the final best
/// on its own inliers), and the inlier set of the result recomputed at the result itself (not
/// the sample's hypothesis's set).
///
/// **The problem contract** (`is_ransac_problem_v<P>`):
///
///     using Scalar = float | double;  using Hypothesis = ...;
///     static constexpr int kSampleSize;                    // k, the minimal sample
///     static constexpr int kMaxHypotheses;                 // the most one sample gives
///     std::size_t size() const;                            // data items
///     int solve(const std::size_t* sample, Hypothesis* out);   // hypotheses written (0..kMax)
///     Scalar squared_error(const Hypothesis&, std::size_t i) const;  // e_i^2; +inf: unusable
///     // optional: bool refine(const std::size_t* inliers, std::size_t n, Hypothesis& h);
///
/// Nothing is allocated by estimate() once its buffers hold the problem's size.

#include <posekit/core/random.hpp>
#include <posekit/core/status.hpp>
#include <posekit/core/traits.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

namespace posekit::solve {

template <typename Scalar>
struct RansacOptions {
  Scalar threshold = Scalar(4);      ///< inlier bound t on e_i, the problem's unit (pixels for PnP)
  Scalar confidence = Scalar(0.99);  ///< p: chance that some sample was all inliers
  int max_iterations = 10000;        ///< samples drawn at most
  int min_iterations = 0;            ///< samples drawn at least
  std::uint64_t seed = 0;            ///< the sample sequence's seed
  bool local_optimization = true;    ///< refine each new best on its inliers (when the problem can)
  /// false: a search within a budget of max_iterations samples, whose caller judges the result
  /// itself (e.g. a plane must hold a share of the points): the best hypothesis is returned Ok
  /// however low its inlier ratio, and summary.required_iterations says what confidence needed.
  bool refuse_unconverged = true;
};

template <typename Scalar>
Status validate(const RansacOptions<Scalar>& o) {
  if (!(o.threshold > 0) || !std::isfinite(o.threshold))
    return Status(StatusCode::InvalidArgument, "solve::RansacOptions: threshold must be finite and > 0");
  if (!(o.confidence > 0 && o.confidence < 1))
    return Status(StatusCode::InvalidArgument, "solve::RansacOptions: confidence must be in (0, 1)");
  if (o.max_iterations < 1 || o.min_iterations < 0 || o.min_iterations > o.max_iterations)
    return Status(StatusCode::InvalidArgument, "solve::RansacOptions: need 0 <= min_iterations <= max_iterations, >= 1");
  return Status::ok();
}

template <typename Scalar>
struct RansacSummary {
  Status status = Status(StatusCode::EmptyInput, "not run");
  int iterations = 0;           ///< samples drawn
  int required_iterations = 0;  ///< N at the best inlier ratio (may exceed max_iterations)
  std::size_t inliers = 0;      ///< at the returned hypothesis
  Scalar inlier_ratio = 0;      ///< inliers / size
  Scalar cost = 0;              ///< MSAC cost of the returned hypothesis
  int local_optimizations = 0;  ///< refinements that improved the best
};

namespace detail {
template <typename P>
using ransac_refine_op = decltype(std::declval<P&>().refine(std::declval<const std::size_t*>(), std::size_t(0),
                                                            std::declval<typename P::Hypothesis&>()));
template <typename P>
using ransac_solve_op =
    decltype(std::declval<P&>().solve(std::declval<const std::size_t*>(), std::declval<typename P::Hypothesis*>()));
template <typename P>
using ransac_error_op =
    decltype(std::declval<const P&>().squared_error(std::declval<const typename P::Hypothesis&>(), std::size_t(0)));
template <typename P>
using ransac_size_op = decltype(std::declval<const P&>().size());
template <typename P>
using ransac_k_op = decltype(P::kSampleSize + P::kMaxHypotheses);
}  // namespace detail

template <typename P>
inline constexpr bool is_ransac_problem_v =
    traits::is_detected_v<detail::ransac_solve_op, P>&& traits::is_detected_v<detail::ransac_error_op, P>&&
        traits::is_detected_v<detail::ransac_size_op, P>&& traits::is_detected_v<detail::ransac_k_op, P>;

template <typename Problem>
class Ransac {
  static_assert(is_ransac_problem_v<Problem>,
                "posekit::solve::Ransac: the problem needs Scalar, Hypothesis, kSampleSize, kMaxHypotheses, size(), "
                "solve(const std::size_t*, Hypothesis*) and squared_error(const Hypothesis&, std::size_t) "
                "(solve/ransac.hpp)");

 public:
  using Scalar = typename Problem::Scalar;
  using Hypothesis = typename Problem::Hypothesis;
  static constexpr int k = Problem::kSampleSize;
  static_assert(k >= 1 && Problem::kMaxHypotheses >= 1, "posekit::solve::Ransac: kSampleSize and kMaxHypotheses must be >= 1");

  explicit Ransac(const RansacOptions<Scalar>& options = RansacOptions<Scalar>()) : options_(options) {}
  const RansacOptions<Scalar>& options() const { return options_; }

  /// The inliers (e_i < t) of the last returned hypothesis, one flag per item.
  const std::vector<std::uint8_t>& inliers() const { return inlier_mask_; }

  /// Ok with `best` written, or: the options' InvalidArgument; TooFewCorrespondences when the
  /// problem has fewer than k items or no hypothesis has k inliers; NotConverged when the
  /// iteration cap came before the confidence (the best inlier ratio is too low for it:
  /// summary.required_iterations says how many it needs), unless refuse_unconverged is false.
  /// `best` is unchanged unless Ok.
  Status estimate(Problem& problem, Hypothesis& best, RansacSummary<Scalar>& summary) {
    summary = RansacSummary<Scalar>();
    if (Status s = validate(options_); !s) return summary.status = s;
    const std::size_t n = problem.size();
    if (n < std::size_t(k))
      return summary.status = Status(StatusCode::TooFewCorrespondences, "RANSAC: fewer items than a sample");
    reserve(n);
    random_.seed(options_.seed);
    const Scalar t2 = options_.threshold * options_.threshold;
    Scalar best_cost = std::numeric_limits<Scalar>::infinity();
    std::size_t best_inliers = 0;
    Hypothesis candidate = best;
    int needed = options_.max_iterations;
    for (int it = 0; it < std::max(options_.min_iterations, std::min(needed, options_.max_iterations)); ++it) {
      ++summary.iterations;
      draw_sample(n);
      const int m = problem.solve(sample_.data(), hypotheses_.data());
      for (int h = 0; h < std::min(m, Problem::kMaxHypotheses); ++h) {
        std::size_t inliers = 0;
        const Scalar cost = score(problem, hypotheses_[std::size_t(h)], t2, inliers);
        if (!(cost < best_cost)) continue;
        best_cost = cost;
        best_inliers = inliers;
        candidate = hypotheses_[std::size_t(h)];
        optimize_locally(problem, t2, candidate, best_cost, best_inliers, summary, 1);
        needed = required_iterations(best_inliers, n);
      }
    }
    summary.required_iterations = required_iterations(best_inliers, n);
    if (best_inliers < std::size_t(k))
      return summary.status = Status(StatusCode::TooFewCorrespondences, "RANSAC: no hypothesis has a sample's worth of inliers");
    // The best refined once more on its own inliers, then its inlier set and cost.
    optimize_locally(problem, t2, candidate, best_cost, best_inliers, summary, 1);
    summary.cost = score(problem, candidate, t2, summary.inliers, &inlier_mask_);
    summary.inlier_ratio = Scalar(summary.inliers) / Scalar(n);
    if (options_.refuse_unconverged && summary.required_iterations > options_.max_iterations)
      return summary.status = Status(StatusCode::NotConverged, "RANSAC: the inlier ratio is too low for max_iterations");
    best = candidate;
    return summary.status = Status::ok();
  }

 private:
  /// Buffers for n items (allocated when n grows) and the identity permutation to draw from.
  void reserve(std::size_t n) {
    indices_.resize(n);
    inlier_list_.resize(n);
    inlier_mask_.resize(n);
    for (std::size_t i = 0; i < n; ++i) indices_[i] = i;
  }

  /// k distinct indices: a partial Fisher-Yates shuffle of the permutation kept between draws.
  void draw_sample(std::size_t n) {
    for (std::size_t j = 0; j < std::size_t(k); ++j) {
      std::swap(indices_[j], indices_[j + std::size_t(random_.index(n - j))]);
      sample_[j] = indices_[j];
    }
  }

  /// MSAC cost and inlier count of h; the inlier flags too when asked.
  Scalar score(const Problem& problem, const Hypothesis& h, Scalar t2, std::size_t& inliers,
               std::vector<std::uint8_t>* mask = nullptr) const {
    Scalar cost = 0;
    inliers = 0;
    for (std::size_t i = 0; i < problem.size(); ++i) {
      const Scalar e2 = problem.squared_error(h, i);
      const bool in = e2 < t2;
      inliers += in;
      cost += in ? e2 : t2;
      if (mask) (*mask)[i] = in;
    }
    return cost;
  }

  /// LO: refine `h` on its inliers while that lowers the cost, at most `passes` times.
  void optimize_locally(Problem& problem, Scalar t2, Hypothesis& h, Scalar& cost, std::size_t& inliers,
                        RansacSummary<Scalar>& summary, int passes) {
    if constexpr (traits::is_detected_v<detail::ransac_refine_op, Problem>) {
      if (!options_.local_optimization) return;
      for (int pass = 0; pass < passes; ++pass) {
        std::size_t m = 0;
        for (std::size_t i = 0; i < problem.size(); ++i)
          if (problem.squared_error(h, i) < t2) inlier_list_[m++] = i;
        Hypothesis refined = h;
        if (m < std::size_t(k) || !problem.refine(inlier_list_.data(), m, refined)) return;
        std::size_t refined_inliers = 0;
        const Scalar refined_cost = score(problem, refined, t2, refined_inliers);
        if (!(refined_cost < cost)) return;
        h = refined;
        cost = refined_cost;
        inliers = refined_inliers;
        ++summary.local_optimizations;
      }
    } else {
      (void)problem, (void)t2, (void)h, (void)cost, (void)inliers, (void)summary, (void)passes;
    }
  }

  int required_iterations(std::size_t inliers, std::size_t n) const {
    const double w = double(inliers) / double(n), wk = std::pow(w, k);
    if (wk >= 1) return 1;
    if (!(wk > 0)) return std::numeric_limits<int>::max();
    const double N = std::log(1 - double(options_.confidence)) / std::log1p(-wk);
    return N >= double(std::numeric_limits<int>::max()) ? std::numeric_limits<int>::max() : std::max(1, int(std::ceil(N)));
  }

  RansacOptions<Scalar> options_;
  Random random_;
  std::array<std::size_t, std::size_t(k)> sample_{};
  std::array<Hypothesis, std::size_t(Problem::kMaxHypotheses)> hypotheses_{};
  std::vector<std::size_t> indices_, inlier_list_;
  std::vector<std::uint8_t> inlier_mask_;
};

}  // namespace posekit::solve
