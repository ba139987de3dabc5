#pragma once
/// \file
/// Model edges for edge tracking (S1 sec. 3): the 3D segments of a triangle mesh that can
/// show up as image edges.
///
///     edge::EdgeModel<double> model;
///     Status s = model.build(mesh.view());                 // once: welds, finds creases
///     model.classify(T_camera_object);                     // per pose: which edges are candidates
///
/// An edge shared by two triangles is a **crease** when the angle between their normals
/// exceeds `EdgeModelOptions::crease_angle` (a box's twelve edges; not the diagonals that
/// split its faces into triangles, nor the facets of a finely tessellated cylinder). At a pose
/// an edge is a **candidate** when
/// - it is a crease and at least one of its faces is front-facing, or
/// - its two faces face opposite ways, i.e. it lies on the contour generator (a smooth
///   surface's silhouette, Drummond & Cipolla 2002 sec. 3.1), or
/// - it borders only one triangle (an open mesh), or more than two (non-manifold): always;
/// - it is a **free line**, a 3D segment given besides the mesh (ViSP `.cao` lines that bound
///   no face: a wire, a painted line): always; the z-buffer decides whether the model's
///   surfaces hide it.
/// Being a candidate is not being visible: another part of the model may hide it. That test
/// needs the rendered depth (control_points.hpp, Drummond & Cipolla's hidden-line removal by
/// z-buffer), so concave and multi-part models work.
///
/// Vertices are welded by position before edges are found (a mesh read from OBJ repeats a
/// vertex for every face that uses it with another normal), so a crease is found whatever the
/// file's vertex sharing. Building allocates; classify() does not.

#include <posekit/core/status.hpp>
#include <posekit/core/types.hpp>
#include <posekit/render/mesh.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <utility>
#include <vector>

namespace posekit {
namespace edge {

template <typename Scalar>
struct EdgeModelOptions {
  /// Faces meeting at more than this angle (radians) make a crease edge. ViSP's polygon models
  /// keep every face outline; 30 deg keeps a box's edges and drops a 32-gon cylinder's facets.
  Scalar crease_angle = Scalar(0.5236);
  /// A face seen at more than this angle (radians) between its normal and the line of sight
  /// counts as not front-facing, so the edges only it would show are dropped: at grazing
  /// angles a face's two long edges project within a few pixels of each other and confuse
  /// the search (ViSP's "angle_disappear", 75 deg in its example settings). The default pi/2
  /// is the pure back-face test (docs/edge.md, "Measured").
  Scalar max_face_angle = Scalar(1.5707964);
  /// Hysteresis (ViSP's "angle_appear"): a face that was not front-facing at the previous
  /// classify() becomes so only within this angle (<= max_face_angle), so a face near the
  /// limit does not flicker in and out from frame to frame. Equal to max_face_angle: none.
  Scalar appear_face_angle = Scalar(1.5707964);
  /// Vertices closer than this fraction of the bounding-box diagonal are welded.
  Scalar weld_tolerance = Scalar(1e-6);
};

/// One model edge: two welded vertex indices and its (up to two) adjacent triangles.
struct ModelEdge {
  std::int32_t a = -1, b = -1;          ///< indices into EdgeModel::vertices()
  std::int32_t face0 = -1, face1 = -1;  ///< adjacent triangles (mesh indices), -1 for none
  bool crease = false;                  ///< dihedral angle above the threshold, or not two faces
  bool always = false;                  ///< boundary, non-manifold or free line: a candidate at every pose
  bool free_line = false;               ///< a segment given besides the mesh (no face)
};

/// A 3D segment of the model that bounds no face (object frame), for EdgeModel::build.
template <typename Scalar>
struct ModelLine {
  Vector3<Scalar> a, b;
};

template <typename Scalar_>
class EdgeModel {
 public:
  using Scalar = Scalar_;
  static_assert(is_supported_scalar_v<Scalar>, "posekit::edge::EdgeModel<Scalar>: Scalar must be float or double");

  /// Welds the vertices, collects the edges of every non-degenerate triangle, marks the
  /// creases, and appends `lines` as free-line edges (their end points become vertices after
  /// the mesh's). Ok, the mesh's own validate() Status, InvalidArgument for bad options or a
  /// non-finite or zero-length line, or Degenerate when no triangle has an area. On failure
  /// the model is left unchanged.
  Status build(const render::MeshView<Scalar>& mesh, const EdgeModelOptions<Scalar>& options = {},
               const std::vector<ModelLine<Scalar>>& lines = {}) {
    if (const Status s = check_inputs(mesh, options, lines); !s) return s;
    std::vector<std::int32_t> weld;
    std::vector<Vector3<Scalar>> vertices;
    weld_vertices(mesh, options.weld_tolerance, weld, vertices);
    std::vector<Vector3<Scalar>> normals;
    std::vector<ModelEdge> edges;
    if (!collect_edges(mesh, weld, vertices, std::cos(options.crease_angle), normals, edges))
      return Status(StatusCode::Degenerate, "EdgeModel: every triangle of the mesh is degenerate");
    merge_collinear_creases(vertices, normals, edges);
    for (const ModelLine<Scalar>& l : lines) {
      ModelEdge e;
      e.a = static_cast<std::int32_t>(vertices.size());
      e.b = e.a + 1;
      vertices.push_back(l.a);
      vertices.push_back(l.b);
      e.crease = e.always = e.free_line = true;
      edges.push_back(e);
    }
    vertices_ = std::move(vertices);
    box_lo_ = box_hi_ = vertices_[0];
    for (const Vector3<Scalar>& v : vertices_) {
      box_lo_ = box_lo_.cwiseMin(v);
      box_hi_ = box_hi_.cwiseMax(v);
    }
    edges_ = std::move(edges);
    face_normals_ = std::move(normals);
    face_front_.assign(face_normals_.size(), 0);
    cos_face_ = std::cos(options.max_face_angle);
    cos_appear_ = std::cos(options.appear_face_angle);
    was_front_.assign(face_normals_.size(), 1);
    candidate_.assign(edges_.size(), 0);
    crease_count_ = static_cast<std::size_t>(
        std::count_if(edges_.begin(), edges_.end(), [](const ModelEdge& e) { return e.crease && !e.free_line; }));
    free_line_count_ = lines.size();
    convex_ = is_convex(mesh);
    return Status::ok();
  }

  /// True when the mesh is a closed convex solid: no vertex lies in front of any face's plane
  /// (by more than 1e-6 of the bounding-box diagonal), every edge has two faces and there are
  /// no free lines (the faces may hide those). Then the front-facing test alone decides
  /// visibility exactly and no z-buffer is needed.
  bool convex() const noexcept { return convex_; }
  /// The centre of the vertices' axis-aligned bounding box (object frame, the mesh's unit).
  Vector3<Scalar> centre() const { return Scalar(0.5) * (box_lo_ + box_hi_); }

  /// Marks the candidate edges at a pose (see the file comment). A face is front-facing when
  /// its outward normal points toward the camera centre, within max_face_angle of the line of
  /// sight: n . (c - v) > cos(max_face_angle) |c - v| for a vertex v of it and the camera
  /// centre c (object frame). Allocates nothing; returns the number of candidates.
  std::size_t classify(const Isometry3<Scalar>& T_camera_object) {
    const Matrix3<Scalar> R = T_camera_object.linear();
    // Camera centre in the object frame: facing is n . (v - c) < 0 with v any vertex of the face.
    const Vector3<Scalar> c = -R.transpose() * T_camera_object.translation();
    for (std::size_t e = 0; e < edges_.size(); ++e) candidate_[e] = 0;
    std::fill(face_front_.begin(), face_front_.end(), std::int8_t(0));
    for (const ModelEdge& e : edges_) {
      for (const std::int32_t f : {e.face0, e.face1}) {
        if (f < 0) continue;
        const auto fi = static_cast<std::size_t>(f);
        const Vector3<Scalar> sight = vertices_[static_cast<std::size_t>(e.a)] - c;  // camera centre -> face
        const Scalar cos_limit = was_front_[fi] ? cos_face_ : cos_appear_;
        face_front_[fi] = face_normals_[fi].dot(sight) < -cos_limit * sight.norm() ? 1 : 0;
      }
    }
    std::size_t n = 0;
    for (std::size_t i = 0; i < edges_.size(); ++i) {
      const ModelEdge& e = edges_[i];
      bool keep;
      if (e.always) {
        keep = true;
      } else {
        const bool f0 = face_front_[static_cast<std::size_t>(e.face0)] != 0;
        const bool f1 = face_front_[static_cast<std::size_t>(e.face1)] != 0;
        keep = f0 != f1 || (e.crease && (f0 || f1));
      }
      candidate_[i] = keep ? 1 : 0;
      n += keep ? 1 : 0;
    }
    was_front_ = face_front_;  // same size: no allocation
    return n;
  }

  /// Forgets the previous pose's facing (see EdgeModelOptions::appear_face_angle): the next
  /// classify() treats every face as having been front-facing.
  void reset_visibility() { std::fill(was_front_.begin(), was_front_.end(), std::int8_t(1)); }

  bool empty() const noexcept { return edges_.empty(); }
  const std::vector<Vector3<Scalar>>& vertices() const noexcept { return vertices_; }
  const std::vector<ModelEdge>& edges() const noexcept { return edges_; }
  /// Unit outward normal of each mesh triangle (zero for a degenerate one).
  const std::vector<Vector3<Scalar>>& face_normals() const noexcept { return face_normals_; }
  /// After classify(): whether edge i is a candidate at that pose.
  bool candidate(std::size_t i) const noexcept { return candidate_[i] != 0; }
  std::size_t crease_count() const noexcept { return crease_count_; }
  std::size_t free_line_count() const noexcept { return free_line_count_; }

 private:
  static Status check_inputs(const render::MeshView<Scalar>& mesh, const EdgeModelOptions<Scalar>& options,
                             const std::vector<ModelLine<Scalar>>& lines) {
    if (const Status s = mesh.validate(); !s) return s;
    for (const ModelLine<Scalar>& l : lines)
      if (!l.a.allFinite() || !l.b.allFinite() || !((l.b - l.a).norm() > 0))
        return Status(StatusCode::InvalidArgument, "EdgeModel: a free line is not finite or has zero length");
    if (!(options.crease_angle >= 0) || !(options.weld_tolerance >= 0) || !(options.max_face_angle > 0) ||
        !(options.max_face_angle <= Scalar(1.5707964)) || !(options.appear_face_angle > 0) ||
        !(options.appear_face_angle <= options.max_face_angle))
      return Status(StatusCode::InvalidArgument,
                    "EdgeModelOptions: crease_angle and weld_tolerance must be >= 0, max_face_angle in (0, pi/2], "
                    "appear_face_angle in (0, max_face_angle]");
    return Status::ok();
  }

  /// Each non-degenerate triangle's unit normal (zero for a degenerate one) and the edges of
  /// the welded mesh, one per vertex pair: a crease between two faces that meet at more than
  /// the crease angle (cosine below cos_crease), always a candidate when it bounds one face or
  /// three or more. False when every triangle is degenerate.
  static bool collect_edges(const render::MeshView<Scalar>& mesh, const std::vector<std::int32_t>& weld,
                            const std::vector<Vector3<Scalar>>& vertices, Scalar cos_crease,
                            std::vector<Vector3<Scalar>>& normals, std::vector<ModelEdge>& edges) {
    normals.assign(mesh.triangle_count, Vector3<Scalar>::Zero());
    struct Half {
      std::int32_t lo, hi, face;
    };
    std::vector<Half> halves;
    halves.reserve(3 * mesh.triangle_count);
    for (std::size_t t = 0; t < mesh.triangle_count; ++t) {
      const render::Triangle& tri = mesh.triangles[t];
      const std::int32_t w[3] = {weld[static_cast<std::size_t>(tri[0])], weld[static_cast<std::size_t>(tri[1])],
                                 weld[static_cast<std::size_t>(tri[2])]};
      const Vector3<Scalar>& A = vertices[static_cast<std::size_t>(w[0])];
      const Vector3<Scalar> n =
          (vertices[static_cast<std::size_t>(w[1])] - A).cross(vertices[static_cast<std::size_t>(w[2])] - A);
      const Scalar len = n.norm();
      if (!(len > 0) || w[0] == w[1] || w[1] == w[2] || w[0] == w[2]) continue;  // degenerate: no edges, no facing
      normals[t] = n / len;
      for (int k = 0; k < 3; ++k) {
        const std::int32_t i = w[k], j = w[(k + 1) % 3];
        halves.push_back(Half{std::min(i, j), std::max(i, j), static_cast<std::int32_t>(t)});
      }
    }
    if (halves.empty()) return false;
    std::sort(halves.begin(), halves.end(), [](const Half& x, const Half& y) {
      return x.lo != y.lo ? x.lo < y.lo : (x.hi != y.hi ? x.hi < y.hi : x.face < y.face);
    });
    for (std::size_t i = 0; i < halves.size();) {
      std::size_t j = i + 1;
      while (j < halves.size() && halves[j].lo == halves[i].lo && halves[j].hi == halves[i].hi) ++j;
      ModelEdge e;
      e.a = halves[i].lo;
      e.b = halves[i].hi;
      e.face0 = halves[i].face;
      if (j - i == 2) {
        e.face1 = halves[i + 1].face;
        e.crease = normals[static_cast<std::size_t>(e.face0)].dot(normals[static_cast<std::size_t>(e.face1)]) < cos_crease;
      } else {
        e.crease = true;
        e.always = true;  // a boundary (1 face) or non-manifold (3+) edge
      }
      edges.push_back(e);
      i = j;
    }
    return true;
  }

  /// A tessellated mesh splits one straight crease into many short ones (a subdivided cube:
  /// 32 segments an edge, each shorter than the control points' step). Two crease segments
  /// meeting at a vertex no other crease touches, collinear and between the same two face
  /// planes, are one edge: merged, so sampling sees the crease's whole length.
  static void merge_collinear_creases(const std::vector<Vector3<Scalar>>& vertices, const std::vector<Vector3<Scalar>>& normals,
                                      std::vector<ModelEdge>& edges) {
    constexpr std::int32_t kNone = -1, kMany = -2;
    std::vector<std::array<std::int32_t, 2>> at(vertices.size(), {kNone, kNone});  // the creases at a vertex
    const auto mergeable = [](const ModelEdge& e) { return e.crease && !e.always && e.face1 >= 0; };
    for (std::size_t i = 0; i < edges.size(); ++i) {
      if (!mergeable(edges[i])) continue;
      for (const std::int32_t v : {edges[i].a, edges[i].b}) {
        auto& slot = at[static_cast<std::size_t>(v)];
        if (slot[0] == kNone)
          slot[0] = static_cast<std::int32_t>(i);
        else if (slot[1] == kNone)
          slot[1] = static_cast<std::int32_t>(i);
        else
          slot[0] = slot[1] = kMany;
      }
    }
    const auto same_planes = [&](const ModelEdge& x, const ModelEdge& y) {
      const auto n = [&](std::int32_t f) -> const Vector3<Scalar>& { return normals[static_cast<std::size_t>(f)]; };
      const Scalar tol = Scalar(1) - Scalar(1e-5);
      return (n(x.face0).dot(n(y.face0)) > tol && n(x.face1).dot(n(y.face1)) > tol) ||
             (n(x.face0).dot(n(y.face1)) > tol && n(x.face1).dot(n(y.face0)) > tol);
    };
    std::vector<char> dead(edges.size(), 0);
    for (std::size_t v = 0; v < vertices.size(); ++v) {
      const std::int32_t i = at[v][0], j = at[v][1];
      if (i < 0 || j < 0 || i == j) continue;
      ModelEdge& e = edges[static_cast<std::size_t>(i)];
      ModelEdge& f = edges[static_cast<std::size_t>(j)];
      const std::int32_t v_index = static_cast<std::int32_t>(v);
      const std::int32_t e_far = e.a == v_index ? e.b : e.a, f_far = f.a == v_index ? f.b : f.a;
      const Vector3<Scalar> de = (vertices[static_cast<std::size_t>(e_far)] - vertices[v]).normalized();
      const Vector3<Scalar> df = (vertices[static_cast<std::size_t>(f_far)] - vertices[v]).normalized();
      if (!(de.dot(df) < Scalar(-1) + Scalar(1e-6)) || !same_planes(e, f)) continue;  // not one straight crease
      e.a = e_far;                                                                    // e now spans both; f's far end now ends e
      e.b = f_far;
      dead[static_cast<std::size_t>(j)] = 1;
      for (auto& slot : at[static_cast<std::size_t>(f_far)])
        if (slot == j) slot = i;
      at[v] = {kNone, kNone};
    }
    std::size_t kept = 0;
    for (std::size_t i = 0; i < edges.size(); ++i)
      if (!dead[i]) edges[kept++] = edges[i];
    edges.resize(kept);
  }

  bool is_convex(const render::MeshView<Scalar>& mesh) const {
    for (const ModelEdge& e : edges_)
      if (e.always) return false;  // open or non-manifold
    const Scalar eps = Scalar(1e-6) * (box_hi_ - box_lo_).norm();
    for (std::size_t t = 0; t < mesh.triangle_count; ++t) {
      const Vector3<Scalar>& n = face_normals_[t];
      if (n.isZero()) continue;
      const Vector3<Scalar>& a = mesh.vertices[static_cast<std::size_t>(mesh.triangles[t][0])];
      for (const auto& v : vertices_)
        if (n.dot(v - a) > eps) return false;
    }
    return true;
  }

  static void weld_vertices(const render::MeshView<Scalar>& mesh, Scalar tolerance, std::vector<std::int32_t>& weld,
                            std::vector<Vector3<Scalar>>& out) {
    Vector3<Scalar> lo = mesh.vertices[0], hi = mesh.vertices[0];
    for (std::size_t i = 1; i < mesh.vertex_count; ++i) {
      lo = lo.cwiseMin(mesh.vertices[i]);
      hi = hi.cwiseMax(mesh.vertices[i]);
    }
    const Scalar eps = tolerance * (hi - lo).norm();
    // Sort by x, then weld each vertex to the first earlier one within eps (a sweep over the
    // window |x_i - x_j| <= eps): O(n log n) for any sane mesh.
    std::vector<std::int32_t> order(mesh.vertex_count);
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = static_cast<std::int32_t>(i);
    std::sort(order.begin(), order.end(), [&](std::int32_t x, std::int32_t y) {
      return mesh.vertices[static_cast<std::size_t>(x)].x() < mesh.vertices[static_cast<std::size_t>(y)].x();
    });
    weld.assign(mesh.vertex_count, -1);
    out.clear();
    for (std::size_t k = 0; k < order.size(); ++k) {
      const auto i = static_cast<std::size_t>(order[k]);
      const Vector3<Scalar>& p = mesh.vertices[i];
      for (std::size_t m = k; m-- > 0;) {
        const auto j = static_cast<std::size_t>(order[m]);
        if (p.x() - mesh.vertices[j].x() > eps) break;
        if ((mesh.vertices[j] - p).squaredNorm() <= eps * eps) {
          weld[i] = weld[j];
          break;
        }
      }
      if (weld[i] < 0) {
        weld[i] = static_cast<std::int32_t>(out.size());
        out.push_back(p);
      }
    }
  }

  std::vector<Vector3<Scalar>> vertices_;
  Vector3<Scalar> box_lo_ = Vector3<Scalar>::Zero(), box_hi_ = Vector3<Scalar>::Zero();  ///< of vertices_
  std::vector<ModelEdge> edges_;
  std::vector<Vector3<Scalar>> face_normals_;
  std::vector<std::int8_t> face_front_;
  std::vector<std::int8_t> candidate_;
  std::size_t crease_count_ = 0;
  Scalar cos_face_ = 0, cos_appear_ = 0;
  std::vector<std::int8_t> was_front_;  ///< face_front_ of the previous classify() (hysteresis)
  bool convex_ = false;
  std::size_t free_line_count_ = 0;
};

}  // namespace edge
}  // namespace posekit
