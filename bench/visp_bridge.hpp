// What the ViSP comparisons share: pose conversions and the edge tracker's set-up from the
// data's own settings. ViSP is optional: only the benchmarks built with libvisp-dev include this.
#pragma once

#include <posekit/core/types.hpp>

#include <visp3/core/vpCameraParameters.h>
#include <visp3/core/vpHomogeneousMatrix.h>
#include <visp3/mbt/vpMbGenericTracker.h>

#include <string>

namespace posekit_bench {

inline vpHomogeneousMatrix to_visp(const posekit::Isometry3<double>& T) {
  vpHomogeneousMatrix M;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) M[r][c] = T.linear()(r, c);
    M[r][3] = T.translation()(r);
  }
  return M;
}

inline posekit::Isometry3<double> from_visp(const vpHomogeneousMatrix& M) {
  posekit::Isometry3<double> T = posekit::Isometry3<double>::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) T.linear()(r, c) = M[r][c];
    T.translation()(r) = M[r][3];
  }
  return T;
}

/// ViSP's edge tracker as the comparisons use it: the data's .xml settings, the camera, the model.
inline void configure(vpMbGenericTracker& tracker, const std::string& xml, const std::string& model, double fx, double fy,
                      double cx, double cy) {
  tracker.loadConfigFile(xml, false);
  tracker.setCameraParameters(vpCameraParameters(fx, fy, cx, cy));
  tracker.loadModel(model);
  tracker.setDisplayFeatures(false);
}

}  // namespace posekit_bench
