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
#include <string>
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

// The castle: real frames, a separate distorted depth camera (inverse Brown-Conrady), no ground
// truth but ViSP's edge + depth estimate of frame 20 (SOURCE.md). The edge and depth cues
// disagree by degrees there; how they are weighed decides where the joint pose lies.
TEST_CASE("Joint edges + depth on the real castle: every frame Tracking, in ViSP's units frame 20 near ViSP's estimate",
          "[data][joint][castle]") {
  const std::string dir = std::string(POSEKIT_SHARED_DATA) + "/visp_castel_rgbd";
  if (!std::ifstream(dir + "/chateau.cao")) {
    WARN("skipped: " << dir << " is absent (the real-data tests need ../shared/data beside the repo)");
    return;
  }
  using DepthCamera = posekit::camera::InverseBrownConradyCamera<S>;
  using Edges = posekit::edge::EdgeModality<Pinhole>;
  using Depth = posekit::depth::DenseDepth<DepthCamera>;
  posekit::render::Mesh<S> mesh;
  std::string error;
  REQUIRE(posekit_examples::read_cao(dir + "/chateau.cao", mesh, error));
  Pose T0, T_depth_color, T_ref;
  REQUIRE(posekit_examples::parse_pose(dir + "/chateau.0.pos", T0, error));
  REQUIRE(posekit_examples::parse_pose(dir + "/depth_M_color.txt", T_depth_color, error));
  REQUIRE(posekit_examples::parse_pose("0.07734634051 0.08993639906 0.342344402 -2.708409543 0.0669276477 -0.3798958303", T_ref,
                                       error));
  // chateau.xml and chateau_depth.xml: the cameras, and the dense depth's 4-pixel grid.
  const posekit::camera::Pinhole<S> colour(615.1674804688f, 615.1675415039f, 312.1889953613f, 243.4373779297f, 640, 480);
  const DepthCamera depth_camera(
      posekit::camera::Pinhole<S>(476.0536193848f, 476.0534973145f, 311.4845581055f, 246.2832336426f, 640, 480),
      posekit::camera::InverseBrownConrady<S>(0.165056542f, -0.0508309528f, 0.00435937941f, 0.00541406544f, 0.250085592f));
  const int last = posekit_test::full_or_instrumented(20, 3);
  posekit::Image<std::uint8_t> grey;
  posekit::Image<S> depth;
  struct Result {
    int tracking = 0;
    double deg = 0, mm = 0;  // at the last frame, from ViSP's frame-20 estimate
  };
  const auto run = [&](bool visp_units) {
    posekit::edge::EdgeModalityOptions<S> edge_options;
    posekit::depth::DenseDepthOptions<S> depth_options;
    depth_options.step = 4;
    if (visp_units) {
      edge_options.noise = 1;
      depth_options.noise = 1 / colour.fx;
    }
    Edges edges(Pinhole(colour), edge_options);
    Depth dense(depth_camera, T_depth_color.cast<S>(), depth_options);
    REQUIRE(edges.set_model(mesh.view()));
    REQUIRE(dense.set_model(mesh.view()));
    posekit::track::Tracker<Motion, Edges, Depth> joint(std::make_tuple(edges, dense));
    REQUIRE(joint.set_pivot(posekit_test::box_centre(mesh)));
    REQUIRE(joint.reset(T0.cast<S>()));
    decltype(joint)::Report report;
    Result r;
    for (int k = 0; k <= last; ++k) {
      REQUIRE(posekit_examples::read_grey(posekit_examples::format_frame(dir + "/images/image_%04d.png", k), grey, error));
      REQUIRE(posekit_examples::read_depth(posekit_examples::format_frame(dir + "/depth/depth_image_%04d.png", k),
                                           0.000124986647f, depth, error));
      posekit::track::RgbdFrame<S> frame;
      frame.grey = posekit::ImageView<const std::uint8_t>(grey.view());
      frame.depth = posekit::ImageView<const S>(depth.view());
      REQUIRE(joint.track(frame, report));
      r.tracking += report.state == posekit::TrackingState::Tracking;
    }
    const Pose T = report.T_camera_object.template cast<double>();
    r.deg = rotation_deg(T, T_ref);
    r.mm = (T.translation() - T_ref.translation()).norm() * 1000;
    return r;
  };
  const Result units = run(true), scales = run(false);
  WARN("castle frame " << last << " against ViSP's frame-20 estimate: in ViSP's units " << units.deg << " deg, " << units.mm
                       << " mm; by the robust scales " << scales.deg << " deg, " << scales.mm << " mm");
  CHECK(units.tracking == last + 1);
  CHECK(scales.tracking == last + 1);
  if (posekit_test::kSanitized) return;  // the comparison is of frame 20
  // Measured 1.99 deg / 4.49 mm in ViSP's units, 2.58 deg / 5.90 mm by the robust scales (where
  // the depth's 3 000 samples outweigh the edges' 480 control points, whose scale grows to 4 px).
  // ViSP's own edge + depth with a 2-pixel depth grid ends 1.49 deg / 3.9 mm from this estimate.
  CHECK(units.deg < 2.1);
  CHECK(units.mm < 5.0);
  CHECK(units.deg < scales.deg - 0.4);
}
