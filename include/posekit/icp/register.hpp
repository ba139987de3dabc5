#pragma once
/// \file
/// `icp::register_clouds`: the common case in one call. From two raw point clouds it builds a
/// coarse-to-fine voxel pyramid, estimates what the chosen metric needs (normals by PCA,
/// GICP covariances), and runs icp::Icp level by level with kd-tree association, the chosen
/// kernel with its schedule (by default MAD-adaptive and annealed) and Gauss-Newton:
///
///     icp::RegistrationOptions<float> options;        // symmetric metric, Tukey, 3 (+1 compared) levels
///     options.voxel_size = 0.002f;                    // finest level, in the clouds' unit
///     options.max_correspondence_distance = 0.01f;    // at the finest level (x2 per coarser level)
///     Isometry3f T = initial_guess;                   // p_target = T p_source
///     icp::Report<float> report = icp::register_clouds(source_points, target_points, T, options);
///
/// Level l (l = levels-1 ... 0) uses voxels of voxel_size * 2^l, a max correspondence distance
/// of max_correspondence_distance * 2^l and a scale floor of schedule.min_scale * 2^l: the
/// coarse levels see far and cheaply, so large initial errors (30-40 degrees) converge, and
/// the finest level gives the accuracy. The kernel is a robust::RuntimeKernel, so the metric
/// alone decides which Icp is compiled (four per Scalar). This function allocates (it owns
/// the pyramid); compose icp::Icp directly for a steady-state loop. The Report is the finest
/// level's, except `iterations`, which counts all levels of all runs; T is written only when
/// it is usable().

#include <posekit/geometry/voxel_grid.hpp>
#include <posekit/icp/icp.hpp>
#include <posekit/robust/kernels.hpp>

#include <vector>

namespace posekit {
namespace icp {

enum class Method { PointToPoint, PointToPlane, Symmetric, Gicp };

constexpr const char* to_string(Method m) noexcept {
  switch (m) {
    case Method::PointToPoint: return "point_to_point";
    case Method::PointToPlane: return "point_to_plane";
    case Method::Symmetric: return "symmetric";
    case Method::Gicp: return "gicp";
  }
  return "unknown";
}

/// register_clouds' solver at every level: 30 iterations, 1e-6 rad / 1e-7 unit steps, a stall
/// after 10 iterations without a new best cost (pairs keep joining while a far start slides
/// into place, so the summed cost can rise for a while), rank-deficient equations refused.
template <typename Scalar>
solve::Options<Scalar> registration_solver_options() {
  solve::Options<Scalar> o = default_solver_options<Scalar>();
  o.max_iterations = 30;
  o.translation_tolerance = Scalar(1e-7);
  o.stall_iterations = 10;
  return o;
}

/// register_clouds' kernel scale: the MAD of the residuals, annealed from 4x over 5 iterations.
template <typename Scalar>
KernelSchedule<Scalar> registration_schedule() {
  KernelSchedule<Scalar> s;
  s.estimate = KernelSchedule<Scalar>::Estimate::Mad;
  s.anneal_factor = Scalar(4);
  s.anneal_iterations = 5;
  return s;
}

template <typename Scalar>
struct RegistrationOptions {
  Method method = Method::Symmetric;
  robust::RuntimeKernel<Scalar> kernel = robust::RuntimeKernel<Scalar>(robust::KernelShape::Tukey);
  /// The kernel's scale per iteration. min_scale is the finest level's floor, doubled per
  /// coarser level; 0: voxel_size / 4. (With the L2 kernel the scale changes nothing, and the
  /// schedule is not run.)
  KernelSchedule<Scalar> schedule = registration_schedule<Scalar>();
  solve::Options<Scalar> solver = registration_solver_options<Scalar>();  ///< every level's
  /// Finest voxel size; 0 keeps every point (and then there is a single level).
  Scalar voxel_size = Scalar(0);
  int levels = 3;  ///< pyramid levels when voxel_size > 0, in [1, 8]
  /// At the finest level; doubled per coarser level. Must be > 0.
  Scalar max_correspondence_distance = std::numeric_limits<Scalar>::infinity();
  int neighbors = 10;  ///< k for normals / covariances
  /// Also register with one level more (a coarser first level, from the same start), compare
  /// the two at the second-finest level by fitness and refine only the fitter one at the
  /// finest: for partial overlaps whose false minima have the lower fitness (docs/icp.md).
  bool compare_deeper_pyramid = true;
  int threads = 1;
};

/// Ok, or InvalidArgument naming the first out-of-range field.
template <typename Scalar>
Status validate(const RegistrationOptions<Scalar>& o) {
  if (!(o.voxel_size >= 0) || !std::isfinite(o.voxel_size))
    return Status(StatusCode::InvalidArgument, "RegistrationOptions::voxel_size must be finite and >= 0");
  if (o.levels < 1 || o.levels > 8) return Status(StatusCode::InvalidArgument, "RegistrationOptions::levels must be in [1, 8]");
  if (!(o.max_correspondence_distance > 0))
    return Status(StatusCode::InvalidArgument, "RegistrationOptions::max_correspondence_distance must be > 0");
  if (o.neighbors < 3 || o.neighbors > geometry::kMaxNormalNeighbors)
    return Status(StatusCode::InvalidArgument, "RegistrationOptions::neighbors must be in [3, kMaxNormalNeighbors]");
  if (o.threads < 0) return Status(StatusCode::InvalidArgument, "RegistrationOptions::threads must be >= 0");
  if (Status s = validate(o.schedule); !s) return s;
  return solve::validate(o.solver);
}

namespace detail {
/// One pyramid level: the downsampled clouds (with what the metric needs) and the target's
/// kd-tree, built once and lent to every run on the level.
template <typename Scalar>
struct Level {
  Cloud<Scalar> source, target;
  geometry::KdTree<Scalar> target_tree;
};

template <typename Scalar>
Status build_cloud(const geometry::PointCloudView<Scalar>& points, Scalar voxel, const PrepareOptions& prepare,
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

/// The pyramid, level l with voxels of voxel_size * 2^l (a single level of all points when
/// voxel_size is 0), `extra` levels above options.levels where they can be built.
template <typename Scalar>
Status build_pyramid(const geometry::PointCloudView<Scalar>& source, const geometry::PointCloudView<Scalar>& target,
                     const RegistrationOptions<Scalar>& options, int extra, std::vector<Level<Scalar>>& pyramid) {
  PrepareOptions prepare;
  prepare.k = options.neighbors;
  prepare.normals = options.method == Method::PointToPlane || options.method == Method::Symmetric;
  prepare.covariances = options.method == Method::Gicp;
  PrepareOptions prepare_source = prepare;
  if (options.method == Method::PointToPlane) prepare_source.normals = false;  // only the target's are used
  const int levels = options.voxel_size > 0 ? options.levels : 1;
  pyramid.resize(static_cast<std::size_t>(levels + extra));
  for (int l = levels + extra - 1; l >= 0; --l) {
    const Scalar voxel = options.voxel_size * Scalar(1 << l);
    Level<Scalar>& L = pyramid[static_cast<std::size_t>(l)];
    geometry::KdTree<Scalar> source_tree;
    Status s = build_cloud(source, voxel, prepare_source, L.source, source_tree);
    if (s) s = build_cloud(target, voxel, prepare, L.target, L.target_tree);
    if (!s && l >= levels) {  // an extra level too small to build: there is none
      pyramid.resize(static_cast<std::size_t>(l));
    } else if (!s) {
      return s;
    }
  }
  return Status::ok();
}

/// One level's ICP from T (in place when usable), its kd-tree lent.
template <typename Metric, typename Scalar>
void run_level(Level<Scalar>& level, int l, const RegistrationOptions<Scalar>& options, Isometry3<Scalar>& T,
               Report<Scalar>& report) {
  using IcpType = Icp<Metric, KdTreeAssociation<Scalar>, robust::RuntimeKernel<Scalar>>;
  const Scalar factor = Scalar(1 << l);
  typename KdTreeAssociation<Scalar>::Options association;
  association.max_distance = options.max_correspondence_distance * factor;
  Options<Scalar> icp_options;
  icp_options.schedule = options.schedule;
  icp_options.schedule.min_scale =
      factor * (options.schedule.min_scale > 0 ? options.schedule.min_scale : options.voxel_size / Scalar(4));
  if (options.kernel.shape == robust::KernelShape::L2) icp_options.schedule.estimate = KernelSchedule<Scalar>::Estimate::Fixed;
  icp_options.threads = options.threads;
  IcpType icp(KdTreeAssociation<Scalar>(std::move(level.target_tree), association), options.kernel, NoRejection{}, icp_options,
              solve::GaussNewton<Scalar>(options.solver));
  if (Status s = icp.set_target(level.target.view()); !s) {
    report = Report<Scalar>{};
    solve::detail::fail(report, s);
  } else {
    icp.align(level.source.view(), T, report);
  }
  level.target_tree = icp.association().release_tree();  // lent, not consumed
}

/// Levels `top` down to `bottom` from T (in place); the Report is level `bottom`'s.
template <typename Scalar>
void run_levels(std::vector<Level<Scalar>>& pyramid, int top, int bottom, const RegistrationOptions<Scalar>& options,
                Isometry3<Scalar>& T, Report<Scalar>& report, int& iterations) {
  for (int l = top; l >= bottom; --l) {
    Level<Scalar>& L = pyramid[static_cast<std::size_t>(l)];
    switch (options.method) {
      case Method::PointToPoint: run_level<PointToPoint<Scalar>>(L, l, options, T, report); break;
      case Method::PointToPlane: run_level<PointToPlane<Scalar>>(L, l, options, T, report); break;
      case Method::Symmetric: run_level<Symmetric<Scalar>>(L, l, options, T, report); break;
      case Method::Gicp: run_level<Gicp<Scalar>>(L, l, options, T, report); break;
    }
    iterations += report.iterations;
    if (!report.usable()) return;
  }
}
}  // namespace detail

/// Registers `source` onto `target` from T_target_source (p_target = T p_source), written only
/// when the Report is usable(). Bad options or clouds: the Report's Status, T unchanged.
template <typename Scalar>
Report<Scalar> register_clouds(const geometry::PointCloudView<Scalar>& source, const geometry::PointCloudView<Scalar>& target,
                               Isometry3<Scalar>& T_target_source, const RegistrationOptions<Scalar>& options = {}) {
  Report<Scalar> result;
  Status s = validate(options);
  if (s) s = source.validate();
  if (s) s = target.validate();
  if (s && !T_target_source.matrix().allFinite()) s = Status(StatusCode::NonFinite, "the initial ICP pose has a NaN or Inf");
  // With the comparison the pyramid has one level more, if it can be built.
  std::vector<detail::Level<Scalar>> pyramid;
  const int extra = options.compare_deeper_pyramid && options.voxel_size > 0 && options.levels < 8 ? 1 : 0;
  if (s) s = detail::build_pyramid(source, target, options, extra, pyramid);
  if (!s) {
    solve::detail::fail(result, s);
    return result;
  }
  const int levels = options.voxel_size > 0 ? options.levels : 1;
  int iterations = 0;
  Isometry3<Scalar> T = T_target_source;
  if (static_cast<int>(pyramid.size()) == levels) {
    detail::run_levels(pyramid, levels - 1, 0, options, T, result, iterations);
  } else {
    // Both pyramids (levels and levels + 1) run down to the compare level (the second finest;
    // the finest when there is one level), where their fitness is measured on the same clouds
    // with the same max distance; only the fitter one goes on to the finest level, so the
    // comparison costs the coarse levels twice, not the finest.
    const int compare_level = levels > 1 ? 1 : 0;
    Isometry3<Scalar> T_deeper = T_target_source;
    Report<Scalar> deeper;
    detail::run_levels(pyramid, levels - 1, compare_level, options, T, result, iterations);
    detail::run_levels(pyramid, levels, compare_level, options, T_deeper, deeper, iterations);
    if (deeper.usable() && (!result.usable() || deeper.fitness > result.fitness)) {
      T = T_deeper;
      result = std::move(deeper);
    }
    if (compare_level > 0 && result.usable()) detail::run_levels(pyramid, compare_level - 1, 0, options, T, result, iterations);
  }
  result.iterations = iterations;  // over all levels and runs; the rest of the Report is the finest level's
  if (result.usable()) T_target_source = T;
  return result;
}

}  // namespace icp
}  // namespace posekit
