#pragma once
/// \file
/// Motion models: the pose a tracker starts each frame from, and what the frame's result says
/// about the motion. Poses are T_camera_object (or T_camera_world for odometry); a motion is a
/// left increment in the camera frame, M = T_k T_{k-1}^-1, so T_k = M T_{k-1}.
///
/// The contract a motion model meets (`track::is_motion_model_v<M>` checks it):
///
///     using Scalar = ...;
///     void reset(const Isometry3<Scalar>& T);    // a new start at T, no motion known
///     Isometry3<Scalar> motion() const;          // the predicted increment of this frame
///     Isometry3<Scalar> predict() const;         // motion() pose(): the frame's start
///     void accept(const Isometry3<Scalar>& T);   // the frame's corrected pose (Tracking or Uncertain)
///     void lose();                               // the frame gave no pose: keep the last, forget the motion
///     const Isometry3<Scalar>& pose() const;     // the last good pose
///     // optional: void accept(const Isometry3<Scalar>& T, const Matrix6<Scalar>& information);
///     //   the pose with the solve's information about it (left increments at the camera's
///     //   origin, translation first; its inverse approximates the pose's covariance), taken
///     //   instead of accept(T) when present

#include <posekit/core/se3.hpp>
#include <posekit/core/traits.hpp>
#include <posekit/core/types.hpp>

#include <type_traits>
#include <utility>

namespace posekit::track {

/// Constant velocity (or none): the next increment is the last one, M_{k+1} = T_k T_{k-1}^-1.
/// The first pose accepted after reset() corrects the start (a hand-made or detected pose), so
/// it is not taken as motion; a lost frame zeroes the velocity, so the next frame retries from
/// the last good pose.
template <typename Scalar_>
class ConstantVelocity {
 public:
  using Scalar = Scalar_;
  struct Options {
    bool enabled = true;  ///< predict with the last increment (else from the last pose)
  };

  explicit ConstantVelocity(const Options& options = Options()) : options_(options) {}

  /// A new start at T (normalised), no motion known.
  void reset(const Isometry3<Scalar>& T) {
    pose_ = se3::normalized(T);
    velocity_ = Isometry3<Scalar>::Identity();
    tracked_ = false;
  }

  /// Takes the current pose as a tracked one, so the next accept() is motion (odometry: its
  /// reference frame defines the world, it is not an estimate to correct).
  void trust() { tracked_ = true; }

  Isometry3<Scalar> motion() const { return options_.enabled ? velocity_ : Isometry3<Scalar>::Identity(); }
  Isometry3<Scalar> predict() const { return options_.enabled ? Isometry3<Scalar>(velocity_ * pose_) : pose_; }

  /// The frame's corrected pose T (a rigid transform: the trackers pass it normalised).
  void accept(const Isometry3<Scalar>& T) {
    velocity_ = tracked_ ? se3::normalized(Isometry3<Scalar>(T * pose_.inverse())) : Isometry3<Scalar>::Identity();
    tracked_ = true;
    pose_ = T;
  }

  void lose() {
    velocity_ = Isometry3<Scalar>::Identity();
    tracked_ = false;
  }

  const Isometry3<Scalar>& pose() const { return pose_; }
  /// The pose came from a tracked frame (not from reset() or before a lost frame).
  bool tracked() const { return tracked_; }
  const Options& options() const { return options_; }

 private:
  Options options_;
  Isometry3<Scalar> pose_ = Isometry3<Scalar>::Identity();
  Isometry3<Scalar> velocity_ = Isometry3<Scalar>::Identity();
  bool tracked_ = false;
};

namespace detail {
template <typename M, typename = void>
struct IsMotionModel : std::false_type {};
template <typename M>
struct IsMotionModel<
    M, std::void_t<typename M::Scalar, decltype(std::declval<M&>().reset(std::declval<const Isometry3<typename M::Scalar>&>())),
                   decltype(std::declval<M&>().accept(std::declval<const Isometry3<typename M::Scalar>&>())),
                   decltype(std::declval<M&>().lose())>>
    : std::bool_constant<std::is_convertible_v<decltype(std::declval<const M&>().predict()), Isometry3<typename M::Scalar>> &&
                         std::is_convertible_v<decltype(std::declval<const M&>().motion()), Isometry3<typename M::Scalar>> &&
                         std::is_convertible_v<decltype(std::declval<const M&>().pose()), const Isometry3<typename M::Scalar>&>> {
};
}  // namespace detail

/// True when M meets the motion-model contract above.
template <typename M>
inline constexpr bool is_motion_model_v = detail::IsMotionModel<M>::value;

namespace detail {
template <typename M>
using accept_information_op = decltype(std::declval<M&>().accept(std::declval<const Isometry3<typename M::Scalar>&>(),
                                                                 std::declval<const Matrix6<typename M::Scalar>&>()));
}  // namespace detail

/// True when M also takes the frame's information with its pose (the optional
/// `accept(T, information)` of the contract).
template <typename M>
inline constexpr bool accepts_information_v = traits::is_detected_v<detail::accept_information_op, M>;

}  // namespace posekit::track
