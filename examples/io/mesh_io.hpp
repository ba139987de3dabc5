#pragma once
// Triangle-mesh reading for the examples and benchmarks (the library itself does no I/O):
// Wavefront OBJ through tinyobjloader (Debian's libtinyobjloader-dev), polygons triangulated
// by it; PLY through point_cloud_io's reader is not enough (it skips faces), so PLY meshes
// are read here: `vertex` x y z and a `face` list of vertex indices (fans for polygons).
// Errors name the file and the problem; a PLY header cannot declare more than kMaxItems
// vertices or faces (limits.hpp), and every face index must name a vertex.

#include "limits.hpp"

#include <posekit/render/mesh.hpp>

#include <tiny_obj_loader.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace posekit_examples {

namespace detail {
/// Validates a mesh just read and moves it into `mesh`; false with `error` naming the file.
template <typename Scalar>
bool adopt(posekit::render::Mesh<Scalar>&& out, const std::string& path, posekit::render::Mesh<Scalar>& mesh,
           std::string& error) {
  if (posekit::Status s = out.view().validate(); !s) {
    error = path + ": " + s.message();
    return false;
  }
  mesh = std::move(out);
  return true;
}
}  // namespace detail

namespace detail {
/// The lines of OBJ text that carry geometry or grouping (v, vt, vn, f, g, o, s, usemtl) and
/// comments; the others (vw, vp, l, p, mtllib, curves, ...) are dropped, as posekit reads only
/// vertices and faces and tinyobjloader 2.0.0rc10 converts some of their numbers unchecked.
inline std::string obj_geometry_lines(const std::string& text) {
  static const char* const kept[] = {"v", "vt", "vn", "f", "g", "o", "s", "usemtl"};
  std::string out;
  out.reserve(text.size());
  std::size_t begin = 0;
  while (begin < text.size()) {
    std::size_t end = text.find_first_of("\r\n", begin);
    if (end == std::string::npos) end = text.size();
    const std::size_t first = text.find_first_not_of(" \t", begin);
    const std::size_t word_end = first < end ? std::min(end, text.find_first_of(" \t", first)) : end;
    const std::string word = first < end ? text.substr(first, word_end - first) : std::string();
    bool keep = word.empty() || word[0] == '#';
    for (const char* k : kept) keep = keep || word == k;
    if (keep) out.append(text, begin, end - begin).push_back('\n');
    begin = end + 1;
  }
  return out;
}
}  // namespace detail

/// Parses OBJ text (`path` names it in errors) into `mesh`: vertices and faces, polygons
/// triangulated by tinyobjloader; only the lines detail::obj_geometry_lines keeps are read (no
/// materials). False with `error` set otherwise, `mesh` then unchanged.
template <typename Scalar>
bool parse_obj(const std::string& text, const std::string& path, posekit::render::Mesh<Scalar>& mesh, std::string& error) {
  tinyobj::ObjReader reader;
  tinyobj::ObjReaderConfig config;
  config.triangulate = true;
  config.vertex_color = false;
  if (!reader.ParseFromString(detail::obj_geometry_lines(text), std::string(), config)) {
    error = path + ": " + (reader.Error().empty() ? std::string("cannot read the OBJ file") : reader.Error());
    while (!error.empty() && error.back() == '\n') error.pop_back();
    return false;
  }
  const tinyobj::attrib_t& attrib = reader.GetAttrib();
  posekit::render::Mesh<Scalar> out;
  for (std::size_t i = 0; i + 2 < attrib.vertices.size(); i += 3)
    out.vertices.emplace_back(Scalar(attrib.vertices[i]), Scalar(attrib.vertices[i + 1]), Scalar(attrib.vertices[i + 2]));
  for (const tinyobj::shape_t& shape : reader.GetShapes()) {
    std::size_t offset = 0;
    for (const unsigned char fv : shape.mesh.num_face_vertices) {
      if (offset + fv > shape.mesh.indices.size()) break;
      if (fv == 3)
        out.triangles.emplace_back(shape.mesh.indices[offset].vertex_index, shape.mesh.indices[offset + 1].vertex_index,
                                   shape.mesh.indices[offset + 2].vertex_index);
      offset += fv;
    }
  }
  return detail::adopt(std::move(out), path, mesh, error);
}

/// Reads `path` (.obj, at most kMaxModelBytes) into `mesh`, as parse_obj.
template <typename Scalar>
bool read_obj(const std::string& path, posekit::render::Mesh<Scalar>& mesh, std::string& error) {
  std::string text;
  switch (read_bounded(path, kMaxModelBytes, text)) {
    case ReadResult::CannotOpen: error = path + ": cannot open"; return false;
    case ReadResult::TooLarge: error = path + ": the model is larger than " + size_text(kMaxModelBytes); return false;
    case ReadResult::Ok: break;
  }
  return parse_obj(text, path, mesh, error);
}

/// Reads an ASCII or binary PLY mesh (vertex x y z as float/double, face vertex_indices as a
/// uchar/int list of int/uint indices).
template <typename Scalar>
bool read_ply_mesh(std::istream& in, const std::string& path, posekit::render::Mesh<Scalar>& mesh, std::string& error);

template <typename Scalar>
bool read_ply_mesh(const std::string& path, posekit::render::Mesh<Scalar>& mesh, std::string& error) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    error = path + ": cannot open";
    return false;
  }
  return read_ply_mesh(in, path, mesh, error);
}

/// As above from a stream (`path` names it in errors).
template <typename Scalar>
bool read_ply_mesh(std::istream& in, const std::string& path, posekit::render::Mesh<Scalar>& mesh, std::string& error) {
  std::string line, format;
  std::size_t vertices = 0, faces = 0;
  std::vector<std::string> vertex_types, vertex_names;
  std::string list_count_type, list_index_type, current;
  std::getline(in, line);
  if (line.rfind("ply", 0) != 0) {
    error = path + ": not a PLY file";
    return false;
  }
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream ls(line);
    std::string word;
    ls >> word;
    if (word == "format")
      ls >> format;
    else if (word == "element") {
      long long count = -1;
      ls >> current >> count;
      if (!ls || count < 0 || static_cast<unsigned long long>(count) > kMaxItems) {
        error = path + ": PLY element line '" + line + "': the count must be in [0, " + std::to_string(kMaxItems) + "]";
        return false;
      }
      const auto n = static_cast<std::size_t>(count);
      if (current == "vertex")
        vertices = n;
      else if (current == "face")
        faces = n;
    } else if (word == "property") {
      std::string type;
      ls >> type;
      if (type == "list") {
        std::string count_type, index_type, name;
        ls >> count_type >> index_type >> name;
        if (current == "face") {
          list_count_type = count_type;
          list_index_type = index_type;
        }
      } else if (current == "vertex") {
        std::string name;
        ls >> name;
        vertex_types.push_back(type);
        vertex_names.push_back(name);
      }
    } else if (word == "end_header") {
      break;
    }
  }
  if (vertices == 0 || faces == 0 || list_index_type.empty()) {
    error = path + ": PLY without vertices or faces";
    return false;
  }
  auto size_of = [](const std::string& t) -> std::size_t {
    if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
    if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
    if (t == "int" || t == "uint" || t == "float" || t == "int32" || t == "uint32" || t == "float32") return 4;
    if (t == "double" || t == "float64") return 8;
    return 0;
  };
  const bool ascii = format == "ascii", big = format == "binary_big_endian";
  if (!ascii && format != "binary_little_endian" && !big) {
    error = path + ": unknown PLY format '" + format + "'";
    return false;
  }
  // The file must hold the data its header declares, each vertex and face at its smallest (a
  // binary record; "0 " per ASCII value, "3 0 1 2" per ASCII face), so a hostile count is refused
  // before anything is read or allocated for it.
  const auto has = [&](const char* name) {
    return std::find(vertex_names.begin(), vertex_names.end(), name) != vertex_names.end();
  };
  if (!has("x") || !has("y") || !has("z")) {
    error = path + ": the PLY vertex element needs x, y and z properties";
    return false;
  }
  std::size_t vertex_bytes = ascii ? 2 * vertex_types.size() : 0, face_bytes = ascii ? 8 : 0;
  if (!ascii) {
    for (const std::string& t : vertex_types) vertex_bytes += size_of(t);
    face_bytes = size_of(list_count_type) + 3 * size_of(list_index_type);
  }
  if (vertices * vertex_bytes + faces * face_bytes > detail::bytes_left(in) + 1) {
    error = path + ": the PLY data is shorter than its header's " + std::to_string(vertices) + " vertices and " +
            std::to_string(faces) + " faces";
    return false;
  }
  auto read_binary = [&](const std::string& t, double& value) {
    unsigned char b[8];
    const std::size_t n = size_of(t);
    if (n == 0 || !in.read(reinterpret_cast<char*>(b), static_cast<std::streamsize>(n))) return false;
    if (big) std::reverse(b, b + n);
    if (t == "float" || t == "float32") {
      float f;
      std::memcpy(&f, b, 4);
      value = f;
    } else if (t == "double" || t == "float64") {
      double d;
      std::memcpy(&d, b, 8);
      value = d;
    } else if (t == "uchar" || t == "uint8")
      value = b[0];
    else if (t == "char" || t == "int8")
      value = static_cast<signed char>(b[0]);
    else if (n == 2) {
      std::uint16_t u;
      std::memcpy(&u, b, 2);
      value = (t == "short" || t == "int16") ? double(static_cast<std::int16_t>(u)) : double(u);
    } else {
      std::uint32_t u;
      std::memcpy(&u, b, 4);
      value = (t == "int" || t == "int32") ? double(static_cast<std::int32_t>(u)) : double(u);
    }
    return true;
  };
  auto read_value = [&](const std::string& t, double& value) { return ascii ? bool(in >> value) : read_binary(t, value); };
  posekit::render::Mesh<Scalar> out;
  out.vertices.reserve(detail::reserve_for(vertices));
  for (std::size_t i = 0; i < vertices; ++i) {
    double xyz[3] = {0, 0, 0};
    for (std::size_t p = 0; p < vertex_types.size(); ++p) {
      double v = 0;
      if (!read_value(vertex_types[p], v)) {
        error = path + ": truncated vertex data";
        return false;
      }
      if (vertex_names[p] == "x")
        xyz[0] = v;
      else if (vertex_names[p] == "y")
        xyz[1] = v;
      else if (vertex_names[p] == "z")
        xyz[2] = v;
    }
    out.vertices.emplace_back(Scalar(xyz[0]), Scalar(xyz[1]), Scalar(xyz[2]));
  }
  for (std::size_t f = 0; f < faces; ++f) {
    double count = 0;
    if (!read_value(list_count_type, count) || !(count >= 3 && count <= 64) || count != std::floor(count)) {
      error = path + ": bad face list (face " + std::to_string(f) + ": 3 to 64 vertices)";
      return false;
    }
    std::int32_t idx[64];
    for (int k = 0; k < int(count); ++k) {
      double v = 0;
      if (!read_value(list_index_type, v)) {
        error = path + ": truncated face data";
        return false;
      }
      if (!(v >= 0 && v < double(vertices)) || v != std::floor(v)) {
        error = path + ": face " + std::to_string(f) + " names vertex " + std::to_string(v) + " of " + std::to_string(vertices);
        return false;
      }
      idx[k] = static_cast<std::int32_t>(v);
    }
    for (int k = 1; k + 1 < int(count); ++k) out.triangles.emplace_back(idx[0], idx[k], idx[k + 1]);
  }
  return detail::adopt(std::move(out), path, mesh, error);
}

/// .obj or .ply by extension.
template <typename Scalar>
bool read_mesh(const std::string& path, posekit::render::Mesh<Scalar>& mesh, std::string& error) {
  auto ends_with = [&](const char* ext) {
    const std::size_t n = std::strlen(ext);
    return path.size() >= n && std::equal(path.end() - static_cast<std::ptrdiff_t>(n), path.end(), ext,
                                          [](char a, char b) { return std::tolower(static_cast<unsigned char>(a)) == b; });
  };
  if (ends_with(".obj")) return read_obj(path, mesh, error);
  if (ends_with(".ply")) return read_ply_mesh(path, mesh, error);
  error = path + ": unknown mesh format (expected .obj or .ply)";
  return false;
}

/// Turns a Y-up model (Blender's OBJ export) into the Z-up frame Panda3D loads it into:
/// X_zup = Rx(+90 deg) X_yup, i.e. (x, y, z) -> (x, -z, y). ViSP's render-based tracker loads
/// models through Panda3D, so its poses (e.g. visp_rbt_rgbd_sequence/init/*.json) refer to the
/// model in this frame.
template <typename Scalar>
void turn_y_up_to_z_up(posekit::render::Mesh<Scalar>& mesh) {
  for (auto& v : mesh.vertices) v = posekit::Vector3<Scalar>(v.x(), -v.z(), v.y());
}

}  // namespace posekit_examples
