#pragma once
/// \file
/// A software z-buffer rasteriser (no OpenGL): a triangle mesh under a pose T_camera_object
/// and a pinhole camera gives depth, vertex, normal and face-id maps.
///
///     render::Renderer<float> renderer;
///     render::RenderMaps<float> maps;
///     Status s = renderer.render(mesh.view(), pinhole, T_camera_object, maps);
///     float z = maps.depth(x, y);                // NaN where no triangle covers pixel (x, y)
///
/// Conventions (Foley et al., "Computer Graphics", sec. 15.4; Pineda, SIGGRAPH 1988 for the
/// edge functions): pixel (x, y) is sampled at its centre, the point (x, y) in the pinhole's
/// pixel coordinates; a pixel is covered when its centre is inside the projected triangle
/// (top-left tie rule, so two triangles sharing an edge never both cover a pixel). Depth is Z
/// along the optical axis, interpolated perspective-correctly (1/Z is affine in the image).
/// Triangles are clipped against the plane Z = near (Sutherland-Hodgman), so a mesh that
/// passes the camera renders its visible part; back faces ((b - a) x (c - a) pointing away
/// from the camera) are culled unless the options say otherwise.
///
/// The maps (the same size as the camera image):
/// - depth(x, y): Z of the nearest surface, NaN where none;
/// - vertex(x, y): the camera-frame point Z * K^-1 (x, y, 1) on that surface, NaN where none
///   (the same back-projection a depth sensor's vertex map uses, so the two align pixel for pixel);
/// - normal(x, y): that face's unit normal in the camera frame (flat shading), NaN where none;
/// - face(x, y): the triangle index (+ RenderOptions::face_id_offset), -1 where none.
/// `bounds` is the covered pixels' bounding box and `covered` their count.
///
/// The Renderer owns its per-vertex and per-face buffers and RenderMaps its images, so
/// rendering the same mesh frame after frame allocates nothing after the first call.
/// Several meshes go into one set of maps with `clear = false` (a scene: part, table, occluder).

#include <posekit/camera/pinhole.hpp>
#include <posekit/core/image.hpp>
#include <posekit/render/mesh.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

namespace posekit {
namespace render {

using posekit::PixelBox;

template <typename Scalar>
struct RenderMaps {
  Image<Scalar> depth;
  Image<Vector3<Scalar>> vertex;
  Image<Vector3<Scalar>> normal;
  Image<std::int32_t> face;
  PixelBox bounds;
  std::size_t covered = 0;

  /// Sizes the images (allocating only on a size change) and clears them to "no surface".
  /// Pixels outside `bounds` are kept "no surface" between renders, so when the size is
  /// unchanged only the last render's bounds are cleared (a small part in a large image
  /// costs its own area, not the image's). Write into the maps only inside `bounds`.
  /// With `depth_only` only the depth map is kept; vertex, normal and face are emptied (0 x 0),
  /// so nothing stale can be read from them.
  void reset(int width, int height, bool depth_only = false) {
    const bool same_size = !depth.empty() && depth.width() == width && depth.height() == height && depth_only == depth_only_;
    depth_only_ = depth_only;
    depth.resize(width, height);
    const Scalar nan = std::numeric_limits<Scalar>::quiet_NaN();
    const Vector3<Scalar> nan3 = Vector3<Scalar>::Constant(nan);
    if (depth_only) {
      vertex.resize(0, 0);
      normal.resize(0, 0);
      face.resize(0, 0);
    } else {
      vertex.resize(width, height);
      normal.resize(width, height);
      face.resize(width, height);
    }
    if (!same_size) {
      depth.fill(nan);
      vertex.fill(nan3);
      normal.fill(nan3);
      face.fill(-1);
    } else if (!bounds.empty()) {
      for (int y = bounds.y0; y <= bounds.y1; ++y) {
        const int n = bounds.x1 - bounds.x0 + 1;
        std::fill_n(depth.view().row(y) + bounds.x0, n, nan);
        if (depth_only) continue;
        std::fill_n(vertex.view().row(y) + bounds.x0, n, nan3);
        std::fill_n(normal.view().row(y) + bounds.x0, n, nan3);
        std::fill_n(face.view().row(y) + bounds.x0, n, std::int32_t(-1));
      }
    }
    bounds = PixelBox{};
    covered = 0;
  }

  bool depth_only() const noexcept { return depth_only_; }

 private:
  bool depth_only_ = false;
};

/// The visible surface of a render, sampled on a pixel grid: the vertex of every stride-th
/// covered pixel inside `maps.bounds` in each direction, the stride the least with at most
/// `max_points` samples, taken to the object's frame by `T_object_camera` (the inverse of the
/// rendered pose). `out` is cleared first; it allocates only when it grows. Needs the vertex
/// and face maps (not a depth-only render).
template <typename Scalar>
void sample_surface(const RenderMaps<Scalar>& maps, const Isometry3<Scalar>& T_object_camera, std::size_t max_points,
                    std::vector<Vector3<Scalar>>& out) {
  out.clear();
  const PixelBox& b = maps.bounds;
  if (b.empty() || maps.face.empty() || max_points == 0) return;
  int stride = 1;
  while (maps.covered > max_points * std::size_t(stride) * std::size_t(stride)) ++stride;
  for (int y = b.y0; y <= b.y1; y += stride)
    for (int x = b.x0; x <= b.x1; x += stride)
      if (maps.face(x, y) >= 0) out.push_back(T_object_camera * maps.vertex(x, y));
}

template <typename Scalar>
struct RenderOptions {
  Scalar near_plane = Scalar(0.01);                            ///< clip plane Z = near (camera frame, mesh unit); > 0
  Scalar far_plane = std::numeric_limits<Scalar>::infinity();  ///< fragments beyond are dropped
  bool cull_back_faces = true;
  bool clear = true;  ///< false: draw over the maps' current content (z-tested)
  /// Draw only the depth map (the edge tracker's hidden-edge test needs no more); vertex,
  /// normal and face maps are left empty. About 3x less memory traffic per covered pixel.
  bool depth_only = false;
  std::int32_t face_id_offset = 0;  ///< added to triangle indices in the face map
};

template <typename Scalar_>
class Renderer {
 public:
  using Scalar = Scalar_;
  using Options = RenderOptions<Scalar>;

  /// Renders `mesh` under T_camera_object. Ok; or EmptyInput / InvalidArgument / NonFinite for
  /// a bad mesh, camera, options or pose, with the maps untouched. A mesh entirely outside the
  /// view is Ok with covered == 0 (the caller decides whether that is an error).
  Status render(const MeshView<Scalar>& mesh, const camera::Pinhole<Scalar>& camera, const Isometry3<Scalar>& T_camera_object,
                RenderMaps<Scalar>& maps, const Options& options = Options()) {
    if (Status s = camera.validate(); !s) return s;
    if (Status s = mesh.validate(); !s) return s;
    if (!(options.near_plane > 0) || !(options.far_plane > options.near_plane))
      return Status(StatusCode::InvalidArgument, "render: need 0 < near_plane < far_plane");
    if (!T_camera_object.matrix().allFinite()) return Status(StatusCode::NonFinite, "render: the pose is not finite");
    if (!options.clear &&
        (maps.depth.width() != camera.width || maps.depth.height() != camera.height || maps.depth_only() != options.depth_only))
      return Status(StatusCode::SizeMismatch, "render: clear = false needs maps of the camera's size and the same depth_only");
    if (options.clear) maps.reset(camera.width, camera.height, options.depth_only);

    camera_vertices_.resize(mesh.vertex_count);
    for (std::size_t i = 0; i < mesh.vertex_count; ++i) camera_vertices_[i] = T_camera_object * mesh.vertices[i];
    camera_ = camera;
    options_ = options;
    for (std::size_t t = 0; t < mesh.triangle_count; ++t) draw_triangle(mesh.triangles[t], static_cast<std::int32_t>(t), maps);
    return Status::ok();
  }

 private:
  struct ClipVertex {
    Vector3<Scalar> p;  ///< camera frame
  };

  void draw_triangle(const Triangle& tri, std::int32_t id, RenderMaps<Scalar>& maps) {
    const Vector3<Scalar>& a = camera_vertices_[static_cast<std::size_t>(tri[0])];
    const Vector3<Scalar>& b = camera_vertices_[static_cast<std::size_t>(tri[1])];
    const Vector3<Scalar>& c = camera_vertices_[static_cast<std::size_t>(tri[2])];
    Vector3<Scalar> n = (b - a).cross(c - a);
    const Scalar len = n.norm();
    if (!(len > Scalar(0))) return;  // degenerate triangle
    n /= len;
    const bool front = n.dot(a) < Scalar(0);  // the camera sits at the origin
    if (options_.cull_back_faces && !front) return;
    if (!front) n = -n;  // two-sided: the normal faces the camera
    const Scalar near = options_.near_plane;
    if (a.z() < near && b.z() < near && c.z() < near) return;

    // Sutherland-Hodgman against Z >= near: a triangle becomes a polygon of at most 4 vertices.
    std::array<Vector3<Scalar>, 4> poly;
    int count = 0;
    const std::array<const Vector3<Scalar>*, 3> in = {&a, &b, &c};
    for (int k = 0; k < 3; ++k) {
      const Vector3<Scalar>& p = *in[static_cast<std::size_t>(k)];
      const Vector3<Scalar>& q = *in[static_cast<std::size_t>((k + 1) % 3)];
      const bool p_in = p.z() >= near, q_in = q.z() >= near;
      if (p_in) poly[static_cast<std::size_t>(count++)] = p;
      if (p_in != q_in) poly[static_cast<std::size_t>(count++)] = p + (q - p) * ((near - p.z()) / (q.z() - p.z()));
    }
    for (int k = 1; k + 1 < count; ++k)
      raster(poly[0], poly[static_cast<std::size_t>(k)], poly[static_cast<std::size_t>(k + 1)], n, id, maps);
  }

  /// Rasterises one triangle wholly in front of the near plane.
  void raster(const Vector3<Scalar>& A, const Vector3<Scalar>& B, const Vector3<Scalar>& C, const Vector3<Scalar>& n,
              std::int32_t id, RenderMaps<Scalar>& maps) {
    const camera::Pinhole<Scalar>& K = camera_;
    // Screen positions and 1/Z of the corners.
    const Scalar wa = Scalar(1) / A.z(), wb = Scalar(1) / B.z(), wc = Scalar(1) / C.z();
    const Scalar ax = K.fx * A.x() * wa + K.cx, ay = K.fy * A.y() * wa + K.cy;
    Scalar bx = K.fx * B.x() * wb + K.cx, by = K.fy * B.y() * wb + K.cy;
    Scalar cx = K.fx * C.x() * wc + K.cx, cy = K.fy * C.y() * wc + K.cy;
    Scalar wB = wb, wC = wc;
    // Orient counter-clockwise in the image (y down): the signed area must be positive.
    Scalar area = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax);
    if (area < Scalar(0)) {
      std::swap(bx, cx);
      std::swap(by, cy);
      std::swap(wB, wC);
      area = -area;
    }
    if (!(area > Scalar(0)) || !std::isfinite(area)) return;
    const Scalar xmin = std::min({ax, bx, cx}), xmax = std::max({ax, bx, cx});
    const Scalar ymin = std::min({ay, by, cy}), ymax = std::max({ay, by, cy});
    const int W = maps.depth.width(), H = maps.depth.height();
    // Pixel centres inside the bounding box, clamped to the image (large coordinates of a
    // triangle close to the near plane are clamped before the int conversion).
    const int x0 = static_cast<int>(std::ceil(std::max(xmin, Scalar(0))));
    const int x1 = static_cast<int>(std::floor(std::min(xmax, Scalar(W - 1))));
    const int y0 = static_cast<int>(std::ceil(std::max(ymin, Scalar(0))));
    const int y1 = static_cast<int>(std::floor(std::min(ymax, Scalar(H - 1))));
    if (x0 > x1 || y0 > y1) return;

    // With a positive signed area (bx-ax)(cy-ay) - (by-ay)(cx-ax) > 0, the interior is where
    // (q - p) x (r - p) > 0 for each edge p->q: E(r) = (qx-px)(ry-py) - (qy-py)(rx-px).
    const EdgeFunction e[3] = {EdgeFunction(bx, by, cx, cy),   // opposite A: weight of A
                               EdgeFunction(cx, cy, ax, ay),   // opposite B
                               EdgeFunction(ax, ay, bx, by)};  // opposite C
    const Scalar inv_area = Scalar(1) / area;
    // Each row's span in blocks of kBlock pixels: a branch-free pass (the compiler vectorises
    // it) finds the covered pixels' depths, then the z-test writes them one by one; a span
    // shorter than a block (small triangles) goes pixel by pixel. Every pixel's arithmetic is
    // the one of the per-pixel form E(x, y) = dx x + dy y + c.
    std::array<Scalar, kBlock> z;
    std::array<std::int32_t, kBlock> covered;
    Firsts first;
    const Scalar far = options_.far_plane;  // read once (the depth stores might alias it)
    for (int y = y0; y <= y1; ++y) {
      const Scalar fy = Scalar(y);
      int xs = x0, xe = x1;
      row_span(e, fy, xs, xe);
      const Scalar r0 = e[0].dy * fy, r1 = e[1].dy * fy, r2 = e[2].dy * fy;
      const bool tl0 = e[0].top_left, tl1 = e[1].top_left, tl2 = e[2].top_left;
      // Inside (E >= 0, an edge's own pixels only on a top or left edge) and in front (a NaN E
      // gives a NaN w, not in front); z = 1/w, w = 1/Z affine in the image.
      const auto pixel = [&](int x, Scalar& z_x) -> std::int32_t {
        const Scalar fx = Scalar(x);
        const Scalar l0 = e[0].dx * fx + r0 + e[0].c, l1 = e[1].dx * fx + r1 + e[1].c, l2 = e[2].dx * fx + r2 + e[2].c;
        const Scalar w = (l0 * wa + l1 * wB + l2 * wC) * inv_area;
        z_x = Scalar(1) / w;
        return (l0 >= 0) & (l1 >= 0) & (l2 >= 0) & ((l0 != 0) | tl0) & ((l1 != 0) | tl1) & ((l2 != 0) | tl2) & (w > Scalar(0));
      };
      Scalar* const depth_row = maps.depth.view().row(y);
      if (xe - xs + 1 < kBlock) {
        for (int x = xs; x <= xe; ++x) {
          Scalar z_x;
          if (pixel(x, z_x)) write(x, y, z_x, far, depth_row[x], n, id, maps, first);
        }
      } else {
        for (int xb = xs; xb <= xe; xb += kBlock) {
          for (int i = 0; i < kBlock; ++i) covered[static_cast<std::size_t>(i)] = pixel(xb + i, z[static_cast<std::size_t>(i)]);
          const int count = std::min(kBlock, xe - xb + 1);
          for (int i = 0; i < count; ++i)
            if (covered[static_cast<std::size_t>(i)])
              write(xb + i, y, z[static_cast<std::size_t>(i)], far, depth_row[xb + i], n, id, maps, first);
        }
      }
    }
    if (first.count > 0) {  // the triangle's newly covered pixels, counted once
      maps.covered += first.count;
      maps.bounds.add(first.box);
    }
  }

  /// Pixels of one triangle drawn for the first time: their count and bounding box.
  struct Firsts {
    std::size_t count = 0;
    PixelBox box;
  };

  static constexpr int kBlock = 8;  ///< pixels of a row per branch-free pass

  /// An edge function E_pq(x, y) = dx x + dy y + c = (q - p) x ((x, y) - p): positive inside a
  /// counter-clockwise triangle.
  struct EdgeFunction {
    Scalar dx, dy, c;
    bool top_left;
    EdgeFunction(Scalar px, Scalar py, Scalar qx, Scalar qy) : dx(-(qy - py)), dy(qx - px), c(-(dx * px + dy * py)) {
      // With this winding (clockwise on screen, y down) a top edge runs in +x and a left
      // edge runs upward (-y); pixels on them are covered, on the others not.
      top_left = (qy == py && qx > px) || (qy < py);
    }
  };

  /// Narrows [xs, xe] to row y's span: each edge function is affine in x, so E >= 0 bounds x
  /// on one side. The bounds are widened by a pixel and every pixel in the span still gets the
  /// exact test (coverage and the top-left rule are unchanged); pixels outside are skipped.
  static POSEKIT_ALWAYS_INLINE void row_span(const EdgeFunction (&e)[3], Scalar fy, int& xs, int& xe) {
    const int x0 = xs, x1 = xe;
    for (const EdgeFunction& f : e) {
      const Scalar rest = f.dy * fy + f.c;
      if (f.dx > 0) {
        const Scalar lo = -rest / f.dx;  // E >= 0 for x >= lo
        if (lo > Scalar(x1))
          xs = x1 + 1;
        else if (lo > Scalar(xs))
          xs = std::max(xs, static_cast<int>(std::floor(lo)) - 1);
      } else if (f.dx < 0) {
        const Scalar hi = -rest / f.dx;  // E >= 0 for x <= hi
        if (hi < Scalar(x0))
          xe = x0 - 1;
        else if (hi < Scalar(xe))
          xe = std::min(xe, static_cast<int>(std::ceil(hi)) + 1);
      }
    }
  }

  /// The far-plane and z-buffer tests at pixel (x, y) (its depth `zbuf`) for depth z, and the
  /// maps where both pass. A pixel drawn for the first time is added to `first` (the caller
  /// counts it in the maps).
  POSEKIT_ALWAYS_INLINE void write(int x, int y, Scalar z, Scalar far, Scalar& zbuf, const Vector3<Scalar>& n, std::int32_t id,
                                   RenderMaps<Scalar>& maps, Firsts& first) const {
    if (z > far) return;
    if (!(z < zbuf) && !std::isnan(zbuf)) return;  // NaN: nothing drawn yet
    if (std::isnan(zbuf)) {
      ++first.count;
      first.box.add(x, y);
    }
    zbuf = z;
    if (options_.depth_only) return;
    const camera::Pinhole<Scalar>& K = camera_;
    maps.vertex(x, y) = Vector3<Scalar>((Scalar(x) - K.cx) / K.fx * z, (Scalar(y) - K.cy) / K.fy * z, z);
    maps.normal(x, y) = n;
    maps.face(x, y) = id + options_.face_id_offset;
  }

  std::vector<Vector3<Scalar>> camera_vertices_;
  camera::Pinhole<Scalar> camera_;
  Options options_;
};

}  // namespace render
}  // namespace posekit
