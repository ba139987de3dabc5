#pragma once
/// \file
/// Triangle meshes: `Mesh<Scalar>` (owning) and `MeshView<Scalar>` (non-owning, over the
/// user's vertex and index arrays), plus procedural builders for tests and demos (boxes,
/// cylinders, and a mechanical-part-like bracket) so nothing needs a model file.
///
///     render::Mesh<float> part = render::make_bracket<float>();   // metres, origin at its base centre
///     render::MeshView<float> view = part.view();
///
/// Triangles are counter-clockwise seen from outside (their normal (b - a) x (c - a) points
/// out of the solid): the renderer's back-face culling relies on it.

#include <posekit/core/status.hpp>
#include <posekit/core/types.hpp>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

namespace posekit {
namespace render {

/// One triangle: three indices into the vertex array.
using Triangle = Eigen::Matrix<std::int32_t, 3, 1>;

template <typename Scalar_>
struct MeshView {
  using Scalar = Scalar_;
  const Vector3<Scalar>* vertices = nullptr;
  std::size_t vertex_count = 0;
  const Triangle* triangles = nullptr;
  std::size_t triangle_count = 0;

  /// Ok, EmptyInput (no vertices or no triangles), InvalidArgument (an index out of range),
  /// NonFinite (a vertex with NaN/Inf). O(vertices + triangles).
  Status validate() const {
    if (vertices == nullptr || vertex_count == 0 || triangles == nullptr || triangle_count == 0)
      return Status(StatusCode::EmptyInput, "mesh has no vertices or no triangles");
    for (std::size_t i = 0; i < vertex_count; ++i)
      if (!all_finite(vertices[i])) return Status(StatusCode::NonFinite, "mesh vertex is not finite");
    const auto n = static_cast<std::int64_t>(vertex_count);
    for (std::size_t t = 0; t < triangle_count; ++t)
      for (int k = 0; k < 3; ++k)
        if (triangles[t][k] < 0 || triangles[t][k] >= n)
          return Status(StatusCode::InvalidArgument, "mesh triangle index out of range");
    return Status::ok();
  }
};

template <typename Scalar_>
struct Mesh {
  using Scalar = Scalar_;
  std::vector<Vector3<Scalar>> vertices;
  std::vector<Triangle> triangles;

  MeshView<Scalar> view() const { return MeshView<Scalar>{vertices.data(), vertices.size(), triangles.data(), triangles.size()}; }

  /// Appends another mesh moved by T (indices shifted), e.g. to build a part from primitives.
  void append(const Mesh& other, const Isometry3<Scalar>& T = Isometry3<Scalar>::Identity()) {
    const auto offset = static_cast<std::int32_t>(vertices.size());
    for (const auto& v : other.vertices) vertices.push_back(T * v);
    for (const auto& t : other.triangles) triangles.push_back(t + Triangle::Constant(offset));
  }
};

/// An axis-aligned box of the given full extents, centred at the origin (12 triangles).
/// A coarser copy of `mesh` for renders whose pixels are larger than its detail: vertex
/// clustering (Rossignac & Borrel 1993) on a grid of `cell`-sized cubes (metres): the vertices in
/// one cube merge into their mean, and triangles left with fewer than three distinct vertices
/// are dropped. The shape moves by at most a cell's diagonal. InvalidArgument for cell <= 0,
/// else the mesh's own Status; `out` is written only on success. Allocates (a one-off step).
template <typename Scalar>
Status cluster_vertices(const MeshView<Scalar>& mesh, Scalar cell, Mesh<Scalar>& out) {
  if (!(cell > Scalar(0)) || !std::isfinite(double(cell)))
    return Status(StatusCode::InvalidArgument, "cluster_vertices: the cell must be positive and finite");
  if (Status s = mesh.validate(); !s) return s;
  // Each vertex's cube as one sortable key (21 bits per axis around the mesh's minimum corner).
  Vector3<Scalar> lo = mesh.vertices[0];
  for (std::size_t i = 1; i < mesh.vertex_count; ++i) lo = lo.cwiseMin(mesh.vertices[i]);
  std::vector<std::pair<std::uint64_t, std::int32_t>> keyed(mesh.vertex_count);
  for (std::size_t i = 0; i < mesh.vertex_count; ++i) {
    const Vector3<Scalar> q = (mesh.vertices[i] - lo) / cell;
    std::uint64_t key = 0;
    for (int a = 0; a < 3; ++a)
      key = (key << 21) | std::min<std::uint64_t>(static_cast<std::uint64_t>(q[a]), (std::uint64_t(1) << 21) - 1);
    keyed[i] = {key, static_cast<std::int32_t>(i)};
  }
  std::sort(keyed.begin(), keyed.end());
  Mesh<Scalar> coarse;
  std::vector<std::int32_t> cluster_of(mesh.vertex_count);
  std::vector<int> members;
  for (std::size_t k = 0; k < keyed.size(); ++k) {
    if (k == 0 || keyed[k].first != keyed[k - 1].first) {
      coarse.vertices.push_back(Vector3<Scalar>::Zero());
      members.push_back(0);
    }
    coarse.vertices.back() += mesh.vertices[static_cast<std::size_t>(keyed[k].second)];
    ++members.back();
    cluster_of[static_cast<std::size_t>(keyed[k].second)] = static_cast<std::int32_t>(coarse.vertices.size() - 1);
  }
  for (std::size_t c = 0; c < coarse.vertices.size(); ++c) coarse.vertices[c] /= Scalar(members[c]);
  for (std::size_t t = 0; t < mesh.triangle_count; ++t) {
    const Triangle tri(cluster_of[static_cast<std::size_t>(mesh.triangles[t][0])],
                       cluster_of[static_cast<std::size_t>(mesh.triangles[t][1])],
                       cluster_of[static_cast<std::size_t>(mesh.triangles[t][2])]);
    if (tri[0] != tri[1] && tri[1] != tri[2] && tri[0] != tri[2]) coarse.triangles.push_back(tri);
  }
  if (coarse.triangles.empty()) return Status(StatusCode::InvalidArgument, "cluster_vertices: the cell swallows the whole mesh");
  out = std::move(coarse);
  return Status::ok();
}

template <typename Scalar>
Mesh<Scalar> make_box(const Vector3<Scalar>& size) {
  Mesh<Scalar> m;
  const Vector3<Scalar> h = size / Scalar(2);
  for (int i = 0; i < 8; ++i)
    m.vertices.emplace_back((i & 1) ? h.x() : -h.x(), (i & 2) ? h.y() : -h.y(), (i & 4) ? h.z() : -h.z());
  // Each face as a quad (a, b, c, d) counter-clockwise seen from outside.
  const int quads[6][4] = {{0, 4, 6, 2}, {1, 3, 7, 5}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 2, 3, 1}, {4, 5, 7, 6}};
  for (const auto& q : quads) {
    m.triangles.emplace_back(q[0], q[1], q[2]);
    m.triangles.emplace_back(q[0], q[2], q[3]);
  }
  return m;
}

/// A closed cylinder along z, centred at the origin, with `segments` sides (4 * segments triangles).
template <typename Scalar>
Mesh<Scalar> make_cylinder(Scalar radius, Scalar height, int segments = 32) {
  Mesh<Scalar> m;
  segments = segments < 3 ? 3 : segments;
  const Scalar h = height / Scalar(2);
  for (int i = 0; i < segments; ++i) {
    const Scalar a = Scalar(2 * kPi) * Scalar(i) / Scalar(segments);
    m.vertices.emplace_back(radius * std::cos(a), radius * std::sin(a), -h);
    m.vertices.emplace_back(radius * std::cos(a), radius * std::sin(a), h);
  }
  const auto bottom = static_cast<std::int32_t>(m.vertices.size());
  m.vertices.emplace_back(Scalar(0), Scalar(0), -h);
  m.vertices.emplace_back(Scalar(0), Scalar(0), h);
  for (int i = 0; i < segments; ++i) {
    const std::int32_t b0 = 2 * i, t0 = 2 * i + 1, b1 = 2 * ((i + 1) % segments), t1 = b1 + 1;
    m.triangles.emplace_back(b0, b1, t1);
    m.triangles.emplace_back(b0, t1, t0);
    m.triangles.emplace_back(bottom, b1, b0);
    m.triangles.emplace_back(bottom + 1, t0, t1);
  }
  return m;
}

/// A mechanical-part-like bracket with no symmetry (so its pose is unique): a 12 x 8 x 2 cm
/// base plate, an upright 2 x 8 x 7 cm web at one end, a 2.5 cm-radius boss on the plate off
/// its centre line and a 1 x 3 x 3 cm rib, all in metres, the base's bottom centre at the
/// origin, z up. About 300 triangles; `segments` sets the boss's.
template <typename Scalar>
Mesh<Scalar> make_bracket(int segments = 48) {
  using V = Vector3<Scalar>;
  auto at = [](Scalar x, Scalar y, Scalar z) {
    Isometry3<Scalar> T = Isometry3<Scalar>::Identity();
    T.translation() = V(x, y, z);
    return T;
  };
  Mesh<Scalar> part;
  part.append(make_box<Scalar>(V(Scalar(0.12), Scalar(0.08), Scalar(0.02))), at(0, 0, Scalar(0.01)));
  part.append(make_box<Scalar>(V(Scalar(0.02), Scalar(0.08), Scalar(0.07))), at(Scalar(-0.05), 0, Scalar(0.055)));
  part.append(make_cylinder<Scalar>(Scalar(0.025), Scalar(0.03), segments), at(Scalar(0.025), Scalar(0.01), Scalar(0.035)));
  part.append(make_box<Scalar>(V(Scalar(0.03), Scalar(0.01), Scalar(0.03))), at(Scalar(-0.025), Scalar(-0.03), Scalar(0.035)));
  return part;
}

}  // namespace render
}  // namespace posekit
