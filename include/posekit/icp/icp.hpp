#pragma once
/// \file
/// `Icp<Metric, Association, Kernel, Solver, Rejector>`: iterative closest point from parts
/// (Besl & McKay 1992; Chen & Medioni 1992; the taxonomy of Rusinkiewicz & Levoy 2001).
///
/// Every outer iteration
///  1. associates each valid source point, moved by the current T_target_source, with a target
///     point (Association, bounded by Options::max_correspondence_distance),
///  2. drops pairs by the Rejector,
///  3. sets the Kernel's scale (fixed, or 1.4826 * median |r| when KernelScale::Mad, times an
///     annealing factor that decays geometrically to 1),
///  4. runs `inner_iterations` steps of the Solver (solve/: Gauss-Newton or Levenberg-Marquardt,
///     or icp::ClosedForm for point-to-point) on the pairs, now fixed,
///  5. stops when the step is small (rotation and translation separately), the cost changed by
///     less than relative_cost_tolerance, the cost stalled above its best for stall_iterations
///     iterations (a cycle of associations), or at max_iterations.
/// A final association at the last pose gives the Report: fitness, inlier RMSE and the 6x6
/// information matrix with its eigenvalues (to detect sliding / degenerate geometry).
///
/// Steps are taken about a pivot, the source centroid in the target frame at the initial
/// pose (icp/metrics.hpp), so rotation and translation are decoupled and float stays
/// precise for clouds far from the origin (a known PCL complaint). The Report's information
/// matrix is in the same (rho, phi)-about-pivot coordinates.
///
///     using Icp = icp::Icp<icp::PointToPlane<float>, icp::KdTreeAssociation<float>, robust::Tukey<float>>;
///     Icp icp;                                  // Options default
///     icp.set_target(target.view());            // builds the kd-tree once
///     Isometry3f T = initial_guess;
///     icp::Report<float> report = icp.align(source.view(), T);
///     if (!report.usable()) { /* report.status says why; T is unchanged */ }
///
/// Bad input (empty or all-NaN clouds, missing normals or covariances, a non-finite initial
/// pose, a non-positive max distance, fewer than min_correspondences pairs, degenerate
/// geometry under DegeneracyPolicy::Refuse, the default) returns its Status with T unchanged.
///
/// Threads: Options::threads > 1 (or 0 = omp_get_max_threads(), which honours
/// OMP_NUM_THREADS) parallelises association and accumulation when compiled with OpenMP;
/// the default is 1. Accumulation sums a fixed number of chunks in a fixed order, so results
/// are bitwise identical for any thread count. After the first align() on a source of a given
/// size, align() allocates nothing (the driver and the Report keep their buffers).

#include <posekit/core/se3.hpp>
#include <posekit/geometry/alignment.hpp>
#include <posekit/icp/association.hpp>
#include <posekit/icp/metrics.hpp>
#include <posekit/icp/rejectors.hpp>
#include <posekit/robust/kernels.hpp>
#include <posekit/robust/scale.hpp>
#include <posekit/solve/gauss_newton.hpp>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <type_traits>
#include <vector>

#if defined(_OPENMP)
#include <omp.h>
#endif

namespace posekit {
namespace icp {

/// The Solver policy for point-to-point ICP in closed form: each inner step is the weighted
/// Umeyama / Horn alignment of the current pairs (geometry/alignment.hpp), weights from the kernel.
template <typename Scalar_>
struct ClosedForm {
  using Scalar = Scalar_;
  ClosedForm() = default;
  explicit ClosedForm(const solve::Options<Scalar>&) {}
};

/// How the kernel's scale is chosen at each outer iteration.
enum class KernelScale {
  Fixed,  ///< the kernel's own `scale`
  Mad,    ///< 1.4826 * median |r| of the current pairs (floored at Options::min_kernel_scale)
};

/// Why an ICP run stopped.
enum class Termination {
  Converged,              ///< the step or the cost change fell below its tolerance
  MaxIterations,          ///< the iteration limit came first; the pose is the last iterate
  InvalidInput,           ///< a cloud, the options or the initial pose is unusable; nothing was run
  TooFewCorrespondences,  ///< fewer than min_correspondences usable pairs at some iteration
  Degenerate,             ///< the pairs do not constrain all six degrees of freedom
  SolverFailed,           ///< the inner solver failed (Report::status says how)
};

constexpr const char* to_string(Termination t) noexcept {
  switch (t) {
    case Termination::Converged: return "Converged";
    case Termination::MaxIterations: return "MaxIterations";
    case Termination::InvalidInput: return "InvalidInput";
    case Termination::TooFewCorrespondences: return "TooFewCorrespondences";
    case Termination::Degenerate: return "Degenerate";
    case Termination::SolverFailed: return "SolverFailed";
  }
  return "Unknown";
}

template <typename Scalar>
solve::Options<Scalar> default_inner_solver_options() {
  solve::Options<Scalar> o;
  o.degeneracy = solve::DegeneracyPolicy::Refuse;  // a sliding plane is an error for ICP, not a partial answer
  o.record_cost_history = false;
  return o;
}

template <typename Scalar>
struct Options {
  int max_iterations = 50;                    ///< outer iterations (associations)
  /// Pairs must be closer than this (in the clouds' unit); must be > 0 (infinity: unbounded).
  Scalar max_correspondence_distance = std::numeric_limits<Scalar>::infinity();
  Scalar rotation_tolerance = Scalar(1e-6);     ///< converged when one step rotates less (rad) ...
  Scalar translation_tolerance = Scalar(1e-6);  ///< ... and translates less (clouds' unit)
  Scalar relative_cost_tolerance = Scalar(1e-6);  ///< or when the cost changes by less than this fraction,
  /// or when it has not gone below its best (by that fraction) for this many iterations: the
  /// pairs cycle (projective association flipping between pixels does) and no progress is made.
  int stall_iterations = 3;
  int min_correspondences = 6;
  int inner_iterations = 1;                   ///< solver steps per association
  solve::Options<Scalar> solver = default_inner_solver_options<Scalar>();  ///< max_iterations is replaced by inner_iterations
  KernelScale kernel_scale = KernelScale::Fixed;
  Scalar min_kernel_scale = Scalar(0);        ///< floor of the MAD scale (the sensor noise)
  Scalar anneal_factor = Scalar(1);           ///< >= 1: initial multiplier of the kernel scale ...
  int anneal_iterations = 0;                  ///< ... decaying geometrically to 1 over this many iterations
  int threads = 1;                            ///< 1: serial; 0: omp_get_max_threads(); needs OpenMP
};

/// Ok, or InvalidArgument naming the first out-of-range field.
template <typename Scalar>
Status validate(const Options<Scalar>& o) {
  if (o.max_iterations < 1) return Status(StatusCode::InvalidArgument, "icp::Options::max_iterations must be >= 1");
  if (!(o.max_correspondence_distance > 0))
    return Status(StatusCode::InvalidArgument, "icp::Options::max_correspondence_distance must be > 0");
  if (!(o.rotation_tolerance >= 0) || !(o.translation_tolerance >= 0) || !(o.relative_cost_tolerance >= 0))
    return Status(StatusCode::InvalidArgument, "icp::Options tolerances must be >= 0");
  if (o.min_correspondences < 6) return Status(StatusCode::InvalidArgument, "icp::Options::min_correspondences must be >= 6");
  if (o.stall_iterations < 1) return Status(StatusCode::InvalidArgument, "icp::Options::stall_iterations must be >= 1");
  if (o.inner_iterations < 1) return Status(StatusCode::InvalidArgument, "icp::Options::inner_iterations must be >= 1");
  if (!(o.min_kernel_scale >= 0)) return Status(StatusCode::InvalidArgument, "icp::Options::min_kernel_scale must be >= 0");
  if (!(o.anneal_factor >= 1) || !std::isfinite(o.anneal_factor) || o.anneal_iterations < 0)
    return Status(StatusCode::InvalidArgument, "icp::Options: anneal_factor must be >= 1 and anneal_iterations >= 0");
  if (o.threads < 0) return Status(StatusCode::InvalidArgument, "icp::Options::threads must be >= 0");
  return solve::validate(o.solver);
}

template <typename Scalar>
struct Report {
  Termination termination = Termination::InvalidInput;
  Status status = Status(StatusCode::NotConverged, "icp not run");
  int iterations = 0;                    ///< outer iterations taken
  std::size_t valid_source = 0;          ///< finite source points
  std::size_t correspondences = 0;       ///< pairs after rejection at the final pose
  std::size_t inliers = 0;               ///< of which with a positive kernel weight
  Scalar fitness = 0;                    ///< inliers / valid_source (Open3D's "fitness")
  Scalar inlier_rmse = 0;                ///< RMS of |T p - q| over the inliers (clouds' unit)
  Scalar final_cost = 0;                 ///< 0.5 sum rho at the final pose and pairs
  Scalar kernel_scale = 1;               ///< the kernel scale of the last iteration
  std::vector<Scalar> cost_history;      ///< cost at each association, before its step
  Vector3<Scalar> pivot = Vector3<Scalar>::Zero();          ///< rotation centre of the steps (target frame)
  Matrix6<Scalar> information = Matrix6<Scalar>::Zero();    ///< sum w J^T J at the final pose, (rho, phi) about pivot
  Vector6<Scalar> eigenvalues = Vector6<Scalar>::Zero();    ///< of `information`, ascending
  /// Eigenvalues of the Jacobi-scaled information (unit diagonal, so in [0, 6]), ascending:
  /// a value near 0 is a direction the geometry does not constrain.
  Vector6<Scalar> normalized_eigenvalues = Vector6<Scalar>::Zero();

  bool usable() const { return termination == Termination::Converged || termination == Termination::MaxIterations; }
  bool converged() const { return termination == Termination::Converged; }
};

namespace detail {
template <typename S>
struct is_closed_form : std::false_type {};
template <typename S>
struct is_closed_form<ClosedForm<S>> : std::true_type {};

template <typename Solver, typename S>
using solver_ops = decltype(Solver(std::declval<const solve::Options<S>&>()));

inline constexpr std::ptrdiff_t kAccumulationChunks = 32;
/// How many pairs ahead the linearisation prefetches its target reads (gathers at the pairs'
/// indices, latency-bound when the target is larger than the cache).
inline constexpr std::ptrdiff_t kPrefetchDistance = 16;
/// An association with locate() moves, locates and prefetches for source points in blocks of
/// this many, a block ahead of the one it reads.
inline constexpr std::ptrdiff_t kAssociationAhead = 16;
/// associate() hands blocks of this many source points to the threads.
inline constexpr std::ptrdiff_t kAssociationBlock = 256;

inline int resolve_threads(int requested) {
#if defined(_OPENMP)
  return requested == 0 ? omp_get_max_threads() : requested;
#else
  (void)requested;
  return 1;
#endif
}

/// Ok, TooFewCorrespondences (fewer pairs with a positive weight than min_correspondences)
/// or NonFinite.
template <typename Scalar>
Status check_normal_equations(const solve::NormalEquations<Scalar, 6>& ne, int min_correspondences) {
  if (ne.inliers < min_correspondences)
    return Status(StatusCode::TooFewCorrespondences, "fewer usable ICP pairs than min_correspondences");
  if (!ne.H.allFinite() || !ne.g.allFinite() || !std::isfinite(ne.cost))
    return Status(StatusCode::NonFinite, "ICP normal equations are not finite");
  return Status::ok();
}

/// The pairs of one association as a solve/ Problem: its pose is T_pivot = Tr(-c) T, so the
/// solvers' left increment is the increment about the pivot c that the metrics differentiate.
template <typename Metric, typename Kernel>
struct PairProblem {
  using Scalar = typename Metric::Scalar;
  static constexpr int M = Metric::kResidualDim;
  const Metric& metric;
  const Kernel& kernel;
  const CloudView<Scalar>& source;
  const CloudView<Scalar>& target;
  const Correspondence<Scalar>* pairs;
  std::size_t count;
  Vector3<Scalar> pivot;
  int threads;
  int min_correspondences;
  std::array<solve::NormalEquations<Scalar, 6>, kAccumulationChunks>& partial;

  Isometry3<Scalar> unpivot(const Isometry3<Scalar>& T_pivot) const {
    Isometry3<Scalar> T = T_pivot;
    T.translation() += pivot;
    return T;
  }

  Status linearize(const Isometry3<Scalar>& T_pivot, solve::NormalEquations<Scalar, 6>& ne) {
    const Isometry3<Scalar> T = unpivot(T_pivot);
    const std::ptrdiff_t chunks = std::clamp<std::ptrdiff_t>(static_cast<std::ptrdiff_t>(count / 512), 1, kAccumulationChunks);
    const std::ptrdiff_t n = static_cast<std::ptrdiff_t>(count);
#if defined(_OPENMP)
#pragma omp parallel for schedule(static) num_threads(threads) if (threads > 1)
#endif
    for (std::ptrdiff_t k = 0; k < chunks; ++k) {
      solve::BlockedNormalEquations<Scalar, 6> part;
      part.set_zero();
      Eigen::Matrix<Scalar, M, 1> r;
      Eigen::Matrix<Scalar, M, 6> J;
      const std::ptrdiff_t end = (k + 1) * n / chunks;
      for (std::ptrdiff_t t = k * n / chunks; t < end; ++t) {
        if (t + kPrefetchDistance < end) target.prefetch(pairs[t + kPrefetchDistance].target);
        const Correspondence<Scalar>& c = pairs[t];
        if (metric.evaluate(T, pivot, source, c.source, target, c.target, r, &J)) part.add_robust(kernel, J, r);
      }
      partial[static_cast<std::size_t>(k)] = part.finish();
    }
    for (std::ptrdiff_t k = 0; k < chunks; ++k) ne += partial[static_cast<std::size_t>(k)];
    return check_normal_equations(ne, min_correspondences);
  }
};
}  // namespace detail

template <typename Metric_, typename Association_, typename Kernel_ = robust::L2<typename Metric_::Scalar>,
          typename Solver_ = solve::GaussNewton<typename Metric_::Scalar>, typename Rejector_ = NoRejection>
class Icp {
 public:
  using Metric = Metric_;
  using Association = Association_;
  using Kernel = Kernel_;
  using Solver = Solver_;
  using Rejector = Rejector_;
  using Scalar = typename Metric::Scalar;

  static_assert(is_metric_v<Metric>,
                "posekit::icp::Icp: Metric must provide Scalar, kResidualDim, kNeedsSourceNormals/kNeedsTargetNormals/"
                "kNeedsCovariances and `bool evaluate(T, pivot, source, i, target, j, r, J*) const` (see icp/metrics.hpp)");
  static_assert(is_association_v<Association>,
                "posekit::icp::Icp: Association must provide Scalar, `Status set_target(const CloudView<Scalar>&)` and "
                "`bool find(const Vector3<Scalar>&, Scalar max_distance, geometry::Neighbor<Scalar>&) const` (see icp/association.hpp)");
  static_assert(robust::is_kernel_v<Kernel>, "posekit::icp::Icp: Kernel must be a robust kernel (see robust/kernels.hpp)");
  static_assert(is_rejector_v<Rejector, Scalar>,
                "posekit::icp::Icp: Rejector must provide `Status check(source, target) const` and "
                "`std::size_t apply(const RejectionContext<S>&, Correspondence<S>*, std::size_t) const` (see icp/rejectors.hpp)");
  static_assert(traits::is_detected_v<detail::solver_ops, Solver, Scalar>,
                "posekit::icp::Icp: Solver must be constructible from solve::Options<Scalar> (solve::GaussNewton, "
                "solve::LevenbergMarquardt or icp::ClosedForm)");
  static_assert(std::is_same_v<typename Association::Scalar, Scalar> && std::is_same_v<typename Kernel::Scalar, Scalar> &&
                    std::is_same_v<typename Solver::Scalar, Scalar>,
                "posekit::icp::Icp: Metric, Association, Kernel and Solver must share one Scalar");
  static_assert(!detail::is_closed_form<Solver>::value || std::is_same_v<Metric, PointToPoint<Scalar>>,
                "posekit::icp::Icp: the ClosedForm solver only minimises the PointToPoint metric");

  using IcpOptions = icp::Options<Scalar>;

  explicit Icp(const IcpOptions& options = IcpOptions(), Association association = Association(), Kernel kernel = Kernel(),
               Rejector rejector = Rejector(), Metric metric = Metric())
      : options_(options), association_(std::move(association)), kernel_(kernel), rejector_(std::move(rejector)),
        metric_(std::move(metric)) {}
  /// For associations without a default constructor (ProjectiveAssociation needs its camera).
  Icp(Association association, const IcpOptions& options, Kernel kernel = Kernel(), Rejector rejector = Rejector(),
      Metric metric = Metric())
      : Icp(options, std::move(association), kernel, std::move(rejector), std::move(metric)) {}

  IcpOptions& options() { return options_; }
  const IcpOptions& options() const { return options_; }
  Kernel& kernel() { return kernel_; }
  Rejector& rejector() { return rejector_; }
  Metric& metric() { return metric_; }
  Association& association() { return association_; }
  const Association& association() const { return association_; }

  /// Indexes the target (which must outlive the Icp or the next set_target). Its Status is
  /// also returned by every align() until a target is set successfully.
  Status set_target(const CloudView<Scalar>& target) {
    target_ = CloudView<Scalar>{};
    target_status_ = target.validate();
    if (target_status_) target_status_ = association_.set_target(target);
    if (target_status_) target_ = target;
    return target_status_;
  }

  /// Sizes the per-point buffers for sources of up to n points (align() does it on demand):
  /// a caller whose source size varies reserves the largest once, so no align() allocates.
  void reserve(std::size_t n) {
    if (pairs_.size() < n) pairs_.resize(n);
    if (options_.kernel_scale == KernelScale::Mad && residuals_.size() < n) residuals_.resize(n);
    if constexpr (detail::is_closed_form<Solver>::value) {
      if (moved_.size() < n) {
        moved_.resize(n);
        matched_.resize(n);
        weights_.resize(n);
      }
    }
  }

  /// Registers `source` onto the target, refining T_target_source (p_target = T p_source) in
  /// place; T is written only when the Report is usable().
  Report<Scalar> align(const CloudView<Scalar>& source, Isometry3<Scalar>& T_target_source) {
    Report<Scalar> report;
    align(source, T_target_source, report);
    return report;
  }

  /// As above, reusing the Report's storage.
  void align(const CloudView<Scalar>& source, Isometry3<Scalar>& T_target_source, Report<Scalar>& report) {
    reset(report);
    if (Status s = check_inputs(source, T_target_source); !s) return fail(report, Termination::InvalidInput, s);
    const int threads = detail::resolve_threads(options_.threads);
    const std::size_t n = source.size();
    reserve(n);

    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < n; ++i) {
      if (!source.points.valid(i)) continue;
      centroid += source.points[i].template cast<double>();
      ++report.valid_source;
    }
    const Vector3<Scalar> pivot = T_target_source * Vector3<Scalar>((centroid / double(report.valid_source)).cast<Scalar>());
    report.pivot = pivot;

    solve::Options<Scalar> inner = options_.solver;
    inner.max_iterations = options_.inner_iterations;
    inner.record_cost_history = false;
    const Solver solver(inner);

    Isometry3<Scalar> T = T_target_source;
    Scalar previous_cost = std::numeric_limits<Scalar>::quiet_NaN();
    Scalar best_cost = std::numeric_limits<Scalar>::infinity();
    int stalled = 0;
    Termination termination = Termination::MaxIterations;
    for (int it = 0; it < options_.max_iterations; ++it) {
      Isometry3<Scalar> T_pivot = T;
      T_pivot.translation() -= pivot;
      const Isometry3<Scalar> T_pivot_before = T_pivot;
      Scalar cost = 0;
      if (Status s = outer_step(source, pivot, inner, solver, threads, it, T_pivot, cost, report); !s)
        return fail(report, termination_of(s), s);
      report.cost_history.push_back(cost);  // reserved in reset()
      ++report.iterations;
      const Isometry3<Scalar> step = T_pivot * T_pivot_before.inverse();
      T = T_pivot;
      T.translation() += pivot;
      const bool small_step = so3::angle(so3::log(step.linear())) <= options_.rotation_tolerance &&
                              step.translation().norm() <= options_.translation_tolerance;
      const bool flat = it > 0 && std::abs(previous_cost - cost) <= options_.relative_cost_tolerance * previous_cost;
      previous_cost = cost;
      if (cost < best_cost * (Scalar(1) - options_.relative_cost_tolerance)) {
        best_cost = cost;
        stalled = 0;
      } else {
        ++stalled;
      }
      if (small_step || flat || stalled >= options_.stall_iterations) {
        termination = Termination::Converged;
        break;
      }
    }

    // Evaluation at the final pose: pairs, fitness, RMSE, information.
    solve::NormalEquations<Scalar, 6> ne;
    bool evaluated = false;
    if constexpr (kOnePassParts) {
      if (fusable()) {  // one pass, as the iterations
        const Kernel kernel = iteration_kernel(source, T, pivot, 0, options_.max_iterations);
        double inlier_squared_sum = 0;
        report.correspondences = associate_and_linearize(source, T, pivot, kernel, threads, ne, &inlier_squared_sum);
        if (Status s = detail::check_normal_equations(ne, options_.min_correspondences); !s)
          return fail(report, termination_of(s), s);
        set_fit(static_cast<std::size_t>(ne.inliers), inlier_squared_sum, report);
        evaluated = true;
      }
    }
    if (!evaluated) {
      const std::size_t m = associate(source, T, threads);
      const Kernel kernel = iteration_kernel(source, T, pivot, m, options_.max_iterations);
      Problem<Kernel> problem{metric_, kernel, source, target_, pairs_.data(), m, pivot, threads, options_.min_correspondences, partial_};
      Isometry3<Scalar> T_pivot = T;
      T_pivot.translation() -= pivot;
      if (Status s = problem.linearize(T_pivot, ne); !s) return fail(report, termination_of(s), s);
      report.correspondences = m;
      summarise_fit(source, T, kernel, m, report);
    }
    report.final_cost = ne.cost;
    report.information = ne.H;
    describe_information(report);
    report.termination = termination;
    report.status = termination == Termination::Converged ? Status::ok()
                                                          : Status(StatusCode::NotConverged, "ICP iteration limit reached");
    T_target_source = T;
  }

 private:
  template <typename K>
  using Problem = detail::PairProblem<Metric, K>;

  void reset(Report<Scalar>& report) const {
    std::vector<Scalar> history = std::move(report.cost_history);
    history.clear();
    history.reserve(static_cast<std::size_t>(std::max(options_.max_iterations, 0)));
    report = Report<Scalar>{};
    report.cost_history = std::move(history);
  }

  static void fail(Report<Scalar>& report, Termination t, const Status& s) {
    report.termination = t;
    report.status = s;
  }

  Status check_inputs(const CloudView<Scalar>& source, const Isometry3<Scalar>& T) const {
    if (Status s = validate(options_); !s) return s;
    if (!target_status_) return target_status_;
    if (Status s = source.validate(); !s) return s;
    if (Status s = check_metric_inputs<Metric>(source, target_); !s) return s;
    if (Status s = rejector_.check(source, target_); !s) return s;
    if (!T.matrix().allFinite()) return Status(StatusCode::NonFinite, "the initial ICP pose has a NaN or Inf");
    const Matrix3<Scalar> RtR = T.linear().transpose() * T.linear();
    if (!RtR.isIdentity(Scalar(1e-3))) return Status(StatusCode::InvalidArgument, "the initial ICP pose's rotation is not orthonormal");
    return Status::ok();
  }

  /// Source points [begin, end); calls visit(i, p_target, neighbour) for each point that found
  /// a target point. When the association can locate() without reading, it goes in blocks of
  /// kAssociationAhead points, software-pipelined: block b + 1 is moved into the target frame,
  /// located (locate_block() when the association has it: vectors across the points) and its
  /// target slots prefetched while block b is read, so the lookups' memory latency overlaps
  /// instead of queueing. Otherwise each point is moved and found in turn.
  template <typename Visit>
  POSEKIT_ALWAYS_INLINE void match_range(const CloudView<Scalar>& source, const Matrix3<Scalar>& R, const Vector3<Scalar>& t,
                                         Scalar max_distance, std::ptrdiff_t begin, std::ptrdiff_t end, Visit&& visit) const {
    if constexpr (has_association_locate_v<Association>) {
      constexpr std::ptrdiff_t kAhead = detail::kAssociationAhead;
      static_assert((kAhead & (kAhead - 1)) == 0, "kAssociationAhead must be a power of two");
      constexpr std::ptrdiff_t kRing = 2 * kAhead;  // two blocks
      std::array<Vector3<Scalar>, kRing> moved;
      std::array<std::size_t, kRing> slot;
      std::array<Scalar, kAhead> x, y, z;
      std::array<std::size_t, kAhead> located;
      const auto stage_block = [&](std::ptrdiff_t b) {
        const std::ptrdiff_t n = std::min(end - b, kAhead);
        for (std::ptrdiff_t k = 0; k < n; ++k) {
          const Vector3<Scalar> p = R * source.points[static_cast<std::size_t>(b + k)] + t;  // NaN in, NaN out
          moved[static_cast<std::size_t>((b - begin + k) & (kRing - 1))] = p;
          x[static_cast<std::size_t>(k)] = p.x();
          y[static_cast<std::size_t>(k)] = p.y();
          z[static_cast<std::size_t>(k)] = p.z();
        }
        if constexpr (has_association_locate_block_v<Association>)
          association_.locate_block(x.data(), y.data(), z.data(), static_cast<std::size_t>(n), located.data());
        else
          detail::locate_each(association_, x.data(), y.data(), z.data(), static_cast<std::size_t>(n), located.data());
        for (std::ptrdiff_t k = 0; k < n; ++k) {
          const std::size_t s = located[static_cast<std::size_t>(k)];
          slot[static_cast<std::size_t>((b - begin + k) & (kRing - 1))] = s;
          if (s != kNoSlot) target_.prefetch(s);
        }
      };
      if (begin < end) stage_block(begin);
      for (std::ptrdiff_t i = begin; i < end; ++i) {
        if (((i - begin) & (kAhead - 1)) == 0 && i + kAhead < end) stage_block(i + kAhead);
        const auto k = static_cast<std::size_t>((i - begin) & (kRing - 1));
        geometry::Neighbor<Scalar> nb;
        if (association_.find_located(slot[k], moved[k], max_distance, nb)) visit(static_cast<std::size_t>(i), moved[k], nb);
      }
    } else {
      for (std::ptrdiff_t i = begin; i < end; ++i) {
        const Vector3<Scalar> p_target = R * source.points[static_cast<std::size_t>(i)] + t;
        geometry::Neighbor<Scalar> nb;
        if (all_finite(p_target) && association_.find(p_target, max_distance, nb)) visit(static_cast<std::size_t>(i), p_target, nb);
      }
    }
  }

  /// The metric on pair (i, j) whose moved source point p_target is known.
  template <typename DerivedR, typename DerivedJ>
  POSEKIT_ALWAYS_INLINE bool evaluate_pair(const Isometry3<Scalar>& T, const Vector3<Scalar>& p_target, const Vector3<Scalar>& pivot,
                                           const CloudView<Scalar>& source, std::size_t i, std::size_t j, DerivedR& r,
                                           DerivedJ* J) const {
    if constexpr (has_evaluate_moved_v<Metric>) {
      return metric_.evaluate_moved(T, p_target, pivot, source, i, target_, j, r, J);
    } else {
      (void)p_target;
      return metric_.evaluate(T, pivot, source, i, target_, j, r, J);
    }
  }

  /// Pairs for every valid source point at T, then the rejector; returns their count.
  std::size_t associate(const CloudView<Scalar>& source, const Isometry3<Scalar>& T, int threads) {
    constexpr std::size_t kNone = std::numeric_limits<std::size_t>::max();
    const std::ptrdiff_t n = static_cast<std::ptrdiff_t>(source.size());
    const Scalar max_distance = options_.max_correspondence_distance;
    const Matrix3<Scalar> R = T.linear();
    const Vector3<Scalar> t = T.translation();
    Correspondence<Scalar>* pairs = pairs_.data();
    constexpr std::ptrdiff_t kBlock = detail::kAssociationBlock;
    const std::ptrdiff_t blocks = (n + kBlock - 1) / kBlock;
#if defined(_OPENMP)
#pragma omp parallel for schedule(static) num_threads(threads) if (threads > 1)
#endif
    for (std::ptrdiff_t b = 0; b < blocks; ++b) {
      const std::ptrdiff_t begin = b * kBlock, end = std::min(n, begin + kBlock);
      for (std::ptrdiff_t i = begin; i < end; ++i) pairs[i].source = kNone;
      match_range(source, R, t, max_distance, begin, end,
                  [&](std::size_t i, const Vector3<Scalar>&, const geometry::Neighbor<Scalar>& nb) {
                    Correspondence<Scalar>& c = pairs[i];
                    c.source = i;
                    c.target = nb.index;
                    c.squared_distance = nb.squared_distance;
                  });
    }
    (void)threads;
    const std::size_t m = icp::detail::compact(pairs, source.size(), [](const Correspondence<Scalar>& c) { return c.source != kNone; });
    const RejectionContext<Scalar> context{source, target_, T};
    return rejector_.apply(context, pairs, m);
  }

  /// The kernel for iteration `it`: MAD scale of the current residuals when asked, times the
  /// annealing factor anneal_factor^(1 - it / anneal_iterations).
  Kernel iteration_kernel(const CloudView<Scalar>& source, const Isometry3<Scalar>& T, const Vector3<Scalar>& pivot,
                          std::size_t m, int it) {
    Scalar scale = kernel_.scale;
    if (options_.kernel_scale == KernelScale::Mad && m > 0) {
      Eigen::Matrix<Scalar, Metric::kResidualDim, 1> r;
      std::size_t k = 0;
      for (std::size_t t = 0; t < m; ++t) {
        const Correspondence<Scalar>& c = pairs_[t];
        if (metric_.evaluate(T, pivot, source, c.source, target_, c.target, r, nullptr)) residuals_[k++] = r.norm();
      }
      if (k > 0) {
        const Scalar mid = robust::detail::median_in_place(residuals_.data(), k);
        scale = std::max(Scalar(robust::kMadToSigma) * mid, options_.min_kernel_scale);
      }
      if (!(scale > 0)) scale = std::max(options_.min_kernel_scale, std::numeric_limits<Scalar>::epsilon());
    }
    if (options_.anneal_iterations > 0 && it < options_.anneal_iterations)
      scale *= std::pow(options_.anneal_factor, Scalar(1) - Scalar(it) / Scalar(options_.anneal_iterations));
    return kernel_.with_scale(scale);
  }

  /// Parts that allow the one-pass iteration: Gauss-Newton and a pointwise rejector (or none).
  static constexpr bool kOnePassParts = std::is_same_v<Solver, solve::GaussNewton<Scalar>> && is_pointwise_rejector_v<Rejector, Scalar>;

  /// True when nothing needs the whole list of pairs between association and accumulation
  /// (Gauss-Newton with one step per association, a pointwise rejector or none, a kernel
  /// scale that does not need the residuals first): then each iteration is one pass over the
  /// source, associate_and_linearize, with the rejector's gate applied to each pair.
  bool fusable() const {
    return kOnePassParts &&
           options_.inner_iterations == 1 && options_.kernel_scale == KernelScale::Fixed;
  }

  static Termination termination_of(const Status& s) {
    return s.code() == StatusCode::TooFewCorrespondences ? Termination::TooFewCorrespondences
           : s.code() == StatusCode::Degenerate          ? Termination::Degenerate
                                                         : Termination::SolverFailed;
  }

  /// One outer iteration from T_pivot (= Tr(-pivot) T): associate, reject, set the kernel,
  /// step. Writes the cost at the iteration's start.
  Status outer_step(const CloudView<Scalar>& source, const Vector3<Scalar>& pivot, const solve::Options<Scalar>& inner,
                    const Solver& solver, int threads, int it, Isometry3<Scalar>& T_pivot, Scalar& cost,
                    Report<Scalar>& report) {
    Isometry3<Scalar> T = T_pivot;
    T.translation() += pivot;
    const Status too_few(StatusCode::TooFewCorrespondences, "fewer ICP correspondences than min_correspondences");
    if constexpr (kOnePassParts) {
      if (fusable()) {
        const Kernel kernel = iteration_kernel(source, T, pivot, 0, it);
        report.kernel_scale = kernel.scale;
        solve::NormalEquations<Scalar, 6> ne;
        if (associate_and_linearize(source, T, pivot, kernel, threads, ne) < static_cast<std::size_t>(options_.min_correspondences))
          return too_few;
        if (Status s = detail::check_normal_equations(ne, options_.min_correspondences); !s) return s;
        cost = ne.cost;
        return gauss_newton_update(ne, inner, T_pivot);
      }
    }
    const std::size_t m = associate(source, T, threads);
    if (m < static_cast<std::size_t>(options_.min_correspondences)) return too_few;
    const Kernel kernel = iteration_kernel(source, T, pivot, m, it);
    report.kernel_scale = kernel.scale;
    Problem<Kernel> problem{metric_, kernel, source, target_, pairs_.data(), m, pivot, threads, options_.min_correspondences, partial_};
    if constexpr (detail::is_closed_form<Solver>::value) {
      (void)inner;
      (void)solver;
      return closed_form_step(problem, T_pivot, cost);
    } else {
      if (std::is_same_v<Solver, solve::GaussNewton<Scalar>> && options_.inner_iterations == 1) {
        // Classic ICP: one Gauss-Newton step per association, here rather than through the
        // solver, which would linearise a second time at the trial pose only to check its
        // cost (the next association re-linearises there anyway): half the work.
        solve::NormalEquations<Scalar, 6> ne;
        if (Status s = solve::detail::linearize_checked(problem, T_pivot, ne); !s) return s;
        cost = ne.cost;
        return gauss_newton_update(ne, inner, T_pivot);
      }
      solver.solve(problem, T_pivot, inner_summary_);
      if (!inner_summary_.usable()) {
        if (inner_summary_.termination == solve::Termination::Degenerate)
          return Status(StatusCode::Degenerate, inner_summary_.status.message());
        return inner_summary_.status.is_ok() ? Status(StatusCode::NumericalFailure, "ICP inner solver failed") : inner_summary_.status;
      }
      cost = inner_summary_.initial_cost;
      return Status::ok();
    }
  }

  /// Association, the rejector's gate and accumulation in one pass (see fusable()): per chunk
  /// of source points, each point is matched (match_range: moved and prefetched ahead), gated,
  /// and its residual accumulated at once, while the target point is still in cache. Chunks
  /// are fixed by the source size and summed in order, so the result does not depend on
  /// threads. Returns the number of pairs kept by the gate; with `inlier_squared_sum`, also the sum of |Tp - q|^2
  /// over the pairs with a positive weight (the Report's RMSE).
  template <typename K>
  std::size_t associate_and_linearize(const CloudView<Scalar>& source, const Isometry3<Scalar>& T,
                                      const Vector3<Scalar>& pivot, const K& kernel, int threads,
                                      solve::NormalEquations<Scalar, 6>& ne, double* inlier_squared_sum = nullptr) {
    const std::ptrdiff_t n = static_cast<std::ptrdiff_t>(source.size());
    const std::ptrdiff_t chunks = std::clamp<std::ptrdiff_t>(n / 512, 1, detail::kAccumulationChunks);
    const Scalar max_distance = options_.max_correspondence_distance;
    const Matrix3<Scalar> R = T.linear();
    const Vector3<Scalar> t = T.translation();
    const RejectionContext<Scalar> context{source, target_, T};
    const auto gate = rejector_.gate(context);
#if defined(_OPENMP)
#pragma omp parallel for schedule(static) num_threads(threads) if (threads > 1)
#endif
    for (std::ptrdiff_t k = 0; k < chunks; ++k) {
      solve::BlockedNormalEquations<Scalar, 6> part;
      part.set_zero();
      std::size_t found = 0;
      double squared_sum = 0;
      Eigen::Matrix<Scalar, Metric::kResidualDim, 1> r;
      Eigen::Matrix<Scalar, Metric::kResidualDim, 6> J;
      match_range(source, R, t, max_distance, k * n / chunks, (k + 1) * n / chunks,
                  [&](std::size_t i, const Vector3<Scalar>& p_target, const geometry::Neighbor<Scalar>& nb) {
                    if (!gate(Correspondence<Scalar>{i, nb.index, nb.squared_distance})) return;
                    ++found;
                    if (!evaluate_pair(T, p_target, pivot, source, i, nb.index, r, &J)) return;
                    part.add_robust(kernel, J, r);
                    if (inlier_squared_sum && kernel.weight(r.squaredNorm()) > Scalar(0))
                      squared_sum += double((p_target - target_.points[nb.index]).squaredNorm());
                  });
      partial_[static_cast<std::size_t>(k)] = part.finish();
      found_[static_cast<std::size_t>(k)] = found;
      squared_sums_[static_cast<std::size_t>(k)] = squared_sum;
    }
    (void)threads;
    std::size_t found = 0;
    for (std::ptrdiff_t k = 0; k < chunks; ++k) {
      ne += partial_[static_cast<std::size_t>(k)];
      found += found_[static_cast<std::size_t>(k)];
      if (inlier_squared_sum) *inlier_squared_sum += squared_sums_[static_cast<std::size_t>(k)];
    }
    return found;
  }

  /// The Gauss-Newton step of `ne` (restricted to its observable directions unless the
  /// degeneracy policy refuses a rank-deficient system), applied to T_pivot.
  Status gauss_newton_update(const solve::NormalEquations<Scalar, 6>& ne, const solve::Options<Scalar>& inner,
                             Isometry3<Scalar>& T_pivot) {
    if (Status s = system_.decompose(ne, inner.degeneracy_threshold); !s) return s;
    if (system_.rank() == 0 || (system_.rank() < 6 && inner.degeneracy == solve::DegeneracyPolicy::Refuse))
      return Status(StatusCode::Degenerate, "ICP normal equations are rank-deficient (the geometry does not fix all 6 DoF)");
    const Vector6<Scalar> delta = system_.step(Scalar(0));
    if (!delta.allFinite()) return Status(StatusCode::NumericalFailure, "ICP step is not finite");
    T_pivot = se3::retract(T_pivot, delta);
    return Status::ok();
  }

  template <typename K>
  Status closed_form_step(const Problem<K>& problem, Isometry3<Scalar>& T_pivot, Scalar& cost) {
    const Isometry3<Scalar> T = problem.unpivot(T_pivot);
    cost = 0;
    for (std::size_t t = 0; t < problem.count; ++t) {
      const Correspondence<Scalar>& c = problem.pairs[t];
      moved_[t] = T * Vector3<Scalar>(problem.source.points[c.source]) - problem.pivot;
      matched_[t] = Vector3<Scalar>(problem.target.points[c.target]) - problem.pivot;
      const Scalar s = (moved_[t] - matched_[t]).squaredNorm();
      weights_[t] = problem.kernel.weight(s);
      cost += Scalar(0.5) * problem.kernel.rho(s);
    }
    geometry::AlignmentResult<Scalar> result;
    const Status s = geometry::align_points(geometry::PointCloudView<Scalar>(moved_.front().data(), problem.count),
                                            geometry::PointCloudView<Scalar>(matched_.front().data(), problem.count), result,
                                            false, weights_.data());
    if (!s) return s;
    T_pivot = result.T_target_source * T_pivot;
    return Status::ok();
  }

  template <typename K>
  void summarise_fit(const CloudView<Scalar>& source, const Isometry3<Scalar>& T, const K& kernel, std::size_t m,
                     Report<Scalar>& report) const {
    Eigen::Matrix<Scalar, Metric::kResidualDim, 1> r;
    double sum2 = 0;
    std::size_t inliers = 0;
    for (std::size_t t = 0; t < m; ++t) {
      const Correspondence<Scalar>& c = pairs_[t];
      if (!metric_.evaluate(T, report.pivot, source, c.source, target_, c.target, r, nullptr)) continue;
      if (!(kernel.weight(r.squaredNorm()) > Scalar(0))) continue;
      ++inliers;
      sum2 += double((T * Vector3<Scalar>(source.points[c.source]) - target_.points[c.target]).squaredNorm());
    }
    set_fit(inliers, sum2, report);
  }

  /// Fitness and inlier RMSE from the inlier count and their sum of squared distances.
  static void set_fit(std::size_t inliers, double inlier_squared_sum, Report<Scalar>& report) {
    report.inliers = inliers;
    report.fitness = report.valid_source > 0 ? Scalar(double(inliers) / double(report.valid_source)) : Scalar(0);
    report.inlier_rmse = inliers > 0 ? Scalar(std::sqrt(inlier_squared_sum / double(inliers))) : Scalar(0);
  }

  static void describe_information(Report<Scalar>& report) {
    Eigen::SelfAdjointEigenSolver<Matrix6<Scalar>> eig(report.information, Eigen::EigenvaluesOnly);
    if (eig.info() == Eigen::Success) report.eigenvalues = eig.eigenvalues();
    const Vector6<Scalar> d = report.information.diagonal();
    if (!(d.minCoeff() > Scalar(0))) return;  // a zero diagonal: that direction is unconstrained
    const Vector6<Scalar> inv_sqrt = d.cwiseSqrt().cwiseInverse();
    const Matrix6<Scalar> scaled = inv_sqrt.asDiagonal() * report.information * inv_sqrt.asDiagonal();
    Eigen::SelfAdjointEigenSolver<Matrix6<Scalar>> eig_scaled(scaled, Eigen::EigenvaluesOnly);
    if (eig_scaled.info() == Eigen::Success) report.normalized_eigenvalues = eig_scaled.eigenvalues();
  }

  IcpOptions options_;
  Association association_;
  Kernel kernel_;
  Rejector rejector_;
  Metric metric_;
  CloudView<Scalar> target_;
  Status target_status_ = Status(StatusCode::EmptyInput, "icp: no target set");
  std::vector<Correspondence<Scalar>> pairs_;
  std::vector<Scalar> residuals_;
  std::vector<Vector3<Scalar>> moved_, matched_;
  std::vector<Scalar> weights_;
  std::array<solve::NormalEquations<Scalar, 6>, detail::kAccumulationChunks> partial_{};
  std::array<std::size_t, detail::kAccumulationChunks> found_{};
  std::array<double, detail::kAccumulationChunks> squared_sums_{};
  solve::Summary<Scalar> inner_summary_;
  solve::detail::ScaledSystem<Scalar> system_;
};

}  // namespace icp
}  // namespace posekit
