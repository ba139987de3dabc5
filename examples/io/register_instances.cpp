// The explicit instantiations declared in register_instances.hpp.
#include "register_instances.hpp"

namespace posekit {
namespace icp {
template Report<float> register_clouds<float>(const geometry::PointCloudView<float>&, const geometry::PointCloudView<float>&,
                                              Isometry3<float>&, const RegistrationOptions<float>&);
template Report<double> register_clouds<double>(const geometry::PointCloudView<double>&, const geometry::PointCloudView<double>&,
                                                Isometry3<double>&, const RegistrationOptions<double>&);
}  // namespace icp
}  // namespace posekit
