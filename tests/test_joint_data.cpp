// The joint RGB-D tracker (edges of the colour camera + dense depth of a separate depth camera,
// track/tracker.hpp) on ../shared/data/visp_teabox_blender (exact ground truth) and
// visp_castel_rgbd (ViSP's frame-20 estimate); each case says when the data is absent.
#include "support.hpp"
#include "teabox_blender.hpp"

#include "../examples/io/cao_io.hpp"
#include "../examples/io/rgbd_io.hpp"

#include <posekit/depth/dense.hpp>
#include <posekit/edge/modality.hpp>
#include <posekit/track/tracker.hpp>

#include <catch2/catch.hpp>

#include <algorithm>
#include <fstream>
#include <vector>

namespace {
using posekit_test::percentile;
using S = float;
using Pose = posekit::Isometry3<double>;
using Pinhole = posekit::camera::PinholeCamera<S>;
using Motion = posekit::track::ConstantVelocity<S>;

double rotation_deg(const Pose& A, const Pose& B) {
  return posekit::so3::angle(posekit::so3::log(Eigen::Matrix3d(A.linear() * B.linear().transpose()))) * 180 / posekit::kPi;
}

struct Run {
  std::vector<double> deg, mm;
  int tracking = 0;
};

template <typename Tracker>
Run track_teabox(posekit_test::TeaboxBlender& box, Tracker& tracker, int last) {
  REQUIRE(tracker.set_pivot(posekit_test::box_centre(box.mesh)));
  REQUIRE(tracker.reset(box.T0.cast<S>()));
  typename Tracker::Report report;
  Run run;
  for (int k = 1; k <= last; ++k) {
    REQUIRE(tracker.track(box.frame(k), report));
    run.tracking += report.state == posekit::TrackingState::Tracking;
    const Pose T = report.T_camera_object.template cast<double>(), G = box.truth(k);
    run.deg.push_back(rotation_deg(T, G));
    run.mm.push_back((T.translation() - G.translation()).norm() * 1000);
  }
  return run;
}
}  // namespace

TEST_CASE("Joint edges + depth on the rendered tea box: every frame Tracking, p90 within 0.1 deg / 0.2 mm of the truth",
          "[data][joint]") {
  posekit_test::TeaboxBlender box;
  if (!box.load()) return;
  using Edges = posekit::edge::EdgeModality<Pinhole>;
  using Depth = posekit::depth::DenseDepth<Pinhole>;
  Edges edges(box.color);
  Depth depth(box.depth_camera, box.T_depth_color.cast<S>());
  REQUIRE(edges.set_model(box.mesh.view()));
  REQUIRE(depth.set_model(box.mesh.view()));
  const int last = posekit_test::full_or_instrumented(49, 6);
  posekit::track::Tracker<Motion, Edges, Depth> joint(std::make_tuple(edges, depth));
  const Run j = track_teabox(box, joint, last);
  posekit::track::Tracker<Motion, Edges> edges_alone(std::make_tuple(edges));
  const Run e = track_teabox(box, edges_alone, last);
  WARN("rendered tea box, " << last << " frames: joint rotation median " << percentile(j.deg, 0.5) << " / p90 "
                            << percentile(j.deg, 0.9) << " deg, translation " << percentile(j.mm, 0.5) << " / "
                            << percentile(j.mm, 0.9) << " mm, Tracking " << j.tracking << "; edges alone "
                            << percentile(e.deg, 0.5) << " / " << percentile(e.deg, 0.9) << " deg, " << percentile(e.mm, 0.5)
                            << " / " << percentile(e.mm, 0.9) << " mm");
  CHECK(j.tracking == last);
  CHECK(percentile(j.deg, 0.9) < 0.1);
  CHECK(percentile(j.mm, 0.9) < 0.2);
  // The joint solve is better than the edges alone in both.
  CHECK(percentile(j.deg, 0.9) < percentile(e.deg, 0.9));
  CHECK(percentile(j.mm, 0.9) < percentile(e.mm, 0.9));
}
