#pragma once
// Point-cloud file reading for the examples (the library itself does no I/O).
//
//   PLY: format ascii / binary_little_endian / binary_big_endian; the `vertex` element's
//        x y z and, when present, nx ny nz; every other element (faces, range_grid, ...) and
//        property is skipped, including list properties.
//   PCD: DATA ascii / binary / binary_compressed (LZF via Debian's liblzf; field-major after
//        decompression); fields x y z and, when present, normal_x normal_y normal_z.
// Points with a non-finite coordinate are dropped unless keep_invalid is set (organised clouds
// keep their width x height layout then). Errors name the file and the problem. A header
// cannot ask for more than kMaxItems items per element (points), kMaxListLength values per
// PLY list or PCD COUNT, or more data than the file holds: each limit is refused with its
// value in the message, before anything is allocated for it.
#include "limits.hpp"

#include <posekit/core/types.hpp>

#include <liblzf/lzf.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

namespace posekit_examples {

template <typename Scalar>
struct PointCloudFile {
  std::vector<posekit::Vector3<Scalar>> points;
  std::vector<posekit::Vector3<Scalar>> normals;  ///< empty when the file has none
  int width = 0, height = 0;                      ///< organised layout (PCD HEIGHT > 1), if kept
  std::string format;                             ///< e.g. "ply binary_little_endian", "pcd binary_compressed"
};

namespace detail {

/// The next whitespace-separated token of `in` as a number (strtod: "nan" and "inf" too);
/// false when there is none or it is not a number.
inline bool next_number(std::istream& in, double& value) {
  std::string token;
  if (!(in >> token)) return false;
  char* end = nullptr;
  value = std::strtod(token.c_str(), &end);
  return end != token.c_str() && *end == '\0';
}

enum class Type { Int8, UInt8, Int16, UInt16, Int32, UInt32, Float32, Float64, Unknown };

inline Type ply_type(const std::string& t) {
  if (t == "char" || t == "int8") return Type::Int8;
  if (t == "uchar" || t == "uint8") return Type::UInt8;
  if (t == "short" || t == "int16") return Type::Int16;
  if (t == "ushort" || t == "uint16") return Type::UInt16;
  if (t == "int" || t == "int32") return Type::Int32;
  if (t == "uint" || t == "uint32") return Type::UInt32;
  if (t == "float" || t == "float32") return Type::Float32;
  if (t == "double" || t == "float64") return Type::Float64;
  return Type::Unknown;
}

inline std::size_t type_size(Type t) {
  switch (t) {
    case Type::Int8:
    case Type::UInt8: return 1;
    case Type::Int16:
    case Type::UInt16: return 2;
    case Type::Int32:
    case Type::UInt32:
    case Type::Float32: return 4;
    case Type::Float64: return 8;
    case Type::Unknown: return 0;
  }
  return 0;
}

inline bool host_is_little_endian() {
  const std::uint16_t one = 1;
  unsigned char byte = 0;
  std::memcpy(&byte, &one, 1);
  return byte == 1;
}

/// The T stored in the first sizeof(T) bytes at b, as double.
template <typename T>
double load_as_double(const unsigned char* b) {
  T v;
  std::memcpy(&v, b, sizeof v);
  return static_cast<double>(v);
}

/// The value of type t at p (swapping bytes when the file's endianness differs), as double.
inline double read_value(const unsigned char* p, Type t, bool swap) {
  unsigned char b[8];
  const std::size_t n = type_size(t);
  for (std::size_t i = 0; i < n; ++i) b[i] = swap ? p[n - 1 - i] : p[i];
  switch (t) {
    case Type::Int8: return load_as_double<std::int8_t>(b);
    case Type::UInt8: return load_as_double<std::uint8_t>(b);
    case Type::Int16: return load_as_double<std::int16_t>(b);
    case Type::UInt16: return load_as_double<std::uint16_t>(b);
    case Type::Int32: return load_as_double<std::int32_t>(b);
    case Type::UInt32: return load_as_double<std::uint32_t>(b);
    case Type::Float32: return load_as_double<float>(b);
    case Type::Float64: return load_as_double<double>(b);
    case Type::Unknown: break;
  }
  return std::numeric_limits<double>::quiet_NaN();
}

inline bool fail(std::string& error, const std::string& path, const std::string& what) {
  error = path + ": " + what;
  return false;
}

template <typename Scalar>
void push_point(PointCloudFile<Scalar>& out, const double xyz[3], const double nxyz[3], bool has_normals, bool keep_invalid) {
  const bool finite = std::isfinite(xyz[0]) && std::isfinite(xyz[1]) && std::isfinite(xyz[2]);
  if (!finite && !keep_invalid) return;
  out.points.emplace_back(Scalar(xyz[0]), Scalar(xyz[1]), Scalar(xyz[2]));
  if (has_normals) out.normals.emplace_back(Scalar(nxyz[0]), Scalar(nxyz[1]), Scalar(nxyz[2]));
}

struct PlyProperty {
  std::string name;
  Type type = Type::Unknown;
  bool list = false;
  Type count_type = Type::Unknown;
};
struct PlyElement {
  std::string name;
  std::size_t count = 0;
  std::vector<PlyProperty> properties;
};

inline int index_of(const std::vector<PlyProperty>& props, const char* name) {
  for (std::size_t i = 0; i < props.size(); ++i)
    if (props[i].name == name) return static_cast<int>(i);
  return -1;
}

template <typename Scalar>
bool read_ply(std::istream& in, const std::string& path, PointCloudFile<Scalar>& out, std::string& error) {
  std::string line, format;
  std::vector<PlyElement> elements;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream ls(line);
    std::string key;
    ls >> key;
    if (key == "format") {
      ls >> format;
    } else if (key == "element") {
      PlyElement e;
      long long count = -1;
      ls >> e.name >> count;
      if (!ls || count < 0) return fail(error, path, "bad PLY element line '" + line + "'");
      if (static_cast<unsigned long long>(count) > kMaxItems)
        return fail(error, path,
                    "PLY element '" + e.name + "' declares " + std::to_string(count) + " items, above the limit of " +
                        std::to_string(kMaxItems));
      e.count = static_cast<std::size_t>(count);
      elements.push_back(e);
    } else if (key == "property") {
      if (elements.empty()) return fail(error, path, "PLY property before any element");
      PlyProperty p;
      std::string t;
      ls >> t;
      if (t == "list") {
        std::string ct, it;
        ls >> ct >> it >> p.name;
        p.list = true;
        p.count_type = ply_type(ct);
        p.type = ply_type(it);
      } else {
        ls >> p.name;
        p.type = ply_type(t);
      }
      if (p.type == Type::Unknown || (p.list && p.count_type == Type::Unknown))
        return fail(error, path, "unknown PLY property type in '" + line + "'");
      elements.back().properties.push_back(p);
    } else if (key == "end_header") {
      break;
    }
  }
  if (line.rfind("end_header", 0) != 0) return fail(error, path, "PLY header has no end_header");
  if (format != "ascii" && format != "binary_little_endian" && format != "binary_big_endian")
    return fail(error, path, "unsupported PLY format '" + format + "'");
  out.format = "ply " + format;
  const bool binary = format != "ascii";
  const bool swap = binary && ((format == "binary_little_endian") != host_is_little_endian());

  bool seen_vertex = false;
  for (const PlyElement& e : elements) {
    const bool is_vertex = e.name == "vertex";
    const int ix = index_of(e.properties, "x"), iy = index_of(e.properties, "y"), iz = index_of(e.properties, "z");
    const int inx = index_of(e.properties, "nx"), iny = index_of(e.properties, "ny"), inz = index_of(e.properties, "nz");
    if (is_vertex) {
      seen_vertex = true;
      if (ix < 0 || iy < 0 || iz < 0) return fail(error, path, "PLY vertex element lacks x, y or z");
      out.points.reserve(reserve_for(e.count));
    }
    const bool has_normals = is_vertex && inx >= 0 && iny >= 0 && inz >= 0;
    if (binary && e.properties.empty()) continue;  // its items hold no bytes
    std::vector<double> values(e.properties.size());
    for (std::size_t k = 0; k < e.count; ++k) {
      if (!binary) {
        if (!std::getline(in, line)) return fail(error, path, "PLY ends inside element '" + e.name + "'");
        if (!is_vertex) continue;  // one line per item: skipped whole
        std::istringstream ls(line);
        for (std::size_t p = 0; p < e.properties.size(); ++p) {
          if (e.properties[p].list) {
            double n = 0;
            if (!next_number(ls, n) || !(n >= 0 && n <= double(kMaxListLength)))
              return fail(error, path, "bad PLY list length in vertex line " + std::to_string(k));
            double dummy;
            for (std::size_t j = 0; j < std::size_t(n); ++j)
              if (!next_number(ls, dummy)) return fail(error, path, "bad PLY vertex line " + std::to_string(k));
          } else if (!next_number(ls, values[p])) {  // "nan" is a number: the point is dropped below
            return fail(error, path, "bad PLY vertex line " + std::to_string(k));
          }
        }
      } else {
        for (std::size_t p = 0; p < e.properties.size(); ++p) {
          const PlyProperty& prop = e.properties[p];
          unsigned char buf[8];
          if (prop.list) {
            if (!in.read(reinterpret_cast<char*>(buf), std::streamsize(type_size(prop.count_type))))
              return fail(error, path, "PLY ends inside element '" + e.name + "'");
            const double n = read_value(buf, prop.count_type, swap);
            if (!(n >= 0)) return fail(error, path, "negative PLY list length");
            if (n > double(kMaxListLength))
              return fail(error, path,
                          "a PLY list of " + std::to_string(n) + " values, above the limit of " + std::to_string(kMaxListLength));
            in.seekg(std::streamoff(double(type_size(prop.type)) * n), std::ios::cur);
          } else {
            if (!in.read(reinterpret_cast<char*>(buf), std::streamsize(type_size(prop.type))))
              return fail(error, path, "PLY ends inside element '" + e.name + "'");
            values[p] = read_value(buf, prop.type, swap);
          }
        }
        if (!in) return fail(error, path, "PLY ends inside element '" + e.name + "'");
      }
      if (is_vertex) {
        const double xyz[3] = {values[std::size_t(ix)], values[std::size_t(iy)], values[std::size_t(iz)]};
        double n[3] = {0, 0, 0};
        if (has_normals) {
          n[0] = values[std::size_t(inx)];
          n[1] = values[std::size_t(iny)];
          n[2] = values[std::size_t(inz)];
        }
        push_point(out, xyz, n, has_normals, false);
      }
    }
    if (is_vertex) break;  // nothing after the vertices is needed
  }
  if (!seen_vertex) return fail(error, path, "PLY file has no vertex element");
  return true;
}

inline Type pcd_type(char t, std::size_t size) {
  if (t == 'F') return size == 4 ? Type::Float32 : size == 8 ? Type::Float64 : Type::Unknown;
  if (t == 'I') return size == 1 ? Type::Int8 : size == 2 ? Type::Int16 : size == 4 ? Type::Int32 : Type::Unknown;
  if (t == 'U') return size == 1 ? Type::UInt8 : size == 2 ? Type::UInt16 : size == 4 ? Type::UInt32 : Type::Unknown;
  return Type::Unknown;
}

template <typename Scalar>
bool read_pcd(std::istream& in, const std::string& path, PointCloudFile<Scalar>& out, std::string& error, bool keep_invalid) {
  std::vector<std::string> fields;
  std::vector<std::size_t> sizes, counts;
  std::vector<char> types;
  // SIZE and COUNT entries as signed numbers, so "-1" is refused rather than read as 2^64 - 1.
  const auto read_sizes = [&](std::istringstream& ls, std::vector<std::size_t>& to, long long lo, long long hi) {
    for (long long v; ls >> v;) {
      if (v < lo || v > hi) return false;
      to.push_back(static_cast<std::size_t>(v));
    }
    return ls.eof();
  };
  long long width = -1, height = 1, points = -1;
  std::string data, line;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    std::string key;
    ls >> key;
    if (key == "FIELDS") {
      for (std::string f; ls >> f;) fields.push_back(f);
    } else if (key == "SIZE") {
      if (!read_sizes(ls, sizes, 1, 8)) return fail(error, path, "PCD SIZE '" + line + "': each must be in [1, 8] bytes");
    } else if (key == "TYPE") {
      for (char v; ls >> v;) types.push_back(v);
    } else if (key == "COUNT") {
      if (!read_sizes(ls, counts, 1, static_cast<long long>(kMaxListLength)))
        return fail(error, path, "PCD COUNT '" + line + "': each must be in [1, " + std::to_string(kMaxListLength) + "]");
    } else if (key == "WIDTH") {
      ls >> width;
    } else if (key == "HEIGHT") {
      ls >> height;
    } else if (key == "POINTS") {
      ls >> points;
    } else if (key == "DATA") {
      ls >> data;
      break;
    }
  }
  if (data.empty()) return fail(error, path, "PCD header has no DATA line");
  if (fields.empty() || sizes.size() != fields.size() || types.size() != fields.size())
    return fail(error, path, "PCD FIELDS, SIZE and TYPE do not match");
  if (fields.size() > 1024)
    return fail(error, path, "PCD has " + std::to_string(fields.size()) + " fields, above the limit of 1024");
  if (counts.empty()) counts.assign(fields.size(), 1);
  if (counts.size() != fields.size()) return fail(error, path, "PCD COUNT does not match FIELDS");
  if (width < 0 || height < 1) return fail(error, path, "PCD WIDTH / HEIGHT missing or invalid");
  const long long max_items = static_cast<long long>(kMaxItems);
  if (width > max_items || height > max_items || width * height > max_items || points > max_items)
    return fail(error, path, "PCD WIDTH x HEIGHT (or POINTS) above the limit of " + std::to_string(kMaxItems) + " points");
  if (points < 0) points = width * height;
  if (points != width * height) return fail(error, path, "PCD POINTS differs from WIDTH * HEIGHT");
  const std::size_t n = static_cast<std::size_t>(points);

  std::vector<Type> tp(fields.size());
  std::vector<std::size_t> offset(fields.size());
  std::size_t record = 0;
  for (std::size_t f = 0; f < fields.size(); ++f) {
    tp[f] = pcd_type(types[f], sizes[f]);
    if (tp[f] == Type::Unknown) return fail(error, path, "unsupported PCD field type for '" + fields[f] + "'");
    offset[f] = record;
    record += sizes[f] * counts[f];
  }
  auto field = [&](const char* name) {
    for (std::size_t f = 0; f < fields.size(); ++f)
      if (fields[f] == name) return static_cast<int>(f);
    return -1;
  };
  const int fx = field("x"), fy = field("y"), fz = field("z");
  const int fnx = field("normal_x"), fny = field("normal_y"), fnz = field("normal_z");
  if (fx < 0 || fy < 0 || fz < 0) return fail(error, path, "PCD has no x, y or z field");
  const bool has_normals = fnx >= 0 && fny >= 0 && fnz >= 0;
  out.format = "pcd " + data;
  out.points.reserve(reserve_for(n));

  // The value of field f (first of its COUNT) of point i, for the three layouts.
  std::vector<unsigned char> bytes;
  bool field_major = false;
  if (data == "ascii") {
    for (std::size_t i = 0; i < n; ++i) {
      if (!std::getline(in, line)) return fail(error, path, "PCD ascii data ends after " + std::to_string(i) + " points");
      std::istringstream ls(line);
      std::vector<double> v(fields.size());
      for (std::size_t f = 0; f < fields.size(); ++f) {
        std::string token;
        for (std::size_t c = 0; c < counts[f]; ++c) {
          ls >> token;
          if (c == 0)
            v[f] = (token == "nan" || token == "NaN") ? std::numeric_limits<double>::quiet_NaN()
                                                      : std::strtod(token.c_str(), nullptr);
        }
      }
      if (!ls) return fail(error, path, "bad PCD ascii line for point " + std::to_string(i));
      const double xyz[3] = {v[std::size_t(fx)], v[std::size_t(fy)], v[std::size_t(fz)]};
      const double nn[3] = {has_normals ? v[std::size_t(fnx)] : 0, has_normals ? v[std::size_t(fny)] : 0,
                            has_normals ? v[std::size_t(fnz)] : 0};
      push_point(out, xyz, nn, has_normals, keep_invalid);
    }
  } else if (data == "binary") {
    if (n * record > bytes_left(in)) return fail(error, path, "PCD binary data is shorter than POINTS * record size");
    // Read in pieces of at most 16 MiB, so a stream that cannot seek costs only what it holds.
    for (std::size_t want = n * record; bytes.size() < want;) {
      const std::size_t at = bytes.size(), piece = std::min<std::size_t>(want - at, std::size_t(1) << 24);
      bytes.resize(at + piece);
      if (!in.read(reinterpret_cast<char*>(bytes.data() + at), std::streamsize(piece)))
        return fail(error, path, "PCD binary data is shorter than POINTS * record size");
    }
  } else if (data == "binary_compressed") {
    std::uint32_t sizes_le[2];
    if (!in.read(reinterpret_cast<char*>(sizes_le), 8)) return fail(error, path, "PCD binary_compressed header is truncated");
    const std::uint32_t compressed = sizes_le[0], uncompressed = sizes_le[1];
    if (uncompressed != n * record) return fail(error, path, "PCD binary_compressed size differs from POINTS * record size");
    if (compressed > bytes_left(in)) return fail(error, path, "PCD binary_compressed data is truncated");
    // (liblzf reads its first byte even for an empty input.)
    if (uncompressed > 0 && compressed == 0) return fail(error, path, "PCD binary_compressed data is empty");
    // LZF expands a byte to at most a few hundred: a larger claim is a corrupt header.
    if (std::size_t(uncompressed) > 512 * std::size_t(compressed) + 512)
      return fail(error, path, "PCD binary_compressed sizes are inconsistent (corrupt header)");
    std::vector<unsigned char> packed(compressed);
    if (!in.read(reinterpret_cast<char*>(packed.data()), std::streamsize(compressed)))
      return fail(error, path, "PCD binary_compressed data is truncated");
    bytes.resize(uncompressed);
    if (uncompressed > 0 && lzf_decompress(packed.data(), compressed, bytes.data(), uncompressed) != uncompressed)
      return fail(error, path, "PCD LZF decompression failed (corrupt data)");
    field_major = true;
  } else {
    return fail(error, path, "unsupported PCD DATA '" + data + "'");
  }
  if (data != "ascii") {
    const bool swap = !host_is_little_endian();  // PCD binary data is little-endian
    auto value = [&](std::size_t i, int f) {
      const std::size_t fi = std::size_t(f);
      const std::size_t at = field_major ? offset[fi] * n + i * sizes[fi] * counts[fi] : i * record + offset[fi];
      return read_value(bytes.data() + at, tp[fi], swap);
    };
    for (std::size_t i = 0; i < n; ++i) {
      const double xyz[3] = {value(i, fx), value(i, fy), value(i, fz)};
      double nn[3] = {0, 0, 0};
      if (has_normals) {
        nn[0] = value(i, fnx);
        nn[1] = value(i, fny);
        nn[2] = value(i, fnz);
      }
      push_point(out, xyz, nn, has_normals, keep_invalid);
    }
  }
  if (keep_invalid && height > 1) {
    out.width = int(width);
    out.height = int(height);
  }
  return true;
}

}  // namespace detail

/// Reads a .ply or .pcd file (by extension). False with `error` naming the file and the problem.
template <typename Scalar>
bool read_point_cloud(const std::string& path, PointCloudFile<Scalar>& out, std::string& error, bool keep_invalid = false) {
  out = PointCloudFile<Scalar>{};
  std::ifstream in(path, std::ios::binary);
  if (!in) return detail::fail(error, path, "cannot open the file (missing or unreadable)");
  const auto dot = path.find_last_of('.');
  std::string ext = dot == std::string::npos ? "" : path.substr(dot + 1);
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  bool ok = false;
  if (ext == "ply") {
    std::string magic;
    std::getline(in, magic);
    if (magic.rfind("ply", 0) != 0) return detail::fail(error, path, "not a PLY file (no 'ply' magic line)");
    ok = detail::read_ply(in, path, out, error);
  } else if (ext == "pcd") {
    ok = detail::read_pcd(in, path, out, error, keep_invalid);
  } else {
    return detail::fail(error, path, "unknown point-cloud extension (expected .ply or .pcd)");
  }
  if (!ok) return false;
  if (out.points.empty()) return detail::fail(error, path, "the file holds no finite point");
  return true;
}

/// Writes a cloud as PLY (for tests of the reader): ascii, binary_little_endian or binary_big_endian.
template <typename Scalar>
bool write_ply(const std::string& path, const std::vector<posekit::Vector3<Scalar>>& points, const std::string& format,
               bool with_face_element = false) {
  std::ofstream out(path, std::ios::binary);
  if (!out) return false;
  out << "ply\nformat " << format << " 1.0\ncomment written by posekit examples\nelement vertex " << points.size()
      << "\nproperty float x\nproperty float y\nproperty float z\nproperty uchar intensity\n";
  if (with_face_element) out << "element face 1\nproperty list uchar int vertex_indices\n";
  out << "end_header\n";
  const bool swap = (format == "binary_big_endian") == detail::host_is_little_endian();
  auto put = [&](const void* p, std::size_t n) {
    unsigned char b[8];
    std::memcpy(b, p, n);
    if (swap) std::reverse(b, b + n);
    out.write(reinterpret_cast<const char*>(b), std::streamsize(n));
  };
  for (const auto& p : points) {
    if (format == "ascii") {
      out << float(p.x()) << ' ' << float(p.y()) << ' ' << float(p.z()) << " 7\n";
    } else {
      for (int k = 0; k < 3; ++k) {
        const float v = float(p(k));
        put(&v, 4);
      }
      const unsigned char intensity = 7;
      put(&intensity, 1);
    }
  }
  if (with_face_element) {
    if (format == "ascii") {
      out << "3 0 1 2\n";
    } else {
      const unsigned char three = 3;
      put(&three, 1);
      for (std::int32_t k = 0; k < 3; ++k) put(&k, 4);
    }
  }
  return bool(out);
}

}  // namespace posekit_examples
