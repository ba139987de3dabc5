#pragma once
// The command-line names of register_clouds' methods and kernels (icp::to_string's), for the
// tools' flag checks and lookups.
#include <posekit/icp/register.hpp>

#include <map>
#include <string>

namespace posekit_examples {

inline const std::map<std::string, posekit::icp::Method>& icp_methods() {
  using posekit::icp::Method;
  static const std::map<std::string, Method> names = [] {
    std::map<std::string, Method> m;
    for (Method x : {Method::PointToPoint, Method::PointToPlane, Method::Symmetric, Method::Gicp}) m[posekit::icp::to_string(x)] = x;
    return m;
  }();
  return names;
}

inline const std::map<std::string, posekit::icp::KernelType>& icp_kernels() {
  using posekit::icp::KernelType;
  static const std::map<std::string, KernelType> names = [] {
    std::map<std::string, KernelType> m;
    for (KernelType x : {KernelType::None, KernelType::Huber, KernelType::Tukey, KernelType::Cauchy, KernelType::GemanMcClure})
      m[posekit::icp::to_string(x)] = x;
    return m;
  }();
  return names;
}

}  // namespace posekit_examples
