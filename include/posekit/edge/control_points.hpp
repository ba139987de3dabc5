#pragma once
/// \file
/// Control points on the visible model edges (S1 sec. 3.1; Harris & Stennett's RAPiD; even
/// spacing in the image as Wuest et al. 2005): each is a 3D point on a model edge with the
/// unit 2D normal of its projected edge, the direction the 1D search (search.hpp) looks along.
///
///     model.classify(T);                                   // candidate edges at T (model.hpp)
///     renderer.render(mesh, pinhole, T, maps);             // z-buffer for hidden edges
///     edge::sample_control_points(model, camera, T, maps, options, points);
///
/// **Sampling.** A candidate edge A-B (clipped to the near plane) at least min_edge_length
/// pixels long is sampled at n = max(1, round(L / step)) points, L its projected length in
/// pixels, at the image fractions
/// s = (i + 1/2) / n. The 3D point at image fraction s is A + t (B - A) with
///
///     t = s Z_A / ((1 - s) Z_B + s Z_A)                 (perspective-correct interpolation)
///
/// so points are evenly spaced in the image, not along the 3D edge. The normal is the
/// projected tangent J_pixel_point * (B - A) turned by 90 degrees, so it follows a distorted
/// camera's curved edge image.
///
/// **Hidden-edge removal** (Drummond & Cipolla 2002 sec. 3.1, by z-buffer): the model's own
/// depth map is read `side_offset` pixels either side of the point along its normal; the
/// point is visible when at least one side shows no surface (a silhouette) or a surface no
/// nearer than Z (1 - depth_tolerance) (the edge's own faces). A point hidden by another part
/// of the model has nearer surfaces on both sides. This works for concave and multi-part
/// models, where back-face tests alone do not.
///
/// The depth map is the pinhole render (render/renderer.hpp) of the same model at the same
/// pose; with a distorted camera it is read at the undistorted projection, where it was drawn.
/// Nothing is allocated when `out` has capacity options.max_points.

#include <posekit/camera/camera.hpp>
#include <posekit/camera/pinhole.hpp>
#include <posekit/core/se3.hpp>
#include <posekit/core/status.hpp>
#include <posekit/edge/model.hpp>
#include <posekit/render/renderer.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

namespace posekit {
namespace edge {

template <typename Scalar>
struct ControlPoint {
  Vector3<Scalar> point_object = Vector3<Scalar>::Zero();  ///< on the model edge, object frame
  Vector2<Scalar> pixel = Vector2<Scalar>::Zero();         ///< its projection at the sampling pose
  Vector2<Scalar> normal = Vector2<Scalar>::Zero();        ///< unit normal of the projected edge there
  std::int32_t edge = -1;                                  ///< index into EdgeModel::edges()
  Scalar edge_t = 0;                                       ///< where on that edge: point_object = A + edge_t (B - A), in [0, 1]
};

template <typename Scalar>
struct ControlPointOptions {
  Scalar step = Scalar(6);                ///< pixels between control points along a projected edge
  Scalar min_edge_length = Scalar(3);     ///< projected edges shorter than this (pixels) give no points
  int border = 10;                        ///< points closer than this to the image border are dropped
  Scalar depth_tolerance = Scalar(0.01);  ///< relative; see "Hidden-edge removal" above
  Scalar side_offset = Scalar(2);         ///< pixels either side of the edge where the depth is read
  std::size_t max_points = 2000;          ///< sampling stops here (the buffers are sized for it)
  Scalar near_plane = Scalar(0.01);       ///< edges are clipped at Z = near (camera frame, model units)
};

template <typename Scalar>
Status validate(const ControlPointOptions<Scalar>& o) {
  if (!(o.step > 0) || !(o.min_edge_length >= 0) || o.border < 0 || !(o.depth_tolerance >= 0) || !(o.side_offset >= 0) ||
      o.max_points == 0 || !(o.near_plane > 0))
    return Status(StatusCode::InvalidArgument,
                  "ControlPointOptions: need step > 0, min_edge_length >= 0, border >= 0, depth_tolerance >= 0, "
                  "side_offset >= 0, max_points > 0, near_plane > 0");
  return Status::ok();
}

namespace detail {
using camera::pinhole_of;

/// Rendered depth at the pixel nearest to `q`, NaN outside the image.
template <typename Scalar>
Scalar depth_at(const render::RenderMaps<Scalar>& maps, const Vector2<Scalar>& q) {
  const int x = static_cast<int>(std::lround(q.x())), y = static_cast<int>(std::lround(q.y()));
  if (x < 0 || y < 0 || x >= maps.depth.width() || y >= maps.depth.height()) return std::numeric_limits<Scalar>::quiet_NaN();
  return maps.depth(x, y);
}

template <typename CameraModel, typename Scalar>
Status sample(const EdgeModel<Scalar>& model, const CameraModel& camera, const Isometry3<Scalar>& T_camera_object,
              const render::RenderMaps<Scalar>* maps, const ControlPointOptions<Scalar>& options,
              std::vector<ControlPoint<Scalar>>& out, const camera::Pinhole<Scalar>* maps_camera);
}  // namespace detail

/// Samples the control points of every candidate edge of `model` (classify() it at
/// T_camera_object first) that the model's own depth map `maps` shows as visible. The maps
/// are rendered through `maps_camera` (default: the camera's pinhole) at T_camera_object or
/// near it: the side test tolerates a few pixels of pose difference, so a tracker can render
/// once per frame and sample at every pyramid level and iteration. `out` is cleared first. Ok
/// (possibly with no points: the caller decides), or InvalidArgument for bad options,
/// SizeMismatch when the maps are not maps_camera's size.
template <typename CameraModel, typename Scalar = typename CameraModel::Scalar>
Status sample_control_points(const EdgeModel<Scalar>& model, const CameraModel& camera, const Isometry3<Scalar>& T_camera_object,
                             const render::RenderMaps<Scalar>& maps, const ControlPointOptions<Scalar>& options,
                             std::vector<ControlPoint<Scalar>>& out, const camera::Pinhole<Scalar>* maps_camera = nullptr) {
  return detail::sample(model, camera, T_camera_object, &maps, options, out, maps_camera);
}

/// As above without the z-buffer: every point of a candidate edge is kept. Exact for a convex
/// model (EdgeModel::convex()), where facing alone decides visibility.
template <typename CameraModel, typename Scalar = typename CameraModel::Scalar>
Status sample_control_points(const EdgeModel<Scalar>& model, const CameraModel& camera, const Isometry3<Scalar>& T_camera_object,
                             const ControlPointOptions<Scalar>& options, std::vector<ControlPoint<Scalar>>& out) {
  return detail::sample(model, camera, T_camera_object, static_cast<const render::RenderMaps<Scalar>*>(nullptr), options, out,
                        static_cast<const camera::Pinhole<Scalar>*>(nullptr));
}

namespace detail {
template <typename CameraModel, typename Scalar>
Status sample(const EdgeModel<Scalar>& model, const CameraModel& camera, const Isometry3<Scalar>& T_camera_object,
              const render::RenderMaps<Scalar>* maps, const ControlPointOptions<Scalar>& options,
              std::vector<ControlPoint<Scalar>>& out, const camera::Pinhole<Scalar>* maps_camera) {
  if (const Status s = validate(options); !s) return s;
  const camera::Pinhole<Scalar>& pinhole = detail::pinhole_of(camera);
  const camera::Pinhole<Scalar>& depth_camera = maps_camera ? *maps_camera : pinhole;
  if (maps && (maps->depth.width() != depth_camera.width || maps->depth.height() != depth_camera.height))
    return Status(StatusCode::SizeMismatch, "sample_control_points: the depth map is not its camera's size");
  out.clear();
  const Scalar x_lo = Scalar(options.border), y_lo = Scalar(options.border);
  const Scalar x_hi = Scalar(pinhole.width - 1 - options.border), y_hi = Scalar(pinhole.height - 1 - options.border);
  const auto& vertices = model.vertices();
  const auto& edges = model.edges();
  for (std::size_t e = 0; e < edges.size() && out.size() < options.max_points; ++e) {
    if (!model.candidate(e)) continue;
    const Vector3<Scalar>& A_o = vertices[static_cast<std::size_t>(edges[e].a)];
    const Vector3<Scalar>& B_o = vertices[static_cast<std::size_t>(edges[e].b)];
    Vector3<Scalar> A = T_camera_object * A_o, B = T_camera_object * B_o;
    Scalar ta = 0, tb = 1;  // the part of the object-frame edge kept by the near-plane clip
    const Scalar near = options.near_plane;
    if (A.z() < near && B.z() < near) continue;
    if (A.z() < near || B.z() < near) {
      const Scalar t = (near - A.z()) / (B.z() - A.z());
      if (A.z() < near)
        ta = t;
      else
        tb = t;
    }
    const Vector3<Scalar> A_c = A + ta * (B - A), B_c = A + tb * (B - A);
    Vector2<Scalar> ua = Vector2<Scalar>::Zero(), ub = Vector2<Scalar>::Zero();
    if (!pinhole.project_unbounded(A_c, ua) || !pinhole.project_unbounded(B_c, ub)) continue;
    const Scalar length = (ub - ua).norm();
    if (!(length >= options.min_edge_length) || !std::isfinite(length)) continue;
    // At least one point per kept edge, so a finely tessellated curve (a cylinder's rim in
    // 5-px facets) still has points: there, about one per facet.
    const int n = std::max(1, static_cast<int>(std::lround(length / options.step)));
    const Vector3<Scalar> dir_c = B_c - A_c;
    for (int i = 0; i < n && out.size() < options.max_points; ++i) {
      const Scalar s = (Scalar(i) + Scalar(0.5)) / Scalar(n);
      const Scalar t = s * A_c.z() / ((Scalar(1) - s) * B_c.z() + s * A_c.z());
      const Vector3<Scalar> P = A_c + t * dir_c;
      Vector2<Scalar> pixel = Vector2<Scalar>::Zero();
      Matrix23<Scalar> J = Matrix23<Scalar>::Zero();
      if (!camera.project_unbounded(P, pixel, &J)) continue;
      if (pixel.x() < x_lo || pixel.y() < y_lo || pixel.x() > x_hi || pixel.y() > y_hi) continue;
      const Vector2<Scalar> tangent = J * dir_c;
      const Scalar tn = tangent.norm();
      if (!(tn > 0)) continue;
      const Vector2<Scalar> normal(-tangent.y() / tn, tangent.x() / tn);
      if (maps) {  // hidden-edge test in the pinhole render (see the file comment)
        Vector2<Scalar> q = pixel;
        if (!depth_camera.project_unbounded(P, q)) continue;
        const Scalar z_min = P.z() * (Scalar(1) - options.depth_tolerance);
        const Scalar side = options.side_offset * depth_camera.fx / pinhole.fx;  // in the depth map's pixels
        const Scalar d1 = detail::depth_at(*maps, Vector2<Scalar>(q + side * normal));
        const Scalar d2 = detail::depth_at(*maps, Vector2<Scalar>(q - side * normal));
        const bool visible = !(d1 < z_min) || !(d2 < z_min);  // NaN (no surface) counts as visible
        if (!visible) continue;
      }
      ControlPoint<Scalar> cp;
      cp.edge_t = ta + t * (tb - ta);
      cp.point_object = A_o + cp.edge_t * (B_o - A_o);
      cp.pixel = pixel;
      cp.normal = normal;
      cp.edge = static_cast<std::int32_t>(e);
      out.push_back(cp);
    }
  }
  return Status::ok();
}
}  // namespace detail

}  // namespace edge
}  // namespace posekit
