#pragma once
// The particle tracker's columns of the tracking tools' --csv files (filter/particle_tracker.hpp):
// the effective sample size, the evidence x and the confidence c at the estimate, the filter's
// own state and reason, and how many particles the local tracker refined.

#include <posekit/filter/particle_tracker.hpp>

#include <cstdio>
#include <string>

namespace posekit_examples {

/// The columns' names, each with a leading comma.
inline constexpr const char* kParticleColumns = ",ess,evidence,confidence,filter_state,filter_reason,refined";

/// A frame's cells, each with a leading comma.
template <typename Scalar>
std::string particle_cells(const posekit::filter::ParticleFrameReport<Scalar>& p) {
  char row[160];
  std::snprintf(row, sizeof row, ",%.1f,%.4f,%.4f,%s,%s,%zu", double(p.effective_sample_size), double(p.evidence),
                double(p.confidence), posekit::to_string(p.state), posekit::filter::to_string(p.reason), p.refined);
  return row;
}

}  // namespace posekit_examples
