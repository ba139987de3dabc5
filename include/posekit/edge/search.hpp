#pragma once
/// \file
/// The moving-edge search (S1 sec. 3.1): from each control point, a 1D search along its edge
/// normal for intensity edges, on the image gradient.
///
///     edge::GradientImage<float> gradient;
///     gradient.reset(grey);                                 // a new frame
///     gradient.ensure(grey, box);                           // Sobel, only inside `box`
///     edge::search_edges(gradient, points, options, measurements);
///
/// **Gradient.** The 3x3 Sobel operator scaled by 1/8, so g = (dI/dx, dI/dy) in grey levels
/// per pixel (a step of height h between two pixels peaks at about h/2). It is computed only
/// inside the boxes asked for (the model's neighbourhood), and reused for every search of
/// the frame. Reset `by_tiles`, ensure() only declares the box and the gradient is computed in
/// 16 x 8 tiles as ensure_tiles() asks for them (the searches' own segments): the same values,
/// on the pixels read and few others.
///
/// **Search.** At q_k = p + k n, k = -R .. R, the directional derivative g_n(k) = g(q_k) . n
/// is read by bilinear interpolation. A local maximum of |g_n| at k that is at least
/// `threshold` is an edge candidate, refined to sub-pixel by a parabola through k - 1, k, k + 1.
/// Optionally (Wang et al. 2015) a candidate is kept only when the gradient is nearly parallel
/// to the edge normal: |g_n| >= cos(max_direction_angle) |g|, which rejects texture edges
/// crossing the model edge at an angle.
/// - max_hypotheses = 1: RAPiD's choice, the candidate nearest to the control point
///   (Harris & Stennett 1990).
/// - max_hypotheses = K > 1: the K strongest candidates are all kept as hypotheses; the robust
///   solve picks among them at every iteration (Vacchetti et al. 2004; robust/multi_hypothesis.hpp).
///
/// A measurement stores each hypothesis as its signed offset d along the normal (pixels), so
/// the matched image point is m' = p + d n. Nothing is allocated when `out` has capacity for
/// one measurement per control point and the gradient's image size is unchanged.

#include <posekit/core/image.hpp>
#include <posekit/core/status.hpp>
#include <posekit/edge/control_points.hpp>

#include <algorithm>
#include <array>
#include <cstddef>
#include <cmath>
#include <cstdint>
#include <utility>
#include <vector>

namespace posekit {
namespace edge {

/// Hypotheses a measurement can hold (SearchOptions::max_hypotheses <= this).
inline constexpr int kMaxHypotheses = 4;
/// Largest search range (pixels either side).
inline constexpr int kMaxSearchRange = 48;

template <typename Scalar>
struct SearchOptions {
  int range = 8;                        ///< pixels searched either side of the control point (ViSP's "range")
  Scalar threshold = Scalar(8);         ///< minimum |dI/dn|, grey levels per pixel
  int max_hypotheses = kMaxHypotheses;  ///< 1: RAPiD's nearest maximum; K: the K strongest maxima
  /// Keep a maximum only when the gradient is within this angle (radians) of the edge normal;
  /// >= pi/2 disables the test.
  Scalar max_direction_angle = Scalar(0.6);
  /// With a known contrast c at the site (EdgeAppearance::strength), keep only maxima with
  /// |g_n| in [(1 - t) c, (1 + t) c] (ViSP's mu1 = mu2 = 0.5). <= 0 disables the test.
  Scalar contrast_tolerance = Scalar(0);
};

/// What the model's edges looked like in the last well-tracked frames, kept per site: each
/// model edge is cut into kBins equal stretches of its 3D segment (ControlPoint::edge_t), and
/// each stretch remembers the sign of its contrast along the edge normal (+1 / -1, 0 unknown)
/// and its strength |g_n| (0 unknown). Sites are fixed on the object, so the memory survives
/// the resampling of control points at every frame and pose. The tracker learns it;
/// search_edges uses it to skip texture edges of the wrong sign or a very different contrast:
/// the moving-edge likelihood test of ViSP (Bouthemy 1989; Marchand et al. 2005), whose sites
/// persist along the edge in the same way.
template <typename Scalar>
struct EdgeAppearance {
  static constexpr int kBins = 16;  ///< stretches per model edge
  std::vector<std::int8_t> sign;    ///< per stretch, index edge * kBins + bin
  std::vector<Scalar> strength;     ///< per stretch, |g_n|

  /// Forgets everything and sizes the memory for `edges` model edges.
  void reset(std::size_t edges) {
    sign.assign(edges * kBins, 0);
    strength.assign(edges * kBins, Scalar(0));
  }
  void forget() {
    std::fill(sign.begin(), sign.end(), std::int8_t(0));
    std::fill(strength.begin(), strength.end(), Scalar(0));
  }
  /// The stretch of a control point, or -1 when the memory does not cover its edge.
  std::ptrdiff_t site(const ControlPoint<Scalar>& cp) const {
    if (cp.edge < 0 || static_cast<std::size_t>(cp.edge + 1) * kBins > sign.size() || sign.size() != strength.size()) return -1;
    const int bin = std::clamp(static_cast<int>(cp.edge_t * Scalar(kBins)), 0, kBins - 1);
    return static_cast<std::ptrdiff_t>(cp.edge) * kBins + bin;
  }
};

template <typename Scalar>
Status validate(const SearchOptions<Scalar>& o) {
  if (o.range < 1 || o.range > kMaxSearchRange)
    return Status(StatusCode::InvalidArgument, "SearchOptions::range must be in [1, 48]");
  if (o.max_hypotheses < 1 || o.max_hypotheses > kMaxHypotheses)
    return Status(StatusCode::InvalidArgument, "SearchOptions::max_hypotheses must be in [1, 4]");
  if (!(o.threshold >= 0) || !(o.max_direction_angle >= 0))
    return Status(StatusCode::InvalidArgument, "SearchOptions: threshold and max_direction_angle must be >= 0");
  return Status::ok();
}

/// The edges found along one control point's normal.
template <typename Scalar>
struct EdgeMeasurement {
  std::int32_t point = -1;                         ///< index of the control point
  int count = 0;                                   ///< hypotheses found, 0 .. kMaxHypotheses
  std::array<Scalar, kMaxHypotheses> offset{};     ///< signed distance along the normal, pixels
  std::array<Scalar, kMaxHypotheses> strength{};   ///< |g_n| there
  std::array<std::int8_t, kMaxHypotheses> sign{};  ///< sign of g_n there (the edge's polarity along n)
};

/// The hypothesis of `m` nearest to a predicted distance `base` = n . (pi(T X) - p): the index
/// j minimising |base - offset_j| (the first among equals). Requires m.count >= 1.
template <typename Scalar>
int nearest_hypothesis(const EdgeMeasurement<Scalar>& m, Scalar base) {
  int best = 0;
  for (int j = 1; j < m.count; ++j)
    if (std::abs(base - m.offset[static_cast<std::size_t>(j)]) < std::abs(base - m.offset[static_cast<std::size_t>(best)]))
      best = j;
  return best;
}

/// The image gradient, computed on demand inside boxes (Sobel / 8).
template <typename Scalar_>
class GradientImage {
 public:
  using Scalar = Scalar_;

  /// Starts a new image: forgets what was computed (allocates only on a size change). With
  /// `by_tiles`, ensure() declares and ensure_tiles() computes (file comment).
  template <typename Pixel>
  Status reset(const ImageView<const Pixel>& image, bool by_tiles = false) {
    if (const Status s = image.validate(); !s) return s;
    if (image.width() < 3 || image.height() < 3)
      return Status(StatusCode::EmptyInput, "GradientImage: the image is smaller than 3x3");
    if (gradient_.width() != image.width() || gradient_.height() != image.height()) {
      gradient_.resize(image.width(), image.height());
      tiles_x_ = (image.width() + kTileW - 1) / kTileW;
      tiles_.assign(static_cast<std::size_t>(tiles_x_) * static_cast<std::size_t>((image.height() + kTileH - 1) / kTileH), 0);
    }
    by_tiles_ = by_tiles;
    if (by_tiles_) std::fill(tiles_.begin(), tiles_.end(), std::uint8_t(0));
    computed_ = PixelBox{};
    return Status::ok();
  }

  /// Makes sure the gradient is known inside `box` (clipped to the image's interior); reset
  /// by tiles, declares it readable, its values to come from ensure_tiles(). Call reset() with
  /// the same image first.
  template <typename Pixel>
  void ensure(const ImageView<const Pixel>& image, PixelBox box) {
    box = interior(box);
    if (box.empty()) return;
    if (!computed_.empty() && computed_.contains(box.x0, box.y0) && computed_.contains(box.x1, box.y1)) return;
    if (by_tiles_) {
      if (!computed_.empty()) box.add(computed_);
      computed_ = box;
      return;
    }
    // The known region stays one rectangle: the bounding box of the old one and `box`; only
    // its pixels outside the old rectangle are computed.
    const PixelBox old = computed_;
    PixelBox target = box;
    if (!old.empty()) target.add(old);
    for (int y = target.y0; y <= target.y1; ++y) {
      if (old.empty() || y < old.y0 || y > old.y1) {
        sobel_span(image, y, target.x0, target.x1);
      } else {  // the row's known middle is skipped
        sobel_span(image, y, target.x0, old.x0 - 1);
        sobel_span(image, y, old.x1 + 1, target.x1);
      }
    }
    computed_ = target;
  }

  /// Reset by tiles: computes the tiles `box` touches (clipped to the image's interior) that
  /// are not yet known. Every pixel at() may read inside `box` is then known.
  template <typename Pixel>
  void ensure_tiles(const ImageView<const Pixel>& image, PixelBox box) {
    box = interior(box);
    if (!by_tiles_ || box.empty()) return;
    for (int ty = box.y0 / kTileH; ty <= box.y1 / kTileH; ++ty)
      for (int tx = box.x0 / kTileW; tx <= box.x1 / kTileW; ++tx) {
        std::uint8_t& known =
            tiles_[static_cast<std::size_t>(ty) * static_cast<std::size_t>(tiles_x_) + static_cast<std::size_t>(tx)];
        if (known) continue;
        known = 1;
        const int x0 = std::max(tx * kTileW, 1), x1 = std::min(tx * kTileW + kTileW - 1, gradient_.width() - 2);
        for (int y = std::max(ty * kTileH, 1); y <= std::min(ty * kTileH + kTileH - 1, gradient_.height() - 2); ++y)
          sobel_span(image, y, x0, x1);
      }
  }

  /// Bilinear gradient at a sub-pixel position; zero outside the computed box.
  Vector2<Scalar> at(Scalar x, Scalar y) const { return inside(x, y) ? at_inside(x, y) : Vector2<Scalar>::Zero(); }

  /// Whether at(x, y) reads the computed box (its four pixels are in it), with `margin` pixels
  /// to spare on every side. A segment whose ends are inside with a margin of 0.01 px lies
  /// inside, rounding of the points between included. False for NaN.
  bool inside(Scalar x, Scalar y, Scalar margin = Scalar(0)) const noexcept {
    return !computed_.empty() && x >= Scalar(computed_.x0) + margin && x < Scalar(computed_.x1) - margin &&
           y >= Scalar(computed_.y0) + margin && y < Scalar(computed_.y1) - margin;
  }

  /// at(x, y) without the test; precondition: inside(x, y).
  Vector2<Scalar> at_inside(Scalar x, Scalar y) const {
    // x, y >= 0 inside the image: the conversion's truncation is the floor.
    const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
    const Scalar fx = Scalar(x0), fy = Scalar(y0);
    const Scalar ax = x - fx, ay = y - fy;
    const Vector2<Scalar>* r0 = gradient_.view().row(y0);
    const Vector2<Scalar>* r1 = gradient_.view().row(y0 + 1);
    return (Scalar(1) - ay) * ((Scalar(1) - ax) * r0[x0] + ax * r0[x0 + 1]) + ay * ((Scalar(1) - ax) * r1[x0] + ax * r1[x0 + 1]);
  }

  const PixelBox& computed() const noexcept { return computed_; }
  const Image<Vector2<Scalar>>& image() const noexcept { return gradient_; }

 private:
  /// The Sobel gradient / 8 of row y, pixels x0..x1 (interior pixels; nothing when x1 < x0).
  template <typename Pixel>
  void sobel_span(const ImageView<const Pixel>& image, int y, int x0, int x1) {
    const Pixel* r0 = image.row(y - 1);
    const Pixel* r1 = image.row(y);
    const Pixel* r2 = image.row(y + 1);
    Vector2<Scalar>* g = gradient_.view().row(y);
    for (int x = x0; x <= x1; ++x) {
      const Scalar a = Scalar(r0[x - 1]), b = Scalar(r0[x]), c = Scalar(r0[x + 1]);
      const Scalar d = Scalar(r1[x - 1]), f = Scalar(r1[x + 1]);
      const Scalar h = Scalar(r2[x - 1]), i = Scalar(r2[x]), j = Scalar(r2[x + 1]);
      g[x] = Vector2<Scalar>(((c - a) + Scalar(2) * (f - d) + (j - h)) * Scalar(0.125),
                             ((h - a) + Scalar(2) * (i - b) + (j - c)) * Scalar(0.125));
    }
  }

  /// `box` clipped to the pixels with a full 3x3 neighbourhood.
  PixelBox interior(PixelBox box) const {
    box = box.dilated(0, gradient_.width(), gradient_.height());
    box.x0 = std::max(box.x0, 1);
    box.y0 = std::max(box.y0, 1);
    box.x1 = std::min(box.x1, gradient_.width() - 2);
    box.y1 = std::min(box.y1, gradient_.height() - 2);
    return box;
  }

  static constexpr int kTileW = 16, kTileH = 8;  ///< pixels of a tile
  Image<Vector2<Scalar>> gradient_;
  PixelBox computed_;
  bool by_tiles_ = false;
  int tiles_x_ = 0;
  std::vector<std::uint8_t> tiles_;  ///< per tile, whether its gradient is known (by tiles)
};

/// Adds a candidate to a measurement keeping at most `max` of them: with max == 1 the nearest
/// to the control point (RAPiD), otherwise the strongest.
template <typename Scalar>
void insert_hypothesis(EdgeMeasurement<Scalar>& m, Scalar offset, Scalar strength, std::int8_t sign, int max) {
  if (max == 1) {
    if (m.count == 0 || std::abs(offset) < std::abs(m.offset[0])) {
      m.offset[0] = offset;
      m.strength[0] = strength;
      m.sign[0] = sign;
      m.count = 1;
    }
    return;
  }
  int pos = m.count;
  while (pos > 0 && m.strength[static_cast<std::size_t>(pos - 1)] < strength) --pos;
  if (pos >= max) return;
  const int last = std::min(m.count, max - 1);
  for (int j = last; j > pos; --j) {
    m.offset[static_cast<std::size_t>(j)] = m.offset[static_cast<std::size_t>(j - 1)];
    m.strength[static_cast<std::size_t>(j)] = m.strength[static_cast<std::size_t>(j - 1)];
    m.sign[static_cast<std::size_t>(j)] = m.sign[static_cast<std::size_t>(j - 1)];
  }
  m.offset[static_cast<std::size_t>(pos)] = offset;
  m.strength[static_cast<std::size_t>(pos)] = strength;
  m.sign[static_cast<std::size_t>(pos)] = sign;
  m.count = std::min(m.count + 1, max);
}

/// The pixel box a set of control points searches in, `range` + 2 pixels around them.
template <typename Scalar>
PixelBox search_box(const std::vector<ControlPoint<Scalar>>& points, int range, int width, int height) {
  PixelBox box;
  for (const auto& p : points) box.add(static_cast<int>(std::floor(p.pixel.x())), static_cast<int>(std::floor(p.pixel.y())));
  return box.empty() ? box : box.dilated(range + 2, width, height);
}

/// The segment a control point's search reads, from cp.pixel - (range + 1) n to
/// cp.pixel + (range + 1) n (pixels): the samples at k = -range .. range and the one beyond each
/// end their maxima test compares with.
template <typename Scalar>
std::pair<Vector2<Scalar>, Vector2<Scalar>> search_segment(const ControlPoint<Scalar>& cp, int range) {
  const Scalar reach = Scalar(range + 1);
  return {cp.pixel - reach * cp.normal, cp.pixel + reach * cp.normal};
}

/// The pixels a bilinear read along search_segment(cp, range) touches; empty for a
/// non-finite control point.
template <typename Scalar>
PixelBox search_segment_box(const ControlPoint<Scalar>& cp, int range) {
  const auto [a, b] = search_segment(cp, range);
  PixelBox box;
  if (!a.allFinite() || !b.allFinite()) return box;
  box.add(static_cast<int>(std::floor(std::min(a.x(), b.x()))), static_cast<int>(std::floor(std::min(a.y(), b.y()))));
  box.add(static_cast<int>(std::floor(std::max(a.x(), b.x()))) + 1, static_cast<int>(std::floor(std::max(a.y(), b.y()))) + 1);
  return box;
}

/// Searches along the normal of every control point (see the file comment); `out` gets one
/// measurement per control point with at least one hypothesis. The gradient must cover
/// search_box(points, options.range, ...). With `appearance` (see EdgeAppearance), maxima of
/// the other sign, or of a contrast outside options.contrast_tolerance, are skipped: a texture
/// edge next to the model edge is then rarely a candidate. Ok, or InvalidArgument for bad
/// options.
template <typename Scalar>
Status search_edges(const GradientImage<Scalar>& gradient, const std::vector<ControlPoint<Scalar>>& points,
                    const SearchOptions<Scalar>& options, std::vector<EdgeMeasurement<Scalar>>& out,
                    const EdgeAppearance<Scalar>* appearance = nullptr) {
  return search_edges(gradient, points, options, out, appearance, [](const ControlPoint<Scalar>&) {});
}

/// search_edges with `before(cp)` called before each control point's search (e.g. to compute
/// the gradient tiles it reads, GradientImage::ensure_tiles, while they are in cache).
template <typename Scalar, typename Before>
Status search_edges(const GradientImage<Scalar>& gradient, const std::vector<ControlPoint<Scalar>>& points,
                    const SearchOptions<Scalar>& options, std::vector<EdgeMeasurement<Scalar>>& out,
                    const EdgeAppearance<Scalar>* appearance, Before&& before) {
  if (const Status s = validate(options); !s) return s;
  out.clear();
  const int R = options.range;
  const Scalar cos_max = std::cos(std::min(options.max_direction_angle, Scalar(1.5707963267948966)));
  const Scalar cos2_max = cos_max * cos_max;
  const bool check_direction = options.max_direction_angle < Scalar(1.5707963267948966);
  std::array<Scalar, 2 * kMaxSearchRange + 3> g_n{};  // g . n at k = -R-1 .. R+1 (signed)
  std::array<Scalar, 2 * kMaxSearchRange + 3> g_2{};  // |g|^2 there
  for (std::size_t i = 0; i < points.size(); ++i) {
    const ControlPoint<Scalar>& cp = points[i];
    before(cp);
    const std::ptrdiff_t site = appearance ? appearance->site(cp) : -1;
    const std::int8_t expected = site >= 0 ? appearance->sign[static_cast<std::size_t>(site)] : std::int8_t(0);
    const Scalar c =
        site >= 0 && options.contrast_tolerance > 0 ? appearance->strength[static_cast<std::size_t>(site)] : Scalar(0);
    const Scalar c_lo = c * (Scalar(1) - options.contrast_tolerance), c_hi = c * (Scalar(1) + options.contrast_tolerance);
    // A line whose ends are inside the computed box lies inside it: no test per sample.
    const auto [first, last] = search_segment(cp, R);
    const bool inside = gradient.inside(first.x(), first.y(), Scalar(0.01)) && gradient.inside(last.x(), last.y(), Scalar(0.01));
    for (int k = -R - 1; k <= R + 1; ++k) {
      const Vector2<Scalar> q = cp.pixel + Scalar(k) * cp.normal;
      const Vector2<Scalar> g = inside ? gradient.at_inside(q.x(), q.y()) : gradient.at(q.x(), q.y());
      const auto j = static_cast<std::size_t>(k + R + 1);
      g_n[j] = g.dot(cp.normal);
      g_2[j] = g.squaredNorm();
    }
    EdgeMeasurement<Scalar> m;
    m.point = static_cast<std::int32_t>(i);
    for (int k = -R; k <= R; ++k) {
      const auto j = static_cast<std::size_t>(k + R + 1);
      const Scalar b = std::abs(g_n[j]);
      if (b < options.threshold) continue;
      const std::int8_t sign = g_n[j] < 0 ? std::int8_t(-1) : std::int8_t(1);
      // |g . n| >= cos_max |g|, both sides >= 0, compared squared.
      if (check_direction && !(b * b >= cos2_max * g_2[j])) continue;
      if (expected != 0 && sign != expected) continue;
      const Scalar a = std::abs(g_n[j - 1]);
      const Scalar cn = std::abs(g_n[j + 1]);
      if (!(b >= a && b > cn)) continue;
      if (c > 0 && (b < c_lo || b > c_hi)) continue;
      const Scalar curvature = a - Scalar(2) * b + cn;
      const Scalar sub = curvature < 0 ? Scalar(0.5) * (a - cn) / curvature : Scalar(0);
      const Scalar offset = Scalar(k) + std::clamp(sub, Scalar(-0.5), Scalar(0.5));
      insert_hypothesis(m, offset, b, sign, options.max_hypotheses);
    }
    if (m.count > 0) out.push_back(m);
  }
  return Status::ok();
}

}  // namespace edge
}  // namespace posekit
