#pragma once
/// \file
/// A colour likelihood for the pose particle filter (filter/particle_filter.hpp): the object's
/// colour histogram (track2d/histogram.hpp, the 2D colour tracker's) back-projected over the
/// object's region of the frame once per frame, and the model's visible surface, sampled at a
/// reference pose, looked up in it for each particle.
///
/// For the model points p_j (object frame, j < M, visible at the reference pose) and a
/// particle's T:
///
///     u_j = pi(T p_j)                          (the colour camera's pixel)
///     b_j = P(u_j)                             the back-projection: the histogram's bin of the
///                                              pixel's colour, the largest bin 1 (0 outside the
///                                              region, the image, or for a masked colour)
///     e_j = min(1, b_j / level)                a pixel at least as likely as most of the
///                                              object's own counts fully
///     evidence(T) = mean_j e_j   in [0, 1],    l(T) = -sharpness (1 - evidence(T))
///
/// The histogram is learnt from the object itself (`learn`: the pixels under its silhouette at
/// a known pose, optionally background-weighted after Comaniciu et al. 2003 against a surround
/// of the silhouette's box), and `level` with it: the back-projection that a fraction 1 -
/// `quantile` of the silhouette's unmasked pixels reach, so a many-coloured object whose
/// colours each hold a small bin scores as a one-coloured one does; or both are given
/// (`set_histogram`, e.g. a ColorTracker's histogram). Colour says
/// where the object is in the image, not how far: a particle moved away along the viewing ray
/// projects its points inside the object's colours as well, so the term is meant to be joined
/// with edges or depth (filter/joint_likelihood.hpp), which fix the scale.
/// Nothing is allocated by log_likelihood(); prepare() allocates only when the frame grows.

#include <posekit/filter/particle_filter.hpp>
#include <posekit/render/renderer.hpp>
#include <posekit/track2d/histogram.hpp>

#include <algorithm>
#include <limits>
#include <vector>

namespace posekit {
namespace filter {

template <typename Scalar>
struct ColorLikelihoodOptions {
  std::size_t points = 200;       ///< model points sampled (on a pixel grid of the render)
  int margin = 40;                ///< pixels: the back-projected region is the projected box grown by this
  Scalar quantile = Scalar(0.2);  ///< learn(): the level is the back-projection this fraction of the object's pixels fall below
  Scalar sharpness = Scalar(50);  ///< the log-likelihood's scale
  /// learn(): the surround whose colours are weighed down, the silhouette's box grown by this
  /// fraction of its size on each side (0: no background weighting).
  Scalar surround = Scalar(0.5);
};

template <typename Scalar>
Status validate(const ColorLikelihoodOptions<Scalar>& o) {
  if (o.points < 6 || o.margin < 0 || !(o.quantile >= 0 && o.quantile < 1) || !(o.sharpness > 0) || !(o.surround >= 0))
    return Status(StatusCode::InvalidArgument,
                  "ColorLikelihoodOptions: points >= 6, margin >= 0, quantile in [0, 1), sharpness > 0, surround >= 0");
  return Status::ok();
}

template <typename Camera_, typename Histogram_ = track2d::ColorHistogram<16, 8>>
class ColorLikelihood {
  static_assert(track2d::is_color_histogram_v<Histogram_>,
                "posekit::filter::ColorLikelihood: the Histogram must satisfy track2d's histogram contract "
                "(is_color_histogram_v in track2d/histogram.hpp)");

 public:
  using Camera = Camera_;
  using Histogram = Histogram_;
  using Scalar = typename Camera::Scalar;
  using State = PoseParticle<Scalar>;
  using Options = ColorLikelihoodOptions<Scalar>;

  explicit ColorLikelihood(const Camera& camera, const Options& options = Options(), const Histogram& histogram = Histogram())
      : camera_(camera), options_(options), histogram_(histogram) {}
  const Options& options() const { return options_; }
  const Histogram& histogram() const { return histogram_; }
  /// The back-projection from which a pixel counts fully (in (0, 1]).
  Scalar level() const { return level_; }

  /// The histogram of the pixels of `image` (the camera's size) under the model's silhouette
  /// at T_camera_object, background-weighted against the surround (options().surround).
  /// InvalidArgument for bad options, SizeMismatch / EmptyInput for a bad image, the
  /// renderer's Status for a bad mesh or pose, TooFewCorrespondences when the model is not in
  /// view, the histogram's Status (Degenerate: every pixel masked); unchanged unless Ok.
  Status learn(const ImageView<const track2d::Rgb8>& image, const render::MeshView<Scalar>& mesh,
               const Isometry3<Scalar>& T_camera_object) {
    if (Status s = check(image); !s) return s;
    if (Status s = renderer_.render(mesh, camera_.projection(), T_camera_object, maps_); !s) return s;
    const PixelBox box = maps_.bounds;
    if (box.empty()) return Status(StatusCode::TooFewCorrespondences, "ColorLikelihood::learn: the model is not in view");
    mask_.resize(image.width(), image.height());
    mask_.fill(0);
    for (int y = box.y0; y <= box.y1; ++y)
      for (int x = box.x0; x <= box.x1; ++x) mask_(x, y) = maps_.face(x, y) >= 0 ? 255 : 0;
    Histogram learnt = histogram_;
    if (Status s = learnt.build(image, box, mask_.view()); !s) return s;
    if (options_.surround > 0) {
      const int grow = static_cast<int>(options_.surround * Scalar(std::max(box.x1 - box.x0, box.y1 - box.y0) + 1));
      if (Status s = learnt.weigh_background(image, box, box.dilated(grow, image.width(), image.height())); !s) return s;
    }
    // The level: the quantile of the back-projection over the silhouette's unmasked pixels.
    std::vector<float> values;
    values.reserve(maps_.covered);
    for (int y = box.y0; y <= box.y1; ++y)
      for (int x = box.x0; x <= box.x1; ++x) {
        const int k = learnt.index(image(x, y));
        if (mask_(x, y) && k < Histogram::kBins) values.push_back(learnt.bins()[std::size_t(k)]);
      }
    if (values.empty()) return Status(StatusCode::Degenerate, "ColorLikelihood::learn: every pixel of the object is masked");
    auto q = values.begin() + static_cast<std::ptrdiff_t>(options_.quantile * Scalar(values.size() - 1));
    std::nth_element(values.begin(), q, values.end());
    histogram_ = learnt;
    level_ = std::max(Scalar(*q), Scalar(1e-3));
    return Status::ok();
  }

  /// Replaces the histogram (one built elsewhere, e.g. a ColorTracker's) and the level from
  /// which a pixel counts fully. InvalidArgument for a histogram never built or a level not in
  /// (0, 1] (both unchanged).
  Status set_histogram(const Histogram& histogram, Scalar level = Scalar(0.25)) {
    if (!histogram.ready())
      return Status(StatusCode::InvalidArgument, "ColorLikelihood::set_histogram: the histogram is not built");
    if (!(level > 0 && level <= 1))
      return Status(StatusCode::InvalidArgument, "ColorLikelihood::set_histogram: the level is not in (0, 1]");
    histogram_ = histogram;
    level_ = level;
    return Status::ok();
  }

  /// The frame (kept by view: it must outlive the calls to log_likelihood) and the model's
  /// points visible at T_reference; the back-projection over the model's projected box grown
  /// by the margin. InvalidArgument for bad options or before a histogram, SizeMismatch /
  /// EmptyInput for a bad image, the renderer's Status, TooFewCorrespondences when fewer than
  /// 6 model points are visible.
  Status prepare(const ImageView<const track2d::Rgb8>& image, const render::MeshView<Scalar>& mesh,
                 const Isometry3<Scalar>& T_reference) {
    ready_ = false;
    if (Status s = check(image); !s) return s;
    if (!histogram_.ready()) return Status(StatusCode::InvalidArgument, "ColorLikelihood: no histogram (learn or set_histogram)");
    if (Status s = renderer_.render(mesh, camera_.projection(), T_reference, maps_); !s) return s;
    render::sample_surface(maps_, Isometry3<Scalar>(T_reference.inverse()), options_.points, points_);
    if (points_.size() < 6) return Status(StatusCode::TooFewCorrespondences, "ColorLikelihood: the model is not in view");
    region_ = maps_.bounds.dilated(options_.margin, image.width(), image.height());
    probability_.resize(image.width(), image.height());
    if (Status s = track2d::back_project(histogram_, image, region_, probability_.view()); !s) return s;
    ready_ = true;
    return Status::ok();
  }

  /// l(T) above; -inf before a successful prepare().
  Scalar log_likelihood(const State& x) const {
    if (!ready_) return -std::numeric_limits<Scalar>::infinity();
    return -options_.sharpness * (Scalar(1) - evidence(x));
  }

  /// The mean of e_j at the particle's pose, in [0, 1] (0 before a successful prepare()).
  Scalar evidence(const State& x) const {
    if (!ready_) return Scalar(0);
    const Matrix3<Scalar> R = x.T.linear();
    const Vector3<Scalar> t = x.T.translation();
    const Scalar inverse_level = Scalar(1) / level_;
    Scalar sum = 0;
    for (const Vector3<Scalar>& p : points_) {
      const Vector3<Scalar> q = R * p + t;
      Vector2<Scalar> pixel;
      if (!(q.z() > Scalar(0)) || !camera_.project(q, pixel)) continue;
      const int u = static_cast<int>(pixel.x() + Scalar(0.5)), v = static_cast<int>(pixel.y() + Scalar(0.5));
      if (u < region_.x0 || v < region_.y0 || u > region_.x1 || v > region_.y1) continue;
      sum += std::min(Scalar(1), probability_(u, v) * inverse_level);
    }
    return sum / Scalar(points_.size());
  }

  /// The model points sampled by the last prepare() (object frame).
  const std::vector<Vector3<Scalar>>& points() const { return points_; }

 private:
  Status check(const ImageView<const track2d::Rgb8>& image) const {
    if (Status s = validate(options_); !s) return s;
    if (Status s = image.validate(); !s) return s;
    if (image.width() != camera_.width() || image.height() != camera_.height())
      return Status(StatusCode::SizeMismatch, "ColorLikelihood: the image is not the camera's size");
    return Status::ok();
  }

  Camera camera_;
  Options options_;
  Histogram histogram_;
  render::Renderer<Scalar> renderer_;
  render::RenderMaps<Scalar> maps_;
  Image<std::uint8_t> mask_;
  Image<Scalar> probability_;
  PixelBox region_;
  Scalar level_ = Scalar(0.25);
  std::vector<Vector3<Scalar>> points_;
  bool ready_ = false;
};

}  // namespace filter
}  // namespace posekit
