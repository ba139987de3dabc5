#pragma once
/// \file
/// `TrackingState`: what every posekit tracker (depth/, edge/) says about its latest frame.
///
/// - Tracking: the pose is trusted (enough of the model matched, residuals at noise level);
/// - Uncertain: the pose was updated but the evidence is weak (partial occlusion, blur);
/// - Lost: the frame did not support a pose; the tracker keeps its last good pose and says so.

namespace posekit {

enum class TrackingState { Tracking, Uncertain, Lost };

constexpr const char* to_string(TrackingState s) noexcept {
  switch (s) {
    case TrackingState::Tracking: return "Tracking";
    case TrackingState::Uncertain: return "Uncertain";
    case TrackingState::Lost: return "Lost";
  }
  return "Unknown";
}

}  // namespace posekit
