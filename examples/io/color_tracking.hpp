#pragma once
// The 2D colour tracker of track_color and camshift_vs_opencv: CAMSHIFT on colour
// (track2d::ColorTracker), or, given depth frames registered to the colour ones (--depth,
// --depth-scale, --intrinsics), the RGB-D window tracker (track2d/rgbd_window.hpp), both
// reporting as ColorTracker does.

#include "color_flags.hpp"
#include "rgbd_io.hpp"

#include <posekit/camera/camera.hpp>
#include <posekit/track2d/camshift.hpp>
#include <posekit/track2d/rgbd_window.hpp>

#include <CLI/CLI.hpp>

#include <string>

namespace posekit_examples {

/// --depth, --depth-scale and --intrinsics.
struct DepthInput {
  std::string pattern, intrinsics;
  float scale = 0.001f;

  bool used() const { return !pattern.empty(); }
  void add_to(CLI::App& app, const std::string& prefix = "") {
    app.add_option("--depth", pattern,
                   prefix + "depth frames registered to the colour ones (16-bit PNG pattern): the RGB-D window tracker");
    app.add_option("--depth-scale", scale, "metres per raw depth unit (default 0.001)")->check(CLI::PositiveNumber);
    app.add_option("--intrinsics", intrinsics, "\"fx fy cx cy\" of the colour camera (with --depth)");
  }
  /// A message for flags that do not fit together, or "".
  std::string usage_error() const {
    if (!used()) return intrinsics.empty() ? "" : "--intrinsics: only with --depth";
    if (!valid_pattern(pattern)) return "--depth: " + pattern + " needs one integer conversion such as %04d";
    float fx = 0, fy = 0, cx = 0, cy = 0;
    if (!parse_intrinsics(intrinsics, fx, fy, cx, cy))
      return "--intrinsics: expected \"fx fy cx cy\" (fx, fy > 0) with --depth, got \"" + intrinsics + "\"";
    return "";
  }
};

template <typename Histogram>
class ColourTracking {
 public:
  using Rgbd = posekit::track2d::RgbdWindowTracker<Histogram, float>;

  ColourTracking(const DepthInput& depth, const typename posekit::track2d::ColorTracker<Histogram, float>::Options& colour)
      : colour_(Histogram{}, colour), rgbd_(Histogram{}, rgbd_options(colour)), input_(depth) {}

  bool with_depth() const { return input_.used(); }
  /// Reads frame k's depth (untimed by the tools); false with `error` naming the file.
  bool load_depth(int k, std::string& error) {
    return !input_.used() || read_depth(format_frame(input_.pattern, k), input_.scale, depth_, error);
  }
  /// Replaces the loaded depth frame by one with nothing measured (--blank-frames).
  void blank_depth() { depth_.fill(0.0f); }

  posekit::Status start(const posekit::Image<posekit::track2d::Rgb8>& frame, const posekit::PixelBox& window) {
    if (!input_.used()) return colour_.start(frame.view(), window);
    float fx = 0, fy = 0, cx = 0, cy = 0;
    if (!parse_intrinsics(input_.intrinsics, fx, fy, cx, cy))
      return posekit::Status(posekit::StatusCode::InvalidArgument, "--intrinsics: expected \"fx fy cx cy\"");
    const posekit::camera::PinholeCamera<float> camera(
        posekit::camera::Pinhole<float>(fx, fy, cx, cy, frame.width(), frame.height()));
    return rgbd_.start(camera, frame.view(), depth_.view(), window);
  }
  /// ColorTracker's report; with depth, the window and state the RGB-D tracker settles on.
  posekit::track2d::ColorTrackReport<float> track(const posekit::Image<posekit::track2d::Rgb8>& frame) {
    if (!input_.used()) return colour_.track(frame.view());
    last_ = rgbd_.track(frame.view(), depth_.view());
    posekit::track2d::ColorTrackReport<float> out = last_.colour;
    out.status = last_.status;
    out.state = last_.state;
    out.window = last_.window;
    if (*last_.reason) out.reason = last_.reason;
    return out;
  }
  const char* name() const {
    return input_.used() ? "posekit RgbdWindowTracker (colour + depth)" : "posekit ColorTracker (region around the window)";
  }
  posekit::TrackingState state() const { return input_.used() ? rgbd_.state() : colour_.state(); }
  posekit::track2d::Window<float> window() const { return input_.used() ? rgbd_.window() : colour_.window(); }
  posekit::track2d::Ellipse<float> ellipse() const {
    return input_.used() ? rgbd_.colour_tracker().ellipse() : colour_.ellipse();
  }
  /// The RGB-D tracker's last report (with depth).
  const posekit::track2d::RgbdWindowReport<float>& rgbd_report() const { return last_; }
  const Rgbd& rgbd() const { return rgbd_; }

 private:
  static typename Rgbd::Options rgbd_options(const typename posekit::track2d::ColorTracker<Histogram, float>::Options& c) {
    typename Rgbd::Options o;
    o.colour = c;
    return o;
  }
  posekit::track2d::ColorTracker<Histogram, float> colour_;
  Rgbd rgbd_;
  DepthInput input_;
  posekit::Image<float> depth_;
  posekit::track2d::RgbdWindowReport<float> last_;
};

}  // namespace posekit_examples
