#pragma once
/// \file
/// `Icp<Metric, Association, Kernel, Solver, Rejector>`: iterative closest point from parts
/// (Besl & McKay 1992; Chen & Medioni 1992; the taxonomy of Rusinkiewicz & Levoy 2001).
///
/// ICP is a solve/ problem whose residual set is found again at every linearisation: the
/// Solver's loop (solve/detail/iterate.hpp, with the criteria of solver().options()) runs it,
/// and each linearisation at T_target_source is one pass of the Reduction (icp/reduction.hpp):
///  1. every valid source point, moved by T, is matched by the Association (within its own
///     max distance) and gated by the Rejector,
///  2. the Kernel's scale is set by the KernelSchedule (fixed, MAD or a quantile of the
///     residuals, annealed from wider),
///  3. the Metric's residuals and Jacobians are accumulated into the normal equations.
/// The Solver takes the step (Gauss-Newton: one per linearisation, so an iteration is one
/// pass over the source); the loop stops on a small step, a small cost change, a stalled cost
/// (a cycle of associations) or the iteration limit. The last linearisation, at the returned
/// pose, fills the Report: fitness, inlier RMSE and the 6x6 information matrix with its
/// Jacobi-scaled eigenvalues (to detect sliding / degenerate geometry).
///
/// Steps are taken about a pivot, the source centroid in the target frame at the initial
/// pose (icp/metrics.hpp), so rotation and translation are decoupled and float stays precise
/// for clouds far from the origin. The Report's information matrix is in the same
/// (rho, phi)-about-pivot coordinates.
///
///     using Icp = icp::Icp<icp::PointToPlane<float>, icp::KdTreeAssociation<float>, robust::Tukey<float>>;
///     Icp icp;
///     icp.association().options().max_distance = 0.01f;   // each part owns its settings
///     icp.set_target(target.view());                      // builds the kd-tree once
///     Isometry3f T = initial_guess;
///     icp::Report<float> report = icp.align(source.view(), T);
///     if (!report.usable()) { /* report.status says why; T is unchanged */ }
///
/// Bad input (empty or all-NaN clouds, missing normals or covariances, a non-finite or
/// non-orthonormal initial pose, an out-of-range setting, fewer than min_correspondences
/// pairs, degenerate geometry under DegeneracyPolicy::Refuse, ICP's default) returns its
/// Status with T unchanged.
///
/// Threads: Options::threads > 1 (or 0 = omp_get_max_threads(), which honours
/// OMP_NUM_THREADS) parallelises the passes when compiled with OpenMP; the default is 1.
/// Results are bitwise identical for any thread count. After the first align() on a source of
/// a given size, align() allocates nothing (the driver and the Report keep their buffers).

#include <posekit/core/se3.hpp>
#include <posekit/icp/association.hpp>
#include <posekit/icp/metrics.hpp>
#include <posekit/icp/reduction.hpp>
#include <posekit/icp/rejectors.hpp>
#include <posekit/icp/schedule.hpp>
#include <posekit/robust/kernels.hpp>
#include <posekit/solve/pivot.hpp>
#include <posekit/solve/gauss_newton.hpp>

#include <cmath>
#include <type_traits>
#include <utility>

namespace posekit {
namespace icp {

/// The solver settings an Icp starts from: at most 50 iterations, 1e-6 tolerances, a stall
/// after 3 iterations without a new best cost, and rank-deficient normal equations refused (a
/// sliding plane is an error for ICP, not a partial answer).
template <typename Scalar>
solve::Options<Scalar> default_solver_options() {
  solve::Options<Scalar> o;
  o.rotation_tolerance = o.translation_tolerance = o.relative_cost_tolerance = Scalar(1e-6);
  o.stall_iterations = 3;
  o.degeneracy = solve::DegeneracyPolicy::Refuse;
  return o;
}

/// What the driver itself uses (each part has its own: the association its max distance, the
/// solver its criteria, the kernel its constant and scale).
template <typename Scalar>
struct Options {
  KernelSchedule<Scalar> schedule;  ///< the kernel's scale per linearisation
  int min_correspondences = 6;      ///< fewer pairs with a positive weight: TooFewCorrespondences; >= 6
  int threads = 1;                  ///< 1: serial; 0: omp_get_max_threads(); needs OpenMP
};

template <typename Scalar>
Status validate(const Options<Scalar>& o) {
  if (o.min_correspondences < 6) return Status(StatusCode::InvalidArgument, "icp::Options::min_correspondences must be >= 6");
  if (o.threads < 0) return Status(StatusCode::InvalidArgument, "icp::Options::threads must be >= 0");
  return validate(o.schedule);
}

/// The solver's Summary (one Status, one Termination; the final linearisation's information,
/// counts and normalized_eigenvalues, about the pivot) and what ICP adds.
template <typename Scalar>
struct Report : solve::Summary<Scalar> {
  std::size_t valid_source = 0;                     ///< finite source points
  std::size_t correspondences = 0;                  ///< pairs the rejector kept at the final pose (`inliers`: of which weighted)
  Scalar fitness = 0;                               ///< inliers / valid_source (Open3D's "fitness")
  Scalar inlier_rmse = 0;                           ///< RMS of |T p - q| over the inliers (clouds' unit)
  Scalar kernel_scale = 1;                          ///< the kernel scale of the final linearisation
  Vector3<Scalar> pivot = Vector3<Scalar>::Zero();  ///< rotation centre of the steps (target frame)
};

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
                "kNeedsCovariances and `bool evaluate(const PairContext<Scalar>&, i, p, j, r, J*) const` (see icp/metrics.hpp)");
  static_assert(is_association_v<Association>,
                "posekit::icp::Icp: Association must provide Scalar, `Status set_target(const CloudView<Scalar>&)` and "
                "`locate_block(const Vector3<Scalar>*, std::size_t, std::size_t* slots) const` and "
                "`find_block(const Vector3<Scalar>*, const std::size_t* slots, std::size_t, geometry::Neighbor<Scalar>*) const` "
                "(see icp/association.hpp)");
  static_assert(robust::is_scalable_kernel_v<Kernel>,
                "posekit::icp::Icp: Kernel must be a robust kernel with a `scale` and `with_scale(s)` (see robust/kernels.hpp)");
  static_assert(is_rejector_v<Rejector, Scalar>,
                "posekit::icp::Icp: Rejector must provide `Status check(source, target) const` and "
                "`auto gate(const PairContext<S>&) const` returning bool(const Correspondence<S>&) (see icp/rejectors.hpp)");
  static_assert(solve::is_solver_v<Solver> && std::is_constructible_v<Solver, const solve::Options<Scalar>&>,
                "posekit::icp::Icp: Solver must be a solve/ Solver policy constructible from solve::Options<Scalar> "
                "(solve::GaussNewton, solve::LevenbergMarquardt; see solve/detail/iterate.hpp)");
  static_assert(std::is_same_v<typename Association::Scalar, Scalar> && std::is_same_v<typename Kernel::Scalar, Scalar> &&
                    std::is_same_v<typename Solver::Scalar, Scalar>,
                "posekit::icp::Icp: Metric, Association, Kernel and Solver must share one Scalar");

  explicit Icp(Association association = Association(), Kernel kernel = Kernel(), Rejector rejector = Rejector(),
               const Options<Scalar>& options = Options<Scalar>(), Solver solver = Solver(default_solver_options<Scalar>()),
               Metric metric = Metric())
      : options_(options),
        kernel_(kernel),
        solver_(std::move(solver)),
        reduction_(std::move(metric), std::move(association), std::move(rejector)) {}

  Options<Scalar>& options() { return options_; }
  const Options<Scalar>& options() const { return options_; }
  Solver& solver() { return solver_; }  ///< its options() are the loop's criteria
  Kernel& kernel() { return kernel_; }
  Association& association() { return reduction_.association(); }
  const Association& association() const { return reduction_.association(); }
  Rejector& rejector() { return reduction_.rejector(); }
  Metric& metric() { return reduction_.metric(); }

  /// Indexes the target (which must outlive the Icp or the next set_target). Its Status is
  /// also returned by every align() until a target is set successfully.
  Status set_target(const CloudView<Scalar>& target) {
    target_ = CloudView<Scalar>{};
    target_status_ = target.validate();
    if (target_status_) target_status_ = association().set_target(target);
    if (target_status_) target_ = target;
    return target_status_;
  }

  /// Sizes the buffers for sources of up to n points (align() does it on demand): a caller
  /// whose source size varies reserves the largest once, so no align() allocates.
  void reserve(std::size_t n) { reduction_.reserve(n); }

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
    if (Status s = check_inputs(source, T_target_source); !s) return solve::detail::fail(report, s);
    if (options_.schedule.needs_residuals()) reserve(source.size());
    Problem problem{*this, source, pivot_of(source, T_target_source, report), detail::resolve_threads(options_.threads)};
    Isometry3<Scalar> T_pivot = solve::to_pivot(T_target_source, problem.pivot);
    solve::detail::iterate(solver_, problem, T_pivot, report);
    if (!report.usable()) return;
    if (Status s = complete(problem, T_pivot, report); !s) return solve::detail::fail(report, s);
    T_target_source = problem.unpivot(T_pivot);
  }

 private:
  /// The solver's view: poses T_pivot = Tr(-pivot) T, so its left increments are the
  /// increments about the pivot that the metrics differentiate.
  struct Problem {
    using Scalar = typename Icp::Scalar;
    Icp& icp;
    const CloudView<Scalar>& source;
    Vector3<Scalar> pivot;
    int threads;
    int linearizations = 0;

    Isometry3<Scalar> unpivot(const Isometry3<Scalar>& T_pivot) const { return solve::from_pivot(T_pivot, pivot); }
    Status linearize(const Isometry3<Scalar>& T_pivot, solve::NormalEquations<Scalar, 6>& ne) {
      return icp.linearize_at(*this, T_pivot, linearizations++, ne);
    }
  };

  /// What the last linearisation measured beside the normal equations.
  struct LastPass {
    Isometry3<Scalar> T_pivot = Isometry3<Scalar>::Identity();
    int k = 0;
    Scalar scale = 1;
    std::size_t pairs = 0;
    double inlier_squared_distance = 0;
  };

  /// Linearisation k at T_pivot: one pass (or, for a schedule that needs the residuals, the
  /// pairs stored first and the scale estimated from them).
  Status linearize_at(const Problem& problem, const Isometry3<Scalar>& T_pivot, int k, solve::NormalEquations<Scalar, 6>& ne) {
    const Isometry3<Scalar> T = problem.unpivot(T_pivot);
    const PairContext<Scalar> ctx{problem.source, target_, T.linear(), T.translation(), problem.pivot};
    const KernelSchedule<Scalar>& schedule = options_.schedule;
    const auto min = static_cast<std::size_t>(options_.min_correspondences);
    LastPass last{T_pivot, k};
    PassResult<Scalar> pass;
    if (schedule.needs_residuals()) {
      const std::size_t m = reduction_.collect(ctx, problem.threads);
      if (m < min) return Status(StatusCode::TooFewCorrespondences, "fewer ICP pairs than min_correspondences");
      last.scale = schedule.scale(kernel_.scale, reduction_.residual_norms(), m, k);
      pass = reduction_.linearize_stored(ctx, kernel_.with_scale(last.scale), problem.threads);
    } else {
      last.scale = schedule.scale(kernel_.scale, nullptr, 0, k);
      pass = reduction_.linearize(ctx, kernel_.with_scale(last.scale), problem.threads);
    }
    if (pass.pairs < min || pass.ne.inliers < options_.min_correspondences)
      return Status(StatusCode::TooFewCorrespondences, "fewer usable ICP pairs than min_correspondences");
    ne = pass.ne;
    last.pairs = pass.pairs;
    last.inlier_squared_distance = pass.inlier_squared_distance;
    last_ = last;
    return Status::ok();
  }

  /// The Report's ICP figures from the linearisation at the returned pose with the schedule's
  /// final (un-annealed) scale: the loop's last one, or, when that was at another pose (a
  /// rejected trial) or still annealed, one more.
  Status complete(Problem& problem, const Isometry3<Scalar>& T_pivot, Report<Scalar>& report) {
    const KernelSchedule<Scalar>& schedule = options_.schedule;
    const int k_final = std::max(last_.k, solver_.options().max_iterations);
    if (!(last_.T_pivot.matrix() == T_pivot.matrix()) ||
        schedule.scale(1, nullptr, 0, last_.k) != schedule.scale(1, nullptr, 0, k_final)) {
      solve::NormalEquations<Scalar, 6> ne;
      ne.set_zero();
      if (Status s = linearize_at(problem, T_pivot, k_final, ne); !s) return s;
      solve::detail::describe_final(report, ne, solver_.options());
    }
    report.correspondences = last_.pairs;
    report.kernel_scale = last_.scale;
    const auto inliers = static_cast<std::size_t>(report.inliers);
    report.fitness = report.valid_source > 0 ? Scalar(double(inliers) / double(report.valid_source)) : Scalar(0);
    report.inlier_rmse = inliers > 0 ? Scalar(std::sqrt(last_.inlier_squared_distance / double(inliers))) : Scalar(0);
    return Status::ok();
  }

  /// The source centroid in the target frame at the initial pose; counts the valid points.
  static Vector3<Scalar> pivot_of(const CloudView<Scalar>& source, const Isometry3<Scalar>& T, Report<Scalar>& report) {
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < source.size(); ++i) {
      if (!source.points.valid(i)) continue;
      centroid += source.points[i].template cast<double>();
      ++report.valid_source;
    }
    report.pivot = T * Vector3<Scalar>((centroid / double(report.valid_source)).cast<Scalar>());
    return report.pivot;
  }

  static void reset(Report<Scalar>& report) {
    std::vector<Scalar> history = std::move(report.cost_history);
    report = Report<Scalar>{};
    report.cost_history = std::move(history);
  }

  Status check_inputs(const CloudView<Scalar>& source, const Isometry3<Scalar>& T) const {
    if (Status s = validate(options_); !s) return s;
    if (!target_status_) return target_status_;
    if (Status s = source.validate(); !s) return s;
    if (Status s = check_metric_inputs<Metric>(source, target_); !s) return s;
    if (Status s = reduction_.rejector().check(source, target_); !s) return s;
    if (!T.matrix().allFinite()) return Status(StatusCode::NonFinite, "the initial ICP pose has a NaN or Inf");
    const Matrix3<Scalar> RtR = T.linear().transpose() * T.linear();
    if (!RtR.isIdentity(Scalar(1e-3)))
      return Status(StatusCode::InvalidArgument, "the initial ICP pose's rotation is not orthonormal");
    return Status::ok();
  }

  Options<Scalar> options_;
  Kernel kernel_;
  Solver solver_;
  Reduction<Metric, Association, Rejector> reduction_;
  CloudView<Scalar> target_;
  Status target_status_ = Status(StatusCode::EmptyInput, "icp: no target set");
  LastPass last_;
};

}  // namespace icp
}  // namespace posekit
