#pragma once
// --redetect of the tracking tools: keyframes learnt from the frames whose pose is trusted (the
// first frame's, and later Tracking frames at views at least min_keyframe_angle from every
// kept one), and, on a frame the tracker is unsure of or has lost, the object's pose from the
// frame's ORB features matched to them (pose::KeyframeDetector: ratio test, P3P RANSAC, LO),
// from which the tracker restarts. Also the frame-range flag that blanks frames, to test it.

#include "orb_features.hpp"

#include <posekit/core/so3.hpp>
#include <posekit/core/tracking_state.hpp>
#include <posekit/pose/keyframes.hpp>
#include <posekit/render/mesh.hpp>

#include <cstdio>
#include <string>
#include <vector>

namespace posekit_examples {

/// True when state a is more confident than b (Tracking > Uncertain > Lost).
inline bool better(posekit::TrackingState a, posekit::TrackingState b) { return static_cast<int>(a) < static_cast<int>(b); }

template <typename CameraModel>
class Redetector {
 public:
  using Scalar = typename CameraModel::Scalar;
  using Options = posekit::pose::KeyframeOptions<Scalar>;

  Redetector(const CameraModel& camera, const posekit::render::MeshView<Scalar>& mesh, const Options& options = Options())
      : orb_(1000), detector_(camera, options) {
    status_ = detector_.status();
    if (status_) status_ = detector_.set_model(mesh);
  }

  posekit::Status status() const { return status_; }
  std::size_t keyframes() const { return detector_.size(); }

  /// Adds keyframes read from a file (io/keyframes_io.hpp); the detector's Status of the first
  /// it refuses.
  template <typename Records>
  posekit::Status load(const Records& records) {
    if (!status_) return status_;
    for (const auto& r : records) {
      std::vector<posekit::Vector3<Scalar>> points(r.points.begin(), r.points.end());
      const posekit::Status s = detector_.add_keyframe_points(r.T_camera_object.template cast<Scalar>(), points.data(),
                                                              r.descriptors.data(), points.size());
      if (!s) return s;
    }
    return posekit::Status::ok();
  }
  const posekit::pose::KeyframeDetector<CameraModel, OrbDescriptor>& detector() const { return detector_; }

  /// True from a Lost frame until a detection confirms the tracker (or `probation` frames
  /// pass without a loss): its poses are not learnt meanwhile, and each frame is checked.
  bool suspect() const { return suspect_ > 0; }
  void confirm() { suspect_ = 0; }
  void observe(posekit::TrackingState state) {
    if (state == posekit::TrackingState::Lost)
      suspect_ = kProbation;
    else if (suspect_ > 0)
      --suspect_;
  }

  /// Learns the frame at a trusted pose when its view is new; true when a keyframe was added.
  bool learn(const posekit::Image<std::uint8_t>& grey, const posekit::Isometry3<Scalar>& T_camera_object) {
    if (!status_ || !detector_.wants_keyframe(T_camera_object)) return false;
    if (!orb_.detect(grey, pixels_, descriptors_)) return false;
    return bool(detector_.add_keyframe(T_camera_object, pixels_.data(), descriptors_.data(), pixels_.size()));
  }

  /// The object's pose in the frame, or the Status that says why there is none.
  posekit::pose::Redetection<Scalar> detect(const posekit::Image<std::uint8_t>& grey) {
    if (!status_) {
      posekit::pose::Redetection<Scalar> none;
      none.status = status_;
      return none;
    }
    orb_.detect(grey, pixels_, descriptors_);
    return detector_.detect(pixels_.data(), descriptors_.data(), pixels_.size());
  }

 private:
  OrbFeatures orb_;
  posekit::pose::KeyframeDetector<CameraModel, OrbDescriptor> detector_;
  static constexpr int kProbation = 15;  ///< frames
  posekit::Status status_;
  int suspect_ = 0;  ///< frames of probation left
  std::vector<posekit::Vector2<Scalar>> pixels_;
  std::vector<OrbDescriptor> descriptors_;
};

/// What the detector did on a frame (the CSV's `redetect` column).
enum class Redetect { off, none, failed, confirmed, rejected, reinitialised, started };

inline const char* to_string(Redetect r) {
  switch (r) {
    case Redetect::off: return "off";
    case Redetect::none: return "none";
    case Redetect::failed: return "failed";
    case Redetect::confirmed: return "confirmed";
    case Redetect::rejected: return "rejected";
    case Redetect::reinitialised: return "reinitialised";
    case Redetect::started: return "started";
  }
  return "?";
}

/// Tracks a frame. With a redetector (null: off), the detector runs on a frame the tracker is
/// not confident on (Uncertain or Lost) and on the frames after a loss until a detection
/// confirms the tracker (a tracker back from a loss can be confidently wrong). A detection
/// within 2 deg / 1 cm of a Tracking pose confirms it; another is tried: the tracker restarts
/// from it and keeps the result when it ends the frame no less confident (reinitialised), else
/// it is put back as it was (rejected). `found`: the detector's answer. A Tracking frame that
/// is not under suspicion is learnt when its view is new. The detector sees the grey image of its own
/// camera: T_tracker_detector takes its poses into the tracker's camera (the identity when both
/// are one camera). Any tracker with reset(T), track(frame, report) and a copy, whose report
/// has `state` and `T_camera_object`.
template <typename Tracker, typename Frame, typename Report, typename CameraModel>
posekit::Status track_with_redetection(Tracker& tracker, const Frame& frame, const posekit::Image<std::uint8_t>& grey,
                                       Redetector<CameraModel>* redetector, Report& report,
                                       posekit::pose::Redetection<typename CameraModel::Scalar>& found, Redetect& outcome,
                                       const posekit::Isometry3<typename CameraModel::Scalar>& T_tracker_detector =
                                           posekit::Isometry3<typename CameraModel::Scalar>::Identity()) {
  using Scalar = typename CameraModel::Scalar;
  posekit::Status s = tracker.track(frame, report);
  found = posekit::pose::Redetection<Scalar>();
  outcome = redetector ? Redetect::none : Redetect::off;
  if (!s || redetector == nullptr) return s;
  if (report.state != posekit::TrackingState::Tracking || redetector->suspect()) {
    found = redetector->detect(grey);
    outcome = Redetect::failed;
    if (found.status) {
      const posekit::Isometry3<Scalar> T_detected = T_tracker_detector * found.T_camera_object;
      const Scalar angle = posekit::so3::angular_distance(T_detected.linear(), report.T_camera_object.linear());
      const Scalar shift = (T_detected.translation() - report.T_camera_object.translation()).norm();
      if (report.state == posekit::TrackingState::Tracking && angle < Scalar(0.035) && shift < Scalar(0.01)) {
        redetector->confirm();
        outcome = Redetect::confirmed;
      } else {
        const Tracker before = tracker;
        const Report report_before = report;
        if (!tracker.reset(T_detected) || !tracker.track(frame, report) || better(report_before.state, report.state)) {
          tracker = before;
          report = report_before;
          outcome = Redetect::rejected;
        } else {
          redetector->confirm();
          outcome = Redetect::reinitialised;
        }
      }
    }
  }
  redetector->observe(report.state);
  if (report.state == posekit::TrackingState::Tracking && !redetector->suspect())
    redetector->learn(grey, T_tracker_detector.inverse() * report.T_camera_object);
  return s;
}

/// The message of a tool asked to --redetect in a build without ORB.
inline const char* no_orb_message() {
  return "--redetect needs ORB features from OpenCV, and this build has none: install Debian's libopencv-features2d-dev "
         "and build again";
}

}  // namespace posekit_examples
