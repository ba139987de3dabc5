#pragma once
// Shared by the ICP test files: scene builders and Icp aliases (see test_icp_*.cpp).

#include "icp_scene.hpp"
#include "support.hpp"

#include <posekit/camera/camera.hpp>
#include <posekit/icp/icp.hpp>
#include "../examples/io/register_instances.hpp"  // register_clouds, compiled once
#include <posekit/solve/levenberg_marquardt.hpp>

#include <catch2/catch.hpp>

#include <cstring>

using namespace posekit;
using namespace posekit::icp;
using namespace posekit_test;

namespace {

template <typename S>
Isometry3<S> pose_from(const Vector3<S>& axis_angle, const Vector3<S>& t) {
  Vector6<S> xi;
  xi.template head<3>() = t;  // not `xi << t, axis_angle`: GCC 12 -Warray-bounds false positive
  xi.template tail<3>() = axis_angle;
  return se3::exp(xi);
}

/// Rotation and translation error between two poses, in degrees and cloud units.
template <typename S>
std::pair<double, double> pose_error(const Isometry3<S>& A, const Isometry3<S>& B) {
  return {double(se3::rotation_distance(A, B)) * 180.0 / M_PI, double(se3::translation_distance(A, B))};
}

template <typename S>
void prepare(Cloud<S>& cloud, const Vector3<S>& viewpoint, bool covariances = false) {
  geometry::KdTree<S> tree(geometry::make_view(cloud.points));
  PrepareOptions o;
  o.covariances = covariances;
  REQUIRE(prepare_cloud(cloud, tree, o, viewpoint));
}

/// A pair with normals (and covariances) on both sides; the blob's centre is the viewpoint.
template <typename S>
BlobPair<S> prepared_pair(std::mt19937& rng, const Isometry3<S>& T_true, double noise = 0.0005) {
  BlobPair<S> pair = make_blob_pair<S>(rng, T_true, 4000, 3000, noise);
  prepare<S>(pair.target, Vector3<S>::Zero(), true);
  prepare<S>(pair.source, T_true.inverse() * Vector3<S>::Zero(), true);
  return pair;
}

/// A metric's residual (and Jacobian) for pair (i, j) at pose T about `pivot`.
template <typename Metric, typename S, typename Residual, typename JacobianPointer>
bool evaluate_at(const Metric& metric, const Isometry3<S>& T, const Vector3<S>& pivot, const CloudView<S>& source, std::size_t i,
                 const CloudView<S>& target, std::size_t j, Residual& r, JacobianPointer J) {
  const PairContext<S> context{source, target, T.linear(), T.translation(), pivot};
  return metric.evaluate(context, i, T * Vector3<S>(source.points[i]), j, r, J);
}

/// FD check of a metric's Jacobian about a pivot: T' = Tr(c) exp(d) Tr(-c) T.
template <typename Metric, typename S = typename Metric::Scalar>
void check_metric_jacobian(const Metric& metric, const CloudView<S>& source, const CloudView<S>& target, const Isometry3<S>& T,
                           const Vector3<S>& pivot) {
  constexpr int M = Metric::kResidualDim;
  int checked = 0;
  for (std::size_t i = 0; i < source.size() && checked < 20; i += 37) {
    const std::size_t j = (i * 7) % target.size();
    Eigen::Matrix<S, M, 1> r;
    Eigen::Matrix<S, M, 6> J;
    J.setZero();
    if (!evaluate_at(metric, T, pivot, source, i, target, j, r, &J)) continue;
    Isometry3<S> C = Isometry3<S>::Identity();
    C.translation() = pivot;
    const Eigen::Matrix<S, M, 6> J_num = numeric_jacobian<M, 6, S>(
        [&](const Vector6<S>& d) {
          const Isometry3<S> Td = C * se3::exp(d) * C.inverse() * T;
          Eigen::Matrix<S, M, 1> rd;
          REQUIRE(evaluate_at(metric, Td, pivot, source, i, target, j, rd, static_cast<Eigen::Matrix<S, M, 6>*>(nullptr)));
          return rd;
        },
        Vector6<S>::Zero().eval());
    INFO("pair " << i << " -> " << j << "\nanalytic\n" << J << "\nnumeric\n" << J_num);
    CHECK(relative_error(J_num, J) < 5 * Tol<S>::jacobian);
    ++checked;
  }
  CHECK(checked >= 10);
}

template <typename Metric, typename Kernel = robust::L2<typename Metric::Scalar>,
          typename Solver = solve::GaussNewton<typename Metric::Scalar>, typename Rejector = NoRejection>
using KdIcp = Icp<Metric, KdTreeAssociation<typename Metric::Scalar>, Kernel, Solver, Rejector>;

/// A kd-tree Icp with the settings the tests vary set on its parts.
template <typename IcpType, typename S = typename IcpType::Scalar>
IcpType kd_icp(S max_distance, int max_iterations = 50, typename IcpType::Kernel kernel = typename IcpType::Kernel(),
               typename IcpType::Rejector rejector = typename IcpType::Rejector()) {
  typename KdTreeAssociation<S>::Options association;
  association.max_distance = max_distance;
  IcpType icp(KdTreeAssociation<S>(association), kernel, std::move(rejector));
  icp.solver().options().max_iterations = max_iterations;
  return icp;
}

}  // namespace
