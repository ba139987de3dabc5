// The depth tracker on real RGB-D data (../shared/data/visp_rbt_rgbd_sequence; each case says
// when the data is absent). Ground truth: the AprilTag board, approximate to 1-3 cm (SOURCE.md).
#include "rbt_sequence.hpp"

#include <catch2/catch.hpp>

#include <fstream>

namespace {
const std::string kRbt = std::string(POSEKIT_SHARED_DATA) + "/visp_rbt_rgbd_sequence";
bool have_rbt() {
  if (std::ifstream(kRbt + "/apriltag_data.json")) return true;
  WARN("skipped: " << kRbt << " is absent (the real-data tests need ../shared/data beside the repo)");
  return false;
}
}  // namespace

TEST_CASE("Depth tracking of the real cube: 99 frames, within ViSP's 3 cm / 10 deg at the 90th percentile", "[data][depth]") {
  if (!have_rbt()) return;
  const posekit_test::RbtRun run = posekit_test::run_rbt(kRbt, "cube");
  REQUIRE(run.error.empty());
  const double p90_mm = posekit_test::RbtRun::percentile(run.trans_m, 0.9) * 1000;
  const double p90_deg = posekit_test::RbtRun::percentile(run.rot_deg, 0.9);
  WARN("cube: 90th percentile " << p90_mm << " mm / " << p90_deg << " deg; Tracking " << run.tracking << ", Uncertain "
                                << run.uncertain << ", Lost " << run.lost);
  CHECK(run.lost == 0);
  CHECK(run.tracking >= 95);
  CHECK(p90_mm < 30.0);
  CHECK(p90_deg < 10.0);
}

TEST_CASE("Depth tracking never calls a wrong pose Tracking (real cube and dragon)", "[data][depth]") {
  if (!have_rbt()) return;
  // Known limit (docs/depth.md): with a looser normal gate (45 deg) the dragon turns ~30 deg in
  // place on 8 frames that are still called Tracking; depth alone barely tells that rotation.
  for (const char* object : {"cube", "dragon"}) {
    const posekit_test::RbtRun run = posekit_test::run_rbt(kRbt, object);
    REQUIRE(run.error.empty());
    WARN(object << ": Tracking " << run.tracking << ", Uncertain " << run.uncertain << ", Lost " << run.lost << "; median error "
                << posekit_test::RbtRun::percentile(run.trans_m, 0.5) * 1000 << " mm / "
                << posekit_test::RbtRun::percentile(run.rot_deg, 0.5) << " deg");
    for (std::size_t k = 0; k < run.tracked.size(); ++k) {
      if (!run.tracked[k]) continue;
      CAPTURE(object, k);
      CHECK(run.trans_init_m[k] < 0.05);  // the board's ground truth is good to 1-3 cm, the initial pose to ~2 cm
      CHECK(run.rot_init_deg[k] < 10.0);
    }
  }
}
