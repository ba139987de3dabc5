#pragma once
/// \file
/// posekit's umbrella header: everything. Prefer the individual headers in your own code to
/// keep compile times short.

#include <posekit/core/image.hpp>
#include <posekit/core/random.hpp>
#include <posekit/core/se3.hpp>
#include <posekit/core/so3.hpp>
#include <posekit/core/status.hpp>
#include <posekit/core/tracking_state.hpp>
#include <posekit/core/traits.hpp>
#include <posekit/core/types.hpp>

#include <posekit/camera/camera.hpp>
#include <posekit/camera/distortion.hpp>
#include <posekit/camera/pinhole.hpp>

#include <posekit/robust/kernels.hpp>
#include <posekit/robust/multi_hypothesis.hpp>
#include <posekit/robust/scale.hpp>

#include <posekit/solve/gauss_newton.hpp>
#include <posekit/solve/irls.hpp>
#include <posekit/solve/levenberg_marquardt.hpp>
#include <posekit/solve/normal_equations.hpp>
#include <posekit/solve/options.hpp>
#include <posekit/solve/pivot.hpp>
#include <posekit/solve/problem.hpp>
#include <posekit/solve/ransac.hpp>

#include <posekit/geometry/alignment.hpp>
#include <posekit/geometry/covariances.hpp>
#include <posekit/geometry/kdtree.hpp>
#include <posekit/geometry/normals.hpp>
#include <posekit/geometry/point_cloud.hpp>
#include <posekit/geometry/voxel_grid.hpp>

#include <posekit/icp/association.hpp>
#include <posekit/icp/cloud.hpp>
#include <posekit/icp/icp.hpp>
#include <posekit/icp/metrics.hpp>
#include <posekit/icp/register.hpp>
#include <posekit/icp/rejectors.hpp>

#include <posekit/filter/color_likelihood.hpp>
#include <posekit/filter/depth_likelihood.hpp>
#include <posekit/filter/edge_likelihood.hpp>
#include <posekit/filter/joint_likelihood.hpp>
#include <posekit/filter/kalman_se3.hpp>
#include <posekit/filter/multi_object.hpp>
#include <posekit/filter/particle_filter.hpp>
#include <posekit/filter/particle_tracker.hpp>
#include <posekit/pose/epnp.hpp>
#include <posekit/pose/keyframes.hpp>
#include <posekit/pose/p3p.hpp>
#include <posekit/pose/pnp.hpp>
#include <posekit/pose/pnp_ransac.hpp>
#include <posekit/pose/sqpnp.hpp>

#include <posekit/render/mesh.hpp>
#include <posekit/render/renderer.hpp>

#include <posekit/depth/maps.hpp>
#include <posekit/depth/odometry.hpp>
#include <posekit/depth/pyramid.hpp>
#include <posekit/depth/synthetic.hpp>
#include <posekit/depth/dense.hpp>
#include <posekit/depth/projective.hpp>
#include <posekit/depth/tracker.hpp>
#include <posekit/depth/window_init.hpp>
#include <posekit/edge/control_points.hpp>
#include <posekit/edge/model.hpp>
#include <posekit/edge/primitives.hpp>
#include <posekit/edge/problem.hpp>
#include <posekit/edge/search.hpp>
#include <posekit/edge/synthetic.hpp>
#include <posekit/edge/texture.hpp>
#include <posekit/edge/modality.hpp>
#include <posekit/edge/texture_modality.hpp>
#include <posekit/edge/tracker.hpp>
#include <posekit/track/frame_loop.hpp>
#include <posekit/track/gate.hpp>
#include <posekit/track/motion.hpp>
#include <posekit/track/tracker.hpp>
#include <posekit/track2d/camshift.hpp>
#include <posekit/track2d/histogram.hpp>
#include <posekit/track2d/rgbd_window.hpp>
