#pragma once
/// \file
/// An object's 2D window from colour and registered depth: the colour picks the surface, the
/// depth delineates it (docs/track2d.md, "RGB-D windows").
///
/// CAMSHIFT's window is the centroid and spread of the colour probability, so an object whose
/// faces are partly the colour of its surround (a white face on a white desk) is tracked off
/// its centre. With a depth map registered to the colour image, each frame:
///
/// 1. **Support planes** (`SupportPlanes`): the planes holding at least `min_share` of the
///    map's points outside the object's start window, found once by RANSAC (Fischler & Bolles
///    1981), then refitted each frame by least squares to the points within 2 `threshold` of
///    them (the camera moves; the planes move with it in its frame).
/// 2. **Surfaces**: the map pixels around the colour window that lie off every plane, split into
///    4-connected surfaces whose neighbours' depths differ by at most `max_gap` z.
/// 3. **The object's surface**: the one with the most colour probability (the histogram's bin
///    of each pixel) inside CAMSHIFT's window.
/// 4. **Its base**: the pixels within `threshold` of the plane it stands on (the plane its
///    points come nearest, within `max_base_gap`) were removed with the plane. Those whose
///    point lies inside the surface's footprint on that plane (the convex hull of its points
///    projected onto it) are the object's and are given back.
/// 5. The window is the centroid of those pixels and the box around them, and CAMSHIFT starts
///    the next frame from it (`ColorTracker::relocate`).
///
/// A frame the colour calls Lost stays Lost (CAMSHIFT then searches the frame); a colour window
/// the depth cannot delineate (no surface with probability, too few points) keeps CAMSHIFT's
/// window and is Uncertain.
///
///     track2d::RgbdWindowTracker<track2d::RgbHistogram<>> tracker(options);
///     tracker.start(camera, colour0, depth0, window);   // depth in metres, the colour's size
///     RgbdWindowReport<float> r = tracker.track(colour, depth);

#include <posekit/core/image.hpp>
#include <posekit/core/status.hpp>
#include <posekit/core/tracking_state.hpp>
#include <posekit/core/types.hpp>
#include <posekit/depth/maps.hpp>
#include <posekit/depth/window_init.hpp>
#include <posekit/solve/ransac.hpp>
#include <posekit/track2d/camshift.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

namespace posekit::track2d {

template <typename Scalar>
struct SupportPlaneOptions {
  Scalar threshold = Scalar(0.01);  ///< metres: a point this near a plane is on it
  Scalar min_share = Scalar(0.1);   ///< of the map's points outside the object's window, for a plane
  int max_planes = 4;               ///< planes found at most
  int max_iterations = 2000;        ///< RANSAC samples a plane: as 99 % confidence needs, at least 200, at most this
  std::uint64_t seed = 1;           ///< RANSAC's samples
};

/// The support planes (a desk, a wall, a board) of a vertex map, (n, d) with |n| = 1 and
/// n . p + d = 0 on the plane.
template <typename Scalar>
class SupportPlanes {
 public:
  using Plane = Eigen::Matrix<Scalar, 4, 1>;
  using Options = SupportPlaneOptions<Scalar>;

  explicit SupportPlanes(const Options& options = Options()) : options_(options) {}
  const Options& options() const noexcept { return options_; }
  const std::vector<Plane>& planes() const noexcept { return planes_; }

  /// Finds up to max_planes planes among the map's points outside `exclude` (map pixels), each
  /// holding at least min_share of them, the largest first. Ok (possibly with no plane), or
  /// InvalidArgument for bad options; the planes are unchanged unless Ok.
  Status find(const Image<Vector3<Scalar>>& vertices, const PixelBox& exclude) {
    const Options& o = options_;
    if (!(o.threshold > 0) || !(o.min_share > 0 && o.min_share <= 1) || o.max_planes < 0 || o.max_iterations < 200)
      return Status(StatusCode::InvalidArgument,
                    "track2d::SupportPlanes: threshold > 0, min_share in (0, 1], max_planes >= 0, max_iterations >= 200");
    points_.clear();
    for (int y = 0; y < vertices.height(); ++y)
      for (int x = 0; x < vertices.width(); ++x)
        if (std::isfinite(vertices(x, y).z()) && !exclude.contains(x, y)) points_.push_back(vertices(x, y));
    solve::RansacOptions<Scalar> r;
    r.threshold = o.threshold;
    r.min_iterations = 200;
    r.max_iterations = o.max_iterations;
    r.seed = o.seed;
    r.refuse_unconverged = false;  // a plane counts by its share, checked below
    solve::Ransac<depth::detail::PlaneProblem<Scalar>> ransac(r);
    std::vector<Plane> found;
    depth::detail::peel_planes(points_, scratch_, ransac, o.max_planes, o.min_share * Scalar(points_.size()),
                               [&](const Plane& plane) { found.push_back(plane); });
    planes_ = found;
    points_.reserve(vertices.size());
    scratch_.reserve(vertices.size());
    return Status::ok();
  }

  /// Refits each plane by least squares to the map's points within 2 threshold of it inside
  /// `region` (map pixels; default the whole map), again on the new plane's band, until a fit
  /// moves it by less than 0.1 mm (its offset, and its normal by 1e-4 rad) or 5 fits. A plane
  /// with fewer than 3 such points is kept as it was. Allocates nothing once find() has run on
  /// a map of this size.
  void follow(const Image<Vector3<Scalar>>& vertices, PixelBox region = PixelBox{0, 0, 1 << 30, 1 << 30}) {
    region = PixelBox{std::max(region.x0, 0), std::max(region.y0, 0), std::min(region.x1, vertices.width() - 1),
                      std::min(region.y1, vertices.height() - 1)};
    const Scalar band = 2 * options_.threshold;
    for (Plane& plane : planes_)
      for (int fit = 0; fit < 5; ++fit) {
        points_.clear();
        for (int y = region.y0; y <= region.y1; y += 2)
          for (int x = region.x0; x <= region.x1; x += 2) {
            const Vector3<Scalar>& p = vertices(x, y);
            if (std::abs(distance(plane, p)) < band) points_.push_back(p);  // false for NaN
          }
        Plane refit;
        if (!depth::detail::fit_plane(points_.data(), points_.size(), refit)) break;
        if (refit.template head<3>().dot(plane.template head<3>()) < 0) refit = -refit;
        const bool settled = (refit - plane).template lpNorm<Eigen::Infinity>() < Scalar(1e-4);
        plane = refit;
        if (settled) break;
      }
  }

  /// Signed distance of p from `plane` (metres).
  static Scalar distance(const Plane& plane, const Vector3<Scalar>& p) noexcept {
    return plane.template head<3>().dot(p) + plane(3);
  }
  /// The index of a plane p lies on (within threshold), or -1.
  int on_plane(const Vector3<Scalar>& p) const noexcept {
    for (std::size_t k = 0; k < planes_.size(); ++k)
      if (std::abs(distance(planes_[k], p)) < options_.threshold) return static_cast<int>(k);
    return -1;
  }

 private:
  Options options_;
  std::vector<Plane> planes_;
  std::vector<Vector3<Scalar>> points_, scratch_;
};

/// What RgbdWindowTracker::track says about a frame.
template <typename Scalar>
struct RgbdWindowReport {
  Status status;  ///< not Ok: the frame was refused (state unchanged)
  TrackingState state = TrackingState::Lost;
  Window<Scalar> window;            ///< the object's window (CAMSHIFT's when not delineated)
  ColorTrackReport<Scalar> colour;  ///< CAMSHIFT's own report on the frame
  bool delineated = false;          ///< the depth gave the window
  std::size_t pixels = 0;           ///< map pixels of the object: its surface and its base
  std::size_t base_pixels = 0;      ///< of those, given back from the support plane
  int support = -1;                 ///< the plane it stands on (SupportPlanes::planes()), or -1
  const char* reason = "";          ///< why the state is not Tracking
};

/// CAMSHIFT on colour (ColorTracker) whose window the registered depth delineates (the file
/// comment). Allocation-free per frame once the first frames have sized the buffers.
template <typename Histogram, typename Scalar = float>
class RgbdWindowTracker {
 public:
  struct Options {
    typename ColorTracker<Histogram, Scalar>::Options colour;  ///< CAMSHIFT's
    SupportPlaneOptions<Scalar> planes;                        ///< the support planes'
    int level = 2;                                             ///< the depth is read at every 2^level-th pixel each way (0-4)
    /// Neighbouring map pixels whose depths differ by more than max_gap z per depth pixel between
    /// them (2^level) are two surfaces (0.015 z at level 1, as depth::SegmentOptions).
    Scalar max_gap = Scalar(0.0075);
    Scalar margin = Scalar(0.5);         ///< surfaces are labelled in the colour window grown by this times its larger side
    std::size_t min_points = 20;         ///< map pixels a surface needs to delineate the window
    Scalar max_base_gap = Scalar(0.03);  ///< metres: a surface whose nearest point is this near a plane stands on it
  };

  explicit RgbdWindowTracker(const Histogram& prototype = Histogram{}, const Options& options = Options{})
      : colour_(prototype, options.colour), planes_(options.planes), options_(options) {}

  /// Starts on frame 0: `camera` (any posekit camera of the colour image's size, whose rays the
  /// registered depth is measured along), the colour image, its depth (metres; 0, negative or
  /// NaN for no measurement) and the object's window (pixels). Finds the support planes outside
  /// the window, then starts CAMSHIFT (ColorTracker::start). Ok, or InvalidArgument (options,
  /// a camera or images of different sizes), the images' and ColorTracker's Statuses; the
  /// tracker is unchanged unless Ok.
  template <typename Camera>
  Status start(const Camera& camera, ImageView<const Rgb8> colour, ImageView<const Scalar> depth, PixelBox window) {
    const Options& o = options_;
    if (o.level < 0 || o.level > 4 || !(o.max_gap > 0) || !(o.margin >= 0) || o.min_points < 3 || !(o.max_base_gap >= 0))
      return Status(StatusCode::InvalidArgument,
                    "track2d::RgbdWindowTracker: level in [0, 4], max_gap > 0, margin >= 0, min_points >= 3, max_base_gap >= 0");
    if (Status s = colour.validate(); !s) return s;
    if (Status s = depth.validate(); !s) return s;
    if (depth.width() != colour.width() || depth.height() != colour.height() || camera.width() != colour.width() ||
        camera.height() != colour.height())
      return Status(StatusCode::SizeMismatch, "track2d::RgbdWindowTracker: the camera, colour and depth sizes differ");
    depth::RayTable<Scalar> rays;
    if (Status s = rays.build(camera); !s) return s;
    const int step = 1 << o.level;
    Image<Vector3<Scalar>> map((colour.width() + step - 1) / step, (colour.height() + step - 1) / step,
                               Vector3<Scalar>::Constant(std::numeric_limits<Scalar>::quiet_NaN()));
    fill_map(rays, depth, step, map);
    SupportPlanes<Scalar> planes(o.planes);
    const PixelBox window_map{window.x0 / step, window.y0 / step, window.x1 / step, window.y1 / step};
    if (Status s = planes.find(map, window_map); !s) return s;
    ColorTracker<Histogram, Scalar> colour_tracker = colour_;
    if (Status s = colour_tracker.start(colour, window); !s) return s;
    colour_ = std::move(colour_tracker);
    planes_ = std::move(planes);
    rays_ = std::move(rays);
    map_ = std::move(map);
    step_ = step;
    labels_.assign(map_.size(), kOff);
    stack_.reserve(map_.size());
    footprint_.reserve(map_.size());
    hull_.reserve(2 * map_.size() + 1);
    surfaces_.reserve(64);
    window_ = colour_.window();
    state_ = colour_.state();
    started_ = true;
    return Status::ok();
  }

  /// Tracks the object into the next colour frame and its registered depth (the start frame's
  /// size). Refused frames (not started, an empty image, SizeMismatch) leave the tracker
  /// unchanged.
  RgbdWindowReport<Scalar> track(ImageView<const Rgb8> colour, ImageView<const Scalar> depth) {
    RgbdWindowReport<Scalar> report;
    report.window = window_;
    if (!started_)
      return report.status = Status(StatusCode::InvalidArgument, "track2d::RgbdWindowTracker: start() first"), report;
    if (Status s = depth.validate(); !s) return report.status = s, report;
    if (Status s = colour.validate(); !s) return report.status = s, report;
    if (depth.width() != rays_.width() || depth.height() != rays_.height() || colour.width() != rays_.width() ||
        colour.height() != rays_.height())
      return report.status = Status(StatusCode::SizeMismatch,
                                    "track2d::RgbdWindowTracker: the frame's colour or depth size differs from the start's"),
             report;
    report.colour = colour_.track(colour);
    if (!report.colour.status) return report.status = report.colour.status, report;
    fill_map(rays_, depth, step_, map_);
    planes_.follow(map_);
    report.state = report.colour.state;
    report.reason = report.colour.reason;
    report.window = report.colour.window;
    if (report.state != TrackingState::Lost) delineate(colour, report);
    window_ = report.window;
    state_ = report.state;
    return report;
  }

  /// The last frame's state, as its report said (Uncertain when the depth did not delineate).
  TrackingState state() const noexcept { return state_; }
  const Window<Scalar>& window() const noexcept { return window_; }
  const ColorTracker<Histogram, Scalar>& colour_tracker() const noexcept { return colour_; }
  const SupportPlanes<Scalar>& support_planes() const noexcept { return planes_; }
  /// The last frame's vertex map (camera frame, metres; NaN where nothing was measured), of
  /// every 2^level-th depth pixel.
  const Image<Vector3<Scalar>>& vertices() const noexcept { return map_; }
  /// Per pixel of vertices(): the last frame's object pixels (kObject), its given-back base
  /// (kBase), other surfaces (their label >= 0) and pixels on a plane, unmeasured or outside
  /// the labelled region (kOff).
  const std::vector<std::int32_t>& labels() const noexcept { return labels_; }
  static constexpr std::int32_t kOff = -1, kObject = -3, kBase = -4;
  const Options& options() const noexcept { return options_; }

 private:
  struct Surface {
    std::size_t points = 0;
    double mass = 0;  ///< colour probability inside CAMSHIFT's window
  };

  /// map(i, j) = z ray at depth pixel (i step, j step), NaN where nothing was measured.
  static void fill_map(const depth::RayTable<Scalar>& rays, ImageView<const Scalar> depth, int step,
                       Image<Vector3<Scalar>>& map) {
    const Vector3<Scalar> none = Vector3<Scalar>::Constant(std::numeric_limits<Scalar>::quiet_NaN());
    for (int j = 0; j < map.height(); ++j)
      for (int i = 0; i < map.width(); ++i) {
        const Scalar z = depth(i * step, j * step);
        map(i, j) = depth::valid_depth(z) ? Vector3<Scalar>(rays(i * step, j * step) * z) : none;
      }
  }

  /// Steps 2-5 of the file comment on a frame the colour did not lose.
  void delineate(ImageView<const Rgb8> colour, RgbdWindowReport<Scalar>& report) {
    const Window<Scalar>& w = report.colour.window;
    const int grow = static_cast<int>(options_.margin * std::max(w.width, w.height));
    const PixelBox region = clip_box(w.box().dilated(grow, colour.width(), colour.height()), colour.width(), colour.height());
    const PixelBox box{region.x0 / step_, region.y0 / step_, std::min(map_.width() - 1, region.x1 / step_),
                       std::min(map_.height() - 1, region.y1 / step_)};
    label_surfaces(box, colour, w.box());
    const int chosen = choose_surface();
    if (chosen < 0) {
      if (report.state == TrackingState::Tracking)
        report.state = TrackingState::Uncertain, report.reason = "the depth does not delineate the colour window";
      return;
    }
    report.support = support_plane(box, chosen);
    report.pixels = surfaces_[std::size_t(chosen)].points;
    if (report.support >= 0) report.base_pixels = give_back_base(box, chosen, report.support);
    report.pixels += report.base_pixels;
    report.window = object_window(box, chosen);
    report.delineated = true;
    (void)colour_.relocate(report.window);
  }

  /// Labels the pixels of `box` that lie off every plane into surfaces (depth::detail::
  /// label_connected), each with its colour mass inside `window` (level-0 pixels).
  void label_surfaces(const PixelBox& box, ImageView<const Rgb8> colour, const PixelBox& window) {
    std::fill(labels_.begin(), labels_.end(), kOff);
    const int W = map_.width();
    for (int j = box.y0; j <= box.y1; ++j)
      for (int i = box.x0; i <= box.x1; ++i) {
        const Vector3<Scalar>& p = map_(i, j);
        if (std::isfinite(p.z()) && planes_.on_plane(p) < 0) labels_[std::size_t(j * W + i)] = kUnlabelled;
      }
    surfaces_.clear();
    const Histogram& h = colour_.histogram();
    depth::detail::label_connected(map_, box, labels_, map_.width(), 0, 0, stack_, options_.max_gap * Scalar(step_), kUnlabelled,
                                   [&](std::int32_t label, int i, int j) {
                                     if (std::size_t(label) == surfaces_.size()) surfaces_.push_back(Surface{});
                                     Surface& s = surfaces_[std::size_t(label)];
                                     ++s.points;
                                     const int x = i * step_, y = j * step_;
                                     if (!window.contains(x, y)) return;
                                     const int bin = h.index(colour(x, y));  // kBins: a masked pixel, no probability
                                     if (bin < Histogram::kBins) s.mass += double(h.bins()[std::size_t(bin)]);
                                   });
  }

  /// The surface with the most colour mass (ties: the most points), if it has mass and
  /// min_points; else -1.
  int choose_surface() const {
    int best = -1;
    for (std::size_t k = 0; k < surfaces_.size(); ++k) {
      const Surface& s = surfaces_[k];
      if (s.points < options_.min_points || !(s.mass > 0)) continue;
      const Surface* b = best < 0 ? nullptr : &surfaces_[std::size_t(best)];
      if (!b || s.mass > b->mass || (s.mass == b->mass && s.points > b->points)) best = static_cast<int>(k);
    }
    return best;
  }

  /// The plane the surface's points come nearest (within max_base_gap), or -1.
  int support_plane(const PixelBox& box, int chosen) const {
    const auto& planes = planes_.planes();
    int best = -1;
    Scalar nearest = options_.max_base_gap;
    const int W = map_.width();
    for (std::size_t k = 0; k < planes.size(); ++k)
      for (int j = box.y0; j <= box.y1; ++j)
        for (int i = box.x0; i <= box.x1; ++i) {
          if (labels_[std::size_t(j * W + i)] != chosen) continue;
          const Scalar d = std::abs(SupportPlanes<Scalar>::distance(planes[k], map_(i, j)));
          if (d <= nearest) nearest = d, best = static_cast<int>(k);
        }
    return best;
  }

  /// Step 4: the pixels of `box` on plane `support` whose points lie inside the convex hull of
  /// the chosen surface's points projected onto it are labelled kBase; returns how many.
  std::size_t give_back_base(const PixelBox& box, int chosen, int support) {
    const typename SupportPlanes<Scalar>::Plane& plane = planes_.planes()[std::size_t(support)];
    const Vector3<Scalar> n = plane.template head<3>();
    const Vector3<Scalar> u = n.unitOrthogonal(), v = n.cross(u);
    const int W = map_.width();
    footprint_.clear();
    for (int j = box.y0; j <= box.y1; ++j)
      for (int i = box.x0; i <= box.x1; ++i)
        if (labels_[std::size_t(j * W + i)] == chosen) footprint_.emplace_back(u.dot(map_(i, j)), v.dot(map_(i, j)));
    convex_hull(footprint_, hull_);
    if (hull_.size() < 3) return 0;
    std::size_t given = 0;
    for (int j = box.y0; j <= box.y1; ++j)
      for (int i = box.x0; i <= box.x1; ++i) {
        std::int32_t& label = labels_[std::size_t(j * W + i)];
        const Vector3<Scalar>& p = map_(i, j);
        if (label != kOff || !std::isfinite(p.z()) ||
            !(std::abs(SupportPlanes<Scalar>::distance(plane, p)) < planes_.options().threshold))
          continue;
        if (inside_hull(hull_, Vector2<Scalar>(u.dot(p), v.dot(p)))) label = kBase, ++given;
      }
    return given;
  }

  /// The centroid and box (level-0 pixels) of the chosen surface and its base, map pixel (i, j)
  /// counting at the depth pixel it samples, (i step, j step), and standing for a step x step
  /// cell in the box; labels them kObject / kBase.
  Window<Scalar> object_window(const PixelBox& box, int chosen) {
    const int W = map_.width();
    double sx = 0, sy = 0, n = 0;
    PixelBox cells;
    for (int j = box.y0; j <= box.y1; ++j)
      for (int i = box.x0; i <= box.x1; ++i) {
        std::int32_t& label = labels_[std::size_t(j * W + i)];
        if (label == chosen) label = kObject;
        if (label != kObject && label != kBase) continue;
        sx += i * step_, sy += j * step_, n += 1;
        cells.add(i, j);
      }
    return Window<Scalar>{Scalar(sx / n), Scalar(sy / n), Scalar((cells.x1 - cells.x0 + 1) * step_),
                          Scalar((cells.y1 - cells.y0 + 1) * step_)};
  }

  /// Andrew's monotone chain: the convex hull of `points` (sorted in place) counter-clockwise.
  static void convex_hull(std::vector<Vector2<Scalar>>& points, std::vector<Vector2<Scalar>>& hull) {
    hull.clear();
    if (points.size() < 3) return;
    std::sort(points.begin(), points.end(), [](const Vector2<Scalar>& a, const Vector2<Scalar>& b) {
      return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
    });
    const auto turn = [](const Vector2<Scalar>& o, const Vector2<Scalar>& a, const Vector2<Scalar>& b) {
      return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
    };
    for (int pass = 0; pass < 2; ++pass) {
      const std::size_t floor = hull.size();
      for (std::size_t k = 0; k < points.size(); ++k) {
        const Vector2<Scalar>& p = pass == 0 ? points[k] : points[points.size() - 1 - k];
        while (hull.size() >= floor + 2 && turn(hull[hull.size() - 2], hull.back(), p) <= 0) hull.pop_back();
        hull.push_back(p);
      }
      hull.pop_back();  // each chain's last point starts the other
    }
  }

  /// p inside (or on) a counter-clockwise convex polygon.
  static bool inside_hull(const std::vector<Vector2<Scalar>>& hull, const Vector2<Scalar>& p) {
    for (std::size_t k = 0; k < hull.size(); ++k) {
      const Vector2<Scalar>& a = hull[k];
      const Vector2<Scalar>& b = hull[(k + 1) % hull.size()];
      if ((b.x() - a.x()) * (p.y() - a.y()) - (b.y() - a.y()) * (p.x() - a.x()) < 0) return false;
    }
    return true;
  }

  static constexpr std::int32_t kUnlabelled = -2;
  ColorTracker<Histogram, Scalar> colour_;
  SupportPlanes<Scalar> planes_;
  Options options_;
  depth::RayTable<Scalar> rays_;
  Image<Vector3<Scalar>> map_;
  std::vector<std::int32_t> labels_, stack_;
  std::vector<Surface> surfaces_;
  std::vector<Vector2<Scalar>> footprint_, hull_;
  Window<Scalar> window_;
  TrackingState state_ = TrackingState::Lost;
  int step_ = 1;
  bool started_ = false;
};

}  // namespace posekit::track2d
