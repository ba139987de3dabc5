#pragma once
// The colour tracker's settings on the command line, for track_color and camshift_vs_opencv:
// the histogram (--hue-saturation, --rgb; default 16 hue bins), the surround's weighting
// (--posterior, --contrast, --no-background-weighting; default Comaniciu's), --histogram-rate,
// --grow and --sampling-side.

#include <posekit/track2d/camshift.hpp>

#include <CLI/CLI.hpp>

#include <string>

namespace posekit_examples {

struct ColorTrackerFlags {
  bool hue_saturation = false, rgb = false, posterior = false, contrast = false, no_background = false;
  float histogram_rate = 0;
  int grow = 10, sampling_side = 64;

  /// Adds the flags; `prefix` starts each description (e.g. "posekit: " in a comparison).
  void add_to(CLI::App& app, const std::string& prefix = "") {
    app.add_flag("--hue-saturation", hue_saturation, prefix + "a 16 x 8 hue-saturation histogram instead of 16 hue bins");
    app.add_flag("--rgb", rgb, prefix + "a 16 x 16 x 16 RGB histogram (no colour conversion, no pixel masked)");
    app.add_flag("--posterior", posterior,
                 prefix + "weigh the histogram by the object-surround posterior instead of Comaniciu's rule");
    app.add_flag("--contrast", contrast,
                 prefix + "weigh the histogram by the colours' contrast between the window and its surround");
    app.add_option("--histogram-rate", histogram_rate, prefix + "blend in a fresh histogram of each Tracking frame at this rate")
        ->check(CLI::Range(0.0, 1.0));
    app.add_flag("--no-background-weighting", no_background,
                 prefix + "the histogram without weighting by the colours around the window");
    app.add_option("--grow", grow, prefix + "pixels the window grows by for CAMSHIFT's moments")->check(CLI::Range(0, 100));
    app.add_option("--sampling-side", sampling_side,
                   prefix + "windows longer than twice this are read on a grid keeping this many samples a side (0: every pixel)")
        ->check(CLI::Range(0, 10000));
  }

  /// The tracker's options for histogram type Histogram.
  template <typename Histogram, typename Scalar = float>
  typename posekit::track2d::ColorTracker<Histogram, Scalar>::Options options() const {
    using posekit::track2d::BackgroundWeighting;
    typename posekit::track2d::ColorTracker<Histogram, Scalar>::Options o;
    o.background_weighted = !no_background;
    o.background_rule = contrast    ? BackgroundWeighting::Contrast
                        : posterior ? BackgroundWeighting::Posterior
                                    : BackgroundWeighting::MinRatio;
    o.histogram_rate = histogram_rate;
    o.camshift.grow = grow;
    o.camshift.sampling_side = sampling_side;
    return o;
  }

  /// f(prototype) with a default-constructed histogram of the chosen type; its result.
  template <typename F>
  auto with_histogram(F&& f) const {
    if (rgb) return f(posekit::track2d::RgbHistogram<4>{});
    if (hue_saturation) return f(posekit::track2d::ColorHistogram<16, 8>{});
    return f(posekit::track2d::ColorHistogram<16>{});
  }
};

}  // namespace posekit_examples
