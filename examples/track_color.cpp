// track_color: follow an object's colours through a video with posekit's CAMSHIFT
// (track2d/camshift.hpp: a background-weighted colour histogram of a start window, its
// back-projection around the window, mean-shift, the moments' ellipse, a confidence and a
// whole-frame search when Lost).
//
//   track_color --frames frames/frame_%04d.png --window "368 210 158 145" --windows windows.txt
//       [--first N] [--last N] [--csv frames.csv] [--overlay DIR] [--every K]
//       [--hue-saturation | --rgb] [--posterior | --contrast] [--histogram-rate R] [--no-background-weighting]
//       [--blank-frames 21-30] [--depth PATTERN --depth-scale S --intrinsics "fx fy cx cy"]
//
// --window: the start window on the first frame, "x y w h" (top-left corner, width, height;
// pixels). --windows writes one line per frame, the first included: "frame x y w h angle
// confidence state", the window the next frame starts from (the bounding box of the ellipse),
// the ellipse's major-axis angle in degrees (from +x towards +y), the confidence min(1, mass
// ratio, density ratio) against the reference (docs/track2d.md) and Tracking / Uncertain / Lost.
// --csv adds the ellipse (centre, axes), the mass and density ratios, the mean-shift moves,
// whether the frame was searched whole, the reason and the time. --overlay writes PNGs with the
// ellipse and the window in the state's colour. --blank-frames replaces the listed frames by
// black ones (and their depth by none). --depth (16-bit PNGs registered to the colour frames,
// in --depth-scale metres, seen through --intrinsics) runs the RGB-D window tracker
// (track2d/rgbd_window.hpp): the colour picks the surface, the depth delineates the window;
// the CSV then adds whether it did and the object's and its base's pixels, and the overlays
// tint the object's depth pixels (green) and its given-back base (blue). Exit 0 on success, 1
// for a file or data error (the message names the file), 2 for a usage error.

#include <posekit/track2d/camshift.hpp>

#include "io/cli.hpp"
#include "io/color_flags.hpp"
#include "io/color_tracking.hpp"
#include "io/overlay.hpp"
#include "io/rgbd_io.hpp"

#include <CLI/CLI.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

namespace {

using posekit::track2d::Rgb8;

int fail(const std::string& message) {
  std::fprintf(stderr, "%s\n", message.c_str());
  return 1;
}

/// The frame with the ellipse (its outline) and the window (its box) in the state's colour.
void draw(posekit_examples::Canvas& canvas, const posekit::Image<Rgb8>& frame, const posekit::track2d::Ellipse<float>& e,
          const posekit::PixelBox& box, posekit::TrackingState state) {
  canvas.width = frame.width();
  canvas.height = frame.height();
  canvas.rgb.resize(frame.size() * 3);
  std::memcpy(canvas.rgb.data(), static_cast<const void*>(frame.data()), canvas.rgb.size());
  const posekit_examples::Rgb c = posekit_examples::state_colour(state);
  const double ct = std::cos(double(e.angle)), st = std::sin(double(e.angle));
  for (int k = 0; k < 720; ++k) {
    const double t = k * posekit::kPi / 360, a = double(e.major) / 2 * std::cos(t), b = double(e.minor) / 2 * std::sin(t);
    canvas.put(posekit::Vector2<double>(double(e.cx) + ct * a - st * b, double(e.cy) + st * a + ct * b), c, 1);
  }
  for (int x = box.x0; x <= box.x1; ++x) {
    canvas.put(posekit::Vector2<double>(x, box.y0), c);
    canvas.put(posekit::Vector2<double>(x, box.y1), c);
  }
  for (int y = box.y0; y <= box.y1; ++y) {
    canvas.put(posekit::Vector2<double>(box.x0, y), c);
    canvas.put(posekit::Vector2<double>(box.x1, y), c);
  }
}

/// The object's depth pixels (each standing for its cell of the map's grid) tinted: green for
/// its surface, blue for its given-back base.
template <typename Tracking>
void tint(posekit_examples::Canvas& canvas, const Tracking& tracking) {
  using Rgbd = typename Tracking::Rgbd;
  const auto& map = tracking.rgbd().vertices();
  const auto& labels = tracking.rgbd().labels();
  const int step = 1 << tracking.rgbd().options().level;
  for (int j = 0; j < map.height(); ++j)
    for (int i = 0; i < map.width(); ++i) {
      const std::int32_t l = labels[std::size_t(j * map.width() + i)];
      if (l != Rgbd::kObject && l != Rgbd::kBase) continue;
      for (int y = j * step; y < std::min(canvas.height, (j + 1) * step); ++y)
        for (int x = i * step; x < std::min(canvas.width, (i + 1) * step); ++x) {
          unsigned char* p = &canvas.rgb[(std::size_t(y) * std::size_t(canvas.width) + std::size_t(x)) * 3];
          const int tint_rgb[3] = {0, l == Rgbd::kObject ? 255 : 0, l == Rgbd::kObject ? 0 : 255};
          for (int c = 0; c < 3; ++c) p[c] = static_cast<unsigned char>((p[c] + tint_rgb[c]) / 2);
        }
    }
}

struct Settings {
  std::string pattern, windows_path, csv_path, overlay_dir;
  posekit::PixelBox start;
  int first = 0, last = -1, every = 10;
  posekit_examples::FrameRanges blank;
  posekit_examples::DepthInput depth;
};

template <typename Histogram>
int run(const Settings& s, const typename posekit::track2d::ColorTracker<Histogram, float>::Options& options) {
  using Clock = std::chrono::steady_clock;
  posekit::Image<Rgb8> frame;
  std::string error;
  const std::string first_path = posekit_examples::format_frame(s.pattern, s.first);
  posekit_examples::ColourTracking<Histogram> tracker(s.depth, options);
  if (!posekit_examples::read_rgb(first_path, frame, error) || !tracker.load_depth(s.first, error)) return fail(error);
  if (const posekit::Status st = tracker.start(frame, s.start); !st)
    return fail(first_path + ": cannot start from --window: " + st.message());
  std::ofstream windows(s.windows_path), csv;
  if (!windows) return fail(s.windows_path + ": cannot write the windows");
  if (!s.csv_path.empty()) {
    csv.open(s.csv_path);
    if (!csv) return fail(s.csv_path + ": cannot write the CSV");
    csv << "frame,state,cx,cy,major,minor,angle_deg,mass_ratio,density_ratio,moves,searched,ms,reason"
        << (tracker.with_depth() ? ",delineated,object_pixels,base_pixels\n" : "\n");
  }
  posekit_examples::Canvas canvas;
  int counts[3] = {0, 0, 0}, frames = 0;
  for (int k = s.first; s.last < 0 || k <= s.last; ++k) {
    posekit::track2d::ColorTrackReport<float> r;
    double ms = 0;
    if (k == s.first) {
      r.state = tracker.state(), r.window = tracker.window(), r.ellipse = tracker.ellipse();
      r.mass_ratio = r.density_ratio = 1;
    } else {
      const std::string path = posekit_examples::format_frame(s.pattern, k);
      if (!posekit_examples::read_rgb(path, frame, error) || !tracker.load_depth(k, error)) {
        if (s.last >= 0) return fail(error);
        break;
      }
      if (s.blank.contains(k)) frame.fill(Rgb8{}), tracker.blank_depth();
      const auto t0 = Clock::now();
      r = tracker.track(frame);
      ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
      if (!r.status) return fail(path + ": " + r.status.message());
    }
    ++frames;
    ++counts[int(r.state)];
    const posekit::PixelBox box = r.window.box();
    const double confidence = std::clamp(std::min(r.mass_ratio, r.density_ratio), 0.0, 1.0);
    char line[160];
    std::snprintf(line, sizeof line, "%d %d %d %d %d %.2f %.3f %s\n", k, box.x0, box.y0, box.x1 - box.x0 + 1, box.y1 - box.y0 + 1,
                  double(r.ellipse.angle) * 180 / posekit::kPi, confidence, posekit::to_string(r.state));
    windows << line;
    if (csv)
      csv << k << ',' << posekit::to_string(r.state) << ',' << r.ellipse.cx << ',' << r.ellipse.cy << ',' << r.ellipse.major
          << ',' << r.ellipse.minor << ',' << double(r.ellipse.angle) * 180 / posekit::kPi << ',' << r.mass_ratio << ','
          << r.density_ratio << ',' << r.iterations << ',' << int(r.searched) << ',' << ms << ",\"" << r.reason << '"';
    if (csv && tracker.with_depth()) {
      const auto& d = tracker.rgbd_report();
      csv << ',' << int(k != s.first && d.delineated) << ',' << (k != s.first ? d.pixels : 0) << ','
          << (k != s.first ? d.base_pixels : 0);
    }
    if (csv) csv << '\n';
    if (!s.overlay_dir.empty() && (k - s.first) % s.every == 0) {
      draw(canvas, frame, r.ellipse, box, r.state);
      if (tracker.with_depth() && k != s.first) tint(canvas, tracker);
      char name[64];
      std::snprintf(name, sizeof name, "/color_%04d.png", k);
      if (!canvas.write_png(s.overlay_dir + name))
        return fail(s.overlay_dir + name + ": cannot write (does the directory exist?)");
    }
  }
  std::printf("%d frames: Tracking %d, Uncertain %d, Lost %d; windows in %s\n", frames, counts[0], counts[1], counts[2],
              s.windows_path.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Follow an object's colours through a video with posekit's CAMSHIFT, from a start window"};
  Settings s;
  std::string window_text, blank_text;
  posekit_examples::ColorTrackerFlags colour;
  double margin = 0.5;
  app.add_option("--frames", s.pattern, "frames: printf pattern of colour PNG/JPG/PPM, e.g. dir/frame_%04d.png")->required();
  app.add_option("--window", window_text, "the start window on the first frame: \"x y w h\" (top-left corner, size; pixels)")
      ->required();
  app.add_option("--first", s.first, "first frame index")->check(posekit_examples::non_negative());
  app.add_option("--last", s.last, "last frame index (inclusive; default: until a frame is missing)");
  app.add_option("--windows", s.windows_path, "write one line per frame: frame x y w h angle confidence state")->required();
  app.add_option("--csv", s.csv_path, "write per-frame figures (CSV)");
  app.add_option("--overlay", s.overlay_dir, "write overlay PNGs into this directory (must exist)");
  app.add_option("--every", s.every, "overlay every K frames")->check(posekit_examples::positive());
  colour.add_to(app);
  app.add_option("--search-margin", margin, "the back-projected region: the window grown by this times its larger side")
      ->check(CLI::Range(0.0, 4.0));
  app.add_option("--blank-frames", blank_text, "frames to replace by black ones, e.g. \"21-30,40\" (tests re-acquisition)");
  s.depth.add_to(app);
  if (const int code = posekit_examples::parse(app, argc, argv); code >= 0) return code;
  if (!posekit_examples::parse_pixel_window(window_text, s.start)) {
    std::fprintf(stderr, "--window: expected \"x y w h\" with w, h >= 1, got \"%s\"\n", window_text.c_str());
    return 2;
  }
  if (!posekit_examples::valid_pattern(s.pattern)) {
    std::fprintf(stderr, "--frames: %s needs one integer conversion such as %%04d\n", s.pattern.c_str());
    return 2;
  }
  if (const std::string e = s.depth.usage_error(); !e.empty()) {
    std::fprintf(stderr, "%s\n", e.c_str());
    return 2;
  }
  if (!blank_text.empty() && !posekit_examples::parse_frame_ranges(blank_text, s.blank)) {
    std::fprintf(stderr, "--blank-frames: expected frames and ranges such as \"21-30,40\", got \"%s\"\n", blank_text.c_str());
    return 2;
  }
  return colour.with_histogram([&](auto prototype) {
    using Histogram = decltype(prototype);
    auto options = colour.options<Histogram>();
    options.search_margin = margin;
    return run<Histogram>(s, options);
  });
}
