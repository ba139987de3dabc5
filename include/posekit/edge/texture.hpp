#pragma once
/// \file
/// The texture cue: model-based direct alignment of the object's surface texture between
/// consecutive frames, added to the edge residuals (a hybrid of edges and texture in the
/// manner of Vacchetti, Lepetit & Fua 2004 and Pressigout & Marchand 2007; S1 sec. 3.4 and 4).
///
/// After a frame is tracked at T_k, points of the visible faces are sampled on a pixel grid
/// where the image has texture (|grad I| >= min_gradient) and the surface is flat around them
/// (away from the model's edges and silhouette), each with its object point X (from the
/// rendered vertex map) and its grey level c = I_k(pi(T_k X)). In the next frame the
/// photometric residual of each is
///
///     r(T) = I_{k+1}(pi(T X)) - c
///     J_r  = grad I_{k+1}(pi(T X))^T J_pixel_point(T X) [I_3, -hat(T X)]   (1x6, left increment)
///
/// (the model-based Lucas-Kanade step of Baker & Matthews 2004, eq. 10, with a rigid 3D warp).
/// grad I is the Sobel / 8 gradient the edge search already computes (search.hpp), so the
/// Jacobian costs one bilinear read. The texture constrains what edges alone leave loose: a
/// face seen nearly frontally pins its in-plane position and turn, where a grazing side face
/// gives its outline almost no contrast.
///
/// The two cues are combined as independent robust likelihoods, each at its own MAD scale
/// (sigma_e pixels, sigma_p grey levels) and with the caller's relative weight lambda:
///
///     E(T) = sum_i rho(l_i^2 / sigma_e^2) + lambda sum_j rho(r_j^2 / sigma_p^2)
///
/// Multiplied through by sigma_e^2 the photometric rows enter the edge problem's normal
/// equations scaled by f = sqrt(lambda) sigma_e / sigma_p, their weights rho' read at
/// sigma_p (`HybridEdgeProblem`). Confidence (matched control points) stays the edges' alone.
/// Nothing is allocated after the buffers have grown to max_points.

#include <posekit/camera/camera.hpp>
#include <posekit/core/image.hpp>
#include <posekit/core/se3.hpp>
#include <posekit/core/status.hpp>
#include <posekit/edge/problem.hpp>
#include <posekit/edge/search.hpp>
#include <posekit/render/renderer.hpp>
#include <posekit/robust/kernels.hpp>
#include <posekit/robust/scale.hpp>
#include <posekit/solve/normal_equations.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <type_traits>
#include <vector>

namespace posekit {
namespace edge {

template <typename Scalar>
struct TextureOptions {
  bool enabled = false;
  int step = 4;                     ///< sampling grid, full-resolution pixels
  int margin = 3;                   ///< pixels a sample keeps from the model's edges and silhouette
  Scalar min_gradient = Scalar(4);  ///< |grad I| at a sample, grey levels per pixel (textureless pixels say nothing)
  /// Faces seen more obliquely than this (radians between the face normal and the viewing ray)
  /// are not sampled: their texture is foreshortened and its sampling unstable.
  Scalar max_view_angle = Scalar(1.2);
  std::size_t max_points = 600;  ///< the grid is thinned evenly to at most this many samples
  /// lambda: the photometric term's weight against the edges' (docs/edge.md, "Measured").
  Scalar weight = Scalar(0.05);
  Scalar min_scale = Scalar(2);  ///< floor of sigma_p, grey levels (image noise)
  /// Keyframe: the texture points are kept (not resampled every frame) until the object has
  /// turned this much (radians) relative to the camera since they were sampled, or fewer than
  /// min_kept of them still project usably; then they are resampled in the next Tracking
  /// frame. 0: resample every tracked frame (frame-to-frame, which drifts).
  Scalar refresh_angle = Scalar(0.17);
  Scalar min_kept = Scalar(0.6);
  /// Per-face brightness offsets (see TextureTerm): a face turning to or from the light
  /// changes its grey levels by the same amount over the face.
  bool compensate_bias = true;
  /// Passes of the 5-tap binomial filter [1 4 6 4 1] / 16 (sigma^2 = 1 each) over the frame
  /// before the term reads it, reference and current alike: a smoother image widens the
  /// photometric basin (about sigma pixels) at the price of detail. 0: the raw frame.
  int blur = 2;
};

template <typename Scalar>
Status validate(const TextureOptions<Scalar>& o) {
  if (o.blur < 0 || o.blur > 8) return Status(StatusCode::InvalidArgument, "TextureOptions::blur must be in [0, 8]");
  if (o.step < 1 || o.margin < 1 || o.margin > 16)
    return Status(StatusCode::InvalidArgument, "TextureOptions: need step >= 1 and margin in [1, 16]");
  if (!(o.min_gradient >= 0) || !(o.max_view_angle > 0) || !(o.weight >= 0) || !(o.min_scale > 0) || o.max_points < 6)
    return Status(StatusCode::InvalidArgument,
                  "TextureOptions: need min_gradient >= 0, max_view_angle > 0, weight >= 0, min_scale > 0, max_points >= 6");
  return Status::ok();
}

/// A surface point of the model and the grey level it showed in the reference frame.
template <typename Scalar>
struct TexturePoint {
  Vector3<Scalar> point_object;
  Vector3<Scalar> normal_object;  ///< the surface's outward normal there
  Scalar intensity = 0;
  std::int32_t group = 0;  ///< its face (the mesh triangle), for the per-face brightness offset
};

/// Bilinear grey level at a sub-pixel position; false outside the image (then v is unchanged).
template <typename Pixel, typename Scalar>
bool bilinear(const ImageView<const Pixel>& image, Scalar x, Scalar y, Scalar& v) {
  const Scalar fx = std::floor(x), fy = std::floor(y);
  if (!(fx >= 0) || !(fy >= 0) || !(fx + 1 < Scalar(image.width())) || !(fy + 1 < Scalar(image.height()))) return false;
  const int x0 = static_cast<int>(fx), y0 = static_cast<int>(fy);
  const Scalar ax = x - fx, ay = y - fy;
  const Pixel* r0 = image.row(y0);
  const Pixel* r1 = image.row(y0 + 1);
  v = (Scalar(1) - ay) * ((Scalar(1) - ax) * Scalar(r0[x0]) + ax * Scalar(r0[x0 + 1])) +
      ay * ((Scalar(1) - ax) * Scalar(r1[x0]) + ax * Scalar(r1[x0 + 1]));
  return true;
}

/// `out` (sized as `in`) holds, inside `box` (clipped to the image), `in` smoothed by `passes`
/// of the binomial filter [1 4 6 4 1] / 16 in x and in y (reads clamped to the box); outside
/// the box it is left as it was. `tmp` is scratch. Allocates only when the size changes.
template <typename Pixel, typename Scalar>
void binomial_blur(const ImageView<const Pixel>& in, PixelBox box, int passes, Image<Scalar>& out, Image<Scalar>& tmp) {
  out.resize(in.width(), in.height());
  box = box.dilated(0, in.width(), in.height());
  if (box.empty()) return;
  for (int y = box.y0; y <= box.y1; ++y) {
    const Pixel* r = in.row(y);
    Scalar* o = out.view().row(y);
    for (int x = box.x0; x <= box.x1; ++x) o[x] = Scalar(r[x]);
  }
  if (passes <= 0) return;
  tmp.resize(in.width(), in.height());
  const auto cx = [&](int x) { return std::clamp(x, box.x0, box.x1); };
  const auto cy = [&](int y) { return std::clamp(y, box.y0, box.y1); };
  const Scalar w0 = Scalar(6) / 16, w1 = Scalar(4) / 16, w2 = Scalar(1) / 16;
  for (int pass = 0; pass < passes; ++pass) {
    for (int y = box.y0; y <= box.y1; ++y) {
      const Scalar* r = out.view().row(y);
      Scalar* t = tmp.view().row(y);
      for (int x = box.x0; x <= box.x1; ++x)
        t[x] = w0 * r[x] + w1 * (r[cx(x - 1)] + r[cx(x + 1)]) + w2 * (r[cx(x - 2)] + r[cx(x + 2)]);
    }
    for (int y = box.y0; y <= box.y1; ++y) {
      const Scalar* a = tmp.view().row(cy(y - 2));
      const Scalar* b = tmp.view().row(cy(y - 1));
      const Scalar* c = tmp.view().row(y);
      const Scalar* d = tmp.view().row(cy(y + 1));
      const Scalar* e = tmp.view().row(cy(y + 2));
      Scalar* o = out.view().row(y);
      for (int x = box.x0; x <= box.x1; ++x) o[x] = w0 * c[x] + w1 * (b[x] + d[x]) + w2 * (a[x] + e[x]);
    }
  }
}

/// What the texture term reads: `image` blurred by `passes` of binomial_blur inside `box` into
/// `blurred` (`scratch` is scratch), and its gradient one pixel further in (the Sobel reads its
/// neighbours). Returns that inner box, where both are valid.
template <typename Pixel, typename Scalar>
PixelBox blur_for_texture(const ImageView<const Pixel>& image, const PixelBox& box, int passes, Image<Scalar>& blurred,
                          Image<Scalar>& scratch, GradientImage<Scalar>& gradient) {
  binomial_blur(image, box, passes, blurred, scratch);
  const ImageView<const Scalar> view(blurred.view());
  const PixelBox inner{box.x0 + 1, box.y0 + 1, box.x1 - 1, box.y1 - 1};
  if (gradient.reset(view)) gradient.ensure(view, inner);
  return inner;
}

/// Samples texture points of the model at T from `image`, given `maps` rendered at T with the
/// camera's pinhole (vertex and normal maps: depth_only = false) and the image's gradient
/// (computed at least inside maps.bounds). A grid pixel (every `step`) is kept when its
/// surface faces the camera within max_view_angle, the pixels `margin` away in x and y show
/// the same plane (so it is off the edges and the silhouette), and |grad I| >= min_gradient.
/// `out` is replaced; InvalidArgument for maps without vertices or of another size.
template <typename CameraModel, typename Pixel, typename Scalar = typename CameraModel::Scalar>
Status sample_texture(const render::RenderMaps<Scalar>& maps, const CameraModel& camera, const Isometry3<Scalar>& T_camera_object,
                      const ImageView<const Pixel>& image, const GradientImage<Scalar>& gradient,
                      const TextureOptions<Scalar>& options, std::vector<TexturePoint<Scalar>>& out) {
  out.clear();
  if (maps.depth_only() || maps.vertex.width() != image.width() || maps.vertex.height() != image.height())
    return Status(StatusCode::InvalidArgument, "sample_texture: the maps need vertex and normal images of the frame's size");
  const PixelBox& b = maps.bounds;
  if (b.empty()) return Status::ok();
  const int m = options.margin;
  const Scalar min_cos = std::cos(options.max_view_angle);
  const Scalar min_g2 = options.min_gradient * options.min_gradient;
  const Isometry3<Scalar> T_object_camera = T_camera_object.inverse();
  const auto vertex = maps.vertex.view();
  const auto normal = maps.normal.view();
  // Same plane as (x, y): the neighbour's normal agrees and its point lies on (x, y)'s plane.
  auto same_plane = [&](const Vector3<Scalar>& p, const Vector3<Scalar>& n, int x, int y) {
    if (x < 0 || y < 0 || x >= image.width() || y >= image.height()) return false;
    const Vector3<Scalar>& q = vertex.row(y)[x];
    const Vector3<Scalar>& nq = normal.row(y)[x];
    if (!q.allFinite() || !(n.dot(nq) > Scalar(0.999))) return false;
    return std::abs(n.dot(q - p)) <= Scalar(1e-3) * p.z();
  };
  // Grid pixel (x, y) as a texture point, or false.
  auto candidate = [&](int x, int y, TexturePoint<Scalar>& t) {
    const Vector3<Scalar>& p = vertex.row(y)[x];
    if (!p.allFinite()) return false;
    const Vector3<Scalar>& n = normal.row(y)[x];
    if (!(-n.dot(p) >= min_cos * p.norm())) return false;
    if (!same_plane(p, n, x - m, y) || !same_plane(p, n, x + m, y) || !same_plane(p, n, x, y - m) || !same_plane(p, n, x, y + m))
      return false;
    Vector2<Scalar> pixel;
    if (!camera.project(p, pixel)) return false;
    if (!(gradient.at(pixel.x(), pixel.y()).squaredNorm() >= min_g2)) return false;
    if (!bilinear(image, pixel.x(), pixel.y(), t.intensity)) return false;
    t.point_object = T_object_camera * p;
    t.normal_object = T_object_camera.linear() * n;
    t.group = std::max<std::int32_t>(0, maps.face.view().row(y)[x]);
    return true;
  };
  const int step = options.step;
  const int gx0 = (b.x0 + step - 1) / step * step, gy0 = (b.y0 + step - 1) / step * step;
  // Counted first, then thinned evenly to max_points (every k-th candidate in raster order).
  std::size_t found = 0;
  TexturePoint<Scalar> t;
  for (int y = gy0; y <= b.y1; y += step)
    for (int x = gx0; x <= b.x1; x += step) found += candidate(x, y, t) ? 1 : 0;
  const std::size_t keep_every = std::max<std::size_t>(1, (found + options.max_points - 1) / options.max_points);
  std::size_t index = 0;
  for (int y = gy0; y <= b.y1; y += step)
    for (int x = gx0; x <= b.x1; x += step)
      if (candidate(x, y, t) && index++ % keep_every == 0) out.push_back(t);
  return Status::ok();
}

/// The photometric residual of one texture point at T (see the file comment), with its 1x6
/// Jacobian when asked. False when the point's face has turned away from the camera, when it
/// projects behind the camera, or outside `valid`
/// (where `image` holds the frame) or the gradient's computed box (then nothing is written).
template <typename CameraModel, typename Scalar = typename CameraModel::Scalar>
bool texture_residual(const CameraModel& camera, const ImageView<const Scalar>& image, const GradientImage<Scalar>& gradient,
                      const PixelBox& valid, const TexturePoint<Scalar>& point, const Isometry3<Scalar>& T_camera_object,
                      Scalar& residual, Eigen::Matrix<Scalar, 1, 6>* J_residual_pose = nullptr) {
  Matrix36<Scalar> J_point_pose;
  const Vector3<Scalar> p_camera =
      se3::transform_point(T_camera_object, point.point_object, J_residual_pose ? &J_point_pose : nullptr);
  if (!((T_camera_object.linear() * point.normal_object).dot(p_camera) < 0)) return false;  // its face turned away
  Vector2<Scalar> pixel;
  Matrix23<Scalar> J_pixel_point;
  if (!camera.project_unbounded(p_camera, pixel, J_residual_pose ? &J_pixel_point : nullptr)) return false;
  const PixelBox& computed = gradient.computed();
  const PixelBox known{std::max(valid.x0, computed.x0), std::max(valid.y0, computed.y0), std::min(valid.x1, computed.x1),
                       std::min(valid.y1, computed.y1)};
  if (!(pixel.x() >= Scalar(known.x0)) || !(pixel.y() >= Scalar(known.y0)) || !(pixel.x() + 1 <= Scalar(known.x1)) ||
      !(pixel.y() + 1 <= Scalar(known.y1)))
    return false;
  Scalar value;
  if (!bilinear(image, pixel.x(), pixel.y(), value)) return false;
  residual = value - point.intensity;
  if (J_residual_pose) *J_residual_pose = gradient.at(pixel.x(), pixel.y()).transpose() * J_pixel_point * J_point_pose;
  return true;
}

/// The photometric term over a set of texture points against one frame (its grey levels as
/// Scalar and its gradient), with its own robust kernel and MAD scale.
///
/// **Per-face brightness.** A face's brightness changes as it turns to or from the light, by
/// the same amount over the face; left alone, that offset reads as motion. With
/// `compensate_bias` each face (each triangle of the mesh) gets an offset b_f, re-estimated
/// at every linearisation as the robustly weighted mean of its points' residuals, and the
/// residual is r - b_f (the offset held fixed in the Jacobian: the alternation of Bartoli's
/// photometric registration, 2008, with an additive model per face).
template <typename CameraModel, typename Kernel = robust::Tukey<typename CameraModel::Scalar>>
class TextureTerm {
 public:
  using Scalar = typename CameraModel::Scalar;
  static_assert(robust::is_kernel_v<Kernel>,
                "posekit::edge::TextureTerm: Kernel must provide Scalar, rho(s), "
                "weight(s) and d2rho(s) (see robust/kernels.hpp)");
  static_assert(std::is_same_v<typename Kernel::Scalar, Scalar>,
                "posekit::edge::TextureTerm: the Kernel's Scalar must match the camera's");

  explicit TextureTerm(const CameraModel& camera, const Kernel& kernel = Kernel{}, bool compensate_bias = true)
      : camera_(camera), kernel_(kernel), compensate_bias_(compensate_bias) {}

  /// Views the points, the frame and its gradient (not copied; they must outlive the use).
  /// `valid`: the box of `image` that holds the frame.
  void set(const std::vector<TexturePoint<Scalar>>& points, const ImageView<const Scalar>& image,
           const GradientImage<Scalar>& gradient, const PixelBox& valid) {
    points_ = &points;
    image_ = image;
    valid_ = valid;
    gradient_ = &gradient;
    if (rows_.size() < points.size()) reserve(points.size());
    std::int32_t groups = 0;
    for (const TexturePoint<Scalar>& p : points) groups = std::max(groups, p.group + 1);
    if (bias_.size() < static_cast<std::size_t>(groups)) {
      bias_.resize(static_cast<std::size_t>(groups));
      sum_.resize(bias_.size());
      weight_.resize(bias_.size());
    }
    groups_ = static_cast<std::size_t>(groups);
  }
  void clear() { points_ = nullptr; }
  void reserve(std::size_t capacity) {
    rows_.resize(std::max(capacity, rows_.size()));
    residuals_.resize(rows_.size());
    scratch_.resize(rows_.size());
  }
  bool active() const { return points_ != nullptr && !points_->empty() && gradient_ != nullptr; }

  void set_scale(Scalar sigma) { kernel_.scale = sigma; }
  Scalar scale() const { return kernel_.scale; }

  /// 1.4826 * median |r - b_f| at T (robust::mad_scale), the offsets first estimated as plain
  /// means; TooFewCorrespondences under 6 usable points.
  Result<Scalar> estimate_scale(const Isometry3<Scalar>& T_camera_object) {
    if (!active()) return Status(StatusCode::EmptyInput, "TextureTerm: no texture points");
    const std::size_t n = evaluate(T_camera_object, false);
    if (n < 6) return Status(StatusCode::TooFewCorrespondences, "TextureTerm: fewer than 6 usable texture points");
    update_bias(false);
    std::size_t m = 0;
    for (std::size_t i = 0; i < points_->size(); ++i)
      if (rows_[i].usable) residuals_[m++] = rows_[i].r - offset(i);
    return robust::mad_scale(residuals_.data(), m, scratch_, robust::Center::Zero);
  }

  /// Problem contract (solve/problem.hpp): the photometric term alone, so any posekit solver
  /// or solve::irls aligns the texture by itself. EmptyInput without points,
  /// TooFewCorrespondences with fewer than 6 usable.
  Status linearize(const Isometry3<Scalar>& T_camera_object, solve::NormalEquations<Scalar, 6>& ne) {
    if (!active()) return Status(StatusCode::EmptyInput, "TextureTerm: no texture points");
    if (linearize(T_camera_object, ne, Scalar(1)) < 6)
      return Status(StatusCode::TooFewCorrespondences, "TextureTerm: fewer than 6 usable texture points");
    return Status::ok();
  }

  /// Adds every usable point's row, J and r - b_f multiplied by `factor`, its weight
  /// rho'(r^2) read at the term's own scale (and its cost scaled by factor^2). Returns the
  /// rows added.
  template <typename NormalEquationsT>
  std::size_t linearize(const Isometry3<Scalar>& T_camera_object, NormalEquationsT& ne, Scalar factor) {
    if (!active()) return 0;
    const std::size_t used = evaluate(T_camera_object, true);
    update_bias(true);
    const Scalar f2 = factor * factor;
    for (std::size_t i = 0; i < points_->size(); ++i) {
      const Row& row = rows_[i];
      if (!row.usable) continue;
      const Scalar r = row.r - offset(i);
      const Scalar s = r * r;
      ne.add_with_cost(factor * row.J, Eigen::Matrix<Scalar, 1, 1>(factor * r), kernel_.weight(s), f2 * kernel_.rho(s));
    }
    return used;
  }

  /// Points whose residual r - b_f at T has a positive weight at the term's scale (the offsets
  /// of the last linearisation), and their RMS (grey levels) in `*rms` when given.
  std::size_t count_inliers(const Isometry3<Scalar>& T_camera_object, Scalar* rms = nullptr) {
    if (rms) *rms = 0;
    if (!active()) return 0;
    evaluate(T_camera_object, false);
    std::size_t n = 0;
    Scalar sum = 0;
    for (std::size_t i = 0; i < points_->size(); ++i) {
      if (!rows_[i].usable) continue;
      const Scalar r = rows_[i].r - offset(i);
      if (!(kernel_.weight(r * r) > 0)) continue;
      ++n;
      sum += r * r;
    }
    if (rms && n > 0) *rms = std::sqrt(sum / Scalar(n));
    return n;
  }

  /// Points that project usably at T (facing the camera, inside the frame box).
  std::size_t usable(const Isometry3<Scalar>& T_camera_object) const {
    if (!active()) return 0;
    std::size_t n = 0;
    Scalar r;
    for (const TexturePoint<Scalar>& p : *points_)
      n += texture_residual(camera_, image_, *gradient_, valid_, p, T_camera_object, r) ? 1 : 0;
    return n;
  }

 private:
  struct Row {
    Scalar r = 0;
    Eigen::Matrix<Scalar, 1, 6> J;
    bool usable = false;
  };

  std::size_t evaluate(const Isometry3<Scalar>& T, bool with_jacobian) {
    std::size_t n = 0;
    for (std::size_t i = 0; i < points_->size(); ++i) {
      Row& row = rows_[i];
      row.usable =
          texture_residual(camera_, image_, *gradient_, valid_, (*points_)[i], T, row.r, with_jacobian ? &row.J : nullptr);
      n += row.usable ? 1 : 0;
    }
    return n;
  }

  Scalar offset(std::size_t i) const {
    return compensate_bias_ ? bias_[static_cast<std::size_t>((*points_)[i].group)] : Scalar(0);
  }

  /// b_f = sum w (r - 0) / sum w over the face's usable points, w = rho'((r - b_f_old)^2)
  /// when `weighted` (else 1); a face whose points all fell out keeps b_f = 0.
  void update_bias(bool weighted) {
    if (!compensate_bias_) return;
    std::fill_n(sum_.begin(), groups_, Scalar(0));
    std::fill_n(weight_.begin(), groups_, Scalar(0));
    for (std::size_t i = 0; i < points_->size(); ++i) {
      if (!rows_[i].usable) continue;
      const auto g = static_cast<std::size_t>((*points_)[i].group);
      const Scalar d = rows_[i].r - bias_[g];
      const Scalar w = weighted ? kernel_.weight(d * d) : Scalar(1);
      sum_[g] += w * rows_[i].r;
      weight_[g] += w;
    }
    for (std::size_t g = 0; g < groups_; ++g) bias_[g] = weight_[g] > 0 ? sum_[g] / weight_[g] : Scalar(0);
  }

  CameraModel camera_;
  Kernel kernel_;
  bool compensate_bias_;
  const std::vector<TexturePoint<Scalar>>* points_ = nullptr;
  ImageView<const Scalar> image_;
  PixelBox valid_;
  const GradientImage<Scalar>* gradient_ = nullptr;
  std::vector<Row> rows_;
  std::vector<Scalar> residuals_, scratch_;
  std::vector<Scalar> bias_, sum_, weight_;  ///< per face (group)
  std::size_t groups_ = 0;
};

/// Edges and texture as one scaled problem (solve/problem.hpp) for solve::irls: the edge
/// problem's scale is the one IRLS sees and sets; the texture term re-estimates its own at
/// each estimate_scale (floored at min_scale) and its rows enter scaled by
/// sqrt(weight) sigma_e / sigma_p (see the file comment). Without texture points it is the
/// edge problem alone.
template <typename CameraModel, typename Kernel = robust::Tukey<typename CameraModel::Scalar>>
class HybridEdgeProblem {
 public:
  using Scalar = typename CameraModel::Scalar;

  HybridEdgeProblem(EdgeProblem<CameraModel, Kernel>& edges, TextureTerm<CameraModel, Kernel>& texture, Scalar weight,
                    Scalar min_texture_scale)
      : edges_(edges), texture_(texture), weight_(weight), min_texture_scale_(min_texture_scale) {}

  Status linearize(const Isometry3<Scalar>& T_camera_object, solve::NormalEquations<Scalar, 6>& ne) {
    const Status s = edges_.linearize(T_camera_object, ne);
    if (!s || !texture_on_) return s;
    const Scalar factor = std::sqrt(weight_) * edges_.kernel().scale / texture_.scale();
    texture_.linearize(T_camera_object, ne, factor);
    return s;
  }

  Result<Scalar> estimate_scale(const Isometry3<Scalar>& T_camera_object) {
    const Result<Scalar> edge_scale = edges_.estimate_scale(T_camera_object);
    texture_on_ = false;
    if (!edge_scale || !texture_.active() || !(weight_ > 0)) return edge_scale;
    const Result<Scalar> texture_scale = texture_.estimate_scale(T_camera_object);
    if (!texture_scale) return edge_scale;  // the texture left the image: edges alone
    texture_.set_scale(std::max(*texture_scale, min_texture_scale_));
    texture_on_ = true;
    return edge_scale;
  }

  void set_scale(Scalar sigma) { edges_.set_scale(sigma); }

 private:
  EdgeProblem<CameraModel, Kernel>& edges_;
  TextureTerm<CameraModel, Kernel>& texture_;
  Scalar weight_, min_texture_scale_;
  bool texture_on_ = false;
};

}  // namespace edge
}  // namespace posekit
