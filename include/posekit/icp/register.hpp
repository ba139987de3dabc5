#pragma once
/// \file
/// `icp::register_clouds`: the common case in one call. From two raw point clouds it builds a
/// coarse-to-fine voxel pyramid, estimates what the chosen metric needs (normals by PCA,
/// GICP covariances), and runs icp::Icp level by level with kd-tree association, the chosen
/// kernel with a MAD-adaptive, annealed scale, and Gauss-Newton:
///
///     icp::RegistrationOptions<float> options;        // symmetric metric, Tukey, 3 (+1 compared) levels
///     options.voxel_size = 0.002f;                    // finest level, in the clouds' unit
///     options.max_correspondence_distance = 0.01f;    // at the finest level (x2 per coarser level)
///     Isometry3f T = initial_guess;                   // p_target = T p_source
///     icp::Report<float> report;
///     Status s = icp::register_clouds(source_points, target_points, T, options, &report);
///
/// Level l (l = levels-1 ... 0) uses voxels of voxel_size * 2^l and a max correspondence
/// distance of max_correspondence_distance * 2^l: the coarse levels see far and cheaply, so
/// large initial errors (30-40 degrees) converge, and the finest level gives the accuracy.
/// This function allocates (it owns the pyramid); compose icp::Icp directly for a
/// steady-state loop. The Status is the last level's; T is written only when it is Ok (or
/// the iteration limit was reached with a usable pose, reported as NotConverged). The Report
/// is the finest level's, except `iterations`, which counts all levels of all runs.

#include <posekit/geometry/voxel_grid.hpp>
#include <posekit/icp/icp.hpp>
#include <posekit/solve/levenberg_marquardt.hpp>

#include <vector>

namespace posekit {
namespace icp {

enum class Method { PointToPoint, PointToPlane, Symmetric, Gicp };
enum class KernelType { None, Huber, Tukey, Cauchy, GemanMcClure };

constexpr const char* to_string(Method m) noexcept {
  switch (m) {
    case Method::PointToPoint: return "point_to_point";
    case Method::PointToPlane: return "point_to_plane";
    case Method::Symmetric: return "symmetric";
    case Method::Gicp: return "gicp";
  }
  return "unknown";
}

constexpr const char* to_string(KernelType k) noexcept {
  switch (k) {
    case KernelType::None: return "none";
    case KernelType::Huber: return "huber";
    case KernelType::Tukey: return "tukey";
    case KernelType::Cauchy: return "cauchy";
    case KernelType::GemanMcClure: return "geman_mcclure";
  }
  return "unknown";
}

template <typename Scalar>
struct RegistrationOptions {
  Method method = Method::Symmetric;
  KernelType kernel = KernelType::Tukey;
  /// Finest voxel size; 0 keeps every point (and then there is a single level).
  Scalar voxel_size = Scalar(0);
  int levels = 3;                       ///< pyramid levels when voxel_size > 0
  /// At the finest level; doubled per coarser level. Must be > 0.
  Scalar max_correspondence_distance = std::numeric_limits<Scalar>::infinity();
  int max_iterations = 30;              ///< per level
  int neighbors = 10;                   ///< k for normals / covariances
  /// Kernel scale: MAD of the residuals at each iteration, floored at this (0: voxel_size / 4).
  Scalar min_kernel_scale = Scalar(0);
  bool adaptive_scale = true;           ///< false: the kernel's default scale 1 (in the clouds' unit)
  Scalar anneal_factor = Scalar(4);     ///< kernel scale multiplier at a level's first iteration
  int anneal_iterations = 5;            ///< ... decaying to 1 over this many iterations
  Scalar rotation_tolerance = Scalar(1e-6);
  Scalar translation_tolerance = Scalar(1e-7);
  /// icp::Options::stall_iterations per level: higher than its default 3, because while a far
  /// start slides into place pairs keep joining and the summed cost rises (10 took bun090 from
  /// 40 deg from 60% to 80% success, docs/icp.md).
  int stall_iterations = 10;
  /// Also register with one level more (a coarser first level, from the same start), compare
  /// the two at the second-finest level by fitness and refine only the fitter one at the
  /// finest: for partial overlaps whose false minima have the lower fitness (bun090 from
  /// 30-40 deg, docs/icp.md), at the cost of the coarse levels twice (~1.15x the time).
  bool compare_deeper_pyramid = true;
  int threads = 1;
};

namespace detail {
template <typename Scalar>
Status build_level(const geometry::PointCloudView<Scalar>& points, Scalar voxel, const PrepareOptions& prepare,
                   Cloud<Scalar>& out, geometry::KdTree<Scalar>& tree) {
  if (voxel > 0) {
    if (Status s = geometry::voxel_downsample(points, voxel, out.points); !s) return s;
  } else {
    out.points.clear();
    out.points.reserve(points.size());
    for (std::size_t i = 0; i < points.size(); ++i)
      if (points.valid(i)) out.points.push_back(points[i]);
  }
  if (Status s = tree.build(geometry::make_view(out.points)); !s) return s;
  if (!prepare.normals && !prepare.covariances) return Status::ok();
  return prepare_cloud(out, tree, prepare);
}

/// One pyramid level: the downsampled clouds (with what the metric needs) and the target's
/// kd-tree, built once and lent to every run on the level.
template <typename Scalar>
struct Level {
  Cloud<Scalar> source, target;
  geometry::KdTree<Scalar> target_tree;
};

template <typename Metric, typename Kernel, typename Scalar>
Status run_level(Level<Scalar>& level, const Options<Scalar>& options, const Kernel& kernel, Isometry3<Scalar>& T,
                 Report<Scalar>& report) {
  using IcpType = Icp<Metric, KdTreeAssociation<Scalar>, Kernel, solve::GaussNewton<Scalar>>;
  IcpType icp(options, KdTreeAssociation<Scalar>(std::move(level.target_tree)), kernel);
  if (Status s = icp.set_target(level.target.view()); !s) {
    report = Report<Scalar>{};
    report.status = s;
  } else {
    icp.align(level.source.view(), T, report);
  }
  level.target_tree = icp.association().release_tree();  // lent, not consumed
  return report.status;
}

template <typename Metric, typename Scalar>
Status dispatch_kernel(KernelType k, Level<Scalar>& level, const Options<Scalar>& options, Isometry3<Scalar>& T,
                       Report<Scalar>& report) {
  switch (k) {
    case KernelType::None: return run_level<Metric>(level, options, robust::L2<Scalar>{}, T, report);
    case KernelType::Huber: return run_level<Metric>(level, options, robust::Huber<Scalar>{}, T, report);
    case KernelType::Tukey: return run_level<Metric>(level, options, robust::Tukey<Scalar>{}, T, report);
    case KernelType::Cauchy: return run_level<Metric>(level, options, robust::Cauchy<Scalar>{}, T, report);
    case KernelType::GemanMcClure: return run_level<Metric>(level, options, robust::GemanMcClure<Scalar>{}, T, report);
  }
  return Status(StatusCode::InvalidArgument, "unknown kernel");
}
}  // namespace detail

/// Ok, or InvalidArgument naming the first out-of-range field.
template <typename Scalar>
Status validate(const RegistrationOptions<Scalar>& o) {
  if (!(o.voxel_size >= 0) || !std::isfinite(o.voxel_size))
    return Status(StatusCode::InvalidArgument, "RegistrationOptions::voxel_size must be finite and >= 0");
  if (o.levels < 1 || o.levels > 8) return Status(StatusCode::InvalidArgument, "RegistrationOptions::levels must be in [1, 8]");
  if (!(o.max_correspondence_distance > 0))
    return Status(StatusCode::InvalidArgument, "RegistrationOptions::max_correspondence_distance must be > 0");
  if (o.max_iterations < 1) return Status(StatusCode::InvalidArgument, "RegistrationOptions::max_iterations must be >= 1");
  if (o.neighbors < 3 || o.neighbors > geometry::kMaxNormalNeighbors)
    return Status(StatusCode::InvalidArgument, "RegistrationOptions::neighbors must be in [3, kMaxNormalNeighbors]");
  if (!(o.min_kernel_scale >= 0)) return Status(StatusCode::InvalidArgument, "RegistrationOptions::min_kernel_scale must be >= 0");
  if (!(o.anneal_factor >= 1) || o.anneal_iterations < 0)
    return Status(StatusCode::InvalidArgument, "RegistrationOptions: anneal_factor must be >= 1, anneal_iterations >= 0");
  if (o.threads < 0) return Status(StatusCode::InvalidArgument, "RegistrationOptions::threads must be >= 0");
  if (o.stall_iterations < 1) return Status(StatusCode::InvalidArgument, "RegistrationOptions::stall_iterations must be >= 1");
  return Status::ok();
}

template <typename Scalar>
Status register_clouds(const geometry::PointCloudView<Scalar>& source, const geometry::PointCloudView<Scalar>& target,
                       Isometry3<Scalar>& T_target_source, const RegistrationOptions<Scalar>& options,
                       Report<Scalar>* report_out = nullptr) {
  Report<Scalar> local;
  Report<Scalar>& result = report_out ? *report_out : local;
  result = Report<Scalar>{};
  auto fail = [&](const Status& s) {
    result.termination = Termination::InvalidInput;
    result.status = s;
    return s;
  };
  if (Status s = validate(options); !s) return fail(s);
  if (Status s = source.validate(); !s) return fail(s);
  if (Status s = target.validate(); !s) return fail(s);
  if (!T_target_source.matrix().allFinite()) return fail(Status(StatusCode::NonFinite, "the initial ICP pose has a NaN or Inf"));

  PrepareOptions prepare;
  prepare.k = options.neighbors;
  prepare.normals = options.method == Method::PointToPlane || options.method == Method::Symmetric;
  prepare.covariances = options.method == Method::Gicp;
  PrepareOptions prepare_source = prepare;
  if (options.method == Method::PointToPlane) prepare_source.normals = false;  // only the target's are used

  // The pyramid, built once: level l has voxels of voxel_size * 2^l. With the comparison it has
  // one level more; if that extra level cannot be built (too few points), there is no comparison.
  const int levels = options.voxel_size > 0 ? options.levels : 1;
  bool compare = options.compare_deeper_pyramid && options.voxel_size > 0 && levels < 8;
  std::vector<detail::Level<Scalar>> pyramid(static_cast<std::size_t>(levels + (compare ? 1 : 0)));
  for (int level = static_cast<int>(pyramid.size()) - 1; level >= 0; --level) {
    const Scalar voxel = options.voxel_size * Scalar(1 << level);
    detail::Level<Scalar>& L = pyramid[static_cast<std::size_t>(level)];
    geometry::KdTree<Scalar> source_tree;
    Status s = detail::build_level(source, voxel, prepare_source, L.source, source_tree);
    if (s) s = detail::build_level(target, voxel, prepare, L.target, L.target_tree);
    if (!s && compare && level == levels) {
      compare = false;
      pyramid.pop_back();
    } else if (!s) {
      return fail(s);
    }
  }

  int iterations = 0;
  // Runs levels `top` down to `bottom` from T (in place); the Report is level `bottom`'s.
  auto run = [&](int top, int bottom, Isometry3<Scalar>& T, Report<Scalar>& report) -> Status {
    Status status = Status::ok();
    for (int level = top; level >= bottom; --level) {
      const Scalar factor = Scalar(1 << level);
      Options<Scalar> o;
      o.max_iterations = options.max_iterations;
      o.max_correspondence_distance = options.max_correspondence_distance * factor;
      o.rotation_tolerance = options.rotation_tolerance;
      o.translation_tolerance = options.translation_tolerance;
      o.stall_iterations = options.stall_iterations;
      o.kernel_scale = options.adaptive_scale && options.kernel != KernelType::None ? KernelScale::Mad : KernelScale::Fixed;
      o.min_kernel_scale = options.min_kernel_scale > 0 ? options.min_kernel_scale * factor : options.voxel_size * factor / Scalar(4);
      o.anneal_factor = options.anneal_factor;
      o.anneal_iterations = options.anneal_iterations;
      o.threads = options.threads;
      detail::Level<Scalar>& L = pyramid[static_cast<std::size_t>(level)];
      switch (options.method) {
        case Method::PointToPoint: status = detail::dispatch_kernel<PointToPoint<Scalar>>(options.kernel, L, o, T, report); break;
        case Method::PointToPlane: status = detail::dispatch_kernel<PointToPlane<Scalar>>(options.kernel, L, o, T, report); break;
        case Method::Symmetric: status = detail::dispatch_kernel<Symmetric<Scalar>>(options.kernel, L, o, T, report); break;
        case Method::Gicp: status = detail::dispatch_kernel<Gicp<Scalar>>(options.kernel, L, o, T, report); break;
      }
      iterations += report.iterations;
      if (!report.usable()) return status;
    }
    return status;
  };

  Isometry3<Scalar> T = T_target_source;
  Status status = Status::ok();
  if (!compare) {
    status = run(levels - 1, 0, T, result);
  } else {
    // Both pyramids (levels and levels + 1) run down to the compare level (the second finest;
    // the finest when there is one level), where their fitness is measured on the same clouds
    // with the same max distance; only the fitter one goes on to the finest level, so the
    // comparison costs the coarse levels twice, not the finest.
    const int compare_level = levels > 1 ? 1 : 0;
    Isometry3<Scalar> T_deeper = T_target_source;
    Report<Scalar> deeper;
    status = run(levels - 1, compare_level, T, result);
    const Status deeper_status = run(levels, compare_level, T_deeper, deeper);
    if (deeper.usable() && (!result.usable() || deeper.fitness > result.fitness)) {
      T = T_deeper;
      result = std::move(deeper);
      status = deeper_status;
    }
    if (compare_level > 0 && result.usable()) status = run(compare_level - 1, 0, T, result);
  }
  result.iterations = iterations;  // over all levels and runs; the rest of the Report is the finest level's
  if (result.usable()) T_target_source = T;  // unchanged otherwise
  return status;
}

}  // namespace icp
}  // namespace posekit
