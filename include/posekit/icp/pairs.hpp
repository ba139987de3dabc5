#pragma once
/// \file
/// What the parts of an ICP iteration hand each other: a source point's match
/// (`Correspondence`), the pose and pivot a metric and a rejector see (`PairContext`), and
/// the block size in which associations find matches.

#include <posekit/core/types.hpp>
#include <posekit/icp/cloud.hpp>

#include <cstddef>
#include <limits>

namespace posekit {
namespace icp {

/// A slot or a found neighbour's index when there is none (Association::locate_block, find_block).
inline constexpr std::size_t kNoMatch = std::numeric_limits<std::size_t>::max();

/// Source points per Association::locate_block / find_block call (ICP moves, locates, finds
/// and evaluates in blocks).
inline constexpr std::size_t kBlock = 32;

/// A source point i and its target point j at squared distance (in the target frame).
template <typename Scalar>
struct Correspondence {
  std::size_t source = 0;
  std::size_t target = 0;
  Scalar squared_distance = Scalar(0);
};

/// One linearisation's view of the problem, for the metric and the rejector: the clouds, the
/// pose T_target_source = [R | t] and the pivot c about which the increments are taken.
template <typename Scalar>
struct PairContext {
  const CloudView<Scalar>& source;
  const CloudView<Scalar>& target;
  Matrix3<Scalar> R;
  Vector3<Scalar> t;
  Vector3<Scalar> pivot;
};

}  // namespace icp
}  // namespace posekit
