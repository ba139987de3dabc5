// rgbd_vs_visp: posekit's track::Tracker with the edge and/or dense-depth modality and ViSP's
// vpMbGenericTracker in the same mode (EDGE_TRACKER, DEPTH_DENSE_TRACKER, or both on two
// cameras) on the same frames, from the same first pose, with the same depth sampling step,
// one thread, in one run. Prints both
// trackers' median ms per frame and their errors against the ground truth (every frame) or a
// reference pose (one frame). Built only when Debian's libvisp-dev is installed (optional; never
// needed by the library or its tests).
//
//   rgbd_vs_visp [--modalities edges|depth|edges,depth] [--color img_%04d.png --intrinsics "fx fy cx cy"
//       --xml colour.xml] [--depth-xml depth.xml]
//       --model box.cao --depth depth_%04d.png --depth-scale 0.0001 [--depth-offset B]
//       --depth-intrinsics "fx fy cx cy" [--depth-distortion "k1 k2 p1 p2 k3" --inverse-distortion]
//       [--depth-M-color M.txt] --init cMo --first 1 --last 49 [--step 2]
//       [--ground-truth gt_%04d.txt | --reference-frame 20 --reference "tx ty tz qx qy qz qw"]
//
// Poses (--init, ground truth, reference, the printed errors) are the colour camera's when
// --depth-M-color is given (X_depth = M X_colour), else the depth camera's. metres =
// depth-scale * raw + depth-offset (raw > 0; 0 is no measurement).

#include <posekit/depth/dense.hpp>
#include <posekit/edge/modality.hpp>
#include <posekit/track/tracker.hpp>

#include "../examples/io/cli.hpp"
#include "../examples/io/cao_io.hpp"
#include "../examples/io/rgbd_io.hpp"

#include <CLI/CLI.hpp>
#include <visp3/core/vpCameraParameters.h>
#include <visp3/core/vpHomogeneousMatrix.h>
#include <visp3/core/vpImage.h>
#include <visp3/mbt/vpMbGenericTracker.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace {
using Scalar = float;
using Pose = posekit::Isometry3<double>;

vpHomogeneousMatrix to_visp(const Pose& T) {
  vpHomogeneousMatrix M;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) M[r][c] = T.linear()(r, c);
    M[r][3] = T.translation()(r);
  }
  return M;
}

Pose from_visp(const vpHomogeneousMatrix& M) {
  Pose T = Pose::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) T.linear()(r, c) = M[r][c];
    T.translation()(r) = M[r][3];
  }
  return T;
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * double(v.size())))];
}

struct Settings {
  std::string model, depth_pattern, intrinsics, distortion, depth_M_color, init, ground_truth, reference;
  std::string color_pattern, color_intrinsics, xml, depth_xml, modalities = "depth";
  bool edges = false, depth = true;
  double depth_scale = 0.001, depth_offset = 0;
  bool inverse_distortion = false, no_velocity = false, no_contour = false;
  bool visp_units = false;  ///< posekit's cues weighed by fixed noises in ViSP's units (1 px of an edge, 1 / fx m of depth)
  int first = 0, last = -1, step = 2, reference_frame = -1;
  int restarts = 0;  ///< > 0: the recovery runs, a start every this many frames
  int rounds = 0;    ///< posekit's prepare-and-solve rounds a frame (0: TrackerOptions' default)
  posekit_examples::RoundTolerances round_tolerances;  ///< posekit's
  std::string reference_track;                         ///< poses file (frame tx ty tz qx qy qz qw) standing in for the truth
  std::string visp_poses;                              ///< where to write ViSP's poses (the same format)
};

struct Errors {
  std::vector<double> ms, deg, mm;  ///< per frame; deg and mm only where the truth is known
  int tracking = 0, uncertain = 0, lost = 0;
  void add(const Pose& T, const std::optional<Pose>& truth) {
    if (!truth) return;
    deg.push_back(posekit::so3::angle(posekit::so3::log(Eigen::Matrix3d(T.linear() * truth->linear().transpose()))) * 180 /
                  posekit::kPi);
    mm.push_back((T.translation() - truth->translation()).norm() * 1000);
  }
  void print(const char* who) const {
    std::printf("  %-24s %7.2f ms median; rotation median %.3f / p90 %.3f deg, translation median %.2f / p90 %.2f mm", who,
                percentile(ms, 0.5), percentile(deg, 0.5), percentile(deg, 0.9), percentile(mm, 0.5), percentile(mm, 0.9));
    if (tracking + uncertain + lost > 0) std::printf("; Tracking %d, Uncertain %d, Lost %d", tracking, uncertain, lost);
    std::printf("\n");
  }
};

/// Frame k's depth in metres (depth-scale * raw + depth-offset), and the same as ViSP's
/// organised point cloud through the full camera model.
template <typename Camera>
bool read_frame(const Settings& s, const Camera& camera, int k, posekit::Image<Scalar>& depth, std::vector<vpColVector>& cloud,
                std::string& error) {
  if (!posekit_examples::read_depth(posekit_examples::format_frame(s.depth_pattern, k), Scalar(s.depth_scale), depth, error,
                                    Scalar(s.depth_offset)))
    return false;
  cloud.resize(depth.size());
  for (int y = 0; y < depth.height(); ++y)
    for (int x = 0; x < depth.width(); ++x) {
      const Scalar z = depth(x, y);
      posekit::Vector3<Scalar> p = posekit::Vector3<Scalar>::Zero();
      if (z > 0 && !camera.unproject(posekit::Vector2<Scalar>(Scalar(x), Scalar(y)), z, p)) p.setZero();
      vpColVector& v = cloud[static_cast<std::size_t>(y) * static_cast<std::size_t>(depth.width()) + static_cast<std::size_t>(x)];
      v.resize(3);
      v[0] = p.x();
      v[1] = p.y();
      v[2] = p.z();
    }
  return true;
}

/// ViSP's generic tracker in the same mode: edges of the colour camera, dense depth of the depth
/// camera, or both (Camera1 colour, Camera2 depth at depth_M_color), with the data's .xml
/// settings where given and the sampling step of posekit's run.
struct Visp {
  std::unique_ptr<vpMbGenericTracker> tracker;
  std::string colour, depth;  ///< camera names
  bool depth_only = false;    ///< its pose is then the depth camera's
};

template <typename Camera>
Visp make_visp(const Settings& s, const posekit::camera::Pinhole<Scalar>& colour, const Camera& depth_camera, const Pose& M,
               const Pose& T_init, vpImage<unsigned char>& I) {
  Visp v;
  const auto& d = depth_camera.projection();
  const vpCameraParameters c_colour(colour.fx, colour.fy, colour.cx, colour.cy), c_depth(d.fx, d.fy, d.cx, d.cy);
  if (s.edges && s.depth) {
    v.tracker = std::make_unique<vpMbGenericTracker>(
        std::vector<int>{vpMbGenericTracker::EDGE_TRACKER, vpMbGenericTracker::DEPTH_DENSE_TRACKER});
    if (!s.xml.empty()) v.tracker->loadConfigFile(s.xml, s.depth_xml.empty() ? s.xml : s.depth_xml, false);
    v.tracker->setCameraParameters(c_colour, c_depth);
    const std::vector<std::string> names = v.tracker->getCameraNames();
    v.colour = names[0];
    v.depth = names[1];
    v.tracker->setCameraTransformationMatrix(v.depth, to_visp(M));
  } else {
    v.tracker = std::make_unique<vpMbGenericTracker>(
        1, s.edges ? vpMbGenericTracker::EDGE_TRACKER : vpMbGenericTracker::DEPTH_DENSE_TRACKER);
    const std::string& xml = s.edges ? s.xml : s.depth_xml;
    if (!xml.empty()) v.tracker->loadConfigFile(xml, false);
    v.tracker->setCameraParameters(s.edges ? c_colour : c_depth);
    v.colour = v.depth = v.tracker->getCameraNames().front();
    v.depth_only = !s.edges;
  }
  if (s.depth) v.tracker->setDepthDenseSamplingStep(static_cast<unsigned>(s.step), static_cast<unsigned>(s.step));
  v.tracker->loadModel(s.model);
  v.tracker->setDisplayFeatures(false);
  v.tracker->initFromPose(I, to_visp(v.depth_only ? Pose(M * T_init) : T_init));
  return v;
}

/// One frame's inputs of both trackers: the grey image and the depth (metres) and cloud.
template <typename Camera>
bool read_inputs(const Settings& s, const Camera& depth_camera, int k, posekit::Image<std::uint8_t>& grey,
                 vpImage<unsigned char>& I, posekit::Image<Scalar>& depth, std::vector<vpColVector>& cloud, std::string& error) {
  if (s.depth && !read_frame(s, depth_camera, k, depth, cloud, error)) return false;
  if (!s.edges) return true;
  const std::string path = posekit_examples::format_frame(s.color_pattern, k);
  if (!posekit_examples::read_grey(path, grey, error)) return false;
  if (I.getWidth() != unsigned(grey.width()) || I.getHeight() != unsigned(grey.height())) {
    error = path + ": not the size of the colour camera";
    return false;
  }
  std::copy(grey.data(), grey.data() + grey.size(), I.bitmap);
  return true;
}

/// One frame of ViSP's tracker; false when it throws.
bool track_visp(const Settings& s, Visp& visp, vpImage<unsigned char>& I, const posekit::Image<Scalar>& depth,
                const std::vector<vpColVector>& cloud) {
  std::map<std::string, const vpImage<unsigned char>*> images{{visp.colour, &I}};
  std::map<std::string, const std::vector<vpColVector>*> clouds;
  std::map<std::string, unsigned> widths, heights;
  if (s.depth) {
    clouds[visp.depth] = &cloud;
    widths[visp.depth] = static_cast<unsigned>(depth.width());
    heights[visp.depth] = static_cast<unsigned>(depth.height());
  }
  try {
    if (s.depth)
      visp.tracker->track(images, clouds, widths, heights);
    else
      visp.tracker->track(I);
  } catch (const vpException&) {
    return false;
  }
  return true;
}

template <typename Tracker, typename Camera>
int compare(const Settings& s, Tracker& ours, Visp& visp, const Camera& depth_camera, const Pose& M,
            const std::optional<Pose>& reference, vpImage<unsigned char>& I) {
  Errors e_ours, e_visp;
  posekit::Image<Scalar> depth;
  posekit::Image<std::uint8_t> grey;
  std::vector<vpColVector> cloud;
  std::string error;
  typename Tracker::Report report;
  std::ofstream visp_poses;
  if (!s.visp_poses.empty()) {
    visp_poses.open(s.visp_poses);
    if (!visp_poses) {
      std::fprintf(stderr, "rgbd_vs_visp: %s: cannot write\n", s.visp_poses.c_str());
      return 1;
    }
  }
  for (int k = s.first; s.last < 0 || k <= s.last; ++k) {
    if (!read_inputs(s, depth_camera, k, grey, I, depth, cloud, error)) {
      if (s.last < 0 && k > s.first) break;
      std::fprintf(stderr, "rgbd_vs_visp: %s\n", error.c_str());
      return 1;
    }
    posekit::track::RgbdFrame<Scalar> frame;
    frame.depth = posekit::ImageView<const Scalar>(depth.view());
    frame.grey = posekit::ImageView<const std::uint8_t>(grey.view());
    const auto t0 = std::chrono::steady_clock::now();
    ours.track(frame, report);
    const auto t1 = std::chrono::steady_clock::now();
    if (!track_visp(s, visp, I, depth, cloud)) {
      std::fprintf(stderr, "rgbd_vs_visp: ViSP failed at frame %d\n", k);
      break;
    }
    const auto t2 = std::chrono::steady_clock::now();
    e_ours.ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
    e_visp.ms.push_back(std::chrono::duration<double, std::milli>(t2 - t1).count());
    (report.state == posekit::TrackingState::Tracking    ? e_ours.tracking
     : report.state == posekit::TrackingState::Uncertain ? e_ours.uncertain
                                                         : e_ours.lost)++;
    std::optional<Pose> truth;
    if (!s.ground_truth.empty()) {
      Pose G;
      if (!posekit_examples::parse_pose(posekit_examples::format_frame(s.ground_truth, k), G, error)) {
        std::fprintf(stderr, "rgbd_vs_visp: --ground-truth %s\n", error.c_str());
        return 1;
      }
      truth = G;
    } else if (k == s.reference_frame) {
      truth = reference;
    }
    e_ours.add(report.T_camera_object.template cast<double>(), truth);
    const Pose T_visp = from_visp(visp.tracker->getPose());
    e_visp.add(visp.depth_only ? Pose(M.inverse() * T_visp) : T_visp, truth);
    if (visp_poses.is_open())
      visp_poses << posekit_examples::pose_line(k, visp.depth_only ? Pose(M.inverse() * T_visp) : T_visp) << "\n";
  }
  std::printf("rgbd_vs_visp: %s, %zu frames, depth step %d, one thread\n", s.modalities.c_str(), e_ours.ms.size(), s.step);
  e_ours.print("posekit track::Tracker");
  e_visp.print("ViSP vpMbGenericTracker");
  std::printf("  time ratio posekit / ViSP (medians): %.2f\n", percentile(e_ours.ms, 0.5) / percentile(e_visp.ms, 0.5));
  return 0;
}

/// The truth (or the reference track's pose) at frame k, when known.
struct Truth {
  const Settings& s;
  std::map<int, Pose> track;  ///< --reference-track
  bool load(std::string& error) {
    if (s.reference_track.empty()) return true;
    std::ifstream in(s.reference_track);
    if (!in) {
      error = s.reference_track + ": cannot open";
      return false;
    }
    int k = 0;
    double t[3], q[4];
    while (in >> k >> t[0] >> t[1] >> t[2] >> q[0] >> q[1] >> q[2] >> q[3]) {
      Pose T = Pose::Identity();
      T.linear() = Eigen::Quaterniond(q[3], q[0], q[1], q[2]).normalized().toRotationMatrix();
      T.translation() = Eigen::Vector3d(t[0], t[1], t[2]);
      track[k] = T;
    }
    if (track.empty()) error = s.reference_track + ": no poses";
    return !track.empty();
  }
  std::optional<Pose> at(int k) const {
    if (!track.empty()) {
      const auto it = track.find(k);
      return it == track.end() ? std::nullopt : std::optional<Pose>(it->second);
    }
    Pose G;
    std::string error;
    if (s.ground_truth.empty() || !posekit_examples::parse_pose(posekit_examples::format_frame(s.ground_truth, k), G, error))
      return std::nullopt;
    return G;
  }
};

/// The recovery runs: from every `restarts`-th frame k, both trackers start at the truth turned
/// about the model's centre by `deg` and shifted by `mm` in one of four fixed directions, track
/// frames k..k+10, and count as back when frame k+10 is within 1 deg / 5 mm of the truth.
/// --reference-track self: each tracker's own undisturbed track from --init, as its truth.
template <typename Tracker, typename Camera>
bool self_tracks(const Settings& s, Tracker& ours, const posekit::camera::Pinhole<Scalar>& colour, const Camera& depth_camera,
                 const Pose& M, const Pose& T_init, Truth& truth_ours, Truth& truth_visp) {
  posekit::Image<Scalar> depth;
  posekit::Image<std::uint8_t> grey;
  std::vector<vpColVector> cloud;
  vpImage<unsigned char> I(static_cast<unsigned>(colour.height), static_cast<unsigned>(colour.width), 0);
  std::string error;
  typename Tracker::Report report;
  if (!read_inputs(s, depth_camera, s.first, grey, I, depth, cloud, error)) return false;
  Visp visp = make_visp(s, colour, depth_camera, M, T_init, I);
  ours.reset(T_init.cast<Scalar>());
  for (int k = s.first; k <= s.last; ++k) {
    if (k > s.first && !read_inputs(s, depth_camera, k, grey, I, depth, cloud, error)) return false;
    posekit::track::RgbdFrame<Scalar> frame;
    frame.depth = posekit::ImageView<const Scalar>(depth.view());
    frame.grey = posekit::ImageView<const std::uint8_t>(grey.view());
    ours.track(frame, report);
    if (!track_visp(s, visp, I, depth, cloud)) return false;
    truth_ours.track[k] = report.T_camera_object.template cast<double>();
    const Pose T_visp = from_visp(visp.tracker->getPose());
    truth_visp.track[k] = visp.depth_only ? Pose(M.inverse() * T_visp) : T_visp;
  }
  return true;
}

template <typename Tracker, typename Camera>
int recover(const Settings& s, Tracker& ours, const posekit::camera::Pinhole<Scalar>& colour, const Camera& depth_camera,
            const Pose& M, const Eigen::Vector3d& centre, const Truth& truth_ours, const Truth& truth_visp) {
  const Eigen::Vector3d axes[4] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 1}};
  const Eigen::Vector3d shifts[4] = {{0, 1, 0}, {0, 0, 1}, {1, 0, 0}, {-1, 1, 1}};
  posekit::Image<Scalar> depth;
  posekit::Image<std::uint8_t> grey;
  std::vector<vpColVector> cloud;
  vpImage<unsigned char> I(static_cast<unsigned>(colour.height), static_cast<unsigned>(colour.width), 0);
  std::string error;
  typename Tracker::Report report;
  std::printf("rgbd_vs_visp: %s, recovery: a start every %d frames, 4 directions, back = within 1 deg / 5 mm after 10 frames\n",
              s.modalities.c_str(), s.restarts);
  for (const auto& [deg, mm] : {std::pair<double, double>{5, 10}, {10, 20}}) {
    int runs = 0, back_ours = 0, back_visp = 0;
    for (int k0 = s.first; k0 + 10 <= s.last; k0 += s.restarts) {
      const std::optional<Pose> start = truth_ours.at(k0), end = truth_ours.at(k0 + 10);
      const std::optional<Pose> start_visp = truth_visp.at(k0), end_visp = truth_visp.at(k0 + 10);
      if (!start || !end || !start_visp || !end_visp) continue;
      for (int d = 0; d < 4; ++d) {
        const auto disturbed = [&](const Pose& T) {
          const Eigen::Vector3d c = T * centre;
          Pose D = Pose::Identity();
          D.linear() = Eigen::AngleAxisd(deg * posekit::kPi / 180, axes[d].normalized()).toRotationMatrix();
          D.translation() = c - D.linear() * c + shifts[d].normalized() * mm / 1000;
          return Pose(D * T);
        };
        if (!read_inputs(s, depth_camera, k0, grey, I, depth, cloud, error)) {
          std::fprintf(stderr, "rgbd_vs_visp: %s\n", error.c_str());
          return 1;
        }
        Visp visp = make_visp(s, colour, depth_camera, M, disturbed(*start_visp), I);
        ours.reset(disturbed(*start).template cast<Scalar>());
        bool visp_ok = true;
        for (int k = k0; k <= k0 + 10; ++k) {
          if (k > k0 && !read_inputs(s, depth_camera, k, grey, I, depth, cloud, error)) {
            std::fprintf(stderr, "rgbd_vs_visp: %s\n", error.c_str());
            return 1;
          }
          posekit::track::RgbdFrame<Scalar> frame;
          frame.depth = posekit::ImageView<const Scalar>(depth.view());
          frame.grey = posekit::ImageView<const std::uint8_t>(grey.view());
          ours.track(frame, report);
          if (visp_ok && !track_visp(s, visp, I, depth, cloud)) visp_ok = false;
        }
        const auto close = [&](const Pose& T, const Pose& E) {
          return posekit::so3::angle(posekit::so3::log(Eigen::Matrix3d(T.linear() * E.linear().transpose()))) * 180 /
                         posekit::kPi <
                     1.0 &&
                 (T.translation() - E.translation()).norm() < 0.005;
        };
        const Pose T_visp = from_visp(visp.tracker->getPose());
        ++runs;
        back_ours += close(report.T_camera_object.template cast<double>(), *end) ? 1 : 0;
        back_visp += visp_ok && close(visp.depth_only ? Pose(M.inverse() * T_visp) : T_visp, *end_visp) ? 1 : 0;
      }
    }
    std::printf("  %4.0f deg / %2.0f mm: back posekit %d / %d, ViSP %d / %d\n", deg, mm, back_ours, runs, back_visp, runs);
  }
  return 0;
}

template <typename Camera>
int run(const Settings& s, const posekit::camera::Pinhole<Scalar>& colour, const Camera& camera, const Pose& M,
        const Pose& T_init, const std::optional<Pose>& reference) {
  std::string error;
  posekit::render::Mesh<Scalar> mesh;
  if (!posekit_examples::read_cao(s.model, mesh, error)) {
    std::fprintf(stderr, "rgbd_vs_visp: %s\n", error.c_str());
    return 1;
  }
  posekit::depth::DenseDepthOptions<Scalar> options;
  options.step = s.step;
  options.contour = !s.no_contour;
  posekit::edge::EdgeModalityOptions<Scalar> edge_options;
  if (s.visp_units) {  // ViSP sums edge distances in normalised image coordinates and depth distances in metres
    edge_options.noise = 1;
    options.noise = 1 / colour.fx;
  }
  posekit::depth::DenseDepth<Camera> dense(camera, M.cast<Scalar>(), options);
  using Edges = posekit::edge::EdgeModality<posekit::camera::PinholeCamera<Scalar>>;
  Edges edges{posekit::camera::PinholeCamera<Scalar>(colour), edge_options};
  for (posekit::Status st : {dense.status(), dense.set_model(mesh.view()), edges.status(), edges.set_model(mesh.view())})
    if (!st) {
      std::fprintf(stderr, "rgbd_vs_visp: %s\n", st.message());
      return 1;
    }
  posekit::Vector3<Scalar> lo = mesh.vertices.front(), hi = lo;
  for (const auto& v : mesh.vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  vpImage<unsigned char> I(static_cast<unsigned>(colour.height), static_cast<unsigned>(colour.width), 0);
  if (s.edges) {  // ViSP's moving edges start on the first frame
    posekit::Image<std::uint8_t> grey;
    posekit::Image<Scalar> depth;
    std::vector<vpColVector> cloud;
    if (!read_inputs(s, camera, s.first, grey, I, depth, cloud, error)) {
      std::fprintf(stderr, "rgbd_vs_visp: %s\n", error.c_str());
      return 1;
    }
  }
  Visp visp = make_visp(s, colour, camera, M, T_init, I);
  using Motion = posekit::track::ConstantVelocity<Scalar>;
  const Motion motion(typename Motion::Options{!s.no_velocity});
  Truth truth{s, {}}, truth_visp{s, {}};
  const bool self = s.reference_track == "self";
  if (!self && !truth.load(error)) {
    std::fprintf(stderr, "rgbd_vs_visp: --reference-track %s\n", error.c_str());
    return 1;
  }
  if (!self) truth_visp.track = truth.track;
  const auto go = [&](auto ours) {
    ours.set_pivot((lo + hi) / 2);
    if (self && !self_tracks(s, ours, colour, camera, M, T_init, truth, truth_visp)) {
      std::fprintf(stderr, "rgbd_vs_visp: the undisturbed tracks failed (a frame missing or ViSP threw)\n");
      return 1;
    }
    if (s.restarts > 0)
      return recover(s, ours, colour, camera, M, Eigen::Vector3d(((lo + hi) / 2).template cast<double>()), truth, truth_visp);
    ours.reset(T_init.cast<Scalar>());
    return compare(s, ours, visp, camera, M, reference, I);
  };
  posekit::track::TrackerOptions<Scalar> tracker_options;
  if (s.rounds > 0) tracker_options.rounds = s.rounds;
  s.round_tolerances.apply(tracker_options);
  if (s.edges && s.depth)
    return go(posekit::track::Tracker<Motion, Edges, decltype(dense)>(std::make_tuple(edges, dense), tracker_options, motion));
  if (s.edges) return go(posekit::track::Tracker<Motion, Edges>(std::make_tuple(edges), tracker_options, motion));
  return go(posekit::track::Tracker<Motion, decltype(dense)>(std::make_tuple(dense), tracker_options, motion));
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"posekit's dense-depth modality against ViSP's dense-depth tracker on the same frames"};
  Settings s;
  app.add_option("--model", s.model, "ViSP .cao model (metres)")->required();
  app.add_option("--modalities", s.modalities, "edges, depth or edges,depth (both trackers in that mode)");
  app.add_option("--color", s.color_pattern, "printf pattern of the colour frames (for edges)");
  app.add_option("--intrinsics", s.color_intrinsics, "\"fx fy cx cy\" of the colour camera (for edges)");
  app.add_option("--xml", s.xml, "ViSP's colour-camera (edge) settings .xml");
  app.add_option("--depth-xml", s.depth_xml, "ViSP's depth settings .xml");
  app.add_option("--depth", s.depth_pattern, "printf pattern of 16-bit PNG depth frames")->required();
  app.add_option("--depth-scale", s.depth_scale, "metres per raw unit")->check(posekit_examples::positive());
  app.add_option("--depth-offset", s.depth_offset, "metres added to every measured pixel (after the scale)");
  app.add_option("--depth-intrinsics", s.intrinsics, "\"fx fy cx cy\" of the depth camera")->required();
  app.add_option("--depth-distortion", s.distortion, "\"k1 k2 p1 p2 k3\" of the depth camera");
  app.add_flag("--inverse-distortion", s.inverse_distortion, "the coefficients map pixels to rays (RealSense)");
  app.add_option("--depth-M-color", s.depth_M_color, "X_depth = M X_colour (file or pose string)");
  app.add_option("--init", s.init, "first frame's cMo (colour camera with --depth-M-color)")->required();
  app.add_option("--first", s.first, "first frame index")->check(posekit_examples::non_negative());
  app.add_option("--last", s.last, "last frame index (inclusive)");
  app.add_option("--rounds", s.rounds, "posekit's prepare-and-solve rounds a frame (default: the library's)")
      ->check(CLI::Range(1, 10));
  s.round_tolerances.add_to(app);
  app.add_option("--step", s.step, "sampling step of both trackers, depth pixels")->check(CLI::Range(1, 16));
  app.add_flag("--no-velocity", s.no_velocity, "posekit predicts from the last pose (ViSP's tracker has no motion model)");
  app.add_flag("--no-depth-contour", s.no_contour, "posekit's dense depth without its occluding-contour rows");
  app.add_flag("--visp-units", s.visp_units,
               "posekit weighs its edges and depth as ViSP does: 1 px of an edge against 1 / fx metres of depth (fx of the "
               "colour camera), not by their robust scales");
  app.add_option("--ground-truth", s.ground_truth, "printf pattern of per-frame cMo files (4x4 text)");
  app.add_option("--restarts", s.restarts,
                 "recovery runs: from every N-th frame, both trackers start from the truth disturbed by 5 deg / 1 cm and "
                 "10 deg / 2 cm in 4 fixed directions; back = within 1 deg / 5 mm after 10 frames")
      ->check(CLI::Range(1, 1000));
  app.add_option("--reference-track", s.reference_track,
                 "a poses file (frame tx ty tz qx qy qz qw, colour camera) standing in for the ground truth; \"self\": "
                 "each tracker's own undisturbed track from --init");
  app.add_option("--visp-poses", s.visp_poses, "write ViSP's pose per frame (frame tx ty tz qx qy qz qw, colour camera)");
  app.add_option("--reference-frame", s.reference_frame, "the frame --reference is for");
  app.add_option("--reference", s.reference, "a reference cMo at --reference-frame");
  if (const int code = posekit_examples::parse(app, argc, argv); code >= 0) return code;
  s.edges = s.modalities == "edges" || s.modalities == "edges,depth";
  s.depth = s.modalities == "depth" || s.modalities == "edges,depth";
  if (!s.edges && !s.depth) {
    std::fprintf(stderr, "rgbd_vs_visp: --modalities \"%s\": expected edges, depth or edges,depth\n", s.modalities.c_str());
    return 2;
  }
  if (s.edges && (s.color_pattern.empty() || s.color_intrinsics.empty())) {
    std::fprintf(stderr, "rgbd_vs_visp: --modalities %s needs --color and --intrinsics\n", s.modalities.c_str());
    return 2;
  }

  std::string error;
  Pose T_init, M = Pose::Identity();
  std::optional<Pose> reference;
  if (!posekit_examples::parse_pose(s.init, T_init, error)) {
    std::fprintf(stderr, "rgbd_vs_visp: --init %s\n", error.c_str());
    return 1;
  }
  if (!s.depth_M_color.empty() && !posekit_examples::parse_pose(s.depth_M_color, M, error)) {
    std::fprintf(stderr, "rgbd_vs_visp: --depth-M-color %s\n", error.c_str());
    return 1;
  }
  if (!s.reference.empty()) {
    Pose R;
    if (!posekit_examples::parse_pose(s.reference, R, error)) {
      std::fprintf(stderr, "rgbd_vs_visp: --reference %s\n", error.c_str());
      return 1;
    }
    reference = R;
  }
  double fx = 0, fy = 0, cx = 0, cy = 0;
  if (!posekit_examples::parse_intrinsics(s.intrinsics, fx, fy, cx, cy)) {
    std::fprintf(stderr, "rgbd_vs_visp: --depth-intrinsics \"%s\": expected \"fx fy cx cy\" with fx, fy > 0\n",
                 s.intrinsics.c_str());
    return 1;
  }
  posekit::Image<Scalar> first;
  if (!posekit_examples::read_depth(posekit_examples::format_frame(s.depth_pattern, s.first), 1.f, first, error)) {
    std::fprintf(stderr, "rgbd_vs_visp: %s\n", error.c_str());
    return 1;
  }
  const posekit::camera::Pinhole<Scalar> pinhole(Scalar(fx), Scalar(fy), Scalar(cx), Scalar(cy), first.width(), first.height());
  posekit::camera::Pinhole<Scalar> colour = pinhole;  // (unused without edges)
  if (s.edges) {
    double cfx = 0, cfy = 0, ccx = 0, ccy = 0;
    if (!posekit_examples::parse_intrinsics(s.color_intrinsics, cfx, cfy, ccx, ccy)) {
      std::fprintf(stderr, "rgbd_vs_visp: --intrinsics \"%s\": expected \"fx fy cx cy\" with fx, fy > 0\n",
                   s.color_intrinsics.c_str());
      return 1;
    }
    posekit::Image<std::uint8_t> grey;
    if (!posekit_examples::read_grey(posekit_examples::format_frame(s.color_pattern, s.first), grey, error)) {
      std::fprintf(stderr, "rgbd_vs_visp: %s\n", error.c_str());
      return 1;
    }
    colour = posekit::camera::Pinhole<Scalar>(Scalar(cfx), Scalar(cfy), Scalar(ccx), Scalar(ccy), grey.width(), grey.height());
  }
  if (s.distortion.empty()) return run(s, colour, posekit::camera::PinholeCamera<Scalar>(pinhole), M, T_init, reference);
  std::vector<double> k;
  for (std::size_t at = 0; at < s.distortion.size();) {
    std::size_t used = 0;
    try {
      k.push_back(std::stod(s.distortion.substr(at), &used));
    } catch (const std::exception&) {
      break;
    }
    at += used;
  }
  if (k.size() != 5) {
    std::fprintf(stderr, "rgbd_vs_visp: --depth-distortion \"%s\": expected five numbers k1 k2 p1 p2 k3\n", s.distortion.c_str());
    return 1;
  }
  if (s.inverse_distortion) {
    const posekit::camera::InverseBrownConrady<Scalar> d{Scalar(k[0]), Scalar(k[1]), Scalar(k[2]), Scalar(k[3]), Scalar(k[4])};
    return run(s, colour, posekit::camera::InverseBrownConradyCamera<Scalar>(pinhole, d), M, T_init, reference);
  }
  const posekit::camera::BrownConrady<Scalar> d{Scalar(k[0]), Scalar(k[1]), Scalar(k[2]), Scalar(k[3]), Scalar(k[4])};
  return run(s, colour, posekit::camera::BrownConradyCamera<Scalar>(pinhole, d), M, T_init, reference);
}
