#pragma once
/// \file
/// From a 2D window to a 6-DoF pose (S3, Fleder et al.: a colour window seeds ICP of the
/// object's model), so a DepthTracker starts, and restarts when Lost, without a given pose.
///
/// 1. **Segment** (`WindowSegmenter`): the depth points of the window and of its surround (the
///    window grown by `surround` of its size on each side). Support planes (the desk the object
///    stands on, a wall behind it) are the planes RANSAC finds among the surround's points
///    *outside* the window, so an object's own flat faces, which lie inside it, are kept; their
///    inliers are removed from the window. The rest of the window is split into surfaces connected
///    in the image (4-neighbours whose depths differ by less than `max_gap` z); the segment is the nearest of
///    those holding at least half as many points as the largest.
/// 2. **Hypotheses**: R_k from a super-Fibonacci grid on SO(3) (so3::super_fibonacci); for
///    each, the translation that puts the model's camera-facing surface centroid (triangle
///    centroids weighted by their area projected onto the viewing ray to the segment, which is
///    what the sensor samples) at the segment's centroid.
/// 3. **Refine and rank**: each hypothesis aligned by the tracker's own coarse-level ICP
///    (DepthTracker::refine_hypothesis; the model's vertices clustered on `coarse_cell` cubes
///    for these renders), scored by fitness x (1 - see-through fraction); the
///    best `finalists` (distinct poses) aligned again down to level 0, and the best of those
///    handed to DepthTracker::reset.
///
///     depth::WindowInitializer<Tracker> init;
///     depth::WindowInitReport<float> report;
///     if (init.initialise(tracker, depth_view, PixelBox{x, y, x + w - 1, y + h - 1}, report)) ...
///
/// An object symmetric in shape (a cube) is found up to its symmetry: depth alone cannot tell.

#include <posekit/core/so3.hpp>
#include <posekit/depth/tracker.hpp>
#include <posekit/geometry/alignment.hpp>
#include <posekit/solve/ransac.hpp>

#include <algorithm>
#include <array>
#include <cstdint>
#include <limits>
#include <vector>

namespace posekit {
namespace depth {

template <typename Scalar>
struct SegmentOptions {
  Scalar surround = Scalar(0.5);               ///< the surround: the window grown by this fraction of its size per side
  Scalar plane_threshold = Scalar(0.01);       ///< metres: a point this near a support plane is on it
  int max_planes = 2;                          ///< support planes removed at most
  Scalar min_plane_share = Scalar(0.2);        ///< of the surround's points outside the window, for a support plane
  int plane_iterations = 200;                  ///< RANSAC samples per plane
  Scalar max_gap = Scalar(0.015);              ///< neighbours whose depths differ by more than max_gap z are not connected
  std::size_t min_points = 20;                 ///< a smaller segment: TooFewCorrespondences
  int proposal_planes = 4;                     ///< propose(): planes removed at most from the whole map
  Scalar proposal_plane_share = Scalar(0.05);  ///< propose(): of all the map's points, for a plane
  std::uint64_t seed = 1;                      ///< RANSAC's samples
};

template <typename Scalar>
Status validate(const SegmentOptions<Scalar>& o) {
  if (!(o.surround >= 0) || !(o.plane_threshold > 0) || !(o.min_plane_share > 0 && o.min_plane_share <= 1) || !(o.max_gap > 0) ||
      o.proposal_planes < 0 || !(o.proposal_plane_share > 0 && o.proposal_plane_share <= 1) || o.max_planes < 0 ||
      o.plane_iterations < 1 || o.min_points < 3)
    return Status(StatusCode::InvalidArgument,
                  "SegmentOptions: surround >= 0, plane_threshold > 0, min_plane_share in (0, 1], max_gap > 0, "
                  "max_planes and proposal_planes >= 0, proposal_plane_share in (0, 1], plane_iterations >= 1 and "
                  "min_points >= 3");
  return Status::ok();
}

/// The object's surface in a window: its points' count, centroid and bounds (camera frame,
/// metres) and its pixels' box (in the segmented map's pixels).
template <typename Scalar>
struct WindowSegment {
  std::size_t points = 0;
  Vector3<Scalar> centroid = Vector3<Scalar>::Zero();
  Vector3<Scalar> min = Vector3<Scalar>::Zero(), max = Vector3<Scalar>::Zero();
  PixelBox box;
  int planes_removed = 0;  ///< support planes found in the surround
};

namespace detail {
/// The least-squares plane (n, d), |n| = 1, of n points (n >= 3): through their centroid, normal
/// to their scatter's least eigenvector. False for fewer than 3 points or a failed eigensolve.
template <typename Scalar>
bool fit_plane(const Vector3<Scalar>* points, std::size_t n, Eigen::Matrix<Scalar, 4, 1>& plane) {
  if (n < 3) return false;
  Eigen::Vector3d c;
  const Eigen::Matrix3d A = geometry::centred_scatter(points, n, c);
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(A);
  if (eig.info() != Eigen::Success) return false;
  const Eigen::Vector3d normal = eig.eigenvectors().col(0);
  plane.template head<3>() = normal.cast<Scalar>();
  plane(3) = Scalar(-normal.dot(c));
  return true;
}

/// Labels the 4-connected surfaces of `box` (map pixels): every pixel whose label is
/// `unlabelled` gets the label 0, 1, ... of its surface, neighbours joining when their depths
/// differ by at most max_gap z. Labels are indexed (y - origin_y) stride + (x - origin_x);
/// visit(label, x, y) is called once per pixel labelled. Returns the number of surfaces.
template <typename Scalar, typename Visit>
std::int32_t label_connected(const Image<Vector3<Scalar>>& vertices, const PixelBox& box, std::vector<std::int32_t>& labels,
                             int stride, int origin_x, int origin_y, std::vector<std::int32_t>& stack, Scalar max_gap,
                             std::int32_t unlabelled, Visit&& visit) {
  const auto index = [&](int x, int y) { return std::size_t((y - origin_y) * stride + (x - origin_x)); };
  std::int32_t surfaces = 0;
  for (int y0 = box.y0; y0 <= box.y1; ++y0)
    for (int x0 = box.x0; x0 <= box.x1; ++x0) {
      if (labels[index(x0, y0)] != unlabelled) continue;
      const std::int32_t label = surfaces++;
      labels[index(x0, y0)] = label;
      stack.clear();
      stack.push_back(y0 * vertices.width() + x0);
      while (!stack.empty()) {
        const int x = stack.back() % vertices.width(), y = stack.back() / vertices.width();
        stack.pop_back();
        visit(label, x, y);
        const Scalar z = vertices(x, y).z();
        const std::array<std::array<int, 2>, 4> next{{{x - 1, y}, {x + 1, y}, {x, y - 1}, {x, y + 1}}};
        for (const auto& q : next) {
          if (!box.contains(q[0], q[1]) || labels[index(q[0], q[1])] != unlabelled) continue;
          if (std::abs(vertices(q[0], q[1]).z() - z) > max_gap * z) continue;
          labels[index(q[0], q[1])] = label;
          stack.push_back(q[1] * vertices.width() + q[0]);
        }
      }
    }
  return surfaces;
}

/// A plane n . p + d = 0 through 3 points, for solve::Ransac; refined by least squares.
template <typename Scalar_>
struct PlaneProblem {
  using Scalar = Scalar_;
  using Hypothesis = Eigen::Matrix<Scalar, 4, 1>;  ///< (n, d), |n| = 1
  static constexpr int kSampleSize = 3;
  static constexpr int kMaxHypotheses = 1;
  const Vector3<Scalar>* points = nullptr;
  std::size_t count = 0;
  std::vector<Vector3<Scalar>>* scratch = nullptr;  ///< for refine

  std::size_t size() const { return count; }
  int solve(const std::size_t* sample, Hypothesis* out) const {
    const Vector3<Scalar>&a = points[sample[0]], &b = points[sample[1]], &c = points[sample[2]];
    const Vector3<Scalar> n = (b - a).cross(c - a);
    const Scalar norm = n.norm();
    if (!(norm > Scalar(1e-9))) return 0;
    out->template head<3>() = n / norm;
    (*out)(3) = -out->template head<3>().dot(a);
    return 1;
  }
  Scalar squared_error(const Hypothesis& h, std::size_t i) const {
    const Scalar e = h.template head<3>().dot(points[i]) + h(3);
    return e * e;
  }
  bool refine(const std::size_t* inliers, std::size_t n, Hypothesis& h) const {
    if (n < 3 || scratch == nullptr) return false;
    scratch->clear();
    for (std::size_t k = 0; k < n; ++k) scratch->push_back(points[inliers[k]]);
    return fit_plane(scratch->data(), n, h);
  }
};

/// Peels up to `max_planes` planes off `points`, the largest first: each is `ransac`'s best on
/// the points the earlier ones left, kept when it has at least `min_inliers` inliers; found(plane)
/// is called for it, then its inliers are removed from `points`. Returns how many were found.
template <typename Scalar, typename Found>
int peel_planes(std::vector<Vector3<Scalar>>& points, std::vector<Vector3<Scalar>>& scratch,
                solve::Ransac<PlaneProblem<Scalar>>& ransac, int max_planes, Scalar min_inliers, Found&& found) {
  int count = 0;
  for (; count < max_planes && points.size() >= 3; ++count) {
    PlaneProblem<Scalar> problem{points.data(), points.size(), &scratch};
    typename PlaneProblem<Scalar>::Hypothesis plane;
    solve::RansacSummary<Scalar> summary;
    if (!ransac.estimate(problem, plane, summary) || Scalar(summary.inliers) < min_inliers) break;
    found(plane);
    const std::vector<std::uint8_t>& on_plane = ransac.inliers();
    std::size_t kept = 0;
    for (std::size_t i = 0; i < points.size(); ++i)
      if (!on_plane[i]) points[kept++] = points[i];
    points.resize(kept);
  }
  return count;
}
}  // namespace detail

/// Step 1 above: the object's surface in a window of a vertex map (camera frame, metres, NaN
/// where nothing was measured; e.g. LivePyramid::vertices or DepthTracker::live_vertices).
/// Buffers are kept between calls: nothing is allocated once they hold the largest surround.
template <typename Scalar>
class WindowSegmenter {
 public:
  using Options = SegmentOptions<Scalar>;
  explicit WindowSegmenter(const Options& options = Options())
      : options_(options), ransac_(ransac_options(options)), proposal_ransac_(proposal_ransac_options(options)) {}
  const Options& options() const { return options_; }

  /// InvalidArgument for bad options or a window off the map, TooFewCorrespondences when
  /// fewer than min_points points are left (the window holds no object surface); `segment`
  /// is written only on success.
  Status segment(const Image<Vector3<Scalar>>& vertices, const PixelBox& window, WindowSegment<Scalar>& segment) {
    if (Status s = validate(options_); !s) return s;
    const PixelBox inner = window.dilated(0, vertices.width(), vertices.height());
    if (window.empty() || inner.empty() || window.x1 < 0 || window.y1 < 0 || window.x0 >= vertices.width() ||
        window.y0 >= vertices.height())
      return Status(StatusCode::InvalidArgument, "WindowSegmenter: the window is empty or off the image");
    const int mx = static_cast<int>(options_.surround * Scalar(inner.x1 - inner.x0 + 1));
    const int my = static_cast<int>(options_.surround * Scalar(inner.y1 - inner.y0 + 1));
    const PixelBox outer{std::max(0, inner.x0 - mx), std::max(0, inner.y0 - my), std::min(vertices.width() - 1, inner.x1 + mx),
                         std::min(vertices.height() - 1, inner.y1 + my)};
    WindowSegment<Scalar> result;
    gather_surround(vertices, inner, outer);
    result.planes_removed = remove_support_planes(vertices, inner, options_.max_planes, options_.min_plane_share, ransac_);
    return connected_surfaces(vertices, inner, result, segment);
  }

  /// Object proposals over the whole map, for a start with no window: up to proposal_planes
  /// support planes found by RANSAC among all its points (every fourth pixel each way; each
  /// holding at least proposal_plane_share of them) are removed, the rest splits into surfaces as in
  /// segment(), and the boxes (map pixels) of the surfaces with at least min_points points whose
  /// 3D bounds have a diagonal in [min_extent, max_extent] metres are written to `windows`, most
  /// points first, at most max_windows. InvalidArgument for bad options or bounds,
  /// TooFewCorrespondences when no surface qualifies (`windows` is then empty).
  Status propose(const Image<Vector3<Scalar>>& vertices, Scalar min_extent, Scalar max_extent, std::size_t max_windows,
                 std::vector<PixelBox>& windows) {
    windows.clear();
    if (Status s = validate(options_); !s) return s;
    if (!(min_extent >= 0) || !(max_extent >= min_extent) || max_windows == 0 || vertices.width() < 1 || vertices.height() < 1)
      return Status(StatusCode::InvalidArgument,
                    "WindowSegmenter::propose: an empty map, max_windows 0 or extents not 0 <= min <= max");
    const PixelBox whole = PixelBox::whole(vertices.width(), vertices.height());
    ring_.clear();
    for (int y = 0; y < vertices.height(); y += 4)
      for (int x = 0; x < vertices.width(); x += 4)
        if (std::isfinite(vertices(x, y).z())) ring_.push_back(vertices(x, y));
    const int w = vertices.width();
    labels_.assign(vertices.size(), -1);
    for (std::size_t i = 0; i < labels_.size(); ++i)
      if (std::isfinite(vertices(int(i) % w, int(i) / w).z())) labels_[i] = kUnlabelled;
    remove_support_planes(vertices, whole, options_.proposal_planes, options_.proposal_plane_share, proposal_ransac_);
    label_surfaces(vertices, whole);
    bounds_.assign(surfaces_.size(), Bounds{});
    for (std::size_t i = 0; i < labels_.size(); ++i) {
      if (labels_[i] < 0) continue;
      Bounds& b = bounds_[std::size_t(labels_[i])];
      b.min = b.min.cwiseMin(vertices(int(i) % w, int(i) / w));
      b.max = b.max.cwiseMax(vertices(int(i) % w, int(i) / w));
      b.box.add(int(i) % w, int(i) / w);
    }
    order_.clear();
    for (std::size_t k = 0; k < surfaces_.size(); ++k) {
      const Scalar extent = (bounds_[k].max - bounds_[k].min).norm();
      if (surfaces_[k].points >= options_.min_points && extent >= min_extent && extent <= max_extent) order_.push_back(k);
    }
    std::sort(order_.begin(), order_.end(),
              [&](std::size_t a, std::size_t b) { return surfaces_[a].points > surfaces_[b].points; });
    for (std::size_t k = 0; k < order_.size() && windows.size() < max_windows; ++k) windows.push_back(bounds_[order_[k]].box);
    if (windows.empty())
      return Status(StatusCode::TooFewCorrespondences,
                    "WindowSegmenter::propose: no surface off the support planes of the object's size");
    return Status::ok();
  }

  /// Per pixel of the last window (row-major over its box): the surface label, -1 for no
  /// point or a support plane; the segment's label is chosen_label().
  const std::vector<std::int32_t>& labels() const { return labels_; }
  int chosen_label() const { return chosen_; }

 private:
  /// propose()'s planes: as many samples as 99 % confidence needs, up to 2000, since the
  /// later planes of a whole scene hold a few per cent of its points. Both searches are
  /// budgets (refuse_unconverged off): a plane counts by the share of points it holds
  /// (min_plane_share, proposal_plane_share), which remove_support_planes checks, not by the
  /// confidence that no better plane exists; 200 samples reach 99 % only above a 28 % share.
  static solve::RansacOptions<Scalar> proposal_ransac_options(const Options& o) {
    solve::RansacOptions<Scalar> r = ransac_options(o);
    r.max_iterations = std::max(2000, o.plane_iterations);
    return r;
  }
  static solve::RansacOptions<Scalar> ransac_options(const Options& o) {
    solve::RansacOptions<Scalar> r;
    r.threshold = o.plane_threshold;
    r.max_iterations = r.min_iterations = o.plane_iterations;
    r.seed = o.seed;
    r.refuse_unconverged = false;
    return r;
  }

  /// The surround's points outside the window (for the planes), and a validity mask of the window.
  void gather_surround(const Image<Vector3<Scalar>>& vertices, const PixelBox& inner, const PixelBox& outer) {
    ring_.clear();
    for (int y = outer.y0; y <= outer.y1; ++y)
      for (int x = outer.x0; x <= outer.x1; ++x) {
        const Vector3<Scalar>& p = vertices(x, y);
        if (!inner.contains(x, y) && std::isfinite(p.z())) ring_.push_back(p);
      }
    const int w = inner.x1 - inner.x0 + 1, h = inner.y1 - inner.y0 + 1;
    labels_.assign(static_cast<std::size_t>(w) * static_cast<std::size_t>(h), -1);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        if (std::isfinite(vertices(inner.x0 + x, inner.y0 + y).z())) labels_[std::size_t(y * w + x)] = kUnlabelled;
  }

  /// Finds up to `planes` support planes among ring_, each holding at least `share` of its
  /// points, and unmarks their inliers in the window.
  int remove_support_planes(const Image<Vector3<Scalar>>& vertices, const PixelBox& inner, int planes, Scalar share,
                            solve::Ransac<detail::PlaneProblem<Scalar>>& ransac) {
    const int w = inner.x1 - inner.x0 + 1;
    const Scalar t = options_.plane_threshold;
    return detail::peel_planes(ring_, scratch_, ransac, planes, share * Scalar(ring_.size()),
                               [&](const typename detail::PlaneProblem<Scalar>::Hypothesis& plane) {
                                 for (std::size_t i = 0; i < labels_.size(); ++i) {
                                   if (labels_[i] == -1) continue;
                                   const Vector3<Scalar>& p =
                                       vertices(inner.x0 + static_cast<int>(i) % w, inner.y0 + static_cast<int>(i) / w);
                                   if (std::abs(plane.template head<3>().dot(p) + plane(3)) < t) labels_[i] = -1;
                                 }
                               });
  }

  struct Surface {
    std::size_t points = 0;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  };
  struct Bounds {
    Vector3<Scalar> min = Vector3<Scalar>::Constant(std::numeric_limits<Scalar>::infinity());
    Vector3<Scalar> max = Vector3<Scalar>::Constant(-std::numeric_limits<Scalar>::infinity());
    PixelBox box;
  };

  /// Labels the surfaces of `inner` (labels_ holds kUnlabelled where a point is left) by flood
  /// fill: 4-neighbours whose depths differ by at most max_gap z are one surface.
  void label_surfaces(const Image<Vector3<Scalar>>& vertices, const PixelBox& inner) {
    surfaces_.clear();
    detail::label_connected(vertices, inner, labels_, inner.x1 - inner.x0 + 1, inner.x0, inner.y0, stack_, options_.max_gap,
                            kUnlabelled, [&](std::int32_t label, int x, int y) {
                              if (std::size_t(label) == surfaces_.size()) surfaces_.push_back(Surface{});
                              Surface& surface = surfaces_[std::size_t(label)];
                              ++surface.points;
                              surface.sum += vertices(x, y).template cast<double>();
                            });
  }

  /// Labels the window's surfaces and picks the segment.
  Status connected_surfaces(const Image<Vector3<Scalar>>& vertices, const PixelBox& inner, WindowSegment<Scalar>& result,
                            WindowSegment<Scalar>& segment) {
    const int w = inner.x1 - inner.x0 + 1, h = inner.y1 - inner.y0 + 1;
    auto at = [&](std::int32_t i) -> const Vector3<Scalar>& { return vertices(inner.x0 + i % w, inner.y0 + i / w); };
    label_surfaces(vertices, inner);
    chosen_ = choose_surface();
    if (chosen_ < 0 || surfaces_[std::size_t(chosen_)].points < options_.min_points)
      return Status(StatusCode::TooFewCorrespondences,
                    "WindowSegmenter: the window holds too few depth points off its support planes");
    const Surface& s = surfaces_[std::size_t(chosen_)];
    result.points = s.points;
    result.centroid = (s.sum / double(s.points)).template cast<Scalar>();
    result.min.setConstant(std::numeric_limits<Scalar>::infinity());
    result.max = -result.min;
    for (std::int32_t i = 0; i < w * h; ++i) {
      if (labels_[std::size_t(i)] != chosen_) continue;
      result.min = result.min.cwiseMin(at(i));
      result.max = result.max.cwiseMax(at(i));
      result.box.add(inner.x0 + i % w, inner.y0 + i / w);
    }
    segment = result;
    return Status::ok();
  }

  /// The nearest (by mean depth) of the surfaces with at least half the largest's points.
  int choose_surface() const {
    std::size_t largest = 0;
    for (const Surface& s : surfaces_) largest = std::max(largest, s.points);
    int best = -1;
    double best_z = std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; k < surfaces_.size(); ++k) {
      const Surface& s = surfaces_[k];
      if (2 * s.points < largest) continue;
      const double z = s.sum.z() / double(s.points);
      if (z < best_z) {
        best_z = z;
        best = static_cast<int>(k);
      }
    }
    return best;
  }

  static constexpr std::int32_t kUnlabelled = -2;
  Options options_;
  solve::Ransac<detail::PlaneProblem<Scalar>> ransac_, proposal_ransac_;
  std::vector<Vector3<Scalar>> ring_, scratch_;
  std::vector<std::int32_t> labels_, stack_;
  std::vector<Surface> surfaces_;
  std::vector<Bounds> bounds_;
  std::vector<std::size_t> order_;
  int chosen_ = -1;
};

template <typename Scalar>
struct WindowInitOptions {
  SegmentOptions<Scalar> segment;
  int segment_level = 1;                    ///< the live pyramid level segmented
  int rotations = 120;                      ///< the SO(3) grid's size
  int coarse_level = 2;                     ///< every hypothesis is aligned down to this level
  int finalists = 4;                        ///< the best this many distinct ones are aligned down to level 0
  Scalar distinct_angle = Scalar(0.2);      ///< radians: finalists differ by more, or by distinct_distance
  Scalar distinct_distance = Scalar(0.01);  ///< metres
  std::size_t min_points = 30;              ///< visible model points for a hypothesis to count
  /// The grid's hypotheses are rendered from the model's vertices clustered on cubes of this
  /// side (metres; render::cluster_vertices), the finalists from the model itself; 0: the
  /// model throughout. 4 mm is about a level-2 pixel at 0.5 m for a 600 px focal length.
  Scalar coarse_cell = Scalar(0.004);
  /// initialise_auto: at most this many proposals tried, surfaces whose 3D extent (their
  /// bounds' diagonal) is within [min_extent, max_extent] times the model's.
  std::size_t max_proposals = 6;
  Scalar min_extent = Scalar(0.25);
  Scalar max_extent = Scalar(1.5);
};

template <typename Scalar>
Status validate(const WindowInitOptions<Scalar>& o) {
  if (Status s = validate(o.segment); !s) return s;
  if (o.rotations < 1 || o.finalists < 1 || o.segment_level < 0 || o.coarse_level < 0 || !(o.distinct_angle >= 0) ||
      !(o.distinct_distance >= 0) || !(o.coarse_cell >= 0) || o.max_proposals < 1 || !(o.min_extent >= 0) ||
      !(o.max_extent >= o.min_extent))
    return Status(StatusCode::InvalidArgument,
                  "WindowInitOptions: rotations, finalists and max_proposals >= 1, levels >= 0, distinct thresholds and "
                  "coarse_cell >= 0, 0 <= min_extent <= max_extent");
  return Status::ok();
}

template <typename Scalar>
struct WindowInitReport {
  Status status = Status(StatusCode::EmptyInput, "no window tried");
  WindowSegment<Scalar> segment;  ///< (at segment_level)
  HypothesisFit<Scalar> best;     ///< the pose handed to reset, and its level-0 fit
  int hypotheses = 0;             ///< aligned on the coarse level
  int finalists = 0;              ///< aligned down to level 0
  Scalar score = 0;               ///< best's fitness x (1 - see-through)
};

/// Steps 2-3 above for a DepthTracker (or any tracker with its set_model / prepare_hypotheses /
/// refine_hypothesis / reset / model() / live_vertices()).
template <typename Tracker>
class WindowInitializer {
 public:
  using Scalar = typename Tracker::Scalar;
  using Options = WindowInitOptions<Scalar>;

  explicit WindowInitializer(const Options& options = Options()) : options_(options), segmenter_(options.segment) {
    if (options_.rotations > 0)
      for (int k = 0; k < options_.rotations; ++k)
        grid_.push_back(so3::super_fibonacci<Scalar>(std::size_t(k), std::size_t(options_.rotations)));
    scores_.reserve(grid_.size());
  }
  const Options& options() const { return options_; }

  /// Finds the model in `depth` (metres, the tracker camera's size) inside `window` (level-0
  /// pixels) and resets the tracker to it. TooFewCorrespondences when the window holds no
  /// surface or no hypothesis sees enough of it (the tracker is then unchanged), else the
  /// tracker's / segmenter's Status. `report` says what was found.
  Status initialise(Tracker& tracker, const ImageView<const Scalar>& depth, const PixelBox& window,
                    WindowInitReport<Scalar>& report) {
    report = WindowInitReport<Scalar>{};
    if (Status s = validate(options_); !s) return report.status = s;
    const int levels = tracker.options().pyramid.levels;
    if (options_.segment_level >= levels || options_.coarse_level >= levels)
      return report.status = Status(StatusCode::InvalidArgument, "WindowInitializer: a level is not in the tracker's pyramid");
    // The live maps within the segmenter's surround and the tracker's own margin around it.
    const int grow =
        static_cast<int>(options_.segment.surround * Scalar(std::max(window.x1 - window.x0, window.y1 - window.y0) + 1));
    const PixelBox region = window.dilated(grow + std::max(0, tracker.options().roi_margin), depth.width(), depth.height());
    if (Status s = tracker.prepare_hypotheses(depth, &region); !s) return report.status = s;
    const int l = options_.segment_level;
    const PixelBox box{window.x0 >> l, window.y0 >> l, window.x1 >> l, window.y1 >> l};
    if (Status s = segmenter_.segment(tracker.live_vertices(l), box, report.segment); !s) return report.status = s;
    const render::MeshView<Scalar> model = tracker.model();
    if (Status s = prepare_coarse_model(model); !s) return report.status = s;
    surface_.build(model);
    if (!coarse_.vertices.empty()) tracker.set_model(coarse_.view());
    rank_hypotheses(tracker, report.segment.centroid);
    if (!coarse_.vertices.empty()) tracker.set_model(model);
    report.hypotheses = static_cast<int>(scores_.size());
    if (Status s = refine_finalists(tracker, report); !s) return report.status = s;
    if (Status s = tracker.reset(report.best.T_camera_object); !s) return report.status = s;
    return report.status = Status::ok();
  }

  /// Finds the model in `depth` with no window (a start, or a restart, from nothing): the
  /// segmenter's proposals over the whole frame (WindowSegmenter::propose at segment_level,
  /// extents relative to the model's bounding-box diagonal), each tried as initialise() tries
  /// a window, and the best by score handed to reset. Statuses as initialise()'s:
  /// TooFewCorrespondences when no proposal holds the model (the tracker is then unchanged).
  /// `report` is the best proposal's; `window`, if given, gets its level-0 box and `tried` the
  /// number of proposals tried.
  Status initialise_auto(Tracker& tracker, const ImageView<const Scalar>& depth, WindowInitReport<Scalar>& report,
                         PixelBox* window = nullptr, int* tried = nullptr) {
    report = WindowInitReport<Scalar>{};
    if (Status s = validate(options_); !s) return report.status = s;
    const int l = options_.segment_level;
    if (l >= tracker.options().pyramid.levels)
      return report.status = Status(StatusCode::InvalidArgument, "WindowInitializer: a level is not in the tracker's pyramid");
    const render::MeshView<Scalar> model = tracker.model();
    if (model.vertex_count == 0)
      return report.status = Status(StatusCode::InvalidArgument, "WindowInitializer: the tracker has no model");
    Vector3<Scalar> lo = model.vertices[0], hi = model.vertices[0];
    for (std::size_t i = 1; i < model.vertex_count; ++i) lo = lo.cwiseMin(model.vertices[i]), hi = hi.cwiseMax(model.vertices[i]);
    const Scalar diagonal = (hi - lo).norm();
    if (Status s = tracker.prepare_hypotheses(depth, nullptr); !s) return report.status = s;
    if (Status s = segmenter_.propose(tracker.live_vertices(l), options_.min_extent * diagonal, options_.max_extent * diagonal,
                                      options_.max_proposals, proposals_);
        !s)
      return report.status = s;
    WindowInitReport<Scalar> best, trial;
    PixelBox best_window;
    for (const PixelBox& b : proposals_) {
      const PixelBox box0{b.x0 << l, b.y0 << l, ((b.x1 + 1) << l) - 1, ((b.y1 + 1) << l) - 1};
      if (!initialise(tracker, depth, box0, trial)) continue;
      if (!best.status || trial.score > best.score) best = trial, best_window = box0;
    }
    if (tried) *tried = static_cast<int>(proposals_.size());
    if (!best.status)  // initialise() resets the tracker only when it succeeds: it is unchanged
      return report.status = Status(StatusCode::TooFewCorrespondences, "WindowInitializer: no proposal holds the model");
    if (Status s = tracker.reset(best.best.T_camera_object); !s) return report.status = s;
    report = best;
    if (window) *window = best_window;
    return report.status = Status::ok();
  }

 private:
  struct Scored {
    Scalar score = 0;
    Isometry3<Scalar> T = Isometry3<Scalar>::Identity();
  };
  static Scalar score_of(const HypothesisFit<Scalar>& fit) { return fit.fitness * (Scalar(1) - fit.see_through); }

  /// The model's triangles as area-weighted normals and centroids (model frame).
  struct SurfaceTable {
    std::vector<Vector3<Scalar>> area_normals, centroids;
    void build(const render::MeshView<Scalar>& mesh) {
      area_normals.clear();
      centroids.clear();
      for (std::size_t f = 0; f < mesh.triangle_count; ++f) {
        const Vector3<Scalar>&a = mesh.vertices[mesh.triangles[f][0]], &b = mesh.vertices[mesh.triangles[f][1]],
              &c = mesh.vertices[mesh.triangles[f][2]];
        area_normals.push_back(Scalar(0.5) * (b - a).cross(c - a));
        centroids.push_back((a + b + c) / Scalar(3));
      }
    }
    /// The centroid (model frame) of the surface facing a camera that looks along `ray`
    /// (model frame), each triangle weighted by its area projected onto the ray.
    Vector3<Scalar> facing_centroid(const Vector3<Scalar>& ray) const {
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      double weight = 0;
      for (std::size_t f = 0; f < area_normals.size(); ++f) {
        const double wf = -double(area_normals[f].dot(ray));
        if (wf <= 0) continue;
        sum += wf * centroids[f].template cast<double>();
        weight += wf;
      }
      return weight > 0 ? Vector3<Scalar>((sum / weight).template cast<Scalar>()) : Vector3<Scalar>::Zero();
    }
  };

  /// Every grid rotation placed on the segment and aligned down to coarse_level; scores_ best first.
  void rank_hypotheses(Tracker& tracker, const Vector3<Scalar>& centroid) {
    scores_.clear();
    const Vector3<Scalar> ray = centroid.normalized();
    HypothesisFit<Scalar> fit;
    for (const Matrix3<Scalar>& R : grid_) {
      Isometry3<Scalar> T = Isometry3<Scalar>::Identity();
      T.linear() = R;
      T.translation() = centroid - R * surface_.facing_centroid(R.transpose() * ray);
      if (!tracker.refine_hypothesis(T, options_.coarse_level, fit, options_.min_points)) continue;
      scores_.push_back(Scored{score_of(fit), fit.T_camera_object});
    }
    std::sort(scores_.begin(), scores_.end(), [](const Scored& a, const Scored& b) { return a.score > b.score; });
  }

  /// The best distinct hypotheses aligned down to level 0; report.best the best of them.
  Status refine_finalists(Tracker& tracker, WindowInitReport<Scalar>& report) {
    finalists_.clear();
    HypothesisFit<Scalar> fit;
    for (const Scored& s : scores_) {
      if (static_cast<int>(finalists_.size()) >= options_.finalists) break;
      const bool repeated = std::any_of(finalists_.begin(), finalists_.end(), [&](const Isometry3<Scalar>& T) {
        return so3::angular_distance(T.linear(), s.T.linear()) < options_.distinct_angle &&
               (T.translation() - s.T.translation()).norm() < options_.distinct_distance;
      });
      if (repeated) continue;
      finalists_.push_back(s.T);
      if (!tracker.refine_hypothesis(s.T, 0, fit, options_.min_points)) continue;
      ++report.finalists;
      if (report.finalists == 1 || score_of(fit) > report.score) {
        report.best = fit;
        report.score = score_of(fit);
      }
    }
    if (report.finalists == 0)
      return Status(StatusCode::TooFewCorrespondences, "WindowInitializer: no hypothesis sees enough of the window's surface");
    return Status::ok();
  }

  /// coarse_ from the model, rebuilt only when the model changes (or empty: coarse_cell = 0).
  Status prepare_coarse_model(const render::MeshView<Scalar>& model) {
    if (!(options_.coarse_cell > 0)) {
      coarse_ = render::Mesh<Scalar>{};
      return Status::ok();
    }
    if (model.vertices == coarse_source_.vertices && model.vertex_count == coarse_source_.vertex_count &&
        model.triangles == coarse_source_.triangles && model.triangle_count == coarse_source_.triangle_count)
      return Status::ok();
    if (Status s = render::cluster_vertices(model, options_.coarse_cell, coarse_); !s) return s;
    coarse_source_ = model;
    return Status::ok();
  }

  Options options_;
  render::Mesh<Scalar> coarse_;             ///< the model for the grid's renders
  render::MeshView<Scalar> coarse_source_;  ///< the model coarse_ was built from
  WindowSegmenter<Scalar> segmenter_;
  std::vector<Matrix3<Scalar>> grid_;
  SurfaceTable surface_;
  std::vector<Scored> scores_;
  std::vector<Isometry3<Scalar>> finalists_;
  std::vector<PixelBox> proposals_;
};

}  // namespace depth
}  // namespace posekit
