#pragma once
// icp::register_clouds for float and double, compiled once (register_instances.cpp, the
// posekit_register_instances object library) for the tools, benchmarks and tests that include
// this header instead of <posekit/icp/register.hpp>: they then compile none of its ICPs.
#include <posekit/icp/register.hpp>

namespace posekit {
namespace icp {
extern template Report<float> register_clouds<float>(const geometry::PointCloudView<float>&,
                                                     const geometry::PointCloudView<float>&, Isometry3<float>&,
                                                     const RegistrationOptions<float>&);
extern template Report<double> register_clouds<double>(const geometry::PointCloudView<double>&,
                                                       const geometry::PointCloudView<double>&, Isometry3<double>&,
                                                       const RegistrationOptions<double>&);
}  // namespace icp
}  // namespace posekit
