#pragma once
/// \file
/// `DenseDepth`: the depth modality of the tracker skeleton (track/tracker.hpp). Depth pixels on a
/// grid inside the model's visible faces, each held to its face's plane (point-to-plane with
/// the roles of ICP reversed: the measured point is fixed, the model's plane moves with the
/// pose). The dense-depth feature of ViSP's generic tracker (Trinh, Spindler, Marchand &
/// Chaumette 2018), on posekit's camera models and robust kernels.
///
/// Each round, at its start pose T (T_camera_object, camera = the tracker's, e.g. the colour
/// camera) and the depth camera's pose M = T_depth_camera:
///   - the model is rendered in the depth camera at 1/step resolution (face ids), at M T;
///   - depth pixel u = step (i, j) gives the point p_d = z ray(u) (the depth camera's full
///     model, so distortion is honoured; the rays are tabulated once), kept when the render
///     shows the same surface `margin` render pixels around it (faces within max_crease_angle
///     count as one), its face is seen within max_view_angle, and |r| <= max_distance at T;
///     it is stored in the camera frame, p = M^-1 p_d.
/// Each linearisation at T (plane n_o . X + d_o = 0 of face f in the object frame, outward n_o):
///
///     n = R n_o,  d = d_o - n . t,   r(T) = n . p + d                       (metres)
///     J_r = -[ n^T, (p x n)^T ]         (left increment delta = (rho, phi) of T, core/se3.hpp)
///
/// with a Tukey kernel at the MAD scale (floored at min_scale). r < 0 is a point behind the
/// face, inside the object: beyond see_through_gap the sensor saw through where the model
/// should be.
///
/// Two faces seen alone leave the slide along their common edge unobserved; the model's
/// occluding contour in the depth image observes it (`contour`, on by default). Each round,
/// every render pixel of the model beside the background is a contour site: its object point
/// X_o, its outward image normal n (the Sobel gradient of the model's mask) and, searched along
/// n within contour_range depth pixels of its projection u_0, the measured occluding contour
/// e: the step from a surface within max_distance of the model's depth to one contour_jump
/// farther (or to no depth). Its residual, in metres at the site's depth z (f = the depth
/// camera's fx), is the distance of the model's contour from it along n:
///
///     r_c(T) = (z / f) (n . (pi(M T X_o) - e) + step / 2)
///     J_c    = (z / f) n^T J_pi(X_d) R_M [I, -[T X_o]x]      (X_d = M T X_o)
///
/// (step / 2: the model's contour lies half a render pixel beyond its last pixel), under the
/// same kernel and scale as the plane rows. With a lens model (a distorted depth camera) pi is
/// K d(m) of the normalised point m = (x/z, y/z), and each round linearises the lens at the
/// site's m_0: n . pi(X_d) ~= n^T D (m - m_0) + n . u_0 with D = d pi / d m at m_0, so an
/// iteration costs one division, not a lens inversion (the error is second order in the
/// round's motion, a fraction of a pixel). Nothing is allocated after the first frame.

#include <posekit/camera/camera.hpp>
#include <posekit/core/image.hpp>
#include <posekit/core/se3.hpp>
#include <posekit/core/so3.hpp>
#include <posekit/core/status.hpp>
#include <posekit/render/renderer.hpp>
#include <posekit/robust/kernels.hpp>
#include <posekit/robust/scale.hpp>
#include <posekit/solve/normal_equations.hpp>
#include <posekit/track/gate.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <type_traits>
#include <utility>
#include <vector>

namespace posekit::depth {

/// r = n_o . (T^-1 p) + d_o: the signed distance (model units, > 0 in front of the face) of a
/// measured point p (camera frame) from the plane (n_o, d_o) of a face (object frame, unit
/// outward n_o) at T = T_camera_object, with J_residual_pose = -[n^T, (p x n)^T], n = R n_o,
/// w.r.t. the left increment of T when asked.
template <typename Scalar>
Scalar plane_residual(const Vector4<Scalar>& plane_object, const Vector3<Scalar>& p_camera,
                      const Isometry3<Scalar>& T_camera_object, Eigen::Matrix<Scalar, 1, 6>* J_residual_pose = nullptr) {
  const Vector3<Scalar> n = T_camera_object.linear() * plane_object.template head<3>();
  if (J_residual_pose) {
    J_residual_pose->template head<3>() = -n.transpose();
    J_residual_pose->template tail<3>() = -p_camera.cross(n).transpose();
  }
  return n.dot(p_camera - T_camera_object.translation()) + plane_object(3);
}

template <typename Scalar>
struct DenseDepthOptions {
  int step = 2;    ///< sampling grid, depth pixels (ViSP's sampling_step); in [1, 16]
  int margin = 1;  ///< render pixels a sample keeps from the silhouette and from creases
  /// Neighbouring faces closer than this (radians) are one smooth surface, not a crease.
  Scalar max_crease_angle = Scalar(0.5236);
  Scalar max_view_angle = Scalar(1.396);     ///< radians (80 degrees): faces seen more obliquely are not sampled
  Scalar max_distance = Scalar(0.03);        ///< metres: |r| at the prediction beyond this is not sampled
  Scalar kernel_threshold = Scalar(4.6851);  ///< Tukey's c, in units of the scale
  Scalar min_scale = Scalar(0.001);          ///< metres: the MAD scale's floor (the sensor's noise)
  Scalar max_scale = Scalar(0.02);           ///< metres: and its cap
  Scalar see_through_gap = Scalar(0.02);     ///< metres behind the face: the sensor saw through the model
  Scalar weight = Scalar(1);                 ///< relative weight in a joint solve (track/tracker.hpp)
  /// Metres: > 0, the residuals' fixed standard deviation, which weighs the cue in a joint
  /// solve in place of its robust scale (track/tracker.hpp); 0: the robust scale.
  Scalar noise = Scalar(0);
  Scalar near_plane = Scalar(0.01);    ///< of the render, metres
  bool contour = true;                 ///< hold the model's occluding contour to the depth's
  int contour_range = 8;               ///< depth pixels searched either side of a contour site; in [1, 64]
  Scalar contour_jump = Scalar(0.02);  ///< metres: a depth step at least this far is an occluding contour
  /// Tracking / Uncertain / Lost of this modality (fitness: inliers / visible samples; residual:
  /// inlier RMS, metres).
  track::GateOptions<Scalar> gate = [] {
    track::GateOptions<Scalar> g;
    g.max_residual_tracking = Scalar(0.006);
    g.max_see_through = Scalar(0.1);
    g.max_see_through_uncertain = Scalar(0.3);
    return g;
  }();
};

template <typename Scalar>
Status validate(const DenseDepthOptions<Scalar>& o) {
  if (o.step < 1 || o.step > 16 || o.margin < 0 || o.margin > 8 || o.contour_range < 1 || o.contour_range > 64)
    return Status(StatusCode::InvalidArgument,
                  "DenseDepthOptions: need step in [1, 16], margin in [0, 8] and contour_range in [1, 64]");
  if (!(o.contour_jump > 0)) return Status(StatusCode::InvalidArgument, "DenseDepthOptions: contour_jump must be > 0");
  if (!(o.max_view_angle > 0) || !(o.max_crease_angle >= 0) || !(o.max_distance > 0) || !(o.kernel_threshold > 0) ||
      !(o.near_plane > 0))
    return Status(StatusCode::InvalidArgument, "DenseDepthOptions: angle, distance, kernel threshold and near plane must be > 0");
  if (!(o.min_scale > 0) || !(o.max_scale >= o.min_scale) || !(o.see_through_gap > 0) || !(o.weight >= 0) ||
      !(o.noise >= 0 && std::isfinite(o.noise)))
    return Status(StatusCode::InvalidArgument,
                  "DenseDepthOptions: need 0 < min_scale <= max_scale, see_through_gap > 0, weight >= 0, finite noise >= 0");
  return track::validate(o.gate);
}

template <typename DepthCamera_>
class DenseDepth {
 public:
  using DepthCamera = DepthCamera_;
  using Scalar = typename DepthCamera::Scalar;
  using Options = DenseDepthOptions<Scalar>;
  using Kernel = robust::Tukey<Scalar>;
  /// Whether the depth camera has a lens model (its contour rows then linearise it per round).
  static constexpr bool kDistorted =
      !std::is_same_v<std::decay_t<decltype(std::declval<const DepthCamera&>().distortion())>, camera::NoDistortion<Scalar>>;

  /// The depth camera and its pose in the tracker's camera frame, T_depth_camera (X_depth =
  /// M X_camera; the identity when depth and tracking camera are one). status() says whether
  /// they and the options are usable; the ray tables are sized here.
  DenseDepth(const DepthCamera& camera, const Isometry3<Scalar>& T_depth_camera = Isometry3<Scalar>::Identity(),
             const Options& options = Options())
      : camera_(camera), options_(options), kernel_(options.kernel_threshold) {
    status_ = camera_.validate();
    if (status_) status_ = validate(options_);
    if (status_ && !T_depth_camera.matrix().allFinite())
      status_ = Status(StatusCode::NonFinite, "DenseDepth: T_depth_camera is not finite");
    if (!status_) return;
    T_depth_camera_ = se3::normalized(T_depth_camera);
    T_camera_depth_ = T_depth_camera_.inverse();
    render_camera_ = scaled(camera_.projection(), options_.step);
    tabulate_rays();
  }

  const Status& status() const { return status_; }
  const Options& options() const { return options_; }

  /// The model (its faces' planes are computed here; the mesh must outlive the modality). Its
  /// validate() Status; a mesh without a usable face is EmptyInput.
  Status set_model(const render::MeshView<Scalar>& mesh) {
    if (!status_) return status_;
    if (Status s = mesh.validate(); !s) return s;
    planes_.clear();
    plane_of_.assign(mesh.triangle_count, -1);
    // Coplanar triangles (normals within 1e-4, offsets within 1e-5 model units) share a plane,
    // so a face made of several triangles is one face for the margin test.
    std::map<std::array<std::int64_t, 4>, std::int32_t> index;
    for (std::size_t f = 0; f < mesh.triangle_count; ++f) {
      const auto& tri = mesh.triangles[f];
      const Vector3<Scalar> a = mesh.vertices[tri[0]], b = mesh.vertices[tri[1]], c = mesh.vertices[tri[2]];
      const Vector3<Scalar> cross = (b - a).cross(c - a);
      if (!(cross.norm() > Scalar(0))) continue;  // a degenerate triangle: no plane, never sampled
      const Vector3<Scalar> n = cross.normalized();
      const Scalar d = -n.dot(a);
      const auto q = [](Scalar v, double unit) { return static_cast<std::int64_t>(std::llround(double(v) / unit)); };
      const auto [it, added] = index.try_emplace({q(n.x(), 1e-4), q(n.y(), 1e-4), q(n.z(), 1e-4), q(d, 1e-5)},
                                                 static_cast<std::int32_t>(planes_.size()));
      if (added) planes_.push_back(Vector4<Scalar>(n.x(), n.y(), n.z(), d));
      plane_of_[f] = it->second;
    }
    if (planes_.empty()) return Status(StatusCode::EmptyInput, "DenseDepth: the mesh has no face with an area");
    mesh_ = mesh;
    return Status::ok();
  }

  /// Samples the frame's depth (metres, the depth camera's size; 0 or NaN: none) at T (every
  /// round alike). SizeMismatch / EmptyInput for a bad image, InvalidArgument without a model;
  /// a model out of view is Ok with no samples (active() false).
  template <typename Frame>
  Status prepare(const Frame& frame, const Isometry3<Scalar>& T_camera_object, int /*round*/ = 0) {
    samples_.clear();
    contour_.clear();
    // (A copy of the modality, e.g. the one a Tracker holds, has lost the reserved capacity.)
    if (samples_.capacity() < rays_.size()) samples_.reserve(rays_.size());
    if (contour_.capacity() < rays_.size()) contour_.reserve(rays_.size());
    visible_ = 0;
    if (!status_) return status_;
    if (mesh_.triangle_count == 0) return Status(StatusCode::InvalidArgument, "DenseDepth: no model (call set_model)");
    const ImageView<const Scalar>& depth = frame.depth;
    if (Status s = depth.validate(); !s) return s;
    if (depth.width() != camera_.width() || depth.height() != camera_.height())
      return Status(StatusCode::SizeMismatch, "DenseDepth: the depth image is not the depth camera's size");
    const Isometry3<Scalar> T_depth_object = T_depth_camera_ * T_camera_object;
    render::RenderOptions<Scalar> ro;
    ro.near_plane = options_.near_plane;
    if (!(T_depth_object.translation().z() > options_.near_plane)) return Status::ok();  // behind the depth camera
    if (Status s = renderer_.render(mesh_, render_camera_, T_depth_object, render_, ro); !s) return s;
    if (render_.covered == 0) return Status::ok();
    sample(depth, T_camera_object, T_depth_object);
    if (options_.contour) find_contour(depth, T_depth_object);
    return Status::ok();
  }

  /// Samples this frame (there is nothing to search again between rounds).
  bool active() const { return samples_.size() >= 6; }
  std::size_t samples() const { return samples_.size(); }

  /// The robust scale at T: 1.4826 median |r|, clamped to [min_scale, max_scale] metres.
  Result<Scalar> update_scale(const Isometry3<Scalar>& T_camera_object) {
    if (!active()) return Status(StatusCode::TooFewCorrespondences, "DenseDepth: fewer than 6 samples");
    for (std::size_t i = 0; i < samples_.size(); ++i) residuals_[i] = std::abs(residual(samples_[i], T_camera_object));
    const Result<Scalar> mad = robust::mad_scale(residuals_.data(), samples_.size(), scratch_, robust::Center::Zero);
    if (!mad) return mad;
    kernel_.scale = std::min(std::max(*mad, options_.min_scale), options_.max_scale);
    return kernel_.scale;
  }
  Scalar scale() const { return kernel_.scale; }

  /// Adds every sample's robust point-to-plane row at T. TooFewCorrespondences below 6 samples.
  template <typename Accumulator>
  Status linearize(const Isometry3<Scalar>& T_camera_object, Accumulator& ne) {
    if (!active()) return Status(StatusCode::TooFewCorrespondences, "DenseDepth: fewer than 6 samples");
    Eigen::Matrix<Scalar, 1, 6> J;
    for (const Sample& s : samples_) {
      const Scalar r = plane_residual(planes_[static_cast<std::size_t>(s.face)], s.point, T_camera_object, &J);
      ne.add_robust(kernel_, J, Eigen::Matrix<Scalar, 1, 1>(r));
    }
    for (const ContourSite& c : contour_) {
      Scalar r;
      if (contour_residual(c, T_camera_object, r, &J)) ne.add_robust(kernel_, J, Eigen::Matrix<Scalar, 1, 1>(r));
    }
    return Status::ok();
  }

  /// The contour term's site at T: r_c (metres) and, when asked, J_c (see the file comment).
  /// False when the site does not project (behind the depth camera, not finite).
  struct ContourSite {
    Vector3<Scalar> point;    ///< X_o, object frame
    Vector2<Scalar> normal;   ///< n, unit, outward from the model (depth pixels)
    Vector2<Scalar> edge;     ///< e, the measured contour (depth pixels)
    Scalar metres_per_pixel;  ///< z / f at the site
    /// A distorted camera's n . pi linearised in the normalised point m = (x/z, y/z) of X_d
    /// for the round: n . pi(X_d) ~= lens_row m + lens_offset (file comment).
    Eigen::Matrix<Scalar, 1, 2> lens_row = Eigen::Matrix<Scalar, 1, 2>::Zero();
    Scalar lens_offset = 0;
  };
  bool contour_residual(const ContourSite& c, const Isometry3<Scalar>& T_camera_object, Scalar& r,
                        Eigen::Matrix<Scalar, 1, 6>* J_residual_pose = nullptr) const {
    const Vector3<Scalar> X = T_camera_object * c.point;
    const Vector3<Scalar> X_d = T_depth_camera_ * X;
    const Scalar half = Scalar(0.5) * Scalar(options_.step);
    Eigen::Matrix<Scalar, 1, 3> J_r_Xd;  // d r / d X_d
    if constexpr (kDistorted) {
      Vector2<Scalar> m;
      Matrix23<Scalar> J_m_Xd;
      if (!camera_.normalize(X_d, m, J_residual_pose ? &J_m_Xd : nullptr)) return false;
      r = c.metres_per_pixel * (c.lens_row.dot(m) + c.lens_offset - c.normal.dot(c.edge) + half);
      if (J_residual_pose) J_r_Xd = c.metres_per_pixel * c.lens_row * J_m_Xd;
    } else {
      Vector2<Scalar> u;
      Matrix23<Scalar> J_pixel_point;
      if (!camera_.project_unbounded(X_d, u, J_residual_pose ? &J_pixel_point : nullptr)) return false;
      r = c.metres_per_pixel * (c.normal.dot(u - c.edge) + half);
      if (J_residual_pose) J_r_Xd = c.metres_per_pixel * c.normal.transpose() * J_pixel_point;
    }
    if (J_residual_pose) {
      const Eigen::Matrix<Scalar, 1, 3> J_r_X = J_r_Xd * T_depth_camera_.linear();
      J_residual_pose->template head<3>() = J_r_X;
      J_residual_pose->template tail<3>() = -J_r_X * so3::hat(X);
    }
    return true;
  }
  const std::vector<ContourSite>& contour_sites() const { return contour_; }

  /// The modality's evidence at T: fitness = samples with a positive kernel weight / visible
  /// grid points (a sample lost to missing depth, an occluder or the distance gate counts
  /// against it), residual = their RMS (metres), see-through = samples beyond see_through_gap
  /// behind their face / samples. Not solved without samples.
  track::Evidence<Scalar> evidence(const Isometry3<Scalar>& T_camera_object) {
    track::Evidence<Scalar> e;
    e.solved = active();
    if (!e.solved) return e;
    std::size_t inliers = 0, behind = 0;
    Scalar sum = 0;
    for (const Sample& s : samples_) {
      const Scalar r = residual(s, T_camera_object);
      behind += r < -options_.see_through_gap;
      if (!(kernel_.weight(r * r) > 0)) continue;
      ++inliers;
      sum += r * r;
    }
    e.fitness = visible_ ? Scalar(inliers) / Scalar(visible_) : Scalar(0);
    e.residual = inliers ? std::sqrt(sum / Scalar(inliers)) : Scalar(0);
    e.see_through = Scalar(behind) / Scalar(samples_.size());
    return e;
  }

  Scalar weight() const { return options_.weight; }
  Scalar noise() const { return options_.noise; }
  const track::GateOptions<Scalar>& gate() const { return options_.gate; }

  /// The samples of this frame, in the tracker's camera frame, with their plane (for overlays).
  struct Sample {
    Vector3<Scalar> point;
    std::int32_t face;  ///< index of its plane
  };
  const std::vector<Sample>& sample_points() const { return samples_; }
  const render::RenderMaps<Scalar>& render_maps() const { return render_; }

 private:
  static camera::Pinhole<Scalar> scaled(camera::Pinhole<Scalar> p, int step) {
    const Scalar s = Scalar(step);
    p.fx /= s;
    p.fy /= s;
    p.cx /= s;  // depth pixel step * i is render pixel i
    p.cy /= s;
    p.width = (p.width + step - 1) / step;
    p.height = (p.height + step - 1) / step;
    return p;
  }

  /// Per grid point: its unit-depth ray through the full camera model and the render pixel
  /// that ray falls on (-1: outside the render, or a pixel the distortion cannot undistort).
  void tabulate_rays() {
    const int step = options_.step;
    grid_w_ = (camera_.width() + step - 1) / step;
    grid_h_ = (camera_.height() + step - 1) / step;
    const std::size_t n = static_cast<std::size_t>(grid_w_) * static_cast<std::size_t>(grid_h_);
    rays_.assign(n, Vector3<Scalar>::Zero());
    render_index_.assign(n, -1);
    samples_.reserve(n);
    residuals_.resize(n);
    scratch_.resize(n);
    for (int j = 0; j < grid_h_; ++j)
      for (int i = 0; i < grid_w_; ++i) {
        const std::size_t k = static_cast<std::size_t>(j) * static_cast<std::size_t>(grid_w_) + static_cast<std::size_t>(i);
        Vector3<Scalar> ray;
        if (!camera_.ray(Vector2<Scalar>(Scalar(i * step), Scalar(j * step)), ray)) continue;
        const Scalar x = render_camera_.fx * ray.x() + render_camera_.cx, y = render_camera_.fy * ray.y() + render_camera_.cy;
        const int rx = static_cast<int>(std::floor(x + Scalar(0.5))), ry = static_cast<int>(std::floor(y + Scalar(0.5)));
        if (rx < 0 || ry < 0 || rx >= render_camera_.width || ry >= render_camera_.height) continue;
        rays_[k] = ray;
        render_index_[k] = ry * render_camera_.width + rx;
      }
  }

  /// The plane at render pixel (x, y) when the render pixels `margin` away in x and y show the
  /// same surface: the model, on a plane within max_crease_angle of this one (-1: near the
  /// silhouette, a crease, or a degenerate triangle). A tessellated curved surface keeps its
  /// samples; the edge of a box does not.
  std::int32_t interior_plane(int x, int y) const {
    const Image<std::int32_t>& F = render_.face;
    const int m = options_.margin;
    if (x < m || y < m || x + m >= F.width() || y + m >= F.height()) return -1;
    const std::int32_t p = plane_at(F(x, y));
    if (p < 0) return -1;
    const Scalar cos_crease = std::cos(options_.max_crease_angle);
    const auto smooth = [&](int u, int v) {
      const std::int32_t q = plane_at(F(u, v));
      if (q == p) return true;
      if (q < 0) return false;
      const auto& a = planes_[static_cast<std::size_t>(p)];
      const auto& b = planes_[static_cast<std::size_t>(q)];
      return a.template head<3>().dot(b.template head<3>()) >= cos_crease;
    };
    return smooth(x - m, y) && smooth(x + m, y) && smooth(x, y - m) && smooth(x, y + m) ? p : -1;
  }
  std::int32_t plane_at(std::int32_t face) const { return face < 0 ? -1 : plane_of_[static_cast<std::size_t>(face)]; }

  void sample(const ImageView<const Scalar>& depth, const Isometry3<Scalar>& T_camera_object,
              const Isometry3<Scalar>& T_depth_object) {
    const render::PixelBox& b = render_.bounds;
    const Scalar cos_max = std::cos(options_.max_view_angle);
    const Matrix3<Scalar> R_depth = T_depth_object.linear();
    const int W = render_camera_.width;
    for (int j = 0; j < grid_h_; ++j) {
      for (int i = 0; i < grid_w_; ++i) {
        const std::size_t k = static_cast<std::size_t>(j) * static_cast<std::size_t>(grid_w_) + static_cast<std::size_t>(i);
        const std::int32_t index = render_index_[k];
        if (index < 0) continue;
        const int rx = index % W, ry = index / W;
        if (rx < b.x0 || rx > b.x1 || ry < b.y0 || ry > b.y1) continue;
        const std::int32_t f = interior_plane(rx, ry);
        if (f < 0) continue;
        const Vector3<Scalar>& ray = rays_[k];
        const Vector3<Scalar> n_depth = R_depth * planes_[static_cast<std::size_t>(f)].template head<3>();
        if (!(-n_depth.dot(ray) >= cos_max * ray.norm())) continue;  // seen too obliquely
        ++visible_;
        const Scalar z = depth(i * options_.step, j * options_.step);
        if (!(z > options_.near_plane) || !std::isfinite(z)) continue;
        const Sample s{T_camera_depth_ * Vector3<Scalar>(ray * z), f};
        if (std::abs(residual(s, T_camera_object)) <= options_.max_distance) samples_.push_back(s);
      }
    }
  }

  /// The contour sites of this round's render (file comment): the model's pixels beside the
  /// background, each with the occluding contour found along its normal in `depth`.
  void find_contour(const ImageView<const Scalar>& depth, const Isometry3<Scalar>& T_depth_object) {
    const render::PixelBox& b = render_.bounds;
    const Image<std::int32_t>& F = render_.face;
    // 1 on the model. The loops below keep off the render's border, so every neighbour is inside.
    const auto model = [&](int x, int y) { return F(x, y) >= 0 ? Scalar(1) : Scalar(0); };
    const Isometry3<Scalar> T_object_depth = T_depth_object.inverse();
    // (Not on the render's border: the model cut by the image's edge has no contour there.)
    for (int y = std::max(b.y0, 1); y <= std::min(b.y1, F.height() - 2); ++y)
      for (int x = std::max(b.x0, 1); x <= std::min(b.x1, F.width() - 2); ++x) {
        if (F(x, y) < 0 || (model(x - 1, y) > 0 && model(x + 1, y) > 0 && model(x, y - 1) > 0 && model(x, y + 1) > 0)) continue;
        // Sobel of the mask: its gradient points into the model, n out of it.
        const Scalar gx = model(x + 1, y - 1) + 2 * model(x + 1, y) + model(x + 1, y + 1) - model(x - 1, y - 1) -
                          2 * model(x - 1, y) - model(x - 1, y + 1);
        const Scalar gy = model(x - 1, y + 1) + 2 * model(x, y + 1) + model(x + 1, y + 1) - model(x - 1, y - 1) -
                          2 * model(x, y - 1) - model(x + 1, y - 1);
        const Scalar g = std::sqrt(gx * gx + gy * gy);
        if (!(g > 0)) continue;
        const Vector3<Scalar>& X_d = render_.vertex(x, y);
        Vector2<Scalar> u0;
        Matrix23<Scalar> J_pixel_point;
        if (!camera_.project(X_d, u0, kDistorted ? &J_pixel_point : nullptr)) continue;
        ContourSite c{T_object_depth * X_d, Vector2<Scalar>(-gx / g, -gy / g), u0, X_d.z() / camera_.projection().fx};
        if (!search_contour(depth, X_d.z(), c)) continue;
        if constexpr (kDistorted) {  // J_pixel_point = D [I / z, -m / z]: the lens's D = z J's first columns
          const Eigen::Matrix<Scalar, 1, 2> lens_row = c.normal.transpose() * (X_d.z() * J_pixel_point.template leftCols<2>());
          c.lens_row = lens_row;
          c.lens_offset = c.normal.dot(u0) - lens_row.dot(Vector2<Scalar>(X_d.x() / X_d.z(), X_d.y() / X_d.z()));
        }
        contour_.push_back(c);
      }
  }

  /// Along c.normal from c.edge (the site's projection): the step nearest to it from a surface
  /// within max_distance of z_model to one contour_jump farther or to no depth (not the
  /// image's edge); c.edge is set half a pixel beyond the near side. False when there is none
  /// within contour_range.
  bool search_contour(const ImageView<const Scalar>& depth, Scalar z_model, ContourSite& c) const {
    const int R = options_.contour_range;
    const auto at = [&](int s) {  // metres; NaN: no depth; -1: outside the image (neither near nor far)
      const Vector2<Scalar> p = c.edge + Scalar(s) * c.normal;
      const int u = static_cast<int>(std::floor(p.x() + Scalar(0.5))), v = static_cast<int>(std::floor(p.y() + Scalar(0.5)));
      if (u < 0 || v < 0 || u >= depth.width() || v >= depth.height()) return Scalar(-1);
      const Scalar z = depth(u, v);
      return z > options_.near_plane && std::isfinite(z) ? z : std::numeric_limits<Scalar>::quiet_NaN();
    };
    int best = R + 1;
    for (int s = -R; s < R; ++s) {
      const Scalar near = at(s);
      if (!(std::abs(near - z_model) <= options_.max_distance)) continue;
      const Scalar far = at(s + 1);
      if (!(far - near >= options_.contour_jump) && !std::isnan(far)) continue;
      if (std::abs(Scalar(s) + Scalar(0.5)) < std::abs(Scalar(best) + Scalar(0.5))) best = s;
    }
    if (best > R) return false;
    c.edge += (Scalar(best) + Scalar(0.5)) * c.normal;
    return true;
  }

  Scalar residual(const Sample& s, const Isometry3<Scalar>& T_camera_object) const {
    return plane_residual(planes_[static_cast<std::size_t>(s.face)], s.point, T_camera_object);
  }

  DepthCamera camera_;
  Options options_;
  Status status_ = Status::ok();
  Kernel kernel_;
  Isometry3<Scalar> T_depth_camera_ = Isometry3<Scalar>::Identity(), T_camera_depth_ = Isometry3<Scalar>::Identity();
  camera::Pinhole<Scalar> render_camera_{};
  int grid_w_ = 0, grid_h_ = 0;
  std::vector<Vector3<Scalar>> rays_;       ///< per grid point, unit depth
  std::vector<std::int32_t> render_index_;  ///< per grid point, its render pixel (or -1)
  render::MeshView<Scalar> mesh_{};
  std::vector<Vector4<Scalar>> planes_;  ///< the model's distinct planes (n_o, d_o)
  std::vector<std::int32_t> plane_of_;   ///< per triangle, its plane (-1: degenerate)
  render::Renderer<Scalar> renderer_;
  render::RenderMaps<Scalar> render_;
  std::vector<Sample> samples_;
  std::vector<ContourSite> contour_;
  std::size_t visible_ = 0;  ///< grid points inside a visible face's interior this frame
  std::vector<Scalar> residuals_, scratch_;
};

}  // namespace posekit::depth
