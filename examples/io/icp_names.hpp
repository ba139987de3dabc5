#pragma once
// The command-line names of register_clouds' methods and kernels (their to_string's), for the
// tools' flag checks and lookups.
#include "register_instances.hpp"

#include <map>
#include <string>

namespace posekit_examples {

inline const std::map<std::string, posekit::icp::Method>& icp_methods() {
  using posekit::icp::Method;
  static const std::map<std::string, Method> names = [] {
    std::map<std::string, Method> m;
    for (Method x : {Method::PointToPoint, Method::PointToPlane, Method::Symmetric, Method::Gicp})
      m[posekit::icp::to_string(x)] = x;
    return m;
  }();
  return names;
}

/// robust::to_string's names, and "none" for the L2 kernel.
inline const std::map<std::string, posekit::robust::KernelShape>& icp_kernels() {
  using posekit::robust::KernelShape;
  static const std::map<std::string, KernelShape> names = [] {
    std::map<std::string, KernelShape> m;
    for (KernelShape x : {KernelShape::L2, KernelShape::Huber, KernelShape::Tukey, KernelShape::Cauchy, KernelShape::GemanMcClure,
                          KernelShape::Welsch, KernelShape::Truncated})
      m[posekit::robust::to_string(x)] = x;
    m["none"] = KernelShape::L2;
    return m;
  }();
  return names;
}

}  // namespace posekit_examples
