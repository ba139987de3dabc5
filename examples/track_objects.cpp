// track_objects: several CAD models tracked at once through a recorded depth sequence by
// posekit's particle filters (filter/multi_object.hpp): one ParticleTracker with the depth
// likelihood per object, the heaviest particles refined by one shared depth tracker's ICP, so
// each frame is prepared once for all the objects.
//
//   track_objects --depth dir/depth_image_%04d.png --depth-scale 0.001
//       --intrinsics "607.18 607.23 321.39 241.92" --model-z-up --first 0 --last 98
//       --model cube.obj --init init/cube.json --poses cube.txt
//       --model dragon.obj --init init/dragon.json --poses dragon.txt
//       [--particles 600 --recursions 3 --refine 5] [--csv frames.csv]
//       [--color dir/color_image_%04d.jpg --overlay DIR --every K] [--blank-frames 45-54]
//
// --model, --init and --poses are given once per object, in the same order. --poses writes
// "frame tx ty tz qx qy qz qw" (cMo: object to camera, metres) per frame; a Lost frame repeats
// the last pose that was not. --csv writes one row per frame and object: frame, object (its
// index), ms (the whole frame, all objects), state, then the filter's columns (ess, evidence,
// confidence, filter_state, filter_reason, refined: io/particle_csv.hpp). --overlay draws each object's visible edges at its
// pose (green Tracking, yellow Uncertain, red Lost) and its particles' origins (orange) over
// the colour frame (registered to the depth), or over the depth in grey without --color.
// --color-weight W (W > 0, with --color) adds each object's colour likelihood
// (filter/color_likelihood.hpp; its colours learnt under its silhouette at --init in the first
// colour frame) to its depth likelihood with weight W, so colour carries it through frames
// without depth (--blank-frames blanks the depth only).
// POSE: a 4x4 JSON cMo file, a ViSP .pos file or "tx ty tz qx qy qz qw".
// Exit 0 on success, 1 for a file or data error (the message names the file), 2 for a usage
// error.

#include <posekit/filter/multi_object.hpp>

#include "io/cli.hpp"
#include "io/cao_io.hpp"
#include "io/mesh_io.hpp"
#include "io/overlay.hpp"
#include "io/particle_csv.hpp"
#include "io/rgbd_io.hpp"

#include <CLI/CLI.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

namespace {

using Scalar = float;
using Camera = posekit::camera::PinholeCamera<Scalar>;

int usage(const std::string& message) {
  std::fprintf(stderr, "track_objects: %s\n", message.c_str());
  return 2;
}

int fail(const std::string& message) {
  std::fprintf(stderr, "track_objects: %s\n", message.c_str());
  return 1;
}

struct Run {
  std::string depth_pattern, color_pattern, csv_path, overlay_dir;
  std::vector<std::string> models, inits, poses;
  float depth_scale = 0.001f;
  int first = 0, last = -1, every = 10;
  int particles = 600, recursions = 3, refine = 5;
  float color_weight = 0;  ///< --color-weight (0: depth alone)
  bool model_z_up = false;
  posekit_examples::FrameRanges blank;
};

/// One object: its mesh, its outline for overlays and its poses file.
struct Object {
  posekit::render::Mesh<Scalar> mesh;
  posekit_examples::ModelOutline<Scalar> outline;
  std::ofstream poses;
  int counts[3] = {0, 0, 0};
};

bool load_objects(const Run& r, std::vector<std::unique_ptr<Object>>& objects, std::vector<posekit::Isometry3<double>>& starts,
                  std::string& error) {
  for (std::size_t i = 0; i < r.models.size(); ++i) {
    auto o = std::make_unique<Object>();
    const std::string& path = r.models[i];
    const bool cao = path.size() > 4 && path.compare(path.size() - 4, 4, ".cao") == 0;
    if (!(cao ? posekit_examples::read_cao(path, o->mesh, error) : posekit_examples::read_mesh(path, o->mesh, error)))
      return false;
    if (r.model_z_up) posekit_examples::turn_y_up_to_z_up(o->mesh);
    if (const posekit::Status s = o->outline.build(o->mesh.view()); !s) return error = path + ": " + s.message(), false;
    posekit::Isometry3<double> T;
    if (!posekit_examples::parse_pose(r.inits[i], T, error)) return error = "--init " + error, false;
    o->poses.open(r.poses[i]);
    if (!o->poses) return error = r.poses[i] + ": cannot write", false;
    starts.push_back(T);
    objects.push_back(std::move(o));
  }
  return true;
}

/// --color-weight: frame k's colour image, which must be the depth's size (registered).
bool read_color(const Run& r, int k, const posekit::Image<Scalar>& depth, posekit::Image<posekit::track2d::Rgb8>& color,
                std::string& error) {
  const std::string path = posekit_examples::format_frame(r.color_pattern, k);
  if (!posekit_examples::read_rgb(path, color, error)) return false;
  if (color.width() != depth.width() || color.height() != depth.height())
    return error = path + ": not the depth frames' size (the colour must be registered to the depth)", false;
  return true;
}

/// The frame to draw on: the colour frame when given (registered to the depth; `color` when
/// --color-weight has read it already), else the depth in grey.
bool overlay_canvas(const Run& r, int k, const posekit::Image<Scalar>& depth, const posekit::Image<posekit::track2d::Rgb8>* color,
                    posekit_examples::Canvas& canvas, std::string& error) {
  if (color) {
    canvas.width = color->width();
    canvas.height = color->height();
    canvas.rgb.resize(std::size_t(canvas.width) * std::size_t(canvas.height) * 3);
    for (int y = 0; y < canvas.height; ++y)
      for (int x = 0; x < canvas.width; ++x) {
        unsigned char* p = &canvas.rgb[3 * (std::size_t(y) * std::size_t(canvas.width) + std::size_t(x))];
        p[0] = (*color)(x, y).r;
        p[1] = (*color)(x, y).g;
        p[2] = (*color)(x, y).b;
      }
    return true;
  }
  if (!r.color_pattern.empty()) {
    const std::string path = posekit_examples::format_frame(r.color_pattern, k);
    if (!posekit_examples::read_rgb(path, canvas.rgb, canvas.width, canvas.height, error)) return false;
    if (canvas.width != depth.width() || canvas.height != depth.height())
      return error = path + ": not the depth frames' size (the colour must be registered to the depth)", false;
    return true;
  }
  posekit::Image<std::uint8_t> grey(depth.width(), depth.height(), 0);
  for (std::size_t i = 0; i < depth.size(); ++i)
    grey.data()[i] = static_cast<std::uint8_t>(depth.data()[i] > 0 ? std::max(0.0f, 255 - depth.data()[i] * 150) : 0);
  canvas.from_grey(grey);
  return true;
}

posekit::filter::MultiObjectOptions<Scalar> options(const Run& r) {
  posekit::filter::MultiObjectOptions<Scalar> o;
  o.tracker.filter.particles = std::size_t(r.particles);
  o.tracker.anneal.recursions = r.recursions;
  o.tracker.anneal.refine = std::size_t(r.refine);
  if (r.color_weight > 0) o.color_weight = r.color_weight;
  return o;
}

/// One frame's rows: the poses files, the CSV, the state counts.
void write_frame(int k, double ms, const posekit::filter::MultiObjectTracker<Camera>& tracker,
                 std::vector<std::unique_ptr<Object>>& objects, std::ofstream& csv) {
  for (std::size_t i = 0; i < objects.size(); ++i) {
    const posekit::filter::ParticleFrameReport<Scalar>& report = tracker.report(i);
    objects[i]->poses << posekit_examples::pose_line(k, report.T_camera_object.cast<double>()) << "\n";
    ++objects[i]->counts[static_cast<int>(report.state)];
    if (!csv.is_open()) continue;
    char row[64];
    std::snprintf(row, sizeof row, "%d,%zu,%.3f,%s", k, i, ms, posekit::to_string(report.state));
    csv << row << posekit_examples::particle_cells(report) << "\n";
  }
}

int run(const Run& r, float fx, float fy, float cx, float cy) {
  std::vector<std::unique_ptr<Object>> objects;
  std::vector<posekit::Isometry3<double>> starts;
  std::string error;
  if (!load_objects(r, objects, starts, error)) return fail(error);
  posekit::Image<Scalar> depth;
  if (!posekit_examples::read_depth(posekit_examples::format_frame(r.depth_pattern, r.first), r.depth_scale, depth, error))
    return fail(error);
  const posekit::camera::Pinhole<Scalar> pinhole(fx, fy, cx, cy, depth.width(), depth.height());
  const Camera camera(pinhole);
  posekit::filter::MultiObjectTracker<Camera> tracker(camera, options(r));
  if (const posekit::Status s = tracker.status(); !s) return fail(std::string("tracker: ") + s.message());
  posekit::Image<posekit::track2d::Rgb8> color;  // read before its view is taken: a read may resize it
  const bool use_color = r.color_weight > 0;
  if (use_color && !read_color(r, r.first, depth, color, error)) return fail(error);
  const posekit::ImageView<const posekit::track2d::Rgb8> first_color(color.view());
  for (std::size_t i = 0; i < objects.size(); ++i)
    if (const posekit::Status s =
            tracker.add(objects[i]->mesh.view(), starts[i].cast<Scalar>(), false, use_color ? &first_color : nullptr);
        !s)
      return fail(r.models[i] + " at --init " + r.inits[i] + ": " + s.message());
  std::ofstream csv;
  if (!r.csv_path.empty()) {
    csv.open(r.csv_path);
    if (!csv) return fail(r.csv_path + ": cannot write");
    csv << "frame,object,ms,state" << posekit_examples::kParticleColumns << "\n";
  }
  posekit_examples::Canvas canvas;
  std::vector<double> ms;
  for (int k = r.first; r.last < 0 || k <= r.last; ++k) {
    const std::string path = posekit_examples::format_frame(r.depth_pattern, k);
    if (r.last < 0 && k != r.first && !std::ifstream(path)) break;  // the end of an open-ended sequence
    if (!posekit_examples::read_depth(path, r.depth_scale, depth, error)) return fail(error);
    if (r.blank.contains(k)) depth.fill(0);
    if (use_color && !read_color(r, k, depth, color, error)) return fail(error);
    const posekit::ImageView<const posekit::track2d::Rgb8> color_view(color.view());
    const auto t0 = std::chrono::steady_clock::now();
    if (const posekit::Status s =
            tracker.track(posekit::ImageView<const Scalar>(depth.view()), use_color ? &color_view : nullptr);
        !s)
      return fail(path + ": " + s.message());
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    write_frame(k, ms.back(), tracker, objects, csv);
    if (r.overlay_dir.empty() || (k - r.first) % r.every != 0) continue;
    if (!overlay_canvas(r, k, depth, use_color ? &color : nullptr, canvas, error)) return fail(error);
    for (std::size_t i = 0; i < objects.size(); ++i) {
      const auto& report = tracker.report(i);
      objects[i]->outline.draw(canvas, objects[i]->mesh.view(), pinhole, report.T_camera_object,
                               posekit_examples::state_colour(report.state));
      posekit_examples::draw_particles(canvas, pinhole, tracker.object(i).filter());
    }
    char name[64];
    std::snprintf(name, sizeof name, "/objects_%04d.png", k);
    if (!canvas.write_png(r.overlay_dir + name)) return fail(r.overlay_dir + name + ": cannot write (does the directory exist?)");
  }
  std::vector<double> sorted = ms;
  std::sort(sorted.begin(), sorted.end());
  std::printf("%zu frames, %zu objects: median %.2f ms per frame (all objects, one thread)\n", ms.size(), objects.size(),
              sorted[sorted.size() / 2]);
  for (std::size_t i = 0; i < objects.size(); ++i)
    std::printf("  %s: Tracking %d, Uncertain %d, Lost %d; poses in %s\n", r.models[i].c_str(), objects[i]->counts[0],
                objects[i]->counts[1], objects[i]->counts[2], r.poses[i].c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Track several CAD models at once through a depth sequence with posekit's particle filters"};
  Run r;
  std::string intrinsics_text, blank_text;
  app.add_option("--model", r.models, "an object's mesh (.obj, .ply or ViSP .cao, metres); once per object")->required();
  app.add_option("--init", r.inits, "that object's first cMo: 4x4 JSON file, ViSP .pos file or \"tx ty tz qx qy qz qw\"")
      ->required();
  app.add_option("--poses", r.poses, "that object's poses file to write: frame tx ty tz qx qy qz qw (cMo)")->required();
  app.add_flag("--model-z-up", r.model_z_up,
               "poses refer to the Y-up meshes turned +90 deg about X into a Z-up frame (visp_rbt_rgbd_sequence/init/*.json)");
  app.add_option("--depth", r.depth_pattern, "depth frames: printf pattern of 16-bit PNGs, e.g. dir/depth_%04d.png")->required();
  app.add_option("--color", r.color_pattern, "colour frames registered to the depth (printf pattern), for --overlay");
  app.add_option("--depth-scale", r.depth_scale, "metres per depth unit (0.001 for millimetres)")
      ->check(posekit_examples::positive());
  app.add_option("--intrinsics", intrinsics_text, "\"fx fy cx cy\" of the depth camera")->required();
  app.add_option("--first", r.first, "first frame index")->check(posekit_examples::non_negative());
  app.add_option("--last", r.last, "last frame index (inclusive; default: until a frame is missing)");
  app.add_option("--particles", r.particles, "particles per object")->check(CLI::Range(1, 100000));
  app.add_option("--recursions", r.recursions, "annealed recursions per frame")->check(CLI::Range(1, 20));
  app.add_option("--refine", r.refine, "the heaviest K particles of each object refined by ICP per recursion")
      ->check(posekit_examples::non_negative());
  app.add_option("--color-weight", r.color_weight,
                 "W > 0: each object's colours, learnt under its silhouette at --init in the first --color frame, "
                 "weigh its particles beside the depth with weight W")
      ->check(posekit_examples::non_negative());
  app.add_option("--csv", r.csv_path, "write per-frame, per-object figures (CSV)");
  app.add_option("--overlay", r.overlay_dir, "write overlay PNGs into this directory (must exist)");
  app.add_option("--every", r.every, "overlay every K frames")->check(posekit_examples::positive());
  app.add_option("--blank-frames", blank_text, "frames to replace by empty ones, e.g. \"45-54\" (tests re-acquisition)");
  if (const int code = posekit_examples::parse(app, argc, argv); code >= 0) return code;
  if (r.inits.size() != r.models.size() || r.poses.size() != r.models.size())
    return usage("give --init and --poses once per --model (" + std::to_string(r.models.size()) + " models, " +
                 std::to_string(r.inits.size()) + " --init, " + std::to_string(r.poses.size()) + " --poses)");
  if (!blank_text.empty() && !posekit_examples::parse_frame_ranges(blank_text, r.blank))
    return usage("--blank-frames \"" + blank_text + "\": expected frame ranges such as \"45-54\"");
  if (!posekit_examples::valid_pattern(r.depth_pattern))
    return usage("--depth " + r.depth_pattern + ": needs exactly one integer conversion such as %04d");
  if (r.color_weight > 0 && r.color_pattern.empty()) return usage("--color-weight needs --color (registered colour frames)");
  if (!r.color_pattern.empty() && !posekit_examples::valid_pattern(r.color_pattern))
    return usage("--color " + r.color_pattern + ": needs exactly one integer conversion such as %04d");
  float fx = 0, fy = 0, cx = 0, cy = 0;
  if (!posekit_examples::parse_intrinsics(intrinsics_text, fx, fy, cx, cy))
    return usage("--intrinsics \"" + intrinsics_text + "\": expected \"fx fy cx cy\" with fx, fy > 0");
  return run(r, fx, fy, cx, cy);
}
