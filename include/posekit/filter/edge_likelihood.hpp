#pragma once
/// \file
/// An edge likelihood for the pose particle filter (filter/particle_filter.hpp), after BLORT
/// (Mörwald et al. 2010) and S4: the model's visible edge samples, chosen once per frame at a
/// reference pose (the filter's mean; edge/control_points.hpp with its z-buffer hidden-edge
/// removal), moved by each particle's pose and scored against the frame's intensity edges in
/// the direction the projected model edge predicts.
///
/// For the samples (p_j, d_j) (a point on a model edge and the edge's unit direction, object
/// frame, j < M) and a particle's T:
///
///     u_j = pi(T p_j),   n_j = the unit normal of J_pi (R d_j)       (the projected edge's normal)
///     g_j = the frame's gradient at u_j by box differences of half-width s:
///           g_x = (mean of [x+1, x+s] x [y-s, y+s] - mean of [x-s, x-1] x [y-s, y+s]) / (s + 1), g_y alike
///     e_j = (s + 1) (n_j . g_j)^2 / |g_j|                              (grey levels: a step edge of
///                                                                       contrast C along n_j gives C;
///                                                                       cos^2 of the orientation error)
///     c_j = 1 - min(1, e_j / contrast),   c_j = 1 off the image or behind the camera
///     l(T) = -sharpness * mean_j c_j
///
/// so l is in [-sharpness, 0] whatever M. The half-width s is BLORT's "spreading": a wide box
/// answers to an edge several pixels away (a broad likelihood for the first recursions), a
/// narrow one only at the edge; `begin_recursion(r, R)` (called by anneal()) shrinks it
/// geometrically from first_spread to last_spread. Each box mean costs four reads of an
/// integral image built once per frame, so a sample costs the same at any s.
/// `evidence(x) = 1 + l(x) / sharpness` is the fraction of the samples' edge contrast found.
///
/// Nothing is allocated by log_likelihood(); prepare() allocates only when the frame grows.

#include <posekit/camera/camera.hpp>
#include <posekit/core/image.hpp>
#include <posekit/core/se3.hpp>
#include <posekit/core/status.hpp>
#include <posekit/edge/control_points.hpp>
#include <posekit/edge/model.hpp>
#include <posekit/filter/particle_filter.hpp>
#include <posekit/render/renderer.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

namespace posekit {
namespace filter {

template <typename Scalar>
struct EdgeLikelihoodOptions {
  std::size_t samples = 200;      ///< edge samples kept (evenly among the visible control points)
  Scalar contrast = Scalar(30);   ///< grey levels: an edge this strong counts in full
  Scalar sharpness = Scalar(50);  ///< the log-likelihood's scale
  int first_spread = 4;           ///< s (pixels) at the first recursion
  int last_spread = 1;            ///< s at the last (and outside anneal())
  int visibility_level = 1;       ///< pyramid level of the z-buffer for hidden edges
  edge::ControlPointOptions<Scalar> points = [] {
    edge::ControlPointOptions<Scalar> o;
    o.step = Scalar(4);
    return o;
  }();                                   ///< the sampling of the model edges (pixels apart)
  edge::EdgeModelOptions<Scalar> model;  ///< creases and face angles
};

template <typename Scalar>
Status validate(const EdgeLikelihoodOptions<Scalar>& o) {
  if (o.samples < 6 || !(o.contrast > 0) || !(o.sharpness > 0) || o.last_spread < 1 || o.first_spread < o.last_spread ||
      o.first_spread > 64 || o.visibility_level < 0 || o.visibility_level > 3)
    return Status(StatusCode::InvalidArgument,
                  "EdgeLikelihoodOptions: samples >= 6, contrast and sharpness > 0, 1 <= last_spread <= first_spread <= 64, "
                  "visibility_level in [0, 3]");
  return edge::validate(o.points);
}

template <typename Camera_>
class EdgeLikelihood {
 public:
  using Camera = Camera_;
  using Scalar = typename Camera::Scalar;
  using State = PoseParticle<Scalar>;
  using Options = EdgeLikelihoodOptions<Scalar>;

  explicit EdgeLikelihood(const Camera& camera, const Options& options = Options())
      : camera_(camera),
        options_(options),
        visibility_camera_(camera::pyramid_camera(camera::pinhole_of(camera), std::max(0, options.visibility_level))) {
    status_ = validate(options_);
    spread_ = options_.last_spread;
    control_points_.reserve(options_.points.max_points);
    samples_.reserve(options_.samples);
  }

  /// Ok, or why the options are refused.
  const Status& status() const { return status_; }
  const Options& options() const { return options_; }

  /// Builds the edge model and keeps a copy of the mesh for the z-buffer. The mesh's or the
  /// edge model's Status; on failure the previous model is kept.
  Status set_model(const render::MeshView<Scalar>& mesh) {
    if (!status_) return status_;
    edge::EdgeModel<Scalar> model;
    if (const Status s = model.build(mesh, options_.model); !s) return s;
    model_ = std::move(model);
    mesh_.vertices.assign(mesh.vertices, mesh.vertices + mesh.vertex_count);
    mesh_.triangles.assign(mesh.triangles, mesh.triangles + mesh.triangle_count);
    has_model_ = true;
    return Status::ok();
  }

  /// The frame (grey levels, the camera's size) and the model's visible edge samples at
  /// T_reference. InvalidArgument before set_model() or for bad options, SizeMismatch /
  /// EmptyInput for a bad image, BehindCamera / NonFinite for a bad pose, TooFewCorrespondences
  /// when fewer than 6 samples are visible. The likelihood is -inf until a prepare() succeeds.
  template <typename Pixel>
  Status prepare(const ImageView<const Pixel>& grey, const Isometry3<Scalar>& T_reference) {
    ready_ = false;
    if (!status_) return status_;
    if (!has_model_) return Status(StatusCode::InvalidArgument, "EdgeLikelihood::prepare: no model (call set_model)");
    if (Status s = grey.validate(); !s) return s;
    const auto& pinhole = camera::pinhole_of(camera_);
    if (grey.width() != pinhole.width || grey.height() != pinhole.height)
      return Status(StatusCode::SizeMismatch, "EdgeLikelihood::prepare: the image is not the camera's size");
    if (!T_reference.matrix().allFinite())
      return Status(StatusCode::NonFinite, "EdgeLikelihood::prepare: the pose is not finite");
    if (!(T_reference.translation().z() > Scalar(0)))
      return Status(StatusCode::BehindCamera, "EdgeLikelihood::prepare: the model is behind the camera");
    if (Status s = sample(T_reference); !s) return s;
    integrate(grey);
    ready_ = true;
    return Status::ok();
  }

  /// s for the next evaluations: first_spread at r = 0, shrinking geometrically to last_spread
  /// at r = R - 1 (anneal() calls this before each recursion's weighing).
  void begin_recursion(int r, int R) {
    if (R <= 1 || r >= R - 1) {
      spread_ = options_.last_spread;
      return;
    }
    const double f = double(r) / double(R - 1);
    spread_ = std::max(options_.last_spread,
                       static_cast<int>(std::lround(double(options_.first_spread) *
                                                    std::pow(double(options_.last_spread) / double(options_.first_spread), f))));
  }
  void set_spread(int s) { spread_ = std::clamp(s, 1, 64); }
  int spread() const { return spread_; }

  /// l(T) above; -inf before a successful prepare().
  Scalar log_likelihood(const State& x) const {
    if (!ready_) return -std::numeric_limits<Scalar>::infinity();
    return -options_.sharpness * Scalar(cost(x.T) / double(samples_.size()));
  }

  /// 1 + l(T) / sharpness, in [0, 1]: the fraction of the samples' edge contrast found at T.
  Scalar evidence(const State& x) const { return ready_ ? Scalar(1 - cost(x.T) / double(samples_.size())) : Scalar(0); }

  /// The samples of the last prepare(): point and unit edge direction, object frame.
  struct Sample {
    Vector3<Scalar> point = Vector3<Scalar>::Zero();
    Vector3<Scalar> direction = Vector3<Scalar>::UnitX();
  };
  const std::vector<Sample>& samples() const { return samples_; }

 private:
  /// Visible control points at T (z-buffer unless convex), thinned evenly to options.samples.
  Status sample(const Isometry3<Scalar>& T) {
    model_.classify(T);
    Status s = Status::ok();
    if (model_.convex()) {
      s = edge::sample_control_points(model_, camera_, T, options_.points, control_points_);
    } else {
      render::RenderOptions<Scalar> ro;
      ro.near_plane = options_.points.near_plane;
      ro.depth_only = true;
      if (s = renderer_.render(mesh_.view(), visibility_camera_, T, maps_, ro); !s) return s;
      s = edge::sample_control_points(model_, camera_, T, maps_, options_.points, control_points_, &visibility_camera_);
    }
    if (!s) return s;
    const std::size_t n = control_points_.size(), m = std::min(n, options_.samples);
    if (m < 6) return Status(StatusCode::TooFewCorrespondences, "EdgeLikelihood::prepare: fewer than 6 visible edge samples");
    samples_.clear();
    const auto& vertices = model_.vertices();
    for (std::size_t k = 0; k < m; ++k) {
      const edge::ControlPoint<Scalar>& cp = control_points_[k * n / m];
      const auto& e = model_.edges()[static_cast<std::size_t>(cp.edge)];
      Sample sm;
      sm.point = cp.point_object;
      sm.direction = (vertices[static_cast<std::size_t>(e.b)] - vertices[static_cast<std::size_t>(e.a)]).normalized();
      samples_.push_back(sm);
    }
    return Status::ok();
  }

  /// integral_(x, y) = sum of grey over [0, x) x [0, y), a (w + 1) x (h + 1) table.
  template <typename Pixel>
  void integrate(const ImageView<const Pixel>& grey) {
    const int w = grey.width(), h = grey.height();
    integral_.resize(w + 1, h + 1);
    auto I = integral_.view();
    std::fill(I.row(0), I.row(0) + w + 1, 0.0);
    for (int y = 0; y < h; ++y) {
      const Pixel* in = grey.row(y);
      const double* above = I.row(y);
      double* out = I.row(y + 1);
      double run = 0;
      out[0] = 0;
      for (int x = 0; x < w; ++x) {
        run += double(in[x]);
        out[x + 1] = above[x + 1] + run;
      }
    }
  }

  /// sum_j c_j at T (see the file comment).
  double cost(const Isometry3<Scalar>& T) const {
    const Matrix3<Scalar> R = T.linear();
    const Vector3<Scalar> t = T.translation();
    const auto I = integral_.view();
    const int s = spread_, w = I.width() - 1, h = I.height() - 1;
    const double area = double(s) * double(2 * s + 1), to_contrast = 1.0 / area;  // (s + 1) g = box-mean difference
    const double inv_contrast = 1.0 / double(options_.contrast);
    double total = 0;
    for (const Sample& sm : samples_) {
      const Vector3<Scalar> q = R * sm.point + t;
      Vector2<Scalar> u;
      Matrix23<Scalar> J;
      if (!camera_.project_unbounded(q, u, &J)) {
        total += 1;
        continue;
      }
      const Vector2<Scalar> tangent = J * (R * sm.direction);
      const double tx = double(tangent.x()), ty = double(tangent.y()), tn2 = tx * tx + ty * ty;
      const double ux = std::floor(double(u.x()) + 0.5), uy = std::floor(double(u.y()) + 0.5);
      if (!(tn2 > 0) || !(ux >= s && uy >= s && ux < w - s && uy < h - s)) {  // also false for NaN
        total += 1;
        continue;
      }
      const int x = int(ux), y = int(uy);
      const double* r0 = I.row(y - s);  // rows [y - s, y + s]: integral rows y - s and y + s + 1
      const double* r1 = I.row(y + s + 1);
      const double* c0 = I.row(y - s);  // for g_y: rows [y - s, y - 1] and [y + 1, y + s]
      const double* c1 = I.row(y);
      const double* c2 = I.row(y + 1);
      const double* c3 = I.row(y + s + 1);
      const double left = r1[x] - r0[x] - r1[x - s] + r0[x - s];
      const double right = r1[x + s + 1] - r0[x + s + 1] - r1[x + 1] + r0[x + 1];
      const double up = c1[x + s + 1] - c0[x + s + 1] - c1[x - s] + c0[x - s];
      const double down = c3[x + s + 1] - c2[x + s + 1] - c3[x - s] + c2[x - s];
      const double gx = (right - left) * to_contrast, gy = (down - up) * to_contrast;  // box-mean differences
      const double g2 = gx * gx + gy * gy;
      if (!(g2 > 0)) {
        total += 1;
        continue;
      }
      const double along = (-ty * gx + tx * gy);  // n . g times |tangent|
      const double e = along * along / (tn2 * std::sqrt(g2));
      total += 1 - std::min(1.0, e * inv_contrast);
    }
    return total;
  }

  Camera camera_;
  Options options_;
  camera::Pinhole<Scalar> visibility_camera_;
  Status status_ = Status::ok();
  edge::EdgeModel<Scalar> model_;
  render::Mesh<Scalar> mesh_;
  bool has_model_ = false, ready_ = false;
  render::Renderer<Scalar> renderer_;
  render::RenderMaps<Scalar> maps_;
  std::vector<edge::ControlPoint<Scalar>> control_points_;
  std::vector<Sample> samples_;
  Image<double> integral_;
  int spread_ = 1;
};

/// A Refiner for ParticleFilter::refine_best / anneal: moves a particle's T by an
/// EdgeTracker's own search and IRLS (EdgeTracker::refine_hypothesis over `levels` levels) on
/// the frame given to its prepare_hypotheses(); a fit below min_fitness leaves the particle
/// where it was.
template <typename Tracker, typename Pixel = std::uint8_t>
struct EdgeRefiner {
  using Scalar = typename Tracker::Scalar;
  Tracker* tracker = nullptr;
  ImageView<const Pixel> image;
  int levels = 2;
  Scalar min_fitness = Scalar(0.3);

  template <typename State>
  bool refine(State& particle) const {
    Isometry3<Scalar> T = particle.T;
    Scalar fitness = 0;
    if (tracker == nullptr || !tracker->refine_hypothesis(image, T, levels, &fitness) || fitness < min_fitness) return false;
    particle.T = T;
    return true;
  }
};

}  // namespace filter
}  // namespace posekit
