#pragma once
/// \file
/// Mean-shift and CAMSHIFT on a probability image (Comaniciu & Meer 2002; Bradski 1998).
///
/// Mean-shift moves a window to the centroid of the probability p(x, y) under it,
///
///     c = (sum x p, sum y p) / M00,   M00 = sum p   over the window's pixels,
///
/// until the move is below epsilon pixels or the window covers the same pixels as before (its
/// centroid would not change); centres are kept in sub-pixel units, and a window holding no
/// probability is a failure, not a result. CAMSHIFT then takes the second central moments
/// mu_pq of the converged window grown by a few pixels and fits the ellipse of the same
/// moments: orientation theta = 1/2 atan2(2 mu11, mu20 - mu02), full axis lengths
/// 4 sqrt(lambda_1,2) of the covariance mu / M00 (a uniform ellipse of semi-axes a, b has
/// variances a^2 / 4, b^2 / 4), and the next search window is the ellipse's bounding box, kept
/// at least min_size pixels on a side so it cannot collapse. A window longer than
/// 2 sampling_side pixels is read on a grid of every k-th pixel, k = floor(longer side /
/// sampling_side), each sample standing for its k x k cell (moments()).
///
/// `ColorTracker<Histogram>` runs this frame after frame on the back-projection of a colour
/// histogram (track2d/histogram.hpp) over a region around the window only, says how sure it
/// is (the mass against a reference mass, the mean probability in the ellipse), and when Lost
/// searches the whole frame for the window-sized block of most mass (an integral image) and
/// reports the result Uncertain until it is confirmed. Pixel (x, y) has its centre at (x, y).

#include <posekit/core/image.hpp>
#include <posekit/core/status.hpp>
#include <posekit/core/tracking_state.hpp>
#include <posekit/core/types.hpp>
#include <posekit/track2d/histogram.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

namespace posekit::track2d {

/// An axis-aligned window: centre (cx, cy) and size in pixels.
template <typename Scalar>
struct Window {
  Scalar cx = 0, cy = 0, width = 0, height = 0;

  static Window from_box(const PixelBox& b) noexcept {
    return Window{Scalar(b.x0 + b.x1) / 2, Scalar(b.y0 + b.y1) / 2, Scalar(b.x1 - b.x0 + 1), Scalar(b.y1 - b.y0 + 1)};
  }
  /// Finite, at least one pixel on a side, and within 1e7 px of the origin.
  bool valid() const noexcept {
    const auto ok = [](Scalar v) { return std::isfinite(double(v)) && std::abs(double(v)) < 1e7; };
    return ok(cx) && ok(cy) && ok(width) && ok(height) && width >= 1 && height >= 1;
  }
  /// The pixels it covers (precondition: valid()).
  PixelBox box() const noexcept {
    const int x0 = int(std::lround(double(cx) - (double(width) - 1) / 2));
    const int y0 = int(std::lround(double(cy) - (double(height) - 1) / 2));
    return PixelBox{x0, y0, x0 + std::max(1, int(std::lround(double(width)))) - 1,
                    y0 + std::max(1, int(std::lround(double(height)))) - 1};
  }
};

/// The ellipse of a window's moments: centre, full axis lengths (major >= minor) in pixels,
/// and the major axis's angle in radians from +x towards +y (image rows grow downwards).
template <typename Scalar>
struct Ellipse {
  Scalar cx = 0, cy = 0, major = 0, minor = 0, angle = 0;
};

/// The box clipped to a width x height image (empty when they do not meet).
inline PixelBox clip_box(const PixelBox& b, int width, int height) noexcept {
  return PixelBox{std::max(b.x0, 0), std::max(b.y0, 0), std::min(b.x1, width - 1), std::min(b.y1, height - 1)};
}

/// Zeroth, first and second central moments of p over a box inside the image; the centroid in
/// image coordinates.
struct Moments {
  double m00 = 0, cx = 0, cy = 0, mu20 = 0, mu11 = 0, mu02 = 0;
};

/// The moments of p over `b`; with SecondOrder false the mu_pq are left 0 (mean-shift needs
/// only the centroid). With step k > 1 only the pixels whose coordinates are both multiples of
/// k are read, each standing for the k x k pixels of its cell: the sums are k^2 times the
/// samples', so masses compare with a dense window's.
template <bool SecondOrder = true, typename Scalar>
Moments moments(ImageView<const Scalar> p, const PixelBox& b, int step = 1) noexcept {
  double s = 0, sx = 0, sy = 0, sxx = 0, sxy = 0, syy = 0;
  const int x_first = detail::first_on_grid(b.x0, step), y_first = detail::first_on_grid(b.y0, step);
  for (int y = y_first; y <= b.y1; y += step) {
    const Scalar* row = p.row(y);
    const double dy = y - b.y0;
    Scalar r = 0, rx = 0, rxx = 0;
    int x = x_first;
    if (step == 1) {
      // A row's sums stay small enough for Scalar; eight independent partial sums let the
      // compiler use vector lanes without reordering a sum.
      constexpr int kLanes = 8;
      Scalar r8[kLanes] = {}, rx8[kLanes] = {}, rxx8[kLanes] = {};
      for (; x + kLanes <= b.x1 + 1; x += kLanes)
        for (int l = 0; l < kLanes; ++l) {
          const Scalar v = row[x + l], dx = Scalar(x + l - b.x0);
          r8[l] += v;
          rx8[l] += v * dx;
          if constexpr (SecondOrder) rxx8[l] += v * dx * dx;
        }
      for (int l = 0; l < kLanes; ++l) r += r8[l], rx += rx8[l], rxx += rxx8[l];
    }
    for (; x <= b.x1; x += step) {
      const Scalar v = row[x], dx = Scalar(x - b.x0);
      r += v;
      rx += v * dx;
      if constexpr (SecondOrder) rxx += v * dx * dx;
    }
    s += double(r), sx += double(rx), sy += double(r) * dy;
    if constexpr (SecondOrder) sxx += double(rxx), syy += double(r) * dy * dy, sxy += double(rx) * dy;
  }
  const double cell = double(step) * double(step);
  s *= cell, sx *= cell, sy *= cell, sxx *= cell, sxy *= cell, syy *= cell;
  Moments m;
  m.m00 = s;
  if (!(s > 0)) return m;
  const double mx = sx / s, my = sy / s;
  m.cx = b.x0 + mx, m.cy = b.y0 + my;
  if constexpr (SecondOrder) m.mu20 = sxx - s * mx * mx, m.mu11 = sxy - s * mx * my, m.mu02 = syy - s * my * my;
  return m;
}

struct MeanShiftOptions {
  int max_iterations = 20;  ///< moves at most
  double epsilon = 0.1;     ///< converged when the centre moves less than this, pixels
  /// Read every step-th pixel of every step-th row (coordinates multiples of step; see
  /// moments()); 1 reads every pixel.
  int step = 1;
};

template <typename Scalar>
struct MeanShiftResult {
  Status status;
  Window<Scalar> window;  ///< the converged window (the start when not Ok)
  double mass = 0;        ///< M00 under the last window
  int iterations = 0;
  bool converged = false;  ///< false: the iteration cap came first
};

/// Mean-shift of `start` on a probability image (values >= 0). Ok (converged or at the cap);
/// EmptyInput for an empty image or a window with no probability, InvalidArgument for a bad
/// window or options, OutOfImage for a window outside the image.
template <typename Scalar>
MeanShiftResult<Scalar> mean_shift(ImageView<const Scalar> probability, const Window<Scalar>& start,
                                   const MeanShiftOptions& options = MeanShiftOptions{}) {
  MeanShiftResult<Scalar> out;
  out.window = start;
  if (const Status s = probability.validate(); !s) return out.status = s, out;
  if (!start.valid() || options.max_iterations < 1 || !(options.epsilon > 0) || options.step < 1)
    return out.status = Status(StatusCode::InvalidArgument, "track2d::mean_shift: a bad window or options"), out;
  Window<Scalar> w = start;
  PixelBox box = clip_box(w.box(), probability.width(), probability.height());
  if (box.empty())
    return out.status = Status(StatusCode::OutOfImage, "track2d::mean_shift: the window is outside the image"), out;
  double mass = 0;
  for (int it = 0; it < options.max_iterations; ++it) {
    const Moments m = moments<false>(probability, box, options.step);
    if (!(m.m00 > 0))
      return out.status = Status(StatusCode::EmptyInput, "track2d::mean_shift: no probability under the window"), out;
    mass = m.m00;
    const double dx = m.cx - double(w.cx), dy = m.cy - double(w.cy);
    w.cx = Scalar(m.cx), w.cy = Scalar(m.cy);
    ++out.iterations;
    const PixelBox next = clip_box(w.box(), probability.width(), probability.height());
    const bool same_pixels = next.x0 == box.x0 && next.x1 == box.x1 && next.y0 == box.y0 && next.y1 == box.y1;
    box = next;
    if (dx * dx + dy * dy < options.epsilon * options.epsilon || same_pixels) {
      out.converged = true;
      break;
    }
  }
  out.window = w;
  out.mass = mass;
  return out;
}

struct CamShiftOptions {
  MeanShiftOptions mean_shift;
  int grow = 10;        ///< the moments are taken over the converged window grown by this, pixels
  double min_size = 8;  ///< the next window's sides are at least this, pixels
  /// A window whose longer side is L pixels is read on a grid of step k = max(mean_shift.step,
  /// floor(L / sampling_side)) pixels, so its longer side keeps at least sampling_side samples;
  /// 0: mean_shift.step alone.
  int sampling_side = 64;
};

/// The grid step camshift() reads `window` on (CamShiftOptions::sampling_side).
template <typename Scalar>
int sampling_step(const Window<Scalar>& window, const CamShiftOptions& options) noexcept {
  const int step = std::max(1, options.mean_shift.step);
  if (options.sampling_side <= 0 || !window.valid()) return step;
  const double longer = std::max(double(window.width), double(window.height));
  return std::max(step, int(longer / options.sampling_side));
}

template <typename Scalar>
struct CamShiftResult {
  Status status;
  Ellipse<Scalar> ellipse;
  Window<Scalar> window;  ///< the next search window: the ellipse's bounding box
  double mass = 0;        ///< M00 over the grown window
  int iterations = 0;     ///< mean-shift moves
  bool converged = false;
};

/// One CAMSHIFT step on a probability image. Statuses as mean_shift's.
template <typename Scalar>
CamShiftResult<Scalar> camshift(ImageView<const Scalar> probability, const Window<Scalar>& start,
                                const CamShiftOptions& options = CamShiftOptions{}) {
  CamShiftResult<Scalar> out;
  out.window = start;
  if (options.grow < 0 || !(options.min_size >= 1) || options.sampling_side < 0)
    return out.status = Status(StatusCode::InvalidArgument, "track2d::camshift: grow < 0, min_size < 1 or sampling_side < 0"),
           out;
  MeanShiftOptions mean_shift_options = options.mean_shift;
  mean_shift_options.step = sampling_step(start, options);
  const MeanShiftResult<Scalar> ms = mean_shift(probability, start, mean_shift_options);
  out.iterations = ms.iterations;
  if (!ms.status) return out.status = ms.status, out;
  const PixelBox box = clip_box(ms.window.box().dilated(options.grow, probability.width(), probability.height()),
                                probability.width(), probability.height());
  const Moments m = moments(probability, box, mean_shift_options.step);
  if (!(m.m00 > 0)) return out.status = Status(StatusCode::EmptyInput, "track2d::camshift: no probability under the window"), out;
  const double a = m.mu20 / m.m00, b = m.mu11 / m.m00, c = m.mu02 / m.m00;
  const double root = std::sqrt((a - c) * (a - c) + 4 * b * b);
  const double l1 = std::max(0.0, (a + c + root) / 2), l2 = std::max(0.0, (a + c - root) / 2);
  const double theta = 0.5 * std::atan2(2 * b, a - c);
  out.ellipse = Ellipse<Scalar>{Scalar(m.cx), Scalar(m.cy), Scalar(4 * std::sqrt(l1)), Scalar(4 * std::sqrt(l2)), Scalar(theta)};
  const double A = 2 * std::sqrt(l1), B = 2 * std::sqrt(l2), ct = std::cos(theta), st = std::sin(theta);
  const double half_w = std::sqrt(A * A * ct * ct + B * B * st * st), half_h = std::sqrt(A * A * st * st + B * B * ct * ct);
  out.window = Window<Scalar>{Scalar(m.cx), Scalar(m.cy), Scalar(std::max(options.min_size, 2 * half_w)),
                              Scalar(std::max(options.min_size, 2 * half_h))};
  out.mass = m.m00;
  out.converged = ms.converged;
  return out;
}

/// What ColorTracker::track says about a frame.
template <typename Scalar>
struct ColorTrackReport {
  Status status;  ///< not Ok: the frame was refused (state unchanged)
  TrackingState state = TrackingState::Lost;
  Ellipse<Scalar> ellipse;   ///< this frame's ellipse (the last good one when Lost)
  Window<Scalar> window;     ///< the window the next frame starts from
  double mass = 0;           ///< probability mass under the window
  double mass_ratio = 0;     ///< mass / the reference mass
  double density = 0;        ///< mass / the ellipse's area: the mean probability inside it
  double density_ratio = 0;  ///< density / the reference density
  int iterations = 0;        ///< mean-shift moves
  bool searched = false;     ///< the whole frame was searched (re-acquisition)
  const char* reason = "";   ///< why the state is not Tracking
};

/// CAMSHIFT on a colour histogram's back-projection, with confidence and re-acquisition.
template <typename Histogram, typename Scalar = float>
class ColorTracker {
  static_assert(is_color_histogram_v<Histogram>,
                "posekit::track2d::ColorTracker: Histogram must provide kBins, index(Rgb8), bins(), ready(), build(), "
                "weigh_background() and update() (see is_color_histogram_v in track2d/histogram.hpp)");

 public:
  struct Options {
    CamShiftOptions camshift;
    double search_margin = 0.5;    ///< back-projected around the window: this times its larger side, plus 8 px
    double lost_mass = 0.25;       ///< Lost below this fraction of the reference mass
    double uncertain_mass = 0.5;   ///< Uncertain below this fraction (or above 1 / this)
    double min_density = 0.25;     ///< Lost when the ellipse's mean probability is below this fraction of the reference's
    double reference_rate = 0.05;  ///< the reference mass follows Tracking frames' mass at this rate
    float histogram_rate = 0;      ///< a fresh histogram of each Tracking frame is blended in at this rate (0: fixed)
    int search_step = 4;           ///< re-acquisition tries window positions this many pixels apart
    double max_growth = 1.25;      ///< a side grows or shrinks by at most this factor a frame
    /// start() weighs the histogram by the colours around the window (ColorHistogram::
    /// weigh_background over the window grown by half its size on every side).
    bool background_weighted = true;
    BackgroundWeighting background_rule = BackgroundWeighting::MinRatio;  ///< how the surround weighs the bins
  };

  explicit ColorTracker(const Histogram& prototype = Histogram{}, const Options& options = Options{})
      : histogram_(prototype), options_(options) {}

  /// Learns the histogram from `window` of `image` (where `mask` is non-zero, if given), then
  /// runs CAMSHIFT on this frame for the reference mass. Allocates the frame buffers. Ok, or
  /// InvalidArgument for options out of range, or the histogram's Status, or camshift's; the
  /// tracker is unchanged unless Ok.
  Status start(ImageView<const Rgb8> image, PixelBox window, ImageView<const std::uint8_t> mask = {}) {
    const Options& o = options_;
    const auto unit = [](double v) { return v >= 0 && v <= 1; };
    if (!(o.search_margin >= 0) || !unit(o.lost_mass) || !unit(o.uncertain_mass) || !unit(o.min_density) ||
        !unit(o.reference_rate) || !unit(o.histogram_rate) || o.search_step < 1 || !(o.max_growth >= 1))
      return Status(StatusCode::InvalidArgument,
                    "track2d::ColorTracker: search_margin < 0, a fraction outside [0, 1], search_step < 1 or max_growth < 1");
    Histogram h = histogram_;
    if (const Status s = learn(image, window, mask, h); !s) return s;
    Image<Scalar> probability(image.width(), image.height(), Scalar(0));
    const PixelBox whole = PixelBox::whole(image.width(), image.height());
    if (const Status s = back_project(h, image, whole, probability.view()); !s) return s;
    const CamShiftResult<Scalar> r =
        camshift(ImageView<const Scalar>(probability.view()), Window<Scalar>::from_box(window), options_.camshift);
    if (!r.status) return r.status;
    histogram_ = h;
    probability_ = std::move(probability);
    integral_.assign(std::size_t(image.width() + 1) * std::size_t(image.height() + 1), 0.0);
    window_ = r.window;
    ellipse_ = r.ellipse;
    reference_mass_ = r.mass;
    reference_density_ = density_of(r);
    state_ = TrackingState::Tracking;
    roi_ = whole;
    started_ = true;
    return Status::ok();
  }

  /// Tracks the window into `image` (the start frame's size). Refused frames (not started,
  /// empty image, SizeMismatch) leave the tracker unchanged; a frame that supports no window is
  /// Lost, keeps the last good window, and the next frame searches the whole image.
  ColorTrackReport<Scalar> track(ImageView<const Rgb8> image) {
    ColorTrackReport<Scalar> report;
    report.window = window_;
    report.ellipse = ellipse_;
    if (!started_) return report.status = Status(StatusCode::InvalidArgument, "track2d::ColorTracker: start() first"), report;
    if (const Status s = image.validate(); !s) return report.status = s, report;
    if (image.width() != probability_.width() || image.height() != probability_.height())
      return report.status =
                 Status(StatusCode::SizeMismatch, "track2d::ColorTracker: the frame's size differs from the start frame's"),
             report;
    CamShiftResult<Scalar> r;
    if (state_ != TrackingState::Lost) r = follow(image);
    if (state_ == TrackingState::Lost || !r.status) {
      r = search(image);
      report.searched = true;
    }
    judge(image, r, report);
    return report;
  }

  /// Moves the window to a caller's better estimate of it (e.g. a 6-DoF tracker's projected
  /// model) for the next frame to start from; the histogram, references and state are kept.
  /// InvalidArgument for an invalid window or before start(), and the window is unchanged.
  Status relocate(const Window<Scalar>& window) {
    if (!started_) return Status(StatusCode::InvalidArgument, "track2d::ColorTracker: start() first");
    if (!window.valid()) return Status(StatusCode::InvalidArgument, "track2d::ColorTracker: the window is not valid");
    window_ = window;
    return Status::ok();
  }

  TrackingState state() const noexcept { return state_; }
  const Window<Scalar>& window() const noexcept { return window_; }
  const Ellipse<Scalar>& ellipse() const noexcept { return ellipse_; }
  const Histogram& histogram() const noexcept { return histogram_; }
  double reference_mass() const noexcept { return reference_mass_; }
  /// The last back-projection; valid inside roi() only, and there on the grid of
  /// sampling_step(window) when the window was large (CamShiftOptions::sampling_side).
  ImageView<const Scalar> probability() const noexcept { return probability_.view(); }
  PixelBox roi() const noexcept { return roi_; }
  const Options& options() const noexcept { return options_; }

 private:
  /// CAMSHIFT from the window on the back-projection of a region around it.
  CamShiftResult<Scalar> follow(ImageView<const Rgb8> image) {
    const int margin = int(options_.search_margin * double(std::max(window_.width, window_.height))) + 8;
    roi_ = clip_box(window_.box().dilated(margin, image.width(), image.height()), image.width(), image.height());
    CamShiftResult<Scalar> r;
    if (roi_.empty()) return r.status = Status(StatusCode::OutOfImage, "track2d::ColorTracker: the window left the image"), r;
    // camshift() reads a window of window_'s size on this grid; the region starts on it, so
    // the sub-view's grid is the image's.
    const int step = sampling_step(window_, options_.camshift);
    roi_.x0 -= roi_.x0 % step, roi_.y0 -= roi_.y0 % step;
    (void)back_project(histogram_, image, roi_, probability_.view(), step);
    const ImageView<const Scalar> sub =
        ImageView<const Scalar>(probability_.view()).sub_view(roi_.x0, roi_.y0, roi_.x1 - roi_.x0 + 1, roi_.y1 - roi_.y0 + 1);
    Window<Scalar> start = window_;
    start.cx -= Scalar(roi_.x0), start.cy -= Scalar(roi_.y0);
    r = camshift(sub, start, options_.camshift);
    r.window.cx += Scalar(roi_.x0), r.window.cy += Scalar(roi_.y0);
    r.ellipse.cx += Scalar(roi_.x0), r.ellipse.cy += Scalar(roi_.y0);
    return r;
  }

  /// Re-acquisition: the whole frame back-projected (on the window's sampling grid), the
  /// window-sized block of most mass found on a grid of positions through an integral image of
  /// the samples, CAMSHIFT from there.
  CamShiftResult<Scalar> search(ImageView<const Rgb8> image) {
    const int W = image.width(), H = image.height();
    roi_ = PixelBox::whole(W, H);
    const int w = std::clamp(int(std::lround(double(window_.width))), 1, W),
              h = std::clamp(int(std::lround(double(window_.height))), 1, H);
    // camshift() reads the w x h start window on this grid.
    const int k = sampling_step(Window<Scalar>{0, 0, Scalar(w), Scalar(h)}, options_.camshift);
    (void)back_project(histogram_, image, roi_, probability_.view(), k);
    // Sample (i k, j k) is cell (i, j); integral_ holds (W + 1) (H + 1) >= the cells' entries.
    const int cells_x = (W + k - 1) / k, cells_y = (H + k - 1) / k;
    const std::size_t stride = std::size_t(cells_x) + 1;
    std::fill(integral_.begin(), integral_.begin() + std::ptrdiff_t(stride), 0.0);  // row 0
    for (int j = 0; j < cells_y; ++j) {
      integral_[std::size_t(j + 1) * stride] = 0;  // column 0
      const Scalar* row = probability_.view().row(j * k);
      double run = 0;
      for (int i = 0; i < cells_x; ++i) {
        run += double(row[i * k]);
        integral_[std::size_t(j + 1) * stride + std::size_t(i + 1)] =
            integral_[std::size_t(j) * stride + std::size_t(i + 1)] + run;
      }
    }
    const int wc = std::max(1, w / k), hc = std::max(1, h / k);
    const auto at = [&](int i, int j) { return integral_[std::size_t(j) * stride + std::size_t(i)]; };
    double best = -1;
    int bi = 0, bj = 0;
    const int step = std::max(1, options_.search_step / k);
    for (int j = 0; j + hc <= cells_y; j += step)
      for (int i = 0; i + wc <= cells_x; i += step) {
        const double m = at(i + wc, j + hc) - at(i, j + hc) - at(i + wc, j) + at(i, j);
        if (m > best) best = m, bi = i, bj = j;
      }
    const Window<Scalar> start{Scalar(bi * k + (w - 1) / 2.0), Scalar(bj * k + (h - 1) / 2.0), Scalar(w), Scalar(h)};
    return camshift(ImageView<const Scalar>(probability_.view()), start, options_.camshift);
  }

  /// Blends into the histogram, at histogram_rate, a fresh one of the box of 0.7 times the
  /// ellipse's bounding box about its centre (for an axis-aligned ellipse about the largest box
  /// inside it: the object's pixels, few of its surround's), weighed by its surround as start()
  /// weighs; a frame whose fresh histogram fails leaves it as it is.
  void adapt(ImageView<const Rgb8> image, const Ellipse<Scalar>& e) {
    const double c = std::cos(double(e.angle)), s = std::sin(double(e.angle));
    const double hw = 0.35 * std::hypot(double(e.major) * c, double(e.minor) * s),
                 hh = 0.35 * std::hypot(double(e.major) * s, double(e.minor) * c);
    const PixelBox inner{int(std::lround(double(e.cx) - hw)), int(std::lround(double(e.cy) - hh)),
                         int(std::lround(double(e.cx) + hw)), int(std::lround(double(e.cy) + hh))};
    if (inner.empty()) return;
    Histogram fresh = histogram_;
    if (learn(image, inner, {}, fresh)) (void)histogram_.blend(fresh, options_.histogram_rate);
  }

  /// `h` built from `window` (where `mask` is non-zero) and, with background_weighted, weighed
  /// by the surround: the window grown by half its larger side (+1 px) on every side.
  Status learn(ImageView<const Rgb8> image, const PixelBox& window, ImageView<const std::uint8_t> mask, Histogram& h) const {
    if (const Status s = h.build(image, window, mask); !s) return s;
    if (!options_.background_weighted) return Status::ok();
    const int margin = std::max(window.x1 - window.x0, window.y1 - window.y0) / 2 + 1;
    return h.weigh_background(image, window, window.dilated(margin, image.width(), image.height()), options_.background_rule);
  }

  /// The mean probability inside the ellipse.
  static double density_of(const CamShiftResult<Scalar>& r) {
    return r.mass / (kPi / 4 * std::max(1.0, double(r.ellipse.major)) * std::max(1.0, double(r.ellipse.minor)));
  }

  /// The state from the mass and the density; the window and the reference updated when the
  /// frame supports them.
  void judge(ImageView<const Rgb8> image, const CamShiftResult<Scalar>& r, ColorTrackReport<Scalar>& report) {
    report.iterations = r.iterations;
    report.mass = r.mass;
    report.mass_ratio = reference_mass_ > 0 ? r.mass / reference_mass_ : 0;
    report.density = density_of(r);
    report.density_ratio = reference_density_ > 0 ? report.density / reference_density_ : 0;
    TrackingState state = TrackingState::Tracking;
    if (!r.status)
      state = TrackingState::Lost, report.reason = "no probability under the window";
    else if (report.mass_ratio < options_.lost_mass)
      state = TrackingState::Lost, report.reason = "too little mass";
    else if (report.density_ratio < options_.min_density)
      state = TrackingState::Lost, report.reason = "the ellipse is mostly empty";
    else if (report.searched)
      state = TrackingState::Uncertain, report.reason = "re-acquired by a search of the frame";
    else if (report.mass_ratio < options_.uncertain_mass || report.mass_ratio * options_.uncertain_mass > 1)
      state = TrackingState::Uncertain, report.reason = "the mass changed a lot";
    if (state != TrackingState::Lost) {
      const Window<Scalar> previous = window_;
      window_ = r.window;
      if (!report.searched) {
        const auto limit = [this](Scalar v, Scalar before) {
          return std::clamp(v, Scalar(double(before) / options_.max_growth), Scalar(double(before) * options_.max_growth));
        };
        window_.width = limit(window_.width, previous.width);
        window_.height = limit(window_.height, previous.height);
      }
      ellipse_ = r.ellipse;
    }
    if (state == TrackingState::Tracking) {
      reference_mass_ += options_.reference_rate * (r.mass - reference_mass_);
      reference_density_ += options_.reference_rate * (report.density - reference_density_);
      if (options_.histogram_rate > 0) adapt(image, r.ellipse);
    }
    state_ = state;
    report.state = state;
    report.window = window_;
    report.ellipse = ellipse_;
  }

  Histogram histogram_;
  Options options_;
  Image<Scalar> probability_;
  std::vector<double> integral_;
  Window<Scalar> window_;
  Ellipse<Scalar> ellipse_;
  PixelBox roi_;
  double reference_mass_ = 0;
  double reference_density_ = 0;
  TrackingState state_ = TrackingState::Lost;
  bool started_ = false;
};

}  // namespace posekit::track2d
