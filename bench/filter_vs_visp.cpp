// filter_vs_visp: the convergence basin and large inter-frame motion of four edge trackers on
// the same frames, in one run, one thread: posekit's IRLS EdgeTracker, posekit's particle
// filter with the edge likelihood (filter/particle_tracker.hpp; 1000 particles by default), the
// same filter with its heaviest particles refined by the EdgeTracker's IRLS, and ViSP's
// vpMbGenericTracker (edges, the data's .xml settings). Built only when Debian's libvisp-dev
// is installed (optional; never needed by the library or its tests).
//
//   filter_vs_visp --model teabox.cao --xml teabox.xml --frames color/%04d_L.jpg
//       --intrinsics "700 700 319.5 239.5" --first 1 --last 49
//       (--truth ground-truth/Camera_L_%04d.txt | --reference visp_poses.txt)
//       [--particles 1000 --recursions 3 --refine 3] [--start-every 10 --run 10]
//       [--basin "10 20,20 50"] [--strides 2,4,8]
//
// Basin: from every --start-every'th frame, the reference pose moved by D deg about the
// model's centre and M mm (four fixed directions, edge_vs_visp's) for each "D M" of --basin;
// each tracker runs --run frames from there and has converged when its last pose is within
// 1 deg / 5 mm of the reference. The filters take the start as a rough guess (their first
// frame searches about it: ParticleTracker::reset(T, true)); the IRLS trackers start from it.
// Strides: each tracker, from the reference pose at --first, sees every K-th frame only; a
// frame is tracked when its pose is within 1 deg / 5 mm of the reference.
// The reference: the exact ground truth (--truth, 4x4 cMo files) or another run's poses
// (--reference, "frame tx ty tz qx qy qz qw", e.g. edge_vs_visp --visp-poses).

#include <posekit/edge/tracker.hpp>
#include <posekit/filter/edge_likelihood.hpp>
#include <posekit/filter/particle_tracker.hpp>

#include "../examples/io/cao_io.hpp"
#include "../examples/io/cli.hpp"
#include "../examples/io/rgbd_io.hpp"
#include "visp_bridge.hpp"

#include <CLI/CLI.hpp>
#include <visp3/core/vpImage.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

namespace {
using Scalar = float;
using Camera = posekit::camera::Pinhole<Scalar>;
using Pose = posekit::Isometry3<double>;

struct Setup {
  std::string model, xml;
  double fx = 0, fy = 0, cx = 0, cy = 0;
  Camera camera;
  posekit::render::Mesh<Scalar> mesh;
  int particles = 1000, recursions = 3, refine = 3;
};

/// One tracker behind one interface: start from a pose, then a frame at a time.
class Runner {
 public:
  virtual ~Runner() = default;
  virtual void start(const Pose& T, bool rough) = 0;
  virtual Pose track(const posekit::Image<std::uint8_t>& grey) = 0;  ///< the frame's pose
};

class IrlsRunner : public Runner {
 public:
  explicit IrlsRunner(const Setup& s) : tracker_(s.camera) { tracker_.set_model(s.mesh.view()); }
  void start(const Pose& T, bool) override { tracker_.reset(T.cast<Scalar>()); }
  Pose track(const posekit::Image<std::uint8_t>& grey) override {
    tracker_.track(posekit::ImageView<const std::uint8_t>(grey.view()), report_);
    return tracker_.pose().cast<double>();
  }

 private:
  posekit::edge::EdgeTracker<Camera> tracker_;
  posekit::edge::EdgeFrameReport<Scalar> report_;
};

class FilterRunner : public Runner {
 public:
  FilterRunner(const Setup& s, bool refine)
      : filter_(options(s, refine)), likelihood_(s.camera), refining_(s.camera), refine_(refine) {
    likelihood_.set_model(s.mesh.view());
    refining_.set_model(s.mesh.view());
  }
  void start(const Pose& T, bool rough) override {
    filter_.reset(T.cast<Scalar>(), rough);
    refining_.reset(T.cast<Scalar>());
  }
  Pose track(const posekit::Image<std::uint8_t>& grey) override {
    const posekit::ImageView<const std::uint8_t> view(grey.view());
    if (!likelihood_.prepare(view, filter_.reference_pose())) return filter_.reference_pose().cast<double>();
    posekit::filter::EdgeRefiner<posekit::edge::EdgeTracker<Camera>> refiner{&refining_, view, 2, Scalar(0.3)};
    const bool refine = refine_ && refining_.prepare_hypotheses(view);
    return filter_.track(likelihood_, refine ? &refiner : nullptr).T_camera_object.cast<double>();
  }

 private:
  static posekit::filter::ParticleTrackerOptions<Scalar> options(const Setup& s, bool refine) {
    return posekit::filter::video_options<Scalar>(std::size_t(s.particles), s.recursions, refine ? std::size_t(s.refine) : 0);
  }
  posekit::filter::ParticleTracker<Scalar> filter_;
  posekit::filter::EdgeLikelihood<Camera> likelihood_;
  posekit::edge::EdgeTracker<Camera> refining_;
  bool refine_;
};

class VispRunner : public Runner {
 public:
  explicit VispRunner(const Setup& s) : s_(s) {}
  void start(const Pose& T, bool) override {
    tracker_ = std::make_unique<vpMbGenericTracker>(1, vpMbGenericTracker::EDGE_TRACKER);
    posekit_bench::configure(*tracker_, s_.xml, s_.model, s_.fx, s_.fy, s_.cx, s_.cy);
    start_ = T;
    started_ = false;
    failed_ = false;
  }
  Pose track(const posekit::Image<std::uint8_t>& grey) override {
    if (failed_) return last_;
    I_.resize(static_cast<unsigned>(grey.height()), static_cast<unsigned>(grey.width()));
    std::copy(grey.data(), grey.data() + grey.size(), I_.bitmap);
    try {
      if (!started_) tracker_->initFromPose(I_, posekit_bench::to_visp(start_));
      started_ = true;
      tracker_->track(I_);
      vpHomogeneousMatrix cMo;
      tracker_->getPose(cMo);
      last_ = posekit_bench::from_visp(cMo);
    } catch (const vpException&) {
      failed_ = true;  // ViSP gave up: its last pose stands (and will count as off)
    }
    return last_;
  }

 private:
  const Setup& s_;
  std::unique_ptr<vpMbGenericTracker> tracker_;
  vpImage<unsigned char> I_;
  Pose start_ = Pose::Identity(), last_ = Pose::Identity();
  bool started_ = false, failed_ = false;
};

bool close_to(const Pose& A, const Pose& B) {
  const double deg =
      posekit::so3::angle(posekit::so3::log(Eigen::Matrix3d(A.linear() * B.linear().transpose()))) * 180 / posekit::kPi;
  return deg <= 1.0 && (A.translation() - B.translation()).norm() <= 0.005;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

/// "frame tx ty tz qx qy qz qw" lines into poses by frame; false (error set) on a bad line.
bool read_reference(const std::string& path, std::map<int, Pose>& out, std::string& error) {
  std::ifstream in(path);
  if (!in) return error = path + ": cannot read", false;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ss(line);
    int k = 0;
    double t[3], q[4];
    if (!(ss >> k >> t[0] >> t[1] >> t[2] >> q[0] >> q[1] >> q[2] >> q[3]))
      return error = path + ": expected \"frame tx ty tz qx qy qz qw\" lines", false;
    Pose T = Pose::Identity();
    T.linear() = Eigen::Quaterniond(q[3], q[0], q[1], q[2]).normalized().toRotationMatrix();
    T.translation() = Eigen::Vector3d(t[0], t[1], t[2]);
    out[k] = T;
  }
  return true;
}

const char* const kNames[4] = {"IRLS edges", "particle filter", "filter + refine", "ViSP edges"};

std::vector<std::unique_ptr<Runner>> make_runners(const Setup& s) {
  std::vector<std::unique_ptr<Runner>> r;
  r.push_back(std::make_unique<IrlsRunner>(s));
  r.push_back(std::make_unique<FilterRunner>(s, false));
  r.push_back(std::make_unique<FilterRunner>(s, true));
  r.push_back(std::make_unique<VispRunner>(s));
  return r;
}

/// The basin study for one perturbation (deg, mm): converged runs per tracker, and ms per frame.
void basin(const Setup& s, const std::vector<posekit::Image<std::uint8_t>>& frames, const std::vector<Pose>& reference, int first,
           int start_every, int run, double deg, double mm) {
  Eigen::Vector3d lo = s.mesh.vertices.front().cast<double>(), hi = lo;
  for (const auto& v : s.mesh.vertices) {
    lo = lo.cwiseMin(v.cast<double>());
    hi = hi.cwiseMax(v.cast<double>());
  }
  const Eigen::Vector3d centre = 0.5 * (lo + hi);
  const Eigen::Vector3d axes[4] = {Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, 1, 0), Eigen::Vector3d(1, 1, 1).normalized(),
                                   Eigen::Vector3d(1, -1, 0).normalized()};
  const Eigen::Vector3d shifts[4] = {Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, 1, 0),
                                     Eigen::Vector3d(-1, 1, 1).normalized()};
  auto runners = make_runners(s);
  int converged[4] = {0, 0, 0, 0}, runs = 0;
  std::vector<double> ms[4];
  std::string starts;
  for (int f = 0; f + run <= int(frames.size()); f += start_every) {
    const Eigen::Vector3d c = reference[std::size_t(f)] * centre;
    for (int j = 0; j < 4; ++j) {
      Pose D = Pose::Identity();
      D.linear() = Eigen::AngleAxisd(deg * posekit::kPi / 180, axes[j]).toRotationMatrix();
      D.translation() = c - D.linear() * c + shifts[j] * (mm / 1000);
      const Pose T_start = D * reference[std::size_t(f)];
      ++runs;
      for (int t = 0; t < 4; ++t) {
        runners[std::size_t(t)]->start(T_start, true);
        Pose T = T_start;
        for (int g = f; g < f + run; ++g) {
          const auto t0 = std::chrono::steady_clock::now();
          T = runners[std::size_t(t)]->track(frames[std::size_t(g)]);
          ms[t].push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
        }
        if (close_to(T, reference[std::size_t(f + run - 1)])) ++converged[t];
      }
    }
    starts += " " + std::to_string(first + f);
  }
  std::printf("basin from %.0f deg / %.0f mm (4 directions at frames%s; %d frames each), converged within 1 deg / 5 mm:\n", deg,
              mm, starts.c_str(), run);
  for (int t = 0; t < 4; ++t)
    std::printf("  %-16s %3d of %d   (median %.2f ms per frame)\n", kNames[t], converged[t], runs, median(ms[t]));
}

/// Every stride-th frame only, from the reference at the first: frames tracked per tracker.
void strides(const Setup& s, const std::vector<posekit::Image<std::uint8_t>>& frames, const std::vector<Pose>& reference,
             int stride) {
  auto runners = make_runners(s);
  int tracked[4] = {0, 0, 0, 0}, seen = 0;
  for (int t = 0; t < 4; ++t) {
    runners[std::size_t(t)]->start(reference.front(), false);
    seen = 0;
    for (std::size_t g = 0; g < frames.size(); g += std::size_t(stride), ++seen)
      if (close_to(runners[std::size_t(t)]->track(frames[g]), reference[g])) ++tracked[t];
  }
  std::printf("every %d-th frame (%d frames), tracked within 1 deg / 5 mm:", stride, seen);
  for (int t = 0; t < 4; ++t) std::printf("  %s %d", kNames[t], tracked[t]);
  std::printf("\n");
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Basin and large-motion study: posekit's IRLS edges, particle filter (with and without refinement), ViSP"};
  Setup s;
  std::string pattern, intrinsics_text, truth, reference_path, basin_text = "10 20,20 50", strides_text = "2,4,8";
  int first = 0, last = -1, start_every = 10, run = 10;
  app.add_option("--model", s.model, "ViSP .cao model")->required();
  app.add_option("--xml", s.xml, "ViSP tracker settings (.xml)")->required();
  app.add_option("--frames", pattern, "printf pattern of the frames")->required();
  app.add_option("--intrinsics", intrinsics_text, "\"fx fy cx cy\"")->required();
  app.add_option("--first", first)->check(posekit_examples::non_negative());
  app.add_option("--last", last)->required();
  app.add_option("--truth", truth, "printf pattern of 4x4 cMo ground-truth files");
  app.add_option("--reference", reference_path, "reference poses: frame tx ty tz qx qy qz qw lines");
  app.add_option("--particles", s.particles, "the filters' particles")->check(CLI::Range(1, 100000));
  app.add_option("--recursions", s.recursions, "the filters' recursions per frame")->check(CLI::Range(1, 20));
  app.add_option("--refine", s.refine, "particles refined per recursion (the refined filter)")->check(CLI::Range(1, 1000));
  app.add_option("--start-every", start_every, "frames between basin starts")->check(posekit_examples::positive());
  app.add_option("--run", run, "frames each basin run lasts")->check(posekit_examples::positive());
  app.add_option("--basin", basin_text, "perturbations \"deg mm,deg mm\" (empty: none)");
  app.add_option("--strides", strides_text, "strides \"2,4,8\" (empty: none)");
  if (const int code = posekit_examples::parse(app, argc, argv); code >= 0) return code;
  if (truth.empty() == reference_path.empty()) {
    std::fprintf(stderr, "filter_vs_visp: give exactly one of --truth and --reference\n");
    return 2;
  }
  if (!posekit_examples::parse_intrinsics(intrinsics_text, s.fx, s.fy, s.cx, s.cy)) {
    std::fprintf(stderr, "filter_vs_visp: --intrinsics \"%s\": expected \"fx fy cx cy\"\n", intrinsics_text.c_str());
    return 1;
  }
  std::string error;
  if (!posekit_examples::read_cao(s.model, s.mesh, error)) {
    std::fprintf(stderr, "filter_vs_visp: %s\n", error.c_str());
    return 1;
  }
  std::map<int, Pose> by_frame;
  if (!reference_path.empty() && !read_reference(reference_path, by_frame, error)) {
    std::fprintf(stderr, "filter_vs_visp: %s\n", error.c_str());
    return 1;
  }
  std::vector<posekit::Image<std::uint8_t>> frames;
  std::vector<Pose> reference;
  for (int k = first; k <= last; ++k) {
    frames.emplace_back();
    if (!posekit_examples::read_grey(posekit_examples::format_frame(pattern, k), frames.back(), error)) {
      std::fprintf(stderr, "filter_vs_visp: %s\n", error.c_str());
      return 1;
    }
    Pose T = Pose::Identity();
    if (!truth.empty() ? !posekit_examples::parse_pose(posekit_examples::format_frame(truth, k), T, error) : !by_frame.count(k)) {
      std::fprintf(stderr, "filter_vs_visp: frame %d: no reference pose %s\n", k, error.c_str());
      return 1;
    }
    reference.push_back(truth.empty() ? by_frame[k] : T);
  }
  if (frames.empty()) return 1;
  s.camera = Camera(Scalar(s.fx), Scalar(s.fy), Scalar(s.cx), Scalar(s.cy), frames[0].width(), frames[0].height());
  std::printf("%zu frames, %d particles, %d recursions, refine %d, one thread\n", frames.size(), s.particles, s.recursions,
              s.refine);
  std::istringstream basins(basin_text);
  for (std::string item; std::getline(basins, item, ',');) {
    double deg = 0, mm = 0;
    if (std::istringstream(item) >> deg >> mm) basin(s, frames, reference, first, start_every, run, deg, mm);
  }
  std::istringstream strides_in(strides_text);
  for (std::string item; std::getline(strides_in, item, ',');)
    if (const int k = std::atoi(item.c_str()); k > 0) strides(s, frames, reference, k);
  return 0;
}
