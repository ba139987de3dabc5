// posekit's Kalman filter on SE(3) beside the filter of OpenCV's real-time pose tutorial
// (samples/cpp/tutorial_code/calib3d/real_time_pose_estimation: cv::KalmanFilter with 18 states,
// position, velocity and acceleration of the translation and of the Euler angles, a linear
// constant-acceleration model, dt = 0.125, process noise 1e-5, measurement noise 1e-4, and a
// frame with too few inliers corrected with the previous measurement), on the same noisy pose
// measurements of a synthetic trajectory, in the same run.
//
//   kalman_vs_opencv [--frames N]
//
// The trajectory: the object turns 0.9 deg and moves 5 mm a frame (constant velocity on SE(3)),
// through a yaw of 180 deg where the Euler angles wrap; measurements carry 2 mm and 0.23 deg of
// noise per axis; frames 100-104 and 300-304 have no measurement (the tutorial's "too few
// inliers"). Printed: the RMS rotation and translation errors of the raw measurements and both
// filters over every frame from 20 on, over the dropped frames, and over the frames after the
// wrap; the median time per frame (one thread).
#include <posekit/core/random.hpp>
#include <posekit/core/se3.hpp>
#include <posekit/filter/kalman_se3.hpp>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/video/tracking.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

using namespace posekit;

namespace {

using Clock = std::chrono::steady_clock;

/// The tutorial's filter (its initKalmanFilter, fillMeasurements and updateKalmanFilter, with its
/// Euler-angle conversions: roll about x, pitch about y, yaw about z, R = Rz Ry Rx).
struct TutorialFilter {
  cv::KalmanFilter kf;
  cv::Mat measurement = cv::Mat::zeros(6, 1, CV_64F);

  TutorialFilter() {
    const double dt = 0.125;
    kf.init(18, 6, 0, CV_64F);
    cv::setIdentity(kf.processNoiseCov, cv::Scalar::all(1e-5));
    cv::setIdentity(kf.measurementNoiseCov, cv::Scalar::all(1e-4));
    cv::setIdentity(kf.errorCovPost, cv::Scalar::all(1));
    cv::setIdentity(kf.transitionMatrix);
    for (int block : {0, 9})
      for (int i = 0; i < 3; ++i) {
        kf.transitionMatrix.at<double>(block + i, block + 3 + i) = dt;
        kf.transitionMatrix.at<double>(block + 3 + i, block + 6 + i) = dt;
        kf.transitionMatrix.at<double>(block + i, block + 6 + i) = 0.5 * dt * dt;
      }
    kf.measurementMatrix = cv::Mat::zeros(6, 18, CV_64F);
    for (int i = 0; i < 3; ++i) {
      kf.measurementMatrix.at<double>(i, i) = 1;
      kf.measurementMatrix.at<double>(3 + i, 9 + i) = 1;
    }
  }

  static Vector3<double> euler(const Matrix3<double>& R) {
    // The tutorial's rot2euler (heading, attitude, bank as x, y, z): here the standard
    // z-y-x decomposition, R = Rz(yaw) Ry(pitch) Rx(roll).
    return Vector3<double>(std::atan2(R(2, 1), R(2, 2)), std::asin(std::clamp(-R(2, 0), -1.0, 1.0)),
                           std::atan2(R(1, 0), R(0, 0)));
  }
  static Matrix3<double> rotation(const Vector3<double>& e) {
    return (Eigen::AngleAxisd(e.z(), Vector3<double>::UnitZ()) * Eigen::AngleAxisd(e.y(), Vector3<double>::UnitY()) *
            Eigen::AngleAxisd(e.x(), Vector3<double>::UnitX()))
        .toRotationMatrix();
  }

  /// One frame: a new measurement when `measured` (else the previous one stays, as in the
  /// tutorial), predict and correct; the estimate.
  Isometry3<double> step(bool measured, const Isometry3<double>& Z) {
    if (measured) {
      const Vector3<double> e = euler(Z.linear());
      for (int i = 0; i < 3; ++i) {
        measurement.at<double>(i) = Z.translation()[i];
        measurement.at<double>(3 + i) = e[i];
      }
    }
    kf.predict();
    const cv::Mat x = kf.correct(measurement);
    Isometry3<double> T = Isometry3<double>::Identity();
    T.translation() = Vector3<double>(x.at<double>(0), x.at<double>(1), x.at<double>(2));
    T.linear() = rotation(Vector3<double>(x.at<double>(9), x.at<double>(10), x.at<double>(11)));
    return T;
  }
};

struct Errors {
  double rotation = 0, translation = 0;
  int n = 0;
  void add(const Isometry3<double>& T, const Isometry3<double>& G) {
    rotation += std::pow(Eigen::AngleAxisd(T.linear().transpose() * G.linear()).angle(), 2);
    translation += (T.translation() - G.translation()).squaredNorm();
    ++n;
  }
  double rms_deg() const { return n ? std::sqrt(rotation / n) * 180 / kPi : 0; }
  double rms_mm() const { return n ? std::sqrt(translation / n) * 1000 : 0; }
};

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(v.size() / 2), v.end());
  return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  cv::setNumThreads(1);
  int frames = 400;
  for (int i = 1; i + 1 < argc; i += 2)
    if (std::strcmp(argv[i], "--frames") == 0) frames = std::atoi(argv[i + 1]);
  if (frames < 40) {
    std::fprintf(stderr, "kalman_vs_opencv: --frames must be >= 40\n");
    return 2;
  }
  Random random(5);
  Vector6<double> v;  // per frame: 5 mm, 0.9 deg (mostly yaw)
  v << 0.003, -0.002, 0.0035, 0.002, 0.003, 0.015;
  Isometry3<double> G = Isometry3<double>::Identity();
  G.translation() = Vector3<double>(0.02, -0.01, 0.6);
  G.linear() =
      (Eigen::AngleAxisd(1.0, Vector3<double>::UnitZ()) * Eigen::AngleAxisd(0.2, Vector3<double>::UnitX())).toRotationMatrix();
  const double sigma_t = 0.002, sigma_r = 0.004;
  Matrix6<double> R = Matrix6<double>::Zero();
  R.diagonal() << Vector3<double>::Constant(sigma_t * sigma_t), Vector3<double>::Constant(sigma_r * sigma_r);

  struct Run {
    const char* name;
    Errors all, dropped, before, after;
    std::vector<double> us;
  };
  // posekit with its defaults (2 mm, 0.005 rad per frame^2 of acceleration: room for a hand's
  // manoeuvres), and with the process noise this trajectory has (none; 0.1 mm, 0.2 mrad allowed).
  filter::KalmanOptions<double> quiet;
  quiet.acceleration_sigma << Vector3<double>::Constant(1e-4), Vector3<double>::Constant(2e-4);
  filter::KalmanSE3<double> kf_default, kf_quiet(quiet);
  TutorialFilter tutorial;
  Run raw{"raw measurements (the last one when unmeasured)", {}, {}, {}, {}, {}};
  Run ours{"posekit KalmanSE3, default process noise", {}, {}, {}, {}, {}};
  Run ours_quiet{"posekit KalmanSE3, process noise 0.1 mm, 0.2 mrad", {}, {}, {}, {}, {}};
  Run theirs{"OpenCV tutorial (cv::KalmanFilter, Euler angles)", {}, {}, {}, {}, {}};
  bool wrapped = false;
  Isometry3<double> last_Z = G;
  const auto posekit_step = [&](filter::KalmanSE3<double>& kf, int k, bool measured, const Isometry3<double>& Z, Run& run) {
    const auto t0 = Clock::now();
    if (k == 0) {
      kf.reset(Z);
    } else {
      kf.predict();
      filter::KalmanUpdate<double> u;
      if (measured) kf.update(Z, R, u);
    }
    run.us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
    return kf.pose();
  };
  for (int k = 0; k < frames; ++k) {
    if (k > 0) G = se3::exp(v) * G;
    Vector6<double> n;
    for (int i = 0; i < 6; ++i) n[i] = random.normal() * (i < 3 ? sigma_t : sigma_r);
    const Isometry3<double> Z = se3::exp(n) * G;
    const bool measured = !((k >= 100 && k < 105) || (k >= 300 && k < 305));
    if (measured) last_Z = Z;
    const Isometry3<double> T_ours = posekit_step(kf_default, k, measured, Z, ours);
    const Isometry3<double> T_quiet = posekit_step(kf_quiet, k, measured, Z, ours_quiet);
    const auto t0 = Clock::now();
    const Isometry3<double> T_theirs = tutorial.step(measured, Z);
    theirs.us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());

    if (std::abs(TutorialFilter::euler(G.linear()).z()) > 3.0) wrapped = true;  // past +-172 deg of yaw
    if (k < 20) continue;
    for (auto [run, T] :
         {std::pair<Run*, Isometry3<double>>{&raw, last_Z}, {&ours, T_ours}, {&ours_quiet, T_quiet}, {&theirs, T_theirs}}) {
      run->all.add(T, G);
      if (!measured) run->dropped.add(T, G);
      (wrapped ? run->after : run->before).add(T, G);
    }
  }
  std::printf(
      "%d frames, 5 mm and 0.9 deg a frame, noise 2 mm and 0.23 deg per axis, frames 100-104 and 300-304 "
      "unmeasured; RMS errors from frame 20, rotation deg / translation mm\n\n",
      frames);
  std::printf("| | all frames | the 10 unmeasured | before the yaw wrap (%d) | after it (%d) | median time per frame |\n",
              raw.before.n, raw.after.n);
  std::printf("|---|---|---|---|---|---|\n");
  for (const Run* r : {&raw, &ours, &ours_quiet, &theirs}) {
    char us[32] = "-";
    if (!r->us.empty()) std::snprintf(us, sizeof us, "%.2f us", median(r->us));
    std::printf("| %s | %.3f / %.2f | %.3f / %.2f | %.3f / %.2f | %.3f / %.2f | %s |\n", r->name, r->all.rms_deg(),
                r->all.rms_mm(), r->dropped.rms_deg(), r->dropped.rms_mm(), r->before.rms_deg(), r->before.rms_mm(),
                r->after.rms_deg(), r->after.rms_mm(), us);
  }
  return 0;
}
