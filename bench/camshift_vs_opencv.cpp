// CAMSHIFT: posekit's ColorTracker beside OpenCV's CAMSHIFT demo (samples/cpp/camshiftdemo.cpp)
// on the same frames, from the same window, with the same histogram (16 hue bins; pixels with
// S < 30 or V < 10 masked), one thread. Per frame, timed: posekit's track() (conversion and
// back-projection of a region around the window, mean-shift, moments) against OpenCV's
// cvtColor(RGB2HSV) + inRange + calcBackProject + mask + CamShift (10 iterations, eps 1) on the
// whole frame, with the demo's reset of a collapsed window. Decoding is not timed.
//
//   camshift_vs_opencv --frames PATTERN --window "x y w h" [--first N] [--last N] [--csv FILE]
//                      [--hue-saturation | --rgb] [--posterior | --contrast] [--histogram-rate R]
//                      [--no-background-weighting] [--grow PX] [--sampling-side PX]
//                      [--depth PATTERN --depth-scale S --intrinsics "fx fy cx cy"]
//
// With --depth (16-bit PNGs registered to the colour frames), posekit's side is the RGB-D
// window tracker (track2d/rgbd_window.hpp: the colour picks the surface, the depth delineates
// it), timed with its depth processing; OpenCV's stays colour-only. Depth decoding is not timed.
//
// Prints the median ms per frame of each and their ratio, posekit's states (Tracking /
// Uncertain / Lost, first Lost frame, re-acquisitions), OpenCV's window resets, and the overlap
// (intersection over union) of the two trackers' windows. --csv writes, per frame, both windows
// (x y w h of the bounding box of each tracker's ellipse), posekit's state and both times.
#include "../examples/io/cli.hpp"
#include "../examples/io/color_flags.hpp"
#include "../examples/io/color_tracking.hpp"
#include "../examples/io/rgbd_io.hpp"

#include <posekit/track2d/camshift.hpp>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include <CLI/CLI.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

using namespace posekit;
using posekit::track2d::Rgb8;

namespace {

using Clock = std::chrono::steady_clock;

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(v.size() / 2), v.end());
  return v[v.size() / 2];
}

double iou(const cv::Rect& a, const cv::Rect& b) {
  const double inter = (a & b).area(), uni = double(a.area()) + double(b.area()) - inter;
  return uni > 0 ? inter / uni : 0;
}

/// OpenCV's demo tracker: its histogram from the first frame's window, then one CamShift a frame.
struct OpenCvCamShift {
  cv::Mat hsv, hue, mask, hist, backproj;
  cv::Rect window;
  int resets = 0;
  const int channels[1] = {0};
  const int bins = 16;
  const float range[2] = {0, 180};

  void prepare(const cv::Mat& rgb) {
    cv::cvtColor(rgb, hsv, cv::COLOR_RGB2HSV);
    cv::inRange(hsv, cv::Scalar(0, 30, 10), cv::Scalar(180, 256, 256), mask);
    hue.create(hsv.size(), CV_8UC1);
    const int from_to[] = {0, 0};
    cv::mixChannels(&hsv, 1, &hue, 1, from_to, 1);
  }
  void start(const cv::Mat& rgb, const cv::Rect& w) {
    prepare(rgb);
    window = w;
    const float* ranges[] = {range};
    cv::Mat roi(hue, w), mask_roi(mask, w);
    cv::calcHist(&roi, 1, nullptr, mask_roi, hist, 1, &bins, ranges);
    cv::normalize(hist, hist, 0, 255, cv::NORM_MINMAX);
  }
  cv::RotatedRect track(const cv::Mat& rgb) {
    prepare(rgb);
    const float* ranges[] = {range};
    cv::calcBackProject(&hue, 1, nullptr, hist, backproj, ranges);
    backproj &= mask;
    const cv::RotatedRect box =
        cv::CamShift(backproj, window, cv::TermCriteria(cv::TermCriteria::EPS | cv::TermCriteria::COUNT, 10, 1));
    if (window.area() <= 1) {  // the demo's reset of a collapsed window
      const int cols = backproj.cols, rows = backproj.rows, r = (std::min(cols, rows) + 5) / 6;
      window = cv::Rect(window.x - r, window.y - r, window.x + r, window.y + r) & cv::Rect(0, 0, cols, rows);
      ++resets;
    }
    return box;
  }
};

/// The frame for posekit and the same bytes as a cv::Mat for OpenCV.
bool load(const std::string& path, Image<Rgb8>& frame, cv::Mat& rgb, std::string& error) {
  if (!posekit_examples::read_rgb(path, frame, error)) return false;
  rgb = cv::Mat(frame.height(), frame.width(), CV_8UC3);
  std::memcpy(rgb.data, static_cast<const void*>(frame.data()), frame.size() * sizeof(Rgb8));
  return true;
}

/// The comparison with posekit's histogram type `Histogram`; the exit status.
template <typename Histogram>
int run(const std::string& pattern, const PixelBox& start, int first, int last, const std::string& csv_path,
        const posekit_examples::ColorTrackerFlags& colour, const posekit_examples::DepthInput& depth) {
  cv::setNumThreads(1);
  Image<Rgb8> frame;
  cv::Mat rgb;
  std::string error;
  posekit_examples::ColourTracking<Histogram> tracker(depth, colour.options<Histogram>());
  if (!load(posekit_examples::format_frame(pattern, first), frame, rgb, error) || !tracker.load_depth(first, error)) {
    std::fprintf(stderr, "%s\n", error.c_str());
    return 1;
  }
  if (const Status s = tracker.start(frame, start); !s) {
    std::fprintf(stderr, "posekit could not start: %s\n", s.message());
    return 1;
  }
  OpenCvCamShift cv_tracker;
  cv_tracker.start(
      rgb, cv::Rect(start.x0, start.y0, start.x1 - start.x0 + 1, start.y1 - start.y0 + 1) & cv::Rect(0, 0, rgb.cols, rgb.rows));
  std::ofstream csv;
  if (!csv_path.empty()) {
    csv.open(csv_path);
    if (!csv) {
      std::fprintf(stderr, "%s: cannot write the CSV\n", csv_path.c_str());
      return 1;
    }
    csv << "frame,posekit_x,posekit_y,posekit_w,posekit_h,posekit_angle,state,mass_ratio,opencv_x,opencv_y,opencv_w,opencv_h,"
           "opencv_angle,posekit_ms,opencv_ms,iou\n";
  }
  std::vector<double> ms_posekit, ms_opencv, overlaps;
  int tracking = 0, uncertain = 0, lost = 0, first_lost = -1, reacquired = 0, frames = 0;
  TrackingState previous = TrackingState::Tracking;
  for (int k = first + 1; last < 0 || k <= last; ++k) {
    const std::string path = posekit_examples::format_frame(pattern, k);
    if (!load(path, frame, rgb, error) || !tracker.load_depth(k, error)) {
      if (last >= 0) {
        std::fprintf(stderr, "%s\n", error.c_str());
        return 1;
      }
      break;
    }
    auto t0 = Clock::now();
    const track2d::ColorTrackReport<float> r = tracker.track(frame);
    const double a = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    t0 = Clock::now();
    const cv::RotatedRect box = cv_tracker.track(rgb);
    const double b = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    if (!r.status) {
      std::fprintf(stderr, "%s: %s\n", path.c_str(), r.status.message());
      return 1;
    }
    ms_posekit.push_back(a);
    ms_opencv.push_back(b);
    ++frames;
    tracking += r.state == TrackingState::Tracking;
    uncertain += r.state == TrackingState::Uncertain;
    lost += r.state == TrackingState::Lost;
    if (r.state == TrackingState::Lost && first_lost < 0) first_lost = k;
    if (previous == TrackingState::Lost && r.state != TrackingState::Lost) ++reacquired;
    previous = r.state;
    const PixelBox pb = r.window.box();
    const cv::Rect mine(pb.x0, pb.y0, pb.x1 - pb.x0 + 1, pb.y1 - pb.y0 + 1), theirs = box.boundingRect();
    const double o = iou(mine, theirs);
    overlaps.push_back(o);
    if (csv)
      csv << k << ',' << mine.x << ',' << mine.y << ',' << mine.width << ',' << mine.height << ',' << r.ellipse.angle * 180 / kPi
          << ',' << to_string(r.state) << ',' << r.mass_ratio << ',' << theirs.x << ',' << theirs.y << ',' << theirs.width << ','
          << theirs.height << ',' << box.angle << ',' << a << ',' << b << ',' << o << '\n';
  }
  if (frames == 0) {
    std::fprintf(stderr, "%s: no frame after the first\n", pattern.c_str());
    return 1;
  }
  const double pa = median(ms_posekit), pb = median(ms_opencv);
  std::printf("%d frames of %dx%d, one thread\n", frames, frame.width(), frame.height());
  std::printf("| tracker | median ms per frame | ratio |\n|---|---|---|\n");
  std::printf("| %s | %.3f | %.2f |\n", tracker.name(), pa, pa / pb);
  std::printf("| OpenCV demo (cvtColor + inRange + calcBackProject + CamShift, whole frame) | %.3f | 1 |\n", pb);
  std::printf("posekit: Tracking %d, Uncertain %d, Lost %d; first Lost frame %d; re-acquisitions %d\n", tracking, uncertain, lost,
              first_lost, reacquired);
  std::printf("OpenCV: collapsed-window resets %d\n", cv_tracker.resets);
  std::printf("window overlap (IoU): median %.3f, frames over 0.5: %d of %d\n", median(overlaps),
              int(std::count_if(overlaps.begin(), overlaps.end(), [](double v) { return v > 0.5; })), frames);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"posekit's ColorTracker beside OpenCV's CAMSHIFT demo, same frames, window and histogram"};
  std::string pattern, window_text, csv_path;
  int first = 0, last = -1;
  posekit_examples::ColorTrackerFlags colour;
  app.add_option("--frames", pattern, "colour frames, a printf pattern such as frame_%04d.png")->required();
  app.add_option("--window", window_text, "start window \"x y w h\" (top-left corner, size; pixels)")->required();
  app.add_option("--first", first, "first frame number")->check(posekit_examples::non_negative());
  app.add_option("--last", last, "last frame number (default: until a frame is missing)");
  app.add_option("--csv", csv_path, "per-frame windows, states and times");
  colour.add_to(app, "posekit: ");
  posekit_examples::DepthInput depth;
  depth.add_to(app, "posekit: ");
  if (const int rc = posekit_examples::parse(app, argc, argv); rc >= 0) return rc;
  PixelBox start;
  if (!posekit_examples::parse_pixel_window(window_text, start)) {
    std::fprintf(stderr, "--window: expected \"x y w h\" with w, h >= 1, got \"%s\"\n", window_text.c_str());
    return 2;
  }
  if (!posekit_examples::valid_pattern(pattern)) {
    std::fprintf(stderr, "--frames: %s needs one integer conversion such as %%04d\n", pattern.c_str());
    return 2;
  }
  if (const std::string e = depth.usage_error(); !e.empty()) {
    std::fprintf(stderr, "%s\n", e.c_str());
    return 2;
  }
  return colour.with_histogram(
      [&](auto prototype) { return run<decltype(prototype)>(pattern, start, first, last, csv_path, colour, depth); });
}
