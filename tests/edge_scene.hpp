#pragma once
// The synthetic edge-tracking scene shared by tests/test_edge.cpp and bench/edge_basin.cpp:
// the bracket (concave, multi-part, with a round boss) at 45 cm over a checkered background,
// optionally with distractor lines and an occluding bar, and the basin study on it (many
// perturbed starts, each tracked on the same frame). No Catch2 here: the callers check.
#include "support.hpp"

#include <posekit/edge/synthetic.hpp>
#include <posekit/edge/tracker.hpp>
#include <posekit/render/mesh.hpp>

#include <cstdint>
#include <random>
#include <vector>

namespace posekit_test {

template <typename S>
posekit::camera::Pinhole<S> edge_camera() {
  return posekit::camera::Pinhole<S>(S(600), S(600), S(319.5), S(239.5), 640, 480);
}

template <typename S>
posekit::Isometry3<S> look_pose(const posekit::Vector3<S>& rotation_vector, const posekit::Vector3<S>& t) {
  posekit::Isometry3<S> T = posekit::Isometry3<S>::Identity();
  T.linear() = posekit::so3::exp(rotation_vector);
  T.translation() = t;
  return T;
}

template <typename S>
double rotation_error_deg(const posekit::Isometry3<S>& A, const posekit::Isometry3<S>& B) {
  return static_cast<double>(posekit::so3::angle(posekit::so3::log(posekit::Matrix3<S>(A.linear() * B.linear().transpose())))) *
         180.0 / 3.14159265358979;
}
template <typename S>
double translation_error_mm(const posekit::Isometry3<S>& A, const posekit::Isometry3<S>& B) {
  return static_cast<double>((A.translation() - B.translation()).norm()) * 1000.0;
}

/// The bracket over a checkered background, noise 2 grey levels; render() draws `frame`.
template <typename S>
struct EdgeScene {
  using Scalar = S;
  posekit::camera::Pinhole<S> camera = edge_camera<S>();
  posekit::render::Mesh<S> mesh = posekit::render::make_bracket<S>();
  posekit::Isometry3<S> T_true =
      look_pose<S>(posekit::Vector3<S>(S(-2.2), S(0.5), S(0.3)), posekit::Vector3<S>(S(0.005), S(0.01), S(0.45)));
  posekit::edge::SceneOptions<S> options;
  posekit::Image<std::uint8_t> frame;
  posekit::Status render() { return posekit::edge::render_scene(mesh.view(), camera, T_true, options, frame); }
};

/// The scene with two distractor lines on the background and an occluding bar across part of
/// the bracket (not rendered yet).
template <typename S>
EdgeScene<S> cluttered_scene() {
  EdgeScene<S> scene;
  scene.options.lines = {{posekit::Vector2<S>(S(100), S(60)), posekit::Vector2<S>(S(560), S(420)), S(2), S(40)},
                         {posekit::Vector2<S>(S(80), S(380)), posekit::Vector2<S>(S(600), S(330)), S(3), S(200)}};
  scene.options.occluders = {{posekit::Vector2<S>(S(250), S(0)), posekit::Vector2<S>(S(300), S(480)), S(14), S(70)}};
  return scene;
}

/// T exp(xi): a random rotation of `degrees` about a random axis and a random translation of
/// `metres`, about the model's origin (not the camera's).
template <typename S>
posekit::Isometry3<S> perturbed(const posekit::Isometry3<S>& T, std::mt19937& rng, double degrees, double metres) {
  posekit::Vector6<S> xi;
  xi.template head<3>() = random_unit<S>(rng) * S(metres);
  xi.template tail<3>() = random_unit<S>(rng) * S(degrees * 3.14159265358979 / 180.0);
  return posekit::Isometry3<S>(T * posekit::se3::exp(xi));
}

/// One start of the basin study: where it ended after three track() calls on the frame (each
/// one frame's search-and-solve; the first runs the coarse-to-fine pass).
struct StartOutcome {
  posekit::Status status;  ///< the first failed set_model / reset / track, else Ok
  double rotation_deg = 0, translation_mm = 0;
  posekit::TrackingState state = posekit::TrackingState::Lost;
  std::size_t points = 0;
  double fitness = 0;
  /// Under 0.5 deg / 2 mm and Tracking.
  bool converged() const {
    return status.is_ok() && rotation_deg < 0.5 && translation_mm < 2.0 && state == posekit::TrackingState::Tracking;
  }
};

/// Tracks the scene's frame from `trials` starts perturbed by `degrees` / `metres` (seeded).
template <typename Tracker, typename S = typename Tracker::Scalar>
std::vector<StartOutcome> track_starts(const EdgeScene<S>& scene, const posekit::edge::EdgeTrackerOptions<S>& options,
                                       double degrees, double metres, int trials, unsigned seed) {
  std::mt19937 rng(seed);
  std::vector<StartOutcome> outcomes;
  for (int trial = 0; trial < trials; ++trial) {
    StartOutcome o;
    Tracker tracker(scene.camera, options);
    const posekit::Isometry3<S> start = perturbed(scene.T_true, rng, degrees, metres);
    o.status = tracker.set_model(scene.mesh.view());
    if (o.status) o.status = tracker.reset(start);
    posekit::edge::EdgeFrameReport<S> report;
    for (int k = 0; k < 3 && o.status; ++k)
      o.status = tracker.track(posekit::ImageView<const std::uint8_t>(scene.frame.view()), report);
    o.rotation_deg = rotation_error_deg(tracker.pose(), scene.T_true);
    o.translation_mm = translation_error_mm(tracker.pose(), scene.T_true);
    o.state = report.state;
    o.points = report.points;
    o.fitness = static_cast<double>(report.fitness);
    outcomes.push_back(o);
  }
  return outcomes;
}

}  // namespace posekit_test
