#pragma once
/// \file
/// The confidence gate: what a frame's solve says about itself (`Evidence`) turned into a
/// `TrackingState` and the reason for it (`Verdict`), by thresholds (`GateOptions`).
///
/// Lost, in this order of reasons, when
///   - the solve gave no usable pose (NotSolved),
///   - the frame's step is not believable: its rotation or translation exceeds
///     max_step_rotation (rad) / max_step_translation (model units) (StepTooLarge),
///   - more than max_see_through_uncertain of the checked points were seen through (SeenThrough),
///   - the fitness is below min_fitness_uncertain (LowFitness);
/// else Tracking when every one of
///   fitness >= min_fitness_tracking, residual <= max_residual_tracking,
///   conditioning >= min_conditioning, see_through <= max_see_through
/// holds, and Uncertain (with the first that failed as its reason) when one does not.
///
/// What the numbers are is the tracker's to say (docs/track.md): the fitness is a matched
/// fraction in [0, 1], the residual an RMS in the modality's unit (pixels, metres), the
/// conditioning the smallest Jacobi-scaled eigenvalue of the information (0..6), the see-through
/// fraction that of the free-space check. `step_at` measures a step the way the trackers do.

#include <posekit/core/so3.hpp>
#include <posekit/core/status.hpp>
#include <posekit/core/tracking_state.hpp>
#include <posekit/core/types.hpp>

#include <limits>

namespace posekit::track {

/// Why a frame got its state (Confident for Tracking).
enum class Reason { Confident, NotSolved, StepTooLarge, SeenThrough, LowFitness, HighResidual, IllConditioned };

constexpr const char* to_string(Reason r) noexcept {
  switch (r) {
    case Reason::Confident: return "confident";
    case Reason::NotSolved: return "not solved";
    case Reason::StepTooLarge: return "step too large";
    case Reason::SeenThrough: return "seen through";
    case Reason::LowFitness: return "low fitness";
    case Reason::HighResidual: return "high residual";
    case Reason::IllConditioned: return "ill-conditioned";
  }
  return "unknown";
}

/// A frame's evidence about its own pose. Fields a tracker does not measure keep values that
/// pass every check (conditioning 0 passes min_conditioning = 0, see-through 0 passes any bound).
template <typename Scalar>
struct Evidence {
  bool solved = false;          ///< the solve returned a usable pose
  Scalar fitness = 0;           ///< matched fraction, [0, 1]
  Scalar residual = 0;          ///< RMS of the matched residuals, the modality's unit
  Scalar conditioning = 0;      ///< smallest Jacobi-scaled eigenvalue of the information (0..6)
  Scalar see_through = 0;       ///< fraction of checked points the sensor saw through
  Scalar step_rotation = 0;     ///< the frame's step, radians
  Scalar step_translation = 0;  ///< and model units (see step_at)
};

template <typename Scalar>
struct GateOptions {
  Scalar min_fitness_tracking = Scalar(0.5);                               ///< Tracking needs fitness >= this ...
  Scalar max_residual_tracking = std::numeric_limits<Scalar>::infinity();  ///< ... residual <= this ...
  Scalar min_conditioning = Scalar(0);                                     ///< ... conditioning >= this (0: unchecked) ...
  Scalar max_see_through = Scalar(1);                                      ///< ... and see-through <= this (1: unchecked)
  Scalar min_fitness_uncertain = Scalar(0.25);                             ///< below: Lost
  Scalar max_see_through_uncertain = Scalar(1);                            ///< above: Lost (1: unchecked)
  Scalar max_step_rotation = Scalar(0.35);                                 ///< radians: a larger step is not believed: Lost
  Scalar max_step_translation = Scalar(0.08);                              ///< model units: likewise
};

/// InvalidArgument naming the field for thresholds that contradict each other.
template <typename Scalar>
Status validate(const GateOptions<Scalar>& o) {
  if (!(o.min_fitness_uncertain >= 0) || !(o.min_fitness_tracking >= o.min_fitness_uncertain))
    return Status(StatusCode::InvalidArgument, "GateOptions: need 0 <= min_fitness_uncertain <= min_fitness_tracking");
  if (!(o.max_residual_tracking > 0) || !(o.min_conditioning >= 0))
    return Status(StatusCode::InvalidArgument, "GateOptions: need max_residual_tracking > 0 and min_conditioning >= 0");
  if (!(o.max_see_through >= 0) || !(o.max_see_through_uncertain >= o.max_see_through))
    return Status(StatusCode::InvalidArgument, "GateOptions: need 0 <= max_see_through <= max_see_through_uncertain");
  if (!(o.max_step_rotation > 0) || !(o.max_step_translation > 0))
    return Status(StatusCode::InvalidArgument, "GateOptions: max_step_rotation and max_step_translation must be > 0");
  return Status::ok();
}

struct Verdict {
  TrackingState state = TrackingState::Lost;
  Reason reason = Reason::NotSolved;
};

/// The gate of the file comment. A value type: copy it, change its options, judge.
template <typename Scalar_>
class ConfidenceGate {
 public:
  using Scalar = Scalar_;
  using Options = GateOptions<Scalar>;

  explicit ConfidenceGate(const Options& options = Options()) : options_(options) {}
  const Options& options() const { return options_; }

  Verdict judge(const Evidence<Scalar>& e) const {
    const Options& o = options_;
    if (!e.solved) return {TrackingState::Lost, Reason::NotSolved};
    // (Negated comparisons: a NaN step or fitness fails its check.)
    if (!(e.step_rotation <= o.max_step_rotation) || !(e.step_translation <= o.max_step_translation))
      return {TrackingState::Lost, Reason::StepTooLarge};
    if (!(e.see_through <= o.max_see_through_uncertain)) return {TrackingState::Lost, Reason::SeenThrough};
    if (!(e.fitness >= o.min_fitness_uncertain)) return {TrackingState::Lost, Reason::LowFitness};
    if (!(e.fitness >= o.min_fitness_tracking)) return {TrackingState::Uncertain, Reason::LowFitness};
    if (!(e.residual <= o.max_residual_tracking)) return {TrackingState::Uncertain, Reason::HighResidual};
    if (!(e.conditioning >= o.min_conditioning)) return {TrackingState::Uncertain, Reason::IllConditioned};
    if (!(e.see_through <= o.max_see_through)) return {TrackingState::Uncertain, Reason::SeenThrough};
    return {TrackingState::Tracking, Reason::Confident};
  }

 private:
  Options options_;
};

/// The size of a step S (a left increment in the camera frame): its rotation angle (rad) and
/// how far it moves the point p (camera frame), |S p - p|. The object trackers measure the
/// correction of their prediction at the object's origin (a turn about the object is then no
/// translation); odometry measures the whole inter-frame motion at the camera (p = 0).
template <typename Scalar>
void step_at(const Isometry3<Scalar>& S, const typename Isometry3<Scalar>::VectorType& p, Evidence<Scalar>& e) {
  e.step_rotation = so3::angle(so3::log(Matrix3<Scalar>(S.linear())));
  e.step_translation = (S * p - p).norm();
}

}  // namespace posekit::track
