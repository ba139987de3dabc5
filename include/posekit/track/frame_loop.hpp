#pragma once
/// \file
/// `FrameLoop<Motion>`: the frame loop of every posekit tracker, written once. Each frame:
///
/// 1. T_pred: the caller's prior, else the motion model's prediction (normalised);
/// 2. the tracker's correction from T_pred: `Status correct(const Isometry3<Scalar>& T_pred,
///    Correction<Scalar>& c)`, which sets c.solved, c.T (the corrected pose) and optionally
///    c.information. A Status that is not Ok refuses the frame: nothing below runs and the
///    motion model is unchanged (a bad image, a model out of view before any solve);
/// 3. the verdict: `Verdict judge(const Correction<Scalar>&, const Isometry3<Scalar>& T_pred)`,
///    a ConfidenceGate (track/gate.hpp) on the correction's evidence;
/// 4. Lost: the motion model loses the frame (the next starts from the last good pose); else
///    it accepts the normalised c.T, with c.information when it takes one (track/motion.hpp);
/// 5. `void learn(TrackingState, const Isometry3<Scalar>& pose)`: what the tracker keeps from a
///    judged frame (appearance, keyframes, the odometry's reference), at the motion model's pose.
///
/// The trackers differ in what they pass for steps 2, 3 and 5 (their correction, the evidence
/// their gate judges, what they learn): `Tracker<Motion, Modalities...>` (track/tracker.hpp)
/// solves its modalities jointly; `depth::DepthTracker` aligns its pyramid coarse to fine by
/// ICP; `edge::EdgeTracker` runs its coarse-to-fine passes; `depth::FrameToFrameTracker`
/// aligns the frame to the last one. Nothing here allocates.

#include <posekit/core/se3.hpp>
#include <posekit/core/status.hpp>
#include <posekit/core/tracking_state.hpp>
#include <posekit/core/types.hpp>
#include <posekit/track/gate.hpp>
#include <posekit/track/motion.hpp>

#include <type_traits>
#include <utility>

namespace posekit::track {

/// What a tracker's correction step gives the frame loop.
template <typename Scalar>
struct Correction {
  bool solved = false;                                  ///< a pose to judge (else the frame is Lost)
  Isometry3<Scalar> T = Isometry3<Scalar>::Identity();  ///< the corrected pose, when solved
  /// The solve's information about T (left increments at the camera's origin, translation
  /// first), for a motion model that takes one; nullptr: none.
  const Matrix6<Scalar>* information = nullptr;
};

template <typename Motion>
class FrameLoop {
  static_assert(is_motion_model_v<Motion>,
                "posekit::track::FrameLoop: Motion must meet the motion-model contract (track/motion.hpp)");

 public:
  using Scalar = typename Motion::Scalar;

  explicit FrameLoop(const Motion& motion = Motion()) : motion_(motion) {}

  /// A new start at T (the tracker has checked it), no motion known.
  void reset(const Isometry3<Scalar>& T) { motion_.reset(T); }

  Motion& motion() { return motion_; }
  const Motion& motion() const { return motion_; }
  /// The last good pose.
  const Isometry3<Scalar>& pose() const { return motion_.pose(); }

  /// One frame (steps 1-5 above); `verdict` is the frame's state and reason. Returns Ok when
  /// the frame was judged, else the correction's refusal (motion model and verdict unchanged).
  template <typename Correct, typename Judge, typename Learn>
  Status run(const Isometry3<Scalar>* prior, Verdict& verdict, Correct&& correct, Judge&& judge, Learn&& learn) {
    constexpr bool corrects = std::is_invocable_r_v<Status, Correct&, const Isometry3<Scalar>&, Correction<Scalar>&>;
    constexpr bool judges = std::is_invocable_r_v<Verdict, Judge&, const Correction<Scalar>&, const Isometry3<Scalar>&>;
    constexpr bool learns = std::is_invocable_v<Learn&, TrackingState, const Isometry3<Scalar>&>;
    static_assert(corrects,
                  "posekit::track::FrameLoop::run: the correction must be `Status(const Isometry3<Scalar>& T_pred, "
                  "Correction<Scalar>&)`");
    static_assert(judges,
                  "posekit::track::FrameLoop::run: the judge must be `Verdict(const Correction<Scalar>&, const "
                  "Isometry3<Scalar>& T_pred)`");
    static_assert(learns, "posekit::track::FrameLoop::run: learn must be `void(TrackingState, const Isometry3<Scalar>& pose)`");
    if constexpr (corrects && judges && learns) {
      const Isometry3<Scalar> T_pred = se3::normalized(prior ? *prior : motion_.predict());
      Correction<Scalar> c;
      c.T = T_pred;
      if (Status s = correct(T_pred, c); !s) return s;
      verdict = c.solved ? judge(std::as_const(c), T_pred) : Verdict{TrackingState::Lost, Reason::NotSolved};
      if (verdict.state == TrackingState::Lost)
        motion_.lose();
      else
        accept(c);
      learn(verdict.state, motion_.pose());
    }
    return Status::ok();
  }

 private:
  void accept(const Correction<Scalar>& c) {
    if constexpr (accepts_information_v<Motion>) {
      if (c.information != nullptr) {
        motion_.accept(se3::normalized(c.T), *c.information);
        return;
      }
    }
    motion_.accept(se3::normalized(c.T));
  }

  Motion motion_;
};

}  // namespace posekit::track
