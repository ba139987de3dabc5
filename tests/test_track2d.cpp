// track2d/: hue, saturation and value against the real-valued hexcone formula; the histogram
// and the back-projection against direct counts; background weighting against its formula;
// mean-shift onto a blob's centre from a window half off it; CAMSHIFT's orientation and axes on
// a rotated uniform ellipse; ColorTracker on a moving target, Lost on blank frames and
// re-acquired after them; bad input with its Status and the state unchanged; float and double
// probability images.
#include "support.hpp"

#include <posekit/track2d/camshift.hpp>
#include <posekit/track2d/histogram.hpp>

#include <catch2/catch.hpp>

#include <cmath>
#include <random>
#include <vector>

using namespace posekit;
using namespace posekit::track2d;

namespace {

/// The hexcone in real numbers, H in [0, 180) (two degrees a unit).
void hsv_reference(int r, int g, int b, double& h, double& s, double& v) {
  v = std::max({r, g, b});
  const double lo = std::min({r, g, b}), d = v - lo;
  s = v > 0 ? 255 * d / v : 0;
  if (d == 0) return void(h = 0);
  if (v == r)
    h = 30 * (g - b) / d;
  else if (v == g)
    h = 60 + 30 * (b - r) / d;
  else
    h = 120 + 30 * (r - g) / d;
  if (h < 0) h += 180;
}

using Hist = ColorHistogram<16, 4>;
static_assert(is_color_histogram_v<Hist> && is_color_histogram_v<ColorHistogram<16>>);
static_assert(!is_color_histogram_v<int> && !is_color_histogram_v<Rgb8>);

/// A w x h image of grey noise with a saturated ellipse of colour `c` (semi-axes a, b, angle
/// theta) centred at (cx, cy).
Image<Rgb8> target_image(int w, int h, double cx, double cy, double a, double b, double theta, Rgb8 c, std::mt19937& rng) {
  Image<Rgb8> im(w, h);
  std::uniform_int_distribution<int> grey(20, 230);
  const double ct = std::cos(theta), st = std::sin(theta);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const double dx = x - cx, dy = y - cy, u = (ct * dx + st * dy) / a, v = (-st * dx + ct * dy) / b;
      const auto k = std::uint8_t(grey(rng));
      im(x, y) = u * u + v * v <= 1 ? c : Rgb8{k, std::uint8_t(std::min(255, k + 5)), k};
    }
  return im;
}

/// A 60 x 40 image: the window (20, 10)-(39, 29) half red, half green; around it green (300 px)
/// and blue (100 px) on grey.
constexpr Rgb8 kSceneRed{220, 30, 30}, kSceneGreen{30, 200, 40}, kSceneBlue{30, 40, 220};
Image<Rgb8> weighting_scene() {
  const Rgb8 red = kSceneRed, green = kSceneGreen, blue = kSceneBlue;
  Image<Rgb8> im(60, 40, Rgb8{128, 128, 128});
  for (int y = 10; y < 30; ++y)
    for (int x = 20; x < 40; ++x) im(x, y) = x < 30 ? red : green;
  int placed = 0;
  for (int y = 0; y < 40 && placed < 400; ++y)
    for (int x = 0; x < 60 && placed < 400; ++x)
      if (!(x >= 20 && x < 40 && y >= 10 && y < 30) && (x < 10 || x >= 50)) im(x, y) = placed++ < 300 ? green : blue;
  return im;
}

}  // namespace

TEST_CASE("to_hsv matches the real-valued hexcone to rounding", "[track2d]") {
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> c(0, 255);
  int worst_h = 0, worst_s = 0;
  for (int i = 0; i < 200000; ++i) {
    const int r = c(rng), g = c(rng), b = i % 7 == 0 ? r : c(rng);
    const Hsv8 out = to_hsv(Rgb8{std::uint8_t(r), std::uint8_t(g), std::uint8_t(b)});
    double h, s, v;
    hsv_reference(r, g, b, h, s, v);
    const double dh = std::abs(out.h - h);
    worst_h = std::max(worst_h, int(std::ceil(std::min(dh, 180 - dh) - 0.5)));
    worst_s = std::max(worst_s, int(std::ceil(std::abs(out.s - s) - 0.5)));
    REQUIRE(out.v == v);
    REQUIRE(out.h < 180);
  }
  CHECK(worst_h == 0);  // within 0.5 unit: rounded
  CHECK(worst_s == 0);
}

TEMPLATE_TEST_CASE("the histogram and the back-projection equal direct counts", "[track2d]", float, double) {
  using S = TestType;
  std::mt19937 rng(4);
  std::uniform_int_distribution<int> c(0, 255);
  Image<Rgb8> im(64, 48);
  Image<std::uint8_t> mask(64, 48);
  for (int y = 0; y < 48; ++y)
    for (int x = 0; x < 64; ++x) {
      im(x, y) = Rgb8{std::uint8_t(c(rng)), std::uint8_t(c(rng)), std::uint8_t(c(rng))};
      mask(x, y) = std::uint8_t((x + y) % 3 != 0);
    }
  const PixelBox window{10, 5, 50, 40};
  Hist hist;
  REQUIRE(hist.build(im.view(), window, mask.view()));
  std::vector<double> direct(Hist::kBins, 0.0);
  for (int y = window.y0; y <= window.y1; ++y)
    for (int x = window.x0; x <= window.x1; ++x) {
      if (!mask(x, y)) continue;
      double h, s, v;
      const Rgb8 p = im(x, y);
      hsv_reference(p.r, p.g, p.b, h, s, v);
      const Hsv8 q = to_hsv(p);  // bins from the rounded values, as the histogram's
      if (q.s < 30 || q.v < 10) {
        CHECK(hist.bin(p) == -1);
        continue;
      }
      direct[std::size_t((q.h * 16 / 180) * 4 + q.s * 4 / 256)] += 1;
    }
  const double top = *std::max_element(direct.begin(), direct.end());
  for (int k = 0; k < Hist::kBins; ++k) CHECK(hist.bins()[std::size_t(k)] == Approx(direct[std::size_t(k)] / top).epsilon(1e-6));
  Image<S> prob(64, 48, S(-1));
  REQUIRE(back_project(hist, im.view(), PixelBox{5, 5, 20, 30}, prob.view()));
  for (int y = 0; y < 48; ++y)
    for (int x = 0; x < 64; ++x) {
      const bool inside = x >= 5 && x <= 20 && y >= 5 && y <= 30;
      const int k = hist.bin(im(x, y));
      const S expected = !inside ? S(-1) : k < 0 ? S(0) : S(hist.bins()[std::size_t(k)]);
      REQUIRE(prob(x, y) == expected);
    }
}

TEST_CASE("background weighting scales a colour shared with the surround by min(1, b* / b)", "[track2d]") {
  const Image<Rgb8> im = weighting_scene();
  const Rgb8 red = kSceneRed, green = kSceneGreen, blue = kSceneBlue;
  Hist hist;
  const PixelBox window{20, 10, 39, 29};
  REQUIRE(hist.build(im.view(), window));
  const int r = hist.bin(red), g = hist.bin(green);
  CHECK(hist.bins()[std::size_t(r)] == Approx(1));
  CHECK(hist.bins()[std::size_t(g)] == Approx(1));
  REQUIRE(hist.weigh_background(im.view(), window, PixelBox::whole(60, 40)));
  CHECK(hist.bins()[std::size_t(r)] == Approx(1));               // absent around: kept
  CHECK(hist.bins()[std::size_t(g)] == Approx(100.0 / 300.0));   // b* / b = blue's / green's count
  CHECK(hist.bins()[std::size_t(hist.bin(blue))] == Approx(0));  // not in the target
  // A surround of masked pixels only weighs nothing.
  Image<Rgb8> plain(60, 40, Rgb8{128, 128, 128});
  for (int y = 10; y < 30; ++y)
    for (int x = 20; x < 40; ++x) plain(x, y) = red;
  Hist alone;
  REQUIRE(alone.build(plain.view(), window));
  REQUIRE(alone.weigh_background(plain.view(), window, PixelBox::whole(60, 40)));
  CHECK(alone.bins()[std::size_t(alone.bin(red))] == Approx(1));
}

TEST_CASE("the posterior and contrast weightings against their formulas", "[track2d]") {
  // Red only in the window (200 px), green 200 in it and 300 around, blue 100 around only;
  // grey around, masked by the hue histogram, counted by RGB's.
  const Image<Rgb8> im = weighting_scene();
  const Rgb8 red = kSceneRed, green = kSceneGreen, blue = kSceneBlue;
  const PixelBox window{20, 10, 39, 29};
  const auto check = [&](auto hist) {
    REQUIRE(hist.build(im.view(), window));
    REQUIRE(hist.weigh_background(im.view(), window, PixelBox::whole(60, 40), BackgroundWeighting::Posterior));
    CHECK(hist.bins()[std::size_t(hist.bin(red))] == Approx(1));                // 200 / (200 + 0)
    CHECK(hist.bins()[std::size_t(hist.bin(green))] == Approx(200.0 / 500.0));  // 200 / (200 + 300)
    CHECK(hist.bins()[std::size_t(hist.bin(blue))] == Approx(0));               // none inside
    if (hist.bin(Rgb8{128, 128, 128}) >= 0) CHECK(hist.probability(Rgb8{128, 128, 128}) == Approx(0));
  };
  check(Hist{});
  check(RgbHistogram<4>{});
  // Contrast compares frequencies: red 200 / 400 in the window and none around -> 1; green
  // 200 / 400 in the window against 300 / N_b around.
  const auto contrast = [&](auto hist, double n_around) {
    REQUIRE(hist.build(im.view(), window));
    REQUIRE(hist.weigh_background(im.view(), window, PixelBox::whole(60, 40), BackgroundWeighting::Contrast));
    const double o = 0.5, b = 300.0 / n_around;
    CHECK(hist.bins()[std::size_t(hist.bin(red))] == Approx(1));
    CHECK(hist.bins()[std::size_t(hist.bin(green))] == Approx(std::max(0.0, (o - b) / (o + b))));
    CHECK(hist.bins()[std::size_t(hist.bin(blue))] == Approx(0));
  };
  contrast(Hist{}, 400.0);                       // the grey around is masked: 300 green + 100 blue
  contrast(RgbHistogram<4>{}, 60 * 40 - 400.0);  // every pixel around counted
}

TEMPLATE_TEST_CASE("the RGB histogram's bins and back-projection equal direct counts", "[track2d]", float, double) {
  using S = TestType;
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> byte(0, 255);
  Image<Rgb8> im(50, 40);
  for (int y = 0; y < 40; ++y)
    for (int x = 0; x < 50; ++x)
      im(x, y) = Rgb8{std::uint8_t(byte(rng) / 64 * 64), std::uint8_t(byte(rng)), std::uint8_t(byte(rng))};
  RgbHistogram<3> hist;
  const PixelBox window{5, 4, 34, 29};
  REQUIRE(hist.build(im.view(), window));
  std::vector<double> direct(512, 0.0);
  for (int y = window.y0; y <= window.y1; ++y)
    for (int x = window.x0; x <= window.x1; ++x) {
      const Rgb8 p = im(x, y);
      direct[std::size_t((p.r / 32) * 64 + (p.g / 32) * 8 + p.b / 32)] += 1;
    }
  const double top = *std::max_element(direct.begin(), direct.end());
  for (std::size_t k = 0; k < direct.size(); ++k) CHECK(hist.bins()[k] == Approx(direct[k] / top));
  CHECK(hist.pixels() == std::size_t(30 * 26));
  Image<S> p(50, 40, S(-1));
  REQUIRE(back_project(hist, ImageView<const Rgb8>(im.view()), PixelBox{10, 10, 39, 19}, p.view()));
  for (int y = 0; y < 40; ++y)
    for (int x = 0; x < 50; ++x) {
      const Rgb8 c = im(x, y);
      const double want =
          PixelBox{10, 10, 39, 19}.contains(x, y) ? direct[std::size_t((c.r / 32) * 64 + (c.g / 32) * 8 + c.b / 32)] / top : -1.0;
      CHECK(double(p(x, y)) == Approx(want));
    }
}

TEST_CASE("ColorTracker's histogram adaptation follows a target whose colour drifts", "[track2d]") {
  // A shaded red target (each pixel's brightness +-24 levels) brightening by 4 levels a channel
  // a frame, as a camera's exposure drifts: over 30 frames its colours leave the 16-level RGB
  // bins they were learnt in. Fixed, the histogram loses it; blended at 0.3 a frame with a
  // fresh surround-weighted histogram of the ellipse, it follows it.
  const auto run = [](float rate) {
    std::mt19937 rng(11);
    std::uniform_int_distribution<int> shade(-24, 24);
    const auto frame_at = [&](int k) {
      Image<Rgb8> im = target_image(320, 240, 160 + 2.0 * k, 120, 30, 18, 0.4, Rgb8{255, 0, 0}, rng);
      for (int y = 0; y < 240; ++y)
        for (int x = 0; x < 320; ++x)
          if (im(x, y).r == 255 && im(x, y).g == 0) {
            const int d = shade(rng);
            im(x, y) = Rgb8{std::uint8_t(130 + 4 * k + d), std::uint8_t(30 + 4 * k + d / 4), std::uint8_t(30 + 4 * k + d / 4)};
          }
      return im;
    };
    ColorTracker<RgbHistogram<4>, float>::Options options;
    options.histogram_rate = rate;
    ColorTracker<RgbHistogram<4>, float> tracker(RgbHistogram<4>{}, options);
    Image<Rgb8> first = frame_at(0);
    REQUIRE(tracker.start(first.view(), PixelBox{135, 105, 185, 135}));
    int tracking = 0;
    double worst = 0;
    for (int k = 1; k <= 30; ++k) {
      Image<Rgb8> frame = frame_at(k);
      const ColorTrackReport<float> r = tracker.track(frame.view());
      REQUIRE(r.status);
      tracking += r.state == TrackingState::Tracking;
      worst = std::max(worst, std::hypot(double(r.ellipse.cx) - (160 + 2.0 * k), double(r.ellipse.cy) - 120));
    }
    return std::pair<int, double>{tracking, worst};
  };
  const auto fixed = run(0), adapted = run(0.3f);
  CHECK(fixed.first < 20);
  CHECK(adapted.first == 30);
  CHECK(adapted.second < 1.0);
}

TEMPLATE_TEST_CASE("mean-shift reaches a blob's centre from a window half off it", "[track2d]", float, double) {
  using S = TestType;
  Image<S> prob(320, 240, S(0));
  const double cx = 161.3, cy = 118.6, sigma = 12;
  for (int y = 0; y < 240; ++y)
    for (int x = 0; x < 320; ++x) prob(x, y) = S(std::exp(-((x - cx) * (x - cx) + (y - cy) * (y - cy)) / (2 * sigma * sigma)));
  for (const auto& offset : {std::pair<double, double>{30, 0}, {-25, 20}, {0, -30}}) {
    const Window<S> start{S(cx + offset.first), S(cy + offset.second), S(60), S(60)};
    const MeanShiftResult<S> r = mean_shift(ImageView<const S>(prob.view()), start);
    REQUIRE(r.status);
    CHECK(r.converged);
    INFO("from offset " << offset.first << ", " << offset.second << ": " << r.iterations << " moves");
    CHECK(std::abs(double(r.window.cx) - cx) < 0.3);
    CHECK(std::abs(double(r.window.cy) - cy) < 0.3);
  }
  // A window over no probability is a failure, not a result.
  Image<S> empty(50, 50, S(0));
  const MeanShiftResult<S> none = mean_shift(ImageView<const S>(empty.view()), Window<S>{S(25), S(25), S(10), S(10)});
  CHECK(none.status.code() == StatusCode::EmptyInput);
}

TEMPLATE_TEST_CASE("CAMSHIFT recovers a rotated ellipse's orientation and axes", "[track2d]", float, double) {
  using S = TestType;
  // The second ellipse's window is read on a grid of 5 px (sampling_side 64).
  for (const double scale : {1.0, 3.0})
    for (const double degrees : {0.0, 30.0, -55.0, 90.0}) {
      const double a = 60 * scale, b = 25 * scale, theta = degrees * kPi / 180, cx = 200.4 * scale, cy = 150.2 * scale;
      const int width = int(400 * scale), height = int(300 * scale);
      Image<S> prob(width, height, S(0));
      const double ct = std::cos(theta), st = std::sin(theta);
      for (int y = 0; y < height; ++y)
        for (int x = 0; x < width; ++x) {
          const double dx = x - cx, dy = y - cy, u = (ct * dx + st * dy) / a, v = (-st * dx + ct * dy) / b;
          prob(x, y) = S(u * u + v * v <= 1 ? 1 : 0);
        }
      Window<S> w{S(cx + 10 * scale), S(cy - 5 * scale), S(30 * scale), S(30 * scale)};
      CamShiftResult<S> r;
      for (int it = 0; it < 12; ++it) {
        r = camshift(ImageView<const S>(prob.view()), w);
        REQUIRE(r.status);
        w = r.window;
      }
      double angle_error = std::remainder(double(r.ellipse.angle) - theta, kPi) * 180 / kPi;
      INFO("scale " << scale << ", " << degrees << " deg: axes " << r.ellipse.major << " x " << r.ellipse.minor << ", angle "
                    << r.ellipse.angle);
      CHECK(std::abs(angle_error) < 1.0);
      CHECK(double(r.ellipse.major) == Approx(2 * a).epsilon(0.02));
      CHECK(double(r.ellipse.minor) == Approx(2 * b).epsilon(0.02));
      CHECK(std::abs(double(r.ellipse.cx) - cx) < 0.2 * scale);  // on the grid: within 0.12 of its step
      CHECK(std::abs(double(r.ellipse.cy) - cy) < 0.2 * scale);
    }
}

TEMPLATE_TEST_CASE("ColorTracker follows a moving target, is Lost on blank frames and re-acquires it", "[track2d]", float,
                   double) {
  using S = TestType;
  std::mt19937 rng(9);
  const Rgb8 red{200, 40, 30};
  const auto centre = [](int k) { return std::pair<double, double>{120 + 6.0 * k, 100 + 3.0 * k}; };
  ColorTracker<Hist, S> tracker;
  Image<Rgb8> first = target_image(320, 240, centre(0).first, centre(0).second, 30, 18, 0.4, red, rng);
  REQUIRE(tracker.start(first.view(), PixelBox{95, 85, 145, 115}));
  double worst = 0;
  for (int k = 1; k <= 26; ++k) {  // the target stays inside the image
    const bool blank = k >= 12 && k < 16;
    Image<Rgb8> frame = blank ? Image<Rgb8>(320, 240, Rgb8{0, 0, 0})
                              : target_image(320, 240, centre(k).first, centre(k).second, 30, 18, 0.4, red, rng);
    const ColorTrackReport<S> r = tracker.track(frame.view());
    REQUIRE(r.status);
    INFO("frame " << k << ": " << to_string(r.state) << " " << r.reason << ", mass ratio " << r.mass_ratio);
    if (blank) {
      CHECK(r.state == TrackingState::Lost);
      continue;
    }
    if (k == 16) CHECK(r.state == TrackingState::Uncertain);  // re-acquired, said so
    if (k < 12 || k > 16) CHECK(r.state == TrackingState::Tracking);
    const double e = std::hypot(double(r.ellipse.cx) - centre(k).first, double(r.ellipse.cy) - centre(k).second);
    worst = std::max(worst, e);
  }
  CHECK(worst < 0.1);
}

TEMPLATE_TEST_CASE("a sampling grid: back_project writes only its pixels, moments read only them and match dense ones",
                   "[track2d]", float, double) {
  using S = TestType;
  std::mt19937 rng(5);
  Image<Rgb8> im = target_image(400, 300, 190.3, 160.7, 110, 60, 0.5, Rgb8{200, 40, 30}, rng);
  Hist hist;
  REQUIRE(hist.build(im.view(), PixelBox{100, 110, 280, 210}));
  REQUIRE(hist.weigh_background(im.view(), PixelBox{100, 110, 280, 210}, PixelBox{40, 60, 340, 260}));
  Image<S> dense(400, 300, S(0));
  REQUIRE(back_project(hist, im.view(), PixelBox::whole(400, 300), dense.view()));
  const PixelBox roi{33, 41, 371, 287}, window{61, 70, 330, 260};
  const Moments full = moments(ImageView<const S>(dense.view()), window);
  for (const int k : {2, 3, 5}) {
    Image<S> grid(400, 300, std::numeric_limits<S>::quiet_NaN());
    REQUIRE(back_project(hist, im.view(), roi, grid.view(), k));
    int on_grid = 0, wrong = 0;
    for (int y = 0; y < 300; ++y)
      for (int x = 0; x < 400; ++x) {
        const bool inside = roi.contains(x, y) && x % k == 0 && y % k == 0;
        on_grid += inside;
        wrong += inside ? grid(x, y) != dense(x, y) : !std::isnan(double(grid(x, y)));
      }
    INFO("step " << k << ": " << on_grid << " grid pixels");
    CHECK(wrong == 0);
    // NaN everywhere off the grid: a moment that read one would be NaN.
    const Moments m = moments(ImageView<const S>(grid.view()), window, k);
    CHECK(m.m00 == Approx(full.m00).epsilon(0.01));
    CHECK(std::abs(m.cx - full.cx) < 0.1 * k);
    CHECK(std::abs(m.cy - full.cy) < 0.1 * k);
    CHECK(m.mu20 / m.m00 == Approx(full.mu20 / full.m00).epsilon(0.02));
    CHECK(m.mu11 / m.m00 == Approx(full.mu11 / full.m00).epsilon(0.02));
    CHECK(m.mu02 / m.m00 == Approx(full.mu02 / full.m00).epsilon(0.02));
  }
  CHECK(back_project(hist, im.view(), roi, dense.view(), 0).code() == StatusCode::InvalidArgument);
  CamShiftOptions bad;
  bad.sampling_side = -1;
  CHECK(camshift(ImageView<const S>(dense.view()), Window<S>{S(190), S(160), S(100), S(80)}, bad).status.code() ==
        StatusCode::InvalidArgument);
}

TEMPLATE_TEST_CASE("ColorTracker on a target larger than sampling_side tracks on the grid as it does dense", "[track2d]", float,
                   double) {
  using S = TestType;
  const Rgb8 red{200, 40, 30};
  const auto centre = [](int k) { return std::pair<double, double>{300 + 9.0 * k, 250 + 4.0 * k}; };
  const auto run = [&](int sampling_side) {
    std::mt19937 rng(9);
    typename ColorTracker<Hist, S>::Options options;
    options.camshift.sampling_side = sampling_side;
    ColorTracker<Hist, S> tracker(Hist{}, options);
    Image<Rgb8> first = target_image(800, 600, centre(0).first, centre(0).second, 150, 90, 0.4, red, rng);
    REQUIRE(tracker.start(first.view(), PixelBox{175, 175, 425, 325}));
    std::vector<ColorTrackReport<S>> reports;
    for (int k = 1; k <= 20; ++k) {
      const bool blank = k >= 8 && k < 11;
      Image<Rgb8> frame = blank ? Image<Rgb8>(800, 600, Rgb8{0, 0, 0})
                                : target_image(800, 600, centre(k).first, centre(k).second, 150, 90, 0.4, red, rng);
      reports.push_back(tracker.track(frame.view()));
      REQUIRE(reports.back().status);
    }
    return reports;
  };
  const std::vector<ColorTrackReport<S>> grid = run(64), dense = run(0);
  for (int k = 1; k <= 20; ++k) {
    const ColorTrackReport<S>& g = grid[std::size_t(k - 1)];
    const ColorTrackReport<S>& d = dense[std::size_t(k - 1)];
    INFO("frame " << k << ": grid " << to_string(g.state) << " " << g.reason << ", dense " << to_string(d.state));
    CHECK(g.state == d.state);
    if (k >= 8 && k < 11) {
      CHECK(g.state == TrackingState::Lost);
      continue;
    }
    CHECK(g.searched == (k == 11));
    CHECK(std::hypot(double(g.ellipse.cx) - centre(k).first, double(g.ellipse.cy) - centre(k).second) < 1.0);
    CHECK(double(g.ellipse.major) == Approx(double(d.ellipse.major)).epsilon(0.02));
    CHECK(double(g.ellipse.minor) == Approx(double(d.ellipse.minor)).epsilon(0.02));
  }
}

TEMPLATE_TEST_CASE("track2d bad input: a named Status and the state unchanged", "[track2d][status]", float, double) {
  using S = TestType;
  std::mt19937 rng(2);
  Image<Rgb8> im = target_image(100, 80, 50, 40, 15, 10, 0, Rgb8{30, 200, 40}, rng);
  Hist hist;
  CHECK(hist.build(im.view(), PixelBox{}).code() == StatusCode::EmptyInput);
  CHECK(hist.build(im.view(), PixelBox{200, 200, 220, 220}).code() == StatusCode::OutOfImage);
  CHECK(hist.build(ImageView<const Rgb8>(), PixelBox{0, 0, 5, 5}).code() == StatusCode::EmptyInput);
  Image<Rgb8> grey(100, 80, Rgb8{128, 128, 128});
  CHECK(hist.build(grey.view(), PixelBox{0, 0, 50, 50}).code() == StatusCode::Degenerate);  // all masked
  Image<std::uint8_t> small_mask(10, 10, 1);
  CHECK(hist.build(im.view(), PixelBox{0, 0, 50, 50}, small_mask.view()).code() == StatusCode::SizeMismatch);
  CHECK(!hist.ready());
  Hist bad_mask(ColorMask{30, 200, 100});
  CHECK(bad_mask.build(im.view(), PixelBox{0, 0, 50, 50}).code() == StatusCode::InvalidArgument);
  CHECK(hist.update(im.view(), PixelBox{30, 25, 70, 55}, 2.0f).code() == StatusCode::InvalidArgument);

  Image<S> prob(100, 80, S(0));
  CHECK(back_project(hist, im.view(), PixelBox{0, 0, 10, 10}, prob.view()).code() == StatusCode::InvalidArgument);
  REQUIRE(hist.build(im.view(), PixelBox{35, 30, 65, 50}));
  Image<S> wrong(50, 50);
  CHECK(back_project(hist, im.view(), PixelBox{0, 0, 10, 10}, wrong.view()).code() == StatusCode::SizeMismatch);
  CHECK(back_project(hist, im.view(), PixelBox{150, 0, 160, 10}, prob.view()).code() == StatusCode::OutOfImage);

  const ImageView<const S> p(prob.view());
  CHECK(mean_shift(p, Window<S>{S(500), S(500), S(10), S(10)}).status.code() == StatusCode::OutOfImage);
  CHECK(mean_shift(p, Window<S>{S(50), S(40), S(0), S(10)}).status.code() == StatusCode::InvalidArgument);
  CHECK(mean_shift(p, Window<S>{std::numeric_limits<S>::quiet_NaN(), S(40), S(10), S(10)}).status.code() ==
        StatusCode::InvalidArgument);
  CHECK(camshift(p, Window<S>{S(50), S(40), S(10), S(10)}).status.code() == StatusCode::EmptyInput);  // prob is all 0

  typename ColorTracker<Hist, S>::Options bad_options;
  bad_options.max_growth = 0.5;
  ColorTracker<Hist, S> badly(Hist{}, bad_options);
  CHECK(badly.start(im.view(), PixelBox{35, 30, 65, 50}).code() == StatusCode::InvalidArgument);
  ColorTracker<Hist, S> tracker;
  CHECK(tracker.track(im.view()).status.code() == StatusCode::InvalidArgument);  // not started
  CHECK(tracker.start(grey.view(), PixelBox{0, 0, 50, 50}).code() == StatusCode::Degenerate);
  REQUIRE(tracker.start(im.view(), PixelBox{35, 30, 65, 50}));
  const Window<S> before = tracker.window();
  Image<Rgb8> other(60, 60);
  CHECK(tracker.track(other.view()).status.code() == StatusCode::SizeMismatch);
  CHECK(tracker.start(im.view(), PixelBox{300, 300, 310, 310}).code() == StatusCode::OutOfImage);
  CHECK(tracker.relocate(Window<S>{S(50), S(40), S(0), S(10)}).code() == StatusCode::InvalidArgument);
  CHECK(ColorTracker<Hist, S>().relocate(before).code() == StatusCode::InvalidArgument);  // not started
  CHECK(tracker.window().cx == before.cx);
  CHECK(tracker.window().width == before.width);
  CHECK(tracker.state() == TrackingState::Tracking);
}

TEST_CASE("ColorTracker::relocate moves the window the next frame starts from", "[track2d]") {
  std::mt19937 rng(4);
  // Two targets of one colour: relocated onto the second, the tracker follows it.
  Image<Rgb8> im = target_image(200, 120, 50, 60, 12, 10, 0, Rgb8{30, 200, 40}, rng);
  for (int y = 50; y <= 70; ++y)
    for (int x = 138; x <= 162; ++x) im(x, y) = im(x - 100, y);
  ColorTracker<Hist, float> tracker;
  REQUIRE(tracker.start(im.view(), PixelBox{36, 48, 64, 72}));
  REQUIRE(tracker.relocate(Window<float>{145.f, 58.f, 28.f, 24.f}));
  CHECK(tracker.window().cx == 145.f);
  CHECK(tracker.state() == TrackingState::Tracking);
  const ColorTrackReport<float> r = tracker.track(im.view());
  REQUIRE(r.status);
  CHECK(std::abs(r.ellipse.cx - 150.f) < 1.f);
  CHECK(std::abs(r.ellipse.cy - 60.f) < 1.f);
}
