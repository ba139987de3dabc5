#pragma once
/// \file
/// The depth front end of KinectFusion (Newcombe et al., ISMAR 2011, sec. 3.2) as used by
/// S0 (Garrett et al. 2014, eq. 1-3): a bilateral filter on depth, back-projection to a vertex
/// map, a normal map by cross products of neighbours, and a half-resolution depth pyramid.
///
/// Depth images hold metres along the optical axis (Z) as float or double; a pixel is invalid
/// when it is 0, negative or NaN. Every output image marks invalid pixels with NaN. All
/// functions size their outputs (allocating only when the size changes, and then filling
/// them with NaN) and never read outside the input. Each takes an optional region of
/// interest (a PixelBox in output pixels): only its pixels are written, the rest of the output
/// is left as it was (a tracker keeps it NaN), so a small object in a large image costs its
/// own area.
///
///     depth::bilateral_filter(raw, filtered, {});                 // S0 eq. 1
///     depth::RayTable<float> rays;  rays.build(camera);           // once per camera
///     depth::vertex_map(filtered, rays, vertices);                // eq. 2
///     depth::normal_map(vertices, normals, {});                   // eq. 3

#include <posekit/camera/camera.hpp>
#include <posekit/core/image.hpp>
#include <posekit/core/status.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace posekit {
namespace depth {

/// True for a usable depth value (finite and > 0).
template <typename Scalar>
inline bool valid_depth(Scalar d) noexcept {
  return d > Scalar(0) && d < std::numeric_limits<Scalar>::infinity();
}

namespace detail {
template <typename T>
Status check_input(const ImageView<const T>& in, const char* what) {
  if (Status s = in.validate(); !s) return Status(s.code(), what);
  return Status::ok();
}

/// Sizes `out`, filling it with `fill` only when its size changes.
template <typename T>
void prepare_output(Image<T>& out, int width, int height, const T& fill) {
  if (out.width() == width && out.height() == height) return;
  out.resize(width, height);
  out.fill(fill);
}

/// The region clipped to a width x height image (the whole image when none is given).
inline PixelBox clip_region(const PixelBox* region, int width, int height) {
  const PixelBox all = PixelBox::whole(width, height);
  if (!region) return all;
  return PixelBox{std::max(region->x0, 0), std::max(region->y0, 0), std::min(region->x1, all.x1), std::min(region->y1, all.y1)};
}

template <typename Scalar>
inline Vector3<Scalar> nan3() {
  return Vector3<Scalar>::Constant(std::numeric_limits<Scalar>::quiet_NaN());
}
}  // namespace detail

template <typename Scalar>
struct BilateralOptions {
  int radius = 2;                     ///< window half-width in pixels (5x5 by default)
  Scalar sigma_space = Scalar(1.5);   ///< pixels (sigma_s of eq. 1)
  Scalar sigma_depth = Scalar(0.01);  ///< metres (sigma_r of eq. 1)
  /// Neighbours farther than this many sigma_depth from the centre are excluded outright, so
  /// no weight, however small, crosses a depth discontinuity.
  Scalar cutoff_sigmas = Scalar(3);
};

template <typename Scalar>
Status validate(const BilateralOptions<Scalar>& o) {
  if (o.radius < 0 || o.radius > 15) return Status(StatusCode::InvalidArgument, "bilateral: radius must be in [0, 15]");
  if (!(o.sigma_space > 0) || !(o.sigma_depth > 0) || !(o.cutoff_sigmas > 0))
    return Status(StatusCode::InvalidArgument, "bilateral: sigmas and cutoff must be > 0");
  return Status::ok();
}

/// S0 eq. 1 / KinectFusion eq. 2: D_k(u) = 1/W sum_q N_s(|u - q|) N_r(|R(u) - R(q)|) R(q),
/// over the valid neighbours q only (invalid pixels neither contribute nor receive a value).
/// `out` must not alias `in`. Output: same size; NaN where the input is invalid.
template <typename Scalar>
Status bilateral_filter(const ImageView<const Scalar>& in, Image<Scalar>& out, const BilateralOptions<Scalar>& options = {},
                        const PixelBox* region = nullptr) {
  if (Status s = detail::check_input(in, "bilateral: the depth image is empty or malformed"); !s) return s;
  if (Status s = validate(options); !s) return s;
  const int W = in.width(), H = in.height(), r = options.radius;
  detail::prepare_output(out, W, H, std::numeric_limits<Scalar>::quiet_NaN());
  const PixelBox roi = detail::clip_region(region, W, H);
  // Spatial weights, precomputed (at most 31 x 31).
  Scalar spatial[31 * 31];
  const Scalar inv_2ss = Scalar(-0.5) / (options.sigma_space * options.sigma_space);
  for (int dy = -r; dy <= r; ++dy)
    for (int dx = -r; dx <= r; ++dx) spatial[(dy + r) * (2 * r + 1) + dx + r] = std::exp(Scalar(dx * dx + dy * dy) * inv_2ss);
  // Range weights exp(-d^2 / (2 sigma_r^2)) tabulated over |d| in [0, cutoff] (linear
  // interpolation error below 1e-3 of the weight with 256 entries).
  constexpr int kTable = 256;
  Scalar range[kTable + 2];
  const Scalar cutoff = options.cutoff_sigmas * options.sigma_depth;
  const Scalar to_index = Scalar(kTable) / cutoff;
  for (int i = 0; i <= kTable + 1; ++i) {
    const Scalar d = Scalar(i) / to_index;
    range[i] = std::exp(Scalar(-0.5) * d * d / (options.sigma_depth * options.sigma_depth));
  }
  const Scalar nan = std::numeric_limits<Scalar>::quiet_NaN();
  for (int y = roi.y0; y <= roi.y1; ++y) {
    Scalar* out_row = out.view().row(y);
    const int ya = std::max(0, y - r), yb = std::min(H - 1, y + r);
    for (int x = roi.x0; x <= roi.x1; ++x) {
      const Scalar d0 = in(x, y);
      if (!valid_depth(d0)) {
        out_row[x] = nan;
        continue;
      }
      const int xa = std::max(0, x - r), xb = std::min(W - 1, x + r);
      Scalar sum = 0, weight = 0;
      for (int v = ya; v <= yb; ++v) {
        const Scalar* row = in.row(v);
        const Scalar* ws = spatial + (v - y + r) * (2 * r + 1) + r - x;
        for (int u = xa; u <= xb; ++u) {
          const Scalar d = row[u];
          const Scalar a = std::abs(d - d0) * to_index;
          if (!valid_depth(d) || !(a <= Scalar(kTable))) continue;
          const int i = static_cast<int>(a);
          const Scalar f = a - Scalar(i);
          const Scalar w = ws[u] * (range[i] + f * (range[i + 1] - range[i]));
          sum += w * d;
          weight += w;
        }
      }
      out_row[x] = sum / weight;  // weight >= 1: the centre itself
    }
  }
  return Status::ok();
}

/// Per-pixel unit-depth rays (m_x, m_y, 1) of a camera, distortion included: undistorting
/// every pixel is iterative for Brown-Conrady, so it is done once per camera, and a vertex
/// map is then one multiply per pixel.
template <typename Scalar>
class RayTable {
 public:
  template <typename Camera>
  Status build(const Camera& camera) {
    static_assert(std::is_same_v<typename Camera::Scalar, Scalar>, "RayTable: the camera's Scalar must match");
    if (Status s = camera.validate(); !s) return s;
    rays_.resize(camera.width(), camera.height());
    for (int y = 0; y < camera.height(); ++y)
      for (int x = 0; x < camera.width(); ++x) {
        Vector3<Scalar> ray;
        if (!camera.ray(Vector2<Scalar>(Scalar(x), Scalar(y)), ray)) ray.setConstant(std::numeric_limits<Scalar>::quiet_NaN());
        rays_(x, y) = ray;
      }
    return Status::ok();
  }
  int width() const noexcept { return rays_.width(); }
  int height() const noexcept { return rays_.height(); }
  const Vector3<Scalar>& operator()(int x, int y) const noexcept { return rays_(x, y); }
  bool empty() const noexcept { return rays_.empty(); }

 private:
  Image<Vector3<Scalar>> rays_;
};

/// S0 eq. 2 / KinectFusion eq. 3: V(u) = D(u) K^-1 [u, 1] (here through the full camera model,
/// via its ray table). NaN for invalid depth. SizeMismatch when the table is not the image's size.
template <typename Scalar>
Status vertex_map(const ImageView<const Scalar>& depth, const RayTable<Scalar>& rays, Image<Vector3<Scalar>>& out,
                  const PixelBox* region = nullptr) {
  if (Status s = detail::check_input(depth, "vertex_map: the depth image is empty or malformed"); !s) return s;
  if (rays.width() != depth.width() || rays.height() != depth.height())
    return Status(StatusCode::SizeMismatch, "vertex_map: the ray table is not the depth image's size");
  const Vector3<Scalar> invalid = detail::nan3<Scalar>();
  detail::prepare_output(out, depth.width(), depth.height(), invalid);
  const PixelBox roi = detail::clip_region(region, depth.width(), depth.height());
  for (int y = roi.y0; y <= roi.y1; ++y) {
    const Scalar* row = depth.row(y);
    Vector3<Scalar>* out_row = out.view().row(y);
    for (int x = roi.x0; x <= roi.x1; ++x) out_row[x] = valid_depth(row[x]) ? Vector3<Scalar>(rays(x, y) * row[x]) : invalid;
  }
  return Status::ok();
}

template <typename Scalar>
struct NormalOptions {
  /// A neighbour is across a discontinuity (and the normal invalid) when its depth differs
  /// from the centre's by more than this fraction of the centre's depth.
  Scalar max_relative_jump = Scalar(0.05);
};

/// S0 eq. 3 / KinectFusion eq. 4: N(u) = normalise((V(u+1,v) - V(u,v)) x (V(u,v+1) - V(u,v))),
/// here with central differences (V(u+1,v) - V(u-1,v)) x (V(u,v+1) - V(u,v-1)), falling back to a
/// one-sided difference at the border or next to a missing neighbour; invalid (NaN) when a
/// direction has no valid neighbour within the jump bound. Oriented toward the camera
/// (N . V < 0).
template <typename Scalar>
Status normal_map(const ImageView<const Vector3<Scalar>>& vertices, Image<Vector3<Scalar>>& out,
                  const NormalOptions<Scalar>& options = {}, const PixelBox* region = nullptr) {
  if (Status s = detail::check_input(vertices, "normal_map: the vertex map is empty or malformed"); !s) return s;
  if (!(options.max_relative_jump > 0)) return Status(StatusCode::InvalidArgument, "normal_map: max_relative_jump must be > 0");
  const int W = vertices.width(), H = vertices.height();
  const Vector3<Scalar> invalid = detail::nan3<Scalar>();
  detail::prepare_output(out, W, H, invalid);
  const PixelBox roi = detail::clip_region(region, W, H);
  auto usable = [&](const Vector3<Scalar>& v, Scalar z0) {
    return v.z() > Scalar(0) && std::abs(v.z() - z0) <= options.max_relative_jump * z0;  // NaN fails
  };
  // The difference along one axis: central where both neighbours are usable, else one-sided.
  auto diff = [&](const Vector3<Scalar>& c, const Vector3<Scalar>* lo, const Vector3<Scalar>* hi, Vector3<Scalar>& d) {
    const bool l = lo && usable(*lo, c.z()), h = hi && usable(*hi, c.z());
    if (l && h)
      d = *hi - *lo;
    else if (h)
      d = *hi - c;
    else if (l)
      d = c - *lo;
    else
      return false;
    return true;
  };
  for (int y = roi.y0; y <= roi.y1; ++y) {
    for (int x = roi.x0; x <= roi.x1; ++x) {
      const Vector3<Scalar>& c = vertices(x, y);
      Vector3<Scalar>& n = out(x, y);
      n = invalid;
      if (!(c.z() > Scalar(0))) continue;
      Vector3<Scalar> dx, dy;
      if (!diff(c, x > 0 ? &vertices(x - 1, y) : nullptr, x + 1 < W ? &vertices(x + 1, y) : nullptr, dx)) continue;
      if (!diff(c, y > 0 ? &vertices(x, y - 1) : nullptr, y + 1 < H ? &vertices(x, y + 1) : nullptr, dy)) continue;
      Vector3<Scalar> m = dx.cross(dy);
      const Scalar len = m.norm();
      if (!(len > Scalar(0))) continue;
      m /= len;
      n = m.dot(c) < Scalar(0) ? m : Vector3<Scalar>(-m);
    }
  }
  return Status::ok();
}

/// KinectFusion's depth-aware 2x downsampling (sec. 3.2): each output pixel is the mean of the
/// valid pixels of its 2x2 block within `max_difference` of the block's first valid pixel
/// (in scan order), so foreground and background are never averaged. Output (W/2) x (H/2)
/// (rounded down); NaN where the block has no valid pixel. `out` must not alias `in`.
template <typename Scalar>
Status downsample_depth(const ImageView<const Scalar>& in, Image<Scalar>& out, Scalar max_difference,
                        const PixelBox* region = nullptr) {
  if (Status s = detail::check_input(in, "downsample_depth: the depth image is empty or malformed"); !s) return s;
  if (in.width() < 2 || in.height() < 2)
    return Status(StatusCode::InvalidArgument, "downsample_depth: the image is smaller than 2x2");
  if (!(max_difference > 0)) return Status(StatusCode::InvalidArgument, "downsample_depth: max_difference must be > 0");
  const int W = in.width() / 2, H = in.height() / 2;
  detail::prepare_output(out, W, H, std::numeric_limits<Scalar>::quiet_NaN());
  const PixelBox roi = detail::clip_region(region, W, H);
  for (int y = roi.y0; y <= roi.y1; ++y) {
    const Scalar* r0 = in.row(2 * y);
    const Scalar* r1 = in.row(2 * y + 1);
    for (int x = roi.x0; x <= roi.x1; ++x) {
      const Scalar block[4] = {r0[2 * x], r0[2 * x + 1], r1[2 * x], r1[2 * x + 1]};
      Scalar ref = std::numeric_limits<Scalar>::quiet_NaN(), sum = 0;
      int count = 0;
      for (Scalar d : block) {
        if (!valid_depth(d)) continue;
        if (count == 0) ref = d;
        if (std::abs(d - ref) > max_difference) continue;
        sum += d;
        ++count;
      }
      out(x, y) = count ? sum / Scalar(count) : std::numeric_limits<Scalar>::quiet_NaN();
    }
  }
  return Status::ok();
}

/// pyramid_camera lives in camera/camera.hpp (the edge tracker's pyramid uses it too).
using camera::pyramid_camera;

}  // namespace depth
}  // namespace posekit
