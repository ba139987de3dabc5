// The inputs the fuzz targets (fuzz/, docs/fuzz.md) found, kept as regression cases of the
// examples' readers: each is refused with a message naming the file and the problem, the
// output left unchanged; and the readers' ordinary inputs still read.
#include "../examples/io/mesh_io.hpp"
#include "../examples/io/point_cloud_io.hpp"
#include "../examples/io/keyframes_io.hpp"
#include "../examples/io/rgbd_io.hpp"

#include <stb/stb_image_write.h>

#include <catch2/catch.hpp>

#include <cstdint>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace {

std::string temp_file(const std::string& name, const std::string& bytes) {
  const std::string path = "/tmp/posekit_hostile_" + name;
  std::ofstream out(path, std::ios::binary);
  out << bytes;
  return path;
}

/// The bytes of base64 text (the form libFuzzer prints its inputs in).
std::string base64(const std::string& text) {
  const std::string table = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  unsigned value = 0;
  int bits = 0;
  for (const char c : text) {
    const std::size_t k = table.find(c);
    if (k == std::string::npos) continue;  // '=' padding
    value = (value << 6) | unsigned(k);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out.push_back(char((value >> bits) & 0xFF));
    }
  }
  return out;
}

const unsigned char* bytes_of(const std::string& s) { return reinterpret_cast<const unsigned char*>(s.data()); }

/// A 4 x 4 colour JPEG written by stb_image_write.
std::string small_jpeg() {
  std::vector<unsigned char> pixels(4 * 4 * 3);
  for (std::size_t i = 0; i < pixels.size(); ++i) pixels[i] = static_cast<unsigned char>(i * 37);
  std::string jpeg;
  stbi_write_jpg_to_func(
      [](void* context, void* data, int size) {
        static_cast<std::string*>(context)->append(static_cast<char*>(data), std::size_t(size));
      },
      &jpeg, 4, 4, 3, pixels.data(), 90);
  return jpeg;
}

}  // namespace

TEST_CASE("Fuzz regressions: hostile images are refused before or by libpng / libjpeg, bounded in size", "[io]") {
  using namespace posekit_examples;
  posekit::Image<std::uint8_t> grey;
  posekit::Image<float> depth;
  std::vector<unsigned char> rgb;
  int width = 0, height = 0;
  std::string error;
  grey.resize(2, 1);  // a sentinel size: a refused file leaves the image as it was

  // Ordinary files decode: an 8-bit PGM as depth (raw * scale), a JPEG as colour and grey.
  const std::string pgm = std::string("P5\n2 1\n255\n") + std::string("\xFA\x00", 2);
  REQUIRE(decode_depth(bytes_of(pgm), pgm.size(), "d.pgm", 0.001f, depth, error));
  CHECK(depth.width() == 2);
  CHECK(depth(0, 0) == Approx(0.25f));
  CHECK(depth(1, 0) == 0.0f);
  // A 16-bit PGM is big-endian (stb_image 2.27, used before, read 1000 as 59395).
  const std::string pgm16 = std::string("P5\n2 1\n65535\n") + std::string("\x03\xE8\x00\x00", 4);
  REQUIRE(decode_depth(bytes_of(pgm16), pgm16.size(), "d16.pgm", 0.001f, depth, error));
  CHECK(depth(0, 0) == Approx(1.0f));
  const std::string jpeg = small_jpeg();
  REQUIRE(decode_rgb(bytes_of(jpeg), jpeg.size(), "c.jpg", rgb, width, height, error));
  CHECK((width == 4 && height == 4 && rgb.size() == 48));

  // A 16-bit PPM read as one channel: stb_image 2.27 converted its channels as 8-bit data and
  // returned a buffer half the size it reported (a heap-buffer-overflow in decode_depth).
  const std::string ppm16 = base64("OVA2MSAKMjI1NQoyMjU1CgABAAH3AwQF").substr(1);  // minus the decoder byte
  CHECK_FALSE(decode_depth(bytes_of(ppm16), ppm16.size(), "d.ppm", 0.001f, depth, error));
  CHECK(error.find("d.ppm") != std::string::npos);
  CHECK(depth.width() == 2);
  // A JPEG Huffman table of 513 codes in a 3-byte segment (stb_image wrote past its 257-byte
  // array; libjpeg refuses it).
  const std::string dht =
      base64(
          "Af/Y/+AAEEpGSUYAARgVAQAAAQABAAD/2wCEABALDA4CnBAODQ4SERATGCgaGBYWGDEjJR0oOjM9PDkzODdASFxOQERXRTc4UG1R"
          "V19iZ2hnPk1xeXBkeFxlZ2MBERISGBUYLxoaL2NCOEJjAf/Y/+AAEEpGSQCJAP8QSkZJRgABQEhcTkBEV0U3OFBtUVdfYmdoZz5N"
          "cXlwZHhcZWdjARISERgVGC8aGi9jQjhCY2NjY2NjY2NjY2MBAGKQBNuvdGNjY2NjY2MAEQgABAAEAwEiAAIRAQMRAfoB/8QAAwEF"
          "AQEBAQAAAAAAAAAAp6ipqgH/2P/gABBKRv9Ux5kRye8QDuLjXeXm5+jp6vLz9PX29/jAP/RSVaro9mv6bOa7Z//Z")
          .substr(1);
  CHECK_FALSE(decode_grey(bytes_of(dht), dht.size(), "f.jpg", grey, error));
  CHECK(error.find("f.jpg: cannot read the frame (") != std::string::npos);
  CHECK(grey.width() == 2);
  // A PPM width of ten digits (an int overflow inside stb_image), and a 22-byte PPM declaring
  // 2251 x 22522 pixels (over a second of converting unread memory).
  const std::string digits = base64("OVA2IAoyMjIyNTUyMjU1CgABAAH3AwoAAQAB9wMEBQ==").substr(1);
  CHECK_FALSE(decode_grey(bytes_of(digits), digits.size(), "f.ppm", grey, error));
  CHECK(error.find("bad PGM/PPM header") != std::string::npos);
  const std::string short_ppm = base64("OVA2IAoyMjUxCjIyNTIyIf//////BAU=").substr(1);
  CHECK_FALSE(decode_grey(bytes_of(short_ppm), short_ppm.size(), "f.ppm", grey, error));
  INFO(error);
  CHECK(error.find("bad PGM/PPM header") != std::string::npos);  // it has no maximum value either
  const std::string short_header = "P6\n2251 22522\n255\n" + std::string(4, '\x10');
  CHECK_FALSE(decode_grey(bytes_of(short_header), short_header.size(), "g.ppm", grey, error));
  CHECK(error == "g.ppm: the frame is truncated (2251 x 22522 pixels need 152091066 bytes, the file holds 4)");
  // The JPEG above declaring 8000 x 8000 pixels (stb would decode 64 M pixels of zeros).
  std::string large = jpeg;
  const std::size_t sof = large.find("\xFF\xC0");
  REQUIRE(sof != std::string::npos);
  large[sof + 5] = large[sof + 7] = char(8000 >> 8);
  large[sof + 6] = large[sof + 8] = char(8000 & 0xFF);
  CHECK_FALSE(decode_grey(bytes_of(large), large.size(), "f.jpg", grey, error));
  CHECK(error.find("is truncated (8000 x 8000 pixels") != std::string::npos);
  // A PNG whose IDAT chunk declares more than its 77-byte file holds (stb_image allocated 2 GiB).
  const std::string idat = base64(
                               "AIlQTkcNChoKAAAADUlIRFIAAAADAABAAhAAAAAA6I/"
                               "lhQAAABJJREFUeJxjYIR+AgAf7wWFAAAAEklEQVR4nGNYAERJREFUeJxjYIR+AgBJRU5EXa5CYII=")
                               .substr(1);
  CHECK_FALSE(decode_grey(bytes_of(idat), idat.size(), "f.png", grey, error));
  CHECK(error.find("f.png: cannot read the frame (") != std::string::npos);
  // More pixels than a frame may hold, another format, an empty file.
  const std::string huge = "P5\n10000 10000\n255\n";
  CHECK_FALSE(decode_grey(bytes_of(huge), huge.size(), "f.pgm", grey, error));
  CHECK(error.find("10000 x 10000 pixels; a frame holds 1 to 67108864") != std::string::npos);
  const std::string gif = "GIF89a\x01\x00\x01\x00";
  CHECK_FALSE(decode_grey(bytes_of(gif), gif.size(), "f.gif", grey, error));
  CHECK(error.find("not a PNG, JPEG or binary PGM/PPM") != std::string::npos);
  const std::string empty = temp_file("empty.png", "");
  CHECK_FALSE(read_grey(empty, grey, error));
  CHECK(error == empty + ": the frame is an empty file");
  CHECK_FALSE(read_grey("/tmp/posekit_hostile_absent.png", grey, error));
  CHECK(error == "/tmp/posekit_hostile_absent.png: cannot open the frame");
  CHECK(grey.width() == 2);
  std::remove(empty.c_str());
}

TEST_CASE("Fuzz regressions: a PLY mesh must hold what its header declares", "[io]") {
  posekit::render::Mesh<float> mesh;
  std::string error;
  // fuzz_ply_mesh's long run (a timeout): a vertex element with no properties and 77 777 741
  // vertices, each read from no bytes into 930 MB of vertices.
  std::istringstream no_xyz(
      "ply\nformat binary_little_endian 1.0\nelement vertex 77777741\nelement face 2\n"
      "property list uchar int vertex_indices\nend_header\n0123456789");
  CHECK_FALSE(posekit_examples::read_ply_mesh(no_xyz, "m.ply", mesh, error));
  CHECK(error == "m.ply: the PLY vertex element needs x, y and z properties");
  std::istringstream short_data(
      "ply\nformat ascii 1.0\nelement vertex 77777741\nproperty float x\nproperty float y\n"
      "property float z\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n");
  CHECK_FALSE(posekit_examples::read_ply_mesh(short_data, "m.ply", mesh, error));
  CHECK(error == "m.ply: the PLY data is shorter than its header's 77777741 vertices and 2 faces");
  std::istringstream fine(
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2");
  REQUIRE(posekit_examples::read_ply_mesh(fine, "m.ply", mesh, error));
  CHECK(mesh.triangles.size() == 1);
}

TEST_CASE("Fuzz regressions: OBJ lines posekit does not read never reach tinyobjloader", "[io]") {
  using posekit_examples::parse_obj;
  posekit::render::Mesh<float> mesh;
  std::string error;
  // A skin-weight line whose joint id is 1.2e21: tinyobjloader converted it to int (UB).
  const std::string obj =
      "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvw 3 1.2e21 0.5\nvp 0.1 0.2\nl 1 2\nmtllib none.mtl\nf 1 2 3 4\nf -1 -2 -3\n";
  REQUIRE(parse_obj(obj, "m.obj", mesh, error));
  CHECK(mesh.vertices.size() == 4);
  CHECK(mesh.triangles.size() == 3);  // the quad in two, the relative-index triangle
  CHECK(posekit_examples::detail::obj_geometry_lines(obj).find("vw") == std::string::npos);
  CHECK_FALSE(parse_obj("v 0 0 0\nf 1 2 3\n", "bad.obj", mesh, error));
  CHECK(error.find("bad.obj") != std::string::npos);
  CHECK(mesh.vertices.size() == 4);
}

TEST_CASE("Fuzz regressions: TUM lists and frame patterns", "[io]") {
  using namespace posekit_examples;
  TumList depth, rgb;
  std::string error;
  std::istringstream d("# depth\n1.00 depth/1.png\n2.00 depth/2.png\r\n");
  std::istringstream c("# rgb\n0.98 rgb/a.png\n1.40 rgb/b.png\n2.10 rgb/c.png\n");
  REQUIRE(parse_tum_list(d, "depth.txt", "tum", depth, error));
  REQUIRE(parse_tum_list(c, "rgb.txt", "tum", rgb, error));
  const std::vector<TumFrame> frames = associate_tum(depth, rgb);
  REQUIRE(frames.size() == 2);
  CHECK(frames[0].rgb == "tum/rgb/a.png");
  CHECK(frames[1].rgb == "tum/rgb/c.png");
  CHECK(frames[1].depth == "tum/depth/2.png");
  std::istringstream backwards("2.0 a.png\n1.0 b.png\n"), bad("1.0\n"), extra("1.0 a.png b.png\n"), none("# only\n\n");
  CHECK_FALSE(parse_tum_list(backwards, "rgb.txt", "", rgb, error));
  CHECK(error == "rgb.txt:2: the timestamps go back in time");
  CHECK_FALSE(parse_tum_list(bad, "rgb.txt", "", rgb, error));
  CHECK(error == "rgb.txt:1: expected \"timestamp path\"");
  CHECK_FALSE(parse_tum_list(extra, "rgb.txt", "", rgb, error));
  CHECK_FALSE(parse_tum_list(none, "rgb.txt", "", rgb, error));
  CHECK(error == "rgb.txt: no frames listed");
  CHECK(rgb.size() == 3);  // unchanged by the refusals

  CHECK(valid_pattern("frames/frame_%04d.png"));
  CHECK(format_frame("f_%03d.png", 7) == "f_007.png");
  CHECK(format_frame("%999d", 1).size() == 999);
  CHECK_FALSE(valid_pattern("f_%9999d.png"));  // a width of 4 digits
  CHECK_FALSE(valid_pattern("f_%s.png"));
  CHECK_FALSE(valid_pattern("f_%d_%d.png"));
  CHECK_FALSE(valid_pattern("f.png"));
}

TEST_CASE("Fuzz regressions: a PCD binary_compressed block of 0 bytes for 12 is refused", "[io]") {
  posekit_examples::PointCloudFile<float> cloud;
  std::string error;
  // fuzz_pcd in CI: liblzf read the first byte of the empty block (a SEGV).
  std::string pcd =
      "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA binary_compressed\n";
  pcd += std::string("\x00\x00\x00\x00\x0C\x00\x00\x00", 8);
  const std::string path = temp_file("empty_lzf.pcd", pcd);
  CHECK_FALSE(posekit_examples::read_point_cloud(path, cloud, error));
  CHECK(error == path + ": PCD binary_compressed data is empty");
  std::remove(path.c_str());
}

TEST_CASE("Fuzz regressions: a PCD whose DATA line ends the file is not read as 1.2 GB of binary data", "[io]") {
  posekit_examples::PointCloudFile<float> cloud;
  std::string error;
  // fuzz_pcd's long run (a timeout): with no newline after DATA the stream was at its end, the
  // size check could not seek and passed, and 1.2 GB were allocated and cleared.
  const std::string pcd =
      base64(
          "AFZFNwpGSUVMRFMgeCB5IHoKU0laRSA0IDggOApUWVBFIEYgRiBGCkNPVU5UIDEgMSA5MQpXSfcjSQF6WgVXSQpXSURUSCAxNjY2"
          "NjY3KP7//9EzMzMzMUEKREFUQSBiaW5hcnkgNCA0IDQgNCAxVQ==")
          .substr(1);
  const std::string path = temp_file("data_at_end.pcd", pcd);
  CHECK_FALSE(posekit_examples::read_point_cloud(path, cloud, error));
  CHECK(error == path + ": PCD binary data is shorter than POINTS * record size");
  // The cause: at the stream's end the bytes left are 0, not "cannot tell".
  std::ifstream in(path, std::ios::binary);
  std::string line;
  while (std::getline(in, line)) {
  }
  CHECK(posekit_examples::detail::bytes_left(in) == 0);
  std::remove(path.c_str());
}

TEST_CASE("keyframe files: written and read back the same, every malformed line refused naming the line", "[io][keyframes]") {
  using posekit_examples::KeyframeRecord;
  const std::string hex(64, 'a');
  const std::string good = "posekit-keyframes 1\nkeyframes 1\nkeyframe 0.01 -0.02 0.5 0 0 0 1 2\n0.01 0.02 -0.03 " + hex +
                           "\n-0.01 0 0.02 " + std::string(64, '0') + "\n";
  std::vector<KeyframeRecord> records;
  std::string error;
  REQUIRE(posekit_examples::parse_keyframes(good, "good", records, error));
  REQUIRE(records.size() == 1);
  CHECK(records[0].points.size() == 2);
  CHECK(records[0].descriptors[0].bits[5] == 0xaa);
  CHECK(records[0].T_camera_object.translation().z() == Approx(0.5));

  // Through a detector and a file: the same keyframe back.
  posekit::camera::Pinhole<float> camera(600, 600, 320, 240, 640, 480);
  posekit::pose::KeyframeOptions<float> options;
  options.min_keyframe_points = 2;
  posekit::pose::KeyframeDetector<posekit::camera::Pinhole<float>, posekit_examples::OrbDescriptor> detector(camera, options);
  std::vector<posekit::Vector3<float>> points(records[0].points.begin(), records[0].points.end());
  REQUIRE(
      detector.add_keyframe_points(records[0].T_camera_object.cast<float>(), points.data(), records[0].descriptors.data(), 2));
  const std::string path = "posekit_keyframes_roundtrip.txt";
  REQUIRE(posekit_examples::write_keyframes(path, detector, error));
  std::vector<KeyframeRecord> again;
  REQUIRE(posekit_examples::read_keyframes(path, again, error));
  REQUIRE(again.size() == 1);
  CHECK((again[0].T_camera_object.matrix() - records[0].T_camera_object.matrix()).norm() < 1e-6);
  CHECK((again[0].points[1] - records[0].points[1]).norm() < 1e-6f);
  CHECK(again[0].descriptors[0].bits == records[0].descriptors[0].bits);
  std::remove(path.c_str());

  const std::vector<std::pair<std::string, std::string>> bad = {
      {"", ":1: not a posekit keyframe file"},
      {"posekit-keyframes 2\n", ":1: not a posekit keyframe file"},
      {"posekit-keyframes 1\nkeyframes 0\n", ":2: expected \"keyframes K\""},
      {"posekit-keyframes 1\nkeyframes 65\n", ":2: expected \"keyframes K\""},
      {"posekit-keyframes 1\nkeyframes 1e300\n", ":2: expected \"keyframes K\""},
      {"posekit-keyframes 1\nkeyframes 1\nkeyframe 0 0 1 0 0 0 2 1\n", ":3: expected \"keyframe"},       // not unit
      {"posekit-keyframes 1\nkeyframes 1\nkeyframe 0 0 nan 0 0 0 1 1\n", ":3: expected \"keyframe"},     // non-finite
      {"posekit-keyframes 1\nkeyframes 1\nkeyframe 0 0 1 0 0 0 1 100001\n", ":3: expected \"keyframe"},  // too many
      {"posekit-keyframes 1\nkeyframes 1\nkeyframe 0 0 1 0 0 0 1 1.5\n", ":3: expected \"keyframe"},
      {"posekit-keyframes 1\nkeyframes 1\nkeyframe 0 0 1 0 0 0 1 2\n0 0 0 " + hex + "\n", ":5: expected \"x y z HEX\""},  // short
      {"posekit-keyframes 1\nkeyframes 1\nkeyframe 0 0 1 0 0 0 1 1\n0 0 0 " + hex.substr(2) + "\n", ":4: expected"},
      {"posekit-keyframes 1\nkeyframes 1\nkeyframe 0 0 1 0 0 0 1 1\n0 0 0 " + std::string(64, 'g') + "\n", ":4: expected"},
      {"posekit-keyframes 1\nkeyframes 1\nkeyframe 0 0 1 0 0 0 1 1\n0 inf 0 " + hex + "\n", ":4: expected"},
      {good + "keyframe 0 0 1 0 0 0 1 1\n", ":6: text after the last keyframe"},
  };
  for (const auto& [text, message] : bad) {
    INFO(text);
    std::vector<KeyframeRecord> out = records;
    CHECK_FALSE(posekit_examples::parse_keyframes(text, "kf.txt", out, error));
    CHECK(error.find("kf.txt" + message) == 0);
    CHECK(out.size() == records.size());  // unchanged
  }
  CHECK_FALSE(posekit_examples::read_keyframes("no_such_keyframes.txt", records, error));
  CHECK(error == "no_such_keyframes.txt: cannot open the keyframe file");
}
