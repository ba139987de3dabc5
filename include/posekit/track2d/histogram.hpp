#pragma once
/// \file
/// Colour histograms for 2D tracking (Bradski 1998; Swain & Ballard 1991 for back-projection).
///
/// Pixels are 8-bit RGB (`Rgb8`, three bytes a pixel as decoders write them). Their hue,
/// saturation and value follow Smith's hexcone (Smith 1978) in OpenCV's 8-bit units, so
/// thresholds carry over from its CAMSHIFT demo:
///
///     V = max(R, G, B),  S = 255 (V - min) / V,
///     H = 30 (G - B) / (V - min)         if V = R   (mod 180)
///         60 + 30 (B - R) / (V - min)    if V = G
///         120 + 30 (R - G) / (V - min)   if V = B,      H in [0, 180), two degrees a unit
///
/// HSV is kept (rather than a chroma space such as normalised rg) because hue alone is the
/// cue that survives shading, and its known instability where S or V is low is handled by a
/// mask: a pixel with S < s_min, V < v_min or V > v_max is neither counted nor back-projected
/// (Bradski's pitfall; OpenCV's demo masks S < 30 and V < 10).
///
/// `ColorHistogram<HueBins, SatBins>` (SatBins = 1: a hue histogram) counts the unmasked pixels
/// of a window or a mask into HueBins x SatBins bins, bin (h HueBins / 180, s SatBins / 256),
/// normalised so that its largest bin is 1; the back-projection of a pixel is its bin's value,
/// in [0, 1], and 0 for a masked pixel. `RgbHistogram<Bits>` bins the RGB cube itself (no
/// conversion, no mask): the cheaper and, against a surround, the more discriminative of the
/// two, but not invariant to shading or exposure. Either is weighed by the colours around
/// the window (BackgroundWeighting) and can follow fresh histograms (`blend`). Fixed size;
/// nothing is allocated.

#include <posekit/core/image.hpp>
#include <posekit/core/status.hpp>

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <type_traits>
#include <utility>

namespace posekit::track2d {

/// An 8-bit RGB pixel, three bytes (R, G, B) as interleaved RGB buffers hold them.
struct Rgb8 {
  std::uint8_t r = 0, g = 0, b = 0;
};
static_assert(sizeof(Rgb8) == 3, "posekit::track2d::Rgb8 must be three bytes so interleaved RGB buffers can be viewed as it");

/// Hue in [0, 180) (two degrees a unit), saturation and value in [0, 255].
struct Hsv8 {
  std::uint8_t h = 0, s = 0, v = 0;
};

namespace detail {

/// round(k 2^16 / d) for d in [1, 255] (index 0 unused): divisions as multiplications.
template <int K>
struct Reciprocals {
  std::array<std::int32_t, 256> value{};
  constexpr Reciprocals() {
    for (int d = 1; d < 256; ++d) value[std::size_t(d)] = (K * 65536 + d / 2) / d;
  }
};
inline constexpr Reciprocals<30> kInverse30{};
inline constexpr Reciprocals<255> kInverse255{};

/// The first multiple of step at or after v (v >= 0): where a sampling grid starts.
constexpr int first_on_grid(int v, int step) noexcept { return (v + step - 1) / step * step; }

}  // namespace detail

/// The hexcone hue, saturation and value of an RGB pixel (formula in the file comment), rounded.
/// Written with selects rather than branches (colours in a texture defeat branch prediction);
/// the reciprocal tables hold 0 at index 0, so a grey pixel gets hue and saturation 0.
constexpr Hsv8 to_hsv(Rgb8 p) noexcept {
  const int r = p.r, g = p.g, b = p.b;
  const int v = r > g ? (r > b ? r : b) : (g > b ? g : b);
  const int lo = r < g ? (r < b ? r : b) : (g < b ? g : b);
  const int diff = v - lo;
  const bool is_r = v == r, is_g = !is_r && v == g;
  const int num = is_r ? g - b : is_g ? b - r : r - g;
  const int base = is_r ? 0 : is_g ? 60 : 120;
  const int q = ((num < 0 ? -num : num) * detail::kInverse30.value[std::size_t(diff)] + 32768) >> 16;
  int h = base + (num < 0 ? -q : q);
  h += h < 0 ? 180 : 0;
  h -= h >= 180 ? 180 : 0;
  Hsv8 out;
  out.h = std::uint8_t(h);
  out.s = std::uint8_t((diff * detail::kInverse255.value[std::size_t(v)] + 32768) >> 16);
  out.v = std::uint8_t(v);
  return out;
}

/// Which pixels a histogram ignores: those whose hue is unreliable.
struct ColorMask {
  int s_min = 30;   ///< saturation below this is masked (0-255)
  int v_min = 10;   ///< value below this is masked (0-255)
  int v_max = 255;  ///< value above this is masked (0-255)

  constexpr bool masked(const Hsv8& c) const noexcept { return (c.s < s_min) | (c.v < v_min) | (c.v > v_max); }
  /// Ok, or InvalidArgument for a bound outside [0, 255] or v_min > v_max.
  Status validate() const noexcept {
    if (s_min < 0 || s_min > 255 || v_min < 0 || v_min > 255 || v_max < 0 || v_max > 255 || v_min > v_max)
      return Status(StatusCode::InvalidArgument, "track2d::ColorMask: bounds must be in [0, 255] with v_min <= v_max");
    return Status::ok();
  }
};

/// How `weigh_background` uses the colours b_u of a surround (counts of bin u outside the
/// window) against the window's own counts o_u.
enum class BackgroundWeighting {
  /// Comaniciu, Ramesh & Meer's background-weighted histogram (2003): bin u scaled by
  /// min(1, b* / b_u), b* the least non-zero b_u; colours common around the target count less.
  MinRatio,
  /// The object-surround posterior P(object | u) = o_u / (o_u + b_u) (Possegger, Mauthner &
  /// Bischof 2015): a colour counts by the share of its pixels that lie in the window, so one
  /// seen as often around the window as in it scores 1/2 at most.
  Posterior,
  /// The contrast of the colour's frequencies, max(0, (o_u / N_o - b_u / N_b) / (o_u / N_o +
  /// b_u / N_b)), N_o and N_b the pixels counted in the window and around it: 2 P - 1 of the
  /// posterior with equal priors, so a colour no more frequent in the window than around it
  /// (the background inside a window) scores 0, one only in the window 1.
  Contrast,
};

namespace detail {

/// The bins, their counting and weighting, shared by the histogram types below; `Derived`
/// provides `index(Rgb8)` (the bin, kBins for an ignored pixel) and `check()` (its settings'
/// Status).
template <typename Derived, int Bins>
class BinnedHistogram {
 public:
  static constexpr int kBins = Bins;

  /// True once a build succeeded.
  bool ready() const noexcept { return ready_; }
  /// Bin values, largest 1 (all 0 before a build).
  const std::array<float, kBins>& bins() const noexcept { return bins_; }
  /// Pixels counted by the last build (or by the update's fresh histogram).
  std::size_t pixels() const noexcept { return pixels_; }

  /// The bin of a pixel, or -1 when the histogram ignores it.
  int bin(Rgb8 p) const noexcept {
    const int k = self().index(p);
    return k == kBins ? -1 : k;
  }
  /// The back-projection of one pixel: its bin's value, 0 when ignored.
  float probability(Rgb8 p) const noexcept {
    const int k = bin(p);
    return k < 0 ? 0.0f : bins_[std::size_t(k)];
  }

  /// Counts the pixels of `window` (clipped to the image) that the histogram does not ignore,
  /// only where `mask` (same size as the image, optional) is non-zero. Ok; EmptyInput for an
  /// empty image or window, InvalidArgument for bad settings or stride, SizeMismatch for a mask
  /// of another size, OutOfImage for a window outside the image, Degenerate when every pixel is
  /// ignored. The histogram is unchanged unless Ok.
  Status build(ImageView<const Rgb8> image, PixelBox window, ImageView<const std::uint8_t> mask = {}) {
    std::array<float, kBins> counts{};
    std::size_t n = 0;
    const Status s = count(image, window, mask, counts, n);
    if (!s) return s;
    normalise(counts);
    bins_ = counts;
    pixels_ = n;
    ready_ = true;
    return Status::ok();
  }

  /// Weighs the bins by the colours b of `surround` outside `window` (see BackgroundWeighting;
  /// the Posterior rule counts the window's pixels o afresh); the largest bin is set to 1
  /// again; a surround with no counted pixel leaves the bins as they are. Ok, or build()'s
  /// Statuses for the image and the surround (Degenerate when no target bin survives);
  /// unchanged unless Ok.
  Status weigh_background(ImageView<const Rgb8> image, PixelBox window, PixelBox surround,
                          BackgroundWeighting rule = BackgroundWeighting::MinRatio) {
    if (!ready_) return Status(StatusCode::InvalidArgument, "track2d::weigh_background: build() first");
    std::array<float, kBins> background{};
    std::size_t n = 0;
    if (const Status s = count(image, surround, {}, background, n, &window); !s)
      return s.code() == StatusCode::Degenerate ? Status::ok() : s;  // nothing around to weigh by
    std::array<float, kBins> weighted = bins_;
    if (rule != BackgroundWeighting::MinRatio) {
      std::array<float, kBins> object{};
      std::size_t n_object = 0;
      if (const Status s = count(image, window, {}, object, n_object); !s) return s;
      const bool contrast = rule == BackgroundWeighting::Contrast;
      const float scale = contrast ? float(n_object) / float(n) : 1.0f;  // b_u N_o / N_b: frequencies compared
      for (int k = 0; k < kBins; ++k) {
        const float o = object[std::size_t(k)], b = scale * background[std::size_t(k)], total = o + b;
        weighted[std::size_t(k)] = !(total > 0) ? 0.0f : contrast ? std::max(0.0f, (o - b) / total) : o / total;
      }
    } else {
      float least = 0;
      for (float b : background)
        if (b > 0 && (least == 0 || b < least)) least = b;
      for (int k = 0; k < kBins; ++k) {
        const float b = background[std::size_t(k)];
        if (b > least) weighted[std::size_t(k)] *= least / b;
      }
    }
    float top = 0;
    for (float v : weighted) top = std::max(top, v);
    if (!(top > 0)) return Status(StatusCode::Degenerate, "track2d::weigh_background: no target colour survives");
    normalise(weighted);
    bins_ = weighted;
    return Status::ok();
  }

  /// Blends in the histogram of `window`: bins = (1 - rate) bins + rate fresh, then the largest
  /// set to 1 again. rate in [0, 1] (InvalidArgument otherwise; a histogram not yet built is
  /// built). Statuses as build(); unchanged unless Ok.
  Status update(ImageView<const Rgb8> image, PixelBox window, float rate, ImageView<const std::uint8_t> mask = {}) {
    if (!(rate >= 0 && rate <= 1)) return Status(StatusCode::InvalidArgument, "track2d::update: rate outside [0, 1]");
    if (!ready_) return build(image, window, mask);
    std::array<float, kBins> fresh{};
    std::size_t n = 0;
    const Status s = count(image, window, mask, fresh, n);
    if (!s) return s;
    normalise(fresh);
    for (int k = 0; k < kBins; ++k) fresh[std::size_t(k)] = (1 - rate) * bins_[std::size_t(k)] + rate * fresh[std::size_t(k)];
    normalise(fresh);
    bins_ = fresh;
    pixels_ = n;
    return Status::ok();
  }

  /// bins = (1 - rate) bins + rate other's bins, the largest set to 1 again: a model that
  /// follows fresh histograms (each weighed by its own surround) without losing its weighting.
  /// InvalidArgument for a rate outside [0, 1] or a histogram not built; unchanged unless Ok.
  Status blend(const Derived& other, float rate) {
    if (!(rate >= 0 && rate <= 1)) return Status(StatusCode::InvalidArgument, "track2d::blend: rate outside [0, 1]");
    if (!ready_ || !other.ready()) return Status(StatusCode::InvalidArgument, "track2d::blend: both histograms must be built");
    std::array<float, kBins> mixed{};
    for (int k = 0; k < kBins; ++k)
      mixed[std::size_t(k)] = (1 - rate) * bins_[std::size_t(k)] + rate * other.bins()[std::size_t(k)];
    normalise(mixed);
    bins_ = mixed;
    return Status::ok();
  }

 private:
  const Derived& self() const noexcept { return static_cast<const Derived&>(*this); }

  /// Counts the pixels of `window` (clipped) not ignored, where `mask` is non-zero and outside
  /// `exclude` (if given).
  Status count(ImageView<const Rgb8> image, PixelBox window, ImageView<const std::uint8_t> mask, std::array<float, kBins>& counts,
               std::size_t& n, const PixelBox* exclude = nullptr) const {
    if (const Status s = image.validate(); !s) return s;
    if (const Status s = self().check(); !s) return s;
    if (!mask.empty() && (mask.width() != image.width() || mask.height() != image.height()))
      return Status(StatusCode::SizeMismatch, "track2d histogram: the mask's size differs from the image's");
    if (window.empty()) return Status(StatusCode::EmptyInput, "track2d histogram: the window is empty");
    const PixelBox w{std::max(window.x0, 0), std::max(window.y0, 0), std::min(window.x1, image.width() - 1),
                     std::min(window.y1, image.height() - 1)};
    if (w.empty()) return Status(StatusCode::OutOfImage, "track2d histogram: the window is outside the image");
    n = 0;
    for (int y = w.y0; y <= w.y1; ++y) {
      const Rgb8* row = image.row(y);
      const std::uint8_t* m = mask.empty() ? nullptr : mask.row(y);
      for (int x = w.x0; x <= w.x1; ++x) {
        if (m && m[x] == 0) continue;
        if (exclude && exclude->contains(x, y)) continue;
        const int k = bin(row[x]);
        if (k < 0) continue;
        counts[std::size_t(k)] += 1;
        ++n;
      }
    }
    if (n == 0)
      return Status(StatusCode::Degenerate, "track2d histogram: every pixel of the window is masked (low saturation or value)");
    return Status::ok();
  }

  static void normalise(std::array<float, kBins>& h) {
    float top = 0;
    for (float v : h) top = std::max(top, v);
    if (top > 0)
      for (float& v : h) v /= top;
  }

  std::array<float, kBins> bins_{};
  std::size_t pixels_ = 0;
  bool ready_ = false;
};

}  // namespace detail

/// A hue (SatBins = 1) or hue-saturation histogram; pixels the ColorMask drops are ignored.
template <int HueBins, int SatBins = 1>
class ColorHistogram : public detail::BinnedHistogram<ColorHistogram<HueBins, SatBins>, HueBins * SatBins> {
  static_assert(HueBins >= 1 && HueBins <= 180, "posekit::track2d::ColorHistogram: HueBins must be in [1, 180]");
  static_assert(SatBins >= 1 && SatBins <= 256, "posekit::track2d::ColorHistogram: SatBins must be in [1, 256]");

 public:
  static constexpr int kHueBins = HueBins;
  static constexpr int kSatBins = SatBins;
  static constexpr int kBins = HueBins * SatBins;

  explicit ColorHistogram(const ColorMask& mask = ColorMask{}) : mask_(mask) {}

  const ColorMask& mask() const noexcept { return mask_; }
  /// The bin of a pixel, (h HueBins / 180) SatBins + s SatBins / 256, or kBins when the mask
  /// ignores it (a select, not a branch).
  int index(Rgb8 p) const noexcept {
    const Hsv8 c = to_hsv(p);
    const int k = (int(c.h) * HueBins / 180) * SatBins + int(c.s) * SatBins / 256;
    return mask_.masked(c) ? kBins : k;
  }
  /// The mask's Status.
  Status check() const noexcept { return mask_.validate(); }

 private:
  ColorMask mask_;
};

/// A histogram of the RGB cube cut into 2^Bits levels a channel, (2^Bits)^3 bins: bin
/// (R >> (8 - Bits)) 2^(2 Bits) + (G >> (8 - Bits)) 2^Bits + (B >> (8 - Bits)). No pixel is
/// ignored and no colour conversion is made, so its back-projection costs a shift and a table
/// read a pixel; it does not separate hue from shading as HSV does, so it suits a target whose
/// lighting changes little, weighed against its surround (BackgroundWeighting::Contrast or
/// Posterior) and adapted (ColorTracker's histogram_rate).
template <int Bits = 4>
class RgbHistogram : public detail::BinnedHistogram<RgbHistogram<Bits>, 1 << (3 * Bits)> {
  static_assert(Bits >= 1 && Bits <= 4, "posekit::track2d::RgbHistogram: Bits must be in [1, 4] (16^3 bins at most)");

 public:
  static constexpr int kBits = Bits;
  static constexpr int kBins = 1 << (3 * Bits);

  /// The bin of a pixel (never kBins: no pixel is ignored).
  int index(Rgb8 p) const noexcept {
    constexpr int shift = 8 - Bits;
    return ((int(p.r) >> shift) << (2 * Bits)) | ((int(p.g) >> shift) << Bits) | (int(p.b) >> shift);
  }
  /// Always Ok: no settings.
  Status check() const noexcept { return Status::ok(); }
};

namespace detail {
template <typename H, typename = void>
struct is_color_histogram : std::false_type {};
template <typename H>
struct is_color_histogram<
    H,
    std::void_t<decltype(H::kBins), decltype(std::declval<const H&>().index(Rgb8{})), decltype(std::declval<const H&>().bins()),
                decltype(std::declval<const H&>().ready()),
                decltype(std::declval<H&>().build(ImageView<const Rgb8>{}, PixelBox{}, ImageView<const std::uint8_t>{})),
                decltype(std::declval<H&>().weigh_background(ImageView<const Rgb8>{}, PixelBox{}, PixelBox{},
                                                             BackgroundWeighting::MinRatio)),
                decltype(std::declval<H&>().update(ImageView<const Rgb8>{}, PixelBox{}, 0.0f, ImageView<const std::uint8_t>{})),
                decltype(std::declval<H&>().blend(std::declval<const H&>(), 0.0f))>> : std::true_type {};
}  // namespace detail

/// The histogram contract of back_project and ColorTracker: kBins, index(Rgb8) (the bin, kBins
/// when masked), bins() (kBins values), ready(), build(image, window, mask),
/// weigh_background(image, window, surround, BackgroundWeighting), update(image, window, rate, mask),
/// blend(other, rate).
template <typename H>
inline constexpr bool is_color_histogram_v = detail::is_color_histogram<H>::value;

/// Writes the back-projection of `image` through `histogram` into `probability` (the image's
/// size) over `roi` clipped to the image; pixels outside the ROI are not touched, nor, with
/// step k > 1, those whose coordinates are not both multiples of k. Ok, or the image's
/// EmptyInput / InvalidArgument, SizeMismatch, OutOfImage (the ROI misses the image),
/// InvalidArgument for a histogram never built or a step < 1.
template <typename Histogram, typename Scalar>
Status back_project(const Histogram& histogram, ImageView<const Rgb8> image, PixelBox roi, ImageView<Scalar> probability,
                    int step = 1) {
  static_assert(is_color_histogram_v<Histogram>,
                "posekit::track2d::back_project: Histogram must provide kBins, index(Rgb8), bins(), ready(), build(), "
                "weigh_background() and update() (see is_color_histogram_v in track2d/histogram.hpp)");
  if (const Status s = image.validate(); !s) return s;
  if (!histogram.ready()) return Status(StatusCode::InvalidArgument, "track2d::back_project: the histogram was never built");
  if (step < 1) return Status(StatusCode::InvalidArgument, "track2d::back_project: step < 1");
  if (probability.width() != image.width() || probability.height() != image.height() ||
      probability.stride() < probability.width())
    return Status(StatusCode::SizeMismatch, "track2d::back_project: the probability image's size differs from the image's");
  const PixelBox r{std::max(roi.x0, 0), std::max(roi.y0, 0), std::min(roi.x1, image.width() - 1),
                   std::min(roi.y1, image.height() - 1)};
  if (r.empty()) return Status(StatusCode::OutOfImage, "track2d::back_project: the region is outside the image");
  std::array<Scalar, Histogram::kBins + 1> table{};  // the bins, and 0 for a masked pixel
  for (int k = 0; k < Histogram::kBins; ++k) table[std::size_t(k)] = Scalar(histogram.bins()[std::size_t(k)]);
  const int x_first = detail::first_on_grid(r.x0, step), y_first = detail::first_on_grid(r.y0, step);
  for (int y = y_first; y <= r.y1; y += step) {
    const Rgb8* in = image.row(y);
    Scalar* out = probability.row(y);
    if (step == 1)
      for (int x = r.x0; x <= r.x1; ++x) out[x] = table[std::size_t(histogram.index(in[x]))];
    else
      for (int x = x_first; x <= r.x1; x += step) out[x] = table[std::size_t(histogram.index(in[x]))];
  }
  return Status::ok();
}

}  // namespace posekit::track2d
