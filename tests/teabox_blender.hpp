#pragma once
// The rendered tea box of ../shared/data/visp_teabox_blender as the data tests read it: the
// model, the cameras, per-frame ground truth, and the frames (grey colour image, depth in metres).
#include "../examples/io/cao_io.hpp"
#include "../examples/io/rgbd_io.hpp"

#include <posekit/camera/camera.hpp>
#include <posekit/track/tracker.hpp>

#include <catch2/catch.hpp>

#include <fstream>
#include <string>

namespace posekit_test {

/// The centre of a mesh's bounding box (the trackers' pivot).
template <typename S>
posekit::Vector3<S> box_centre(const posekit::render::Mesh<S>& mesh) {
  posekit::Vector3<S> lo = mesh.vertices.front(), hi = lo;
  for (const auto& v : mesh.vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  return (lo + hi) / S(2);
}

/// The rendered tea box (SOURCE.md). Two corrections, both measured against its exact ground
/// truth: Blender puts the optical axis through the image's centre, which is pixel (319.5,
/// 239.5) with pixel centres at integers (the .xml files say 320, 240: with them every tracker
/// is 0.3 mm off sideways); the depth PNGs hold d = 0.85877 z + 0.06241 (z metres, d = raw x
/// 0.1 mm; over all 49 frames' interior face pixels), a limited-range map of the original
/// values (0.85882 z + 0.06275 nominally), so metres = 0.000116446 raw - 0.072674.
struct TeaboxBlender {
  using S = float;
  using Pose = posekit::Isometry3<double>;
  using Pinhole = posekit::camera::PinholeCamera<S>;
  std::string dir = std::string(POSEKIT_SHARED_DATA) + "/visp_teabox_blender";
  posekit::render::Mesh<S> mesh;
  Pose T_depth_color, T0;
  Pinhole color{posekit::camera::Pinhole<S>(700, 700, S(319.5), S(239.5), 640, 480)};
  Pinhole depth_camera{posekit::camera::Pinhole<S>(600, 600, S(319.5), S(239.5), 640, 480)};
  posekit::Image<S> depth;
  posekit::Image<std::uint8_t> grey;

  bool load() {
    if (!std::ifstream(dir + "/model/teabox/teabox.cao")) {
      WARN("skipped: " << dir << " is absent (the real-data tests need ../shared/data beside the repo)");
      return false;
    }
    std::string error;
    REQUIRE(posekit_examples::read_cao(dir + "/model/teabox/teabox.cao", mesh, error));
    REQUIRE(posekit_examples::parse_pose(dir + "/depth_M_color.txt", T_depth_color, error));
    T0 = truth(1);
    return true;
  }
  Pose truth(int k) const {
    Pose G;
    std::string error;
    REQUIRE(posekit_examples::parse_pose(posekit_examples::format_frame(dir + "/ground-truth/Camera_L_%04d.txt", k), G, error));
    return G;
  }
  posekit::track::RgbdFrame<S> frame(int k) {
    std::string error;
    REQUIRE(posekit_examples::read_depth(posekit_examples::format_frame(dir + "/depth_png/depth_%04d.png", k), 0.000116446f,
                                         depth, error, -0.072674f));
    REQUIRE(posekit_examples::read_grey(posekit_examples::format_frame(dir + "/color/%04d_L.jpg", k), grey, error));
    posekit::track::RgbdFrame<S> f;
    f.grey = posekit::ImageView<const std::uint8_t>(grey.view());
    f.depth = posekit::ImageView<const S>(depth.view());
    return f;
  }
};

}  // namespace posekit_test
