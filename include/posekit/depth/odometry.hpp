#pragma once
/// \file
/// `FrameToFrameTracker`: camera tracking with no model, KinectFusion's frame-to-frame ICP
/// odometry (Newcombe et al., ISMAR 2011, sec. 3.5 with the previous frame's maps as the
/// reference, as KinectFusion does before it has a model): each frame's live pyramid is aligned
/// to the previous frame's by the same coarse-to-fine projective ICP as DepthTracker, and the
/// camera pose T_camera_world accumulates (world = the camera of the first frame after reset).
///
///     depth::FrameToFrameTracker<camera::PinholeCamera<float>> odometry(camera);
///     depth::OdometryReport<float> report;
///     for (each frame) odometry.track(depth_metres, report);   // report.T_camera_world, report.state
///
/// The first frame after reset() only becomes the reference. A Lost frame leaves the pose and
/// the reference unchanged (the next frame is aligned to the same reference). Frame-to-frame
/// tracking drifts by construction: use DepthTracker when a model of the object exists.
/// Allocation-free after the first two frames.

#include <posekit/depth/tracker.hpp>
#include <posekit/track/frame_loop.hpp>

namespace posekit {
namespace depth {

template <typename Scalar>
struct OdometryReport {
  Status status = Status(StatusCode::EmptyInput, "no frame tracked");
  TrackingState state = TrackingState::Lost;
  Isometry3<Scalar> T_camera_world = Isometry3<Scalar>::Identity();  ///< after this frame
  int iterations = 0;
  std::size_t points = 0;  ///< valid reference points at level 0
  std::size_t inliers = 0;
  Scalar fitness = 0;                               ///< inliers / points
  Scalar rmse = 0;                                  ///< metres
  Scalar conditioning = 0;                          ///< smallest Jacobi-scaled eigenvalue of the information (0..6)
  bool reference_only = false;                      ///< the first frame after reset: nothing to align to yet
  track::Reason reason = track::Reason::NotSolved;  ///< why the state (track/gate.hpp)
};

template <typename Camera_, template <typename> class Metric_ = icp::Symmetric>
class FrameToFrameTracker {
 public:
  using Camera = Camera_;
  using Scalar = typename Camera::Scalar;
  using Options = TrackerOptions<Scalar>;  ///< roi_margin and the model-only fields are unused
  using Tracker = DepthTracker<Camera, Metric_>;
  using Icp = typename Tracker::Icp;
  static constexpr int kMaxLevels = Options::kMaxLevels;

  explicit FrameToFrameTracker(const Camera& camera, const Options& options = Options()) : options_(options) {
    status_ = validate(options_);
    for (int k = 0; k < 2 && status_; ++k) status_ = pyramids_[k].configure(camera, options_.pyramid);
    if (!status_) return;
    for (int l = 0; l < options_.pyramid.levels; ++l) {
      const Camera& c = pyramids_[0].camera(l);
      icps_.push_back(detail::make_level_icp<Icp>(c, options_, l));
      const std::size_t pixels = static_cast<std::size_t>(c.width()) * static_cast<std::size_t>(c.height());
      Level& L = levels_[static_cast<std::size_t>(l)];
      L.points.reserve(pixels);
      L.normals.reserve(pixels);
    }
  }

  const Status& status() const { return status_; }

  /// Restarts: the next frame becomes the reference, at T_camera_world (identity by default).
  Status reset(const Isometry3<Scalar>& T_camera_world = Isometry3<Scalar>::Identity()) {
    if (!status_) return status_;
    if (!T_camera_world.matrix().allFinite())
      return Status(StatusCode::NonFinite, "FrameToFrameTracker::reset: the pose is not finite");
    loop_.reset(T_camera_world);
    has_reference_ = false;
    return Status::ok();
  }

  const Isometry3<Scalar>& pose() const { return loop_.pose(); }

  /// One frame (metres; 0/NaN invalid; the camera's size). Ok when processed, whatever the
  /// state; a bad image returns its Status with the pose and the reference unchanged.
  Status track(const ImageView<const Scalar>& depth, OdometryReport<Scalar>& report) {
    report = OdometryReport<Scalar>{};
    report.T_camera_world = loop_.pose();
    if (!status_) return refuse(report, status_);
    const int next = 1 - reference_;
    if (Status s = pyramids_[next].compute(depth); !s) return refuse(report, s);
    if (!has_reference_) {
      reference_ = next;
      has_reference_ = true;
      loop_.motion().trust();  // the reference defines the world: the next frame's alignment is motion
      report.status = Status::ok();
      report.state = TrackingState::Tracking;
      report.reason = track::Reason::Confident;
      report.reference_only = true;
      return report.status;
    }
    const auto correct = [&](const Isometry3<Scalar>&, track::Correction<Scalar>& c) {
      align(next, c, report);
      return Status::ok();
    };
    const auto judge = [&](const track::Correction<Scalar>&, const Isometry3<Scalar>&) {
      // The step is the whole inter-frame motion, at the camera (there is no object to pivot on).
      track::Evidence<Scalar> evidence{true, report.fitness, report.rmse, report.conditioning};
      track::step_at(T_cur_ref_, Vector3<Scalar>::Zero(), evidence);
      return gate_.judge(evidence);
    };
    const auto learn = [&](TrackingState state, const Isometry3<Scalar>&) {
      if (state == TrackingState::Lost)
        loop_.motion().trust();  // the next frame starts from the reference's pose, still a tracked one
      else
        reference_ = next;  // this frame is the next one's reference
    };
    track::Verdict verdict;
    loop_.run(nullptr, verdict, correct, judge, learn);  // (the correction never refuses)
    report.state = verdict.state;
    report.reason = verdict.reason;
    report.T_camera_world = loop_.pose();
    return Status::ok();
  }

 private:
  /// The correction: frame `next` aligned to the reference coarse to fine from the predicted
  /// increment; c.T = T_cur_ref pose() when level 0 aligned.
  void align(int next, track::Correction<Scalar>& c, OdometryReport<Scalar>& report) {
    const LivePyramid<Camera>& ref = pyramids_[reference_];
    const LivePyramid<Camera>& cur = pyramids_[next];
    T_cur_ref_ = loop_.motion().motion();  // the predicted increment
    icp::Report<Scalar>& fine = icp_report_;
    for (int l = options_.pyramid.levels - 1; l >= 0; --l) {
      Level& L = levels_[static_cast<std::size_t>(l)];
      Icp& icp = icps_[static_cast<std::size_t>(l)];
      gather(ref, l, L, detail::source_pixels(icp));
      if (l == 0) report.points = L.points.size();
      if (L.points.size() < 6 || !icp.set_target(cur.cloud(l))) {
        if (l > 0) continue;
        report.status = Status(StatusCode::TooFewCorrespondences, "FrameToFrameTracker: too few valid depth pixels");
        return;
      }
      if (!detail::align_level(icp, L.points, L.normals, T_cur_ref_, fine, report.iterations)) {
        if (l > 0) continue;
        report.status = fine.status;
        return;
      }
    }
    report.status = Status::ok();
    report.inliers = fine.inliers;
    report.fitness = report.points ? Scalar(fine.inliers) / Scalar(report.points) : Scalar(0);
    report.rmse = fine.inlier_rmse;
    report.conditioning = fine.normalized_eigenvalues(0);
    c.solved = true;
    c.T = T_cur_ref_ * loop_.pose();
  }

  struct Level {
    std::vector<Vector3<Scalar>> points, normals;  ///< (their pixels are in the level ICP's reprojection gate)
  };

  static Status refuse(OdometryReport<Scalar>& report, const Status& s) {
    report.status = s;
    report.state = TrackingState::Lost;
    return s;
  }

  /// The reference's valid points (with a normal) of level l, with their pixels.
  static void gather(const LivePyramid<Camera>& ref, int l, Level& L, std::vector<std::int32_t>& pixels) {
    L.points.clear();
    L.normals.clear();
    pixels.clear();
    const Image<Vector3<Scalar>>& V = ref.vertices(l);
    const Image<Vector3<Scalar>>& N = ref.normals(l);
    for (int y = 0; y < V.height(); ++y)
      for (int x = 0; x < V.width(); ++x) {
        if (!all_finite(N(x, y))) continue;  // a valid normal implies a valid vertex
        L.points.push_back(V(x, y));
        L.normals.push_back(N(x, y));
        pixels.push_back(y * V.width() + x);
      }
  }

  Options options_;
  Status status_ = Status::ok();
  LivePyramid<Camera> pyramids_[2];
  int reference_ = 0;
  bool has_reference_ = false;
  std::array<Level, kMaxLevels> levels_{};
  std::vector<Icp> icps_;
  icp::Report<Scalar> icp_report_;
  track::FrameLoop<track::ConstantVelocity<Scalar>> loop_{
      track::ConstantVelocity<Scalar>(options_.motion)};         ///< T_camera_world and its velocity
  Isometry3<Scalar> T_cur_ref_ = Isometry3<Scalar>::Identity();  ///< this frame's increment from the reference
  track::ConfidenceGate<Scalar> gate_{options_.gate};            ///< (see-through is not checked: 0)
};

}  // namespace depth
}  // namespace posekit
