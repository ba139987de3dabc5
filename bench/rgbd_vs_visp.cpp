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
  bool inverse_distortion = false, no_velocity = false;
  int first = 0, last = -1, step = 2, reference_frame = -1;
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
  if (!posekit_examples::read_depth(posekit_examples::format_frame(s.depth_pattern, k), Scalar(s.depth_scale), depth, error))
    return false;
  cloud.resize(depth.size());
  for (int y = 0; y < depth.height(); ++y)
    for (int x = 0; x < depth.width(); ++x) {
      Scalar& z = depth(x, y);
      if (z > 0) z += Scalar(s.depth_offset);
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

template <typename Tracker, typename Camera>
int compare(const Settings& s, Tracker& ours, Visp& visp, const Camera& depth_camera, const Pose& M,
            const std::optional<Pose>& reference, vpImage<unsigned char>& I) {
  Errors e_ours, e_visp;
  posekit::Image<Scalar> depth;
  posekit::Image<std::uint8_t> grey;
  std::vector<vpColVector> cloud;
  std::string error;
  typename Tracker::Report report;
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
    } catch (const vpException& ex) {
      std::fprintf(stderr, "rgbd_vs_visp: ViSP failed at frame %d: %s\n", k, ex.getMessage());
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
  }
  std::printf("rgbd_vs_visp: %s, %zu frames, depth step %d, one thread\n", s.modalities.c_str(), e_ours.ms.size(), s.step);
  e_ours.print("posekit track::Tracker");
  e_visp.print("ViSP vpMbGenericTracker");
  std::printf("  time ratio posekit / ViSP (medians): %.2f\n", percentile(e_ours.ms, 0.5) / percentile(e_visp.ms, 0.5));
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
  posekit::depth::DenseDepth<Camera> dense(camera, M.cast<Scalar>(), options);
  using Edges = posekit::edge::EdgeModality<posekit::camera::PinholeCamera<Scalar>>;
  Edges edges{posekit::camera::PinholeCamera<Scalar>(colour)};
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
  const auto go = [&](auto ours) {
    ours.set_pivot((lo + hi) / 2);
    ours.reset(T_init.cast<Scalar>());
    return compare(s, ours, visp, camera, M, reference, I);
  };
  if (s.edges && s.depth)
    return go(posekit::track::Tracker<Motion, Edges, decltype(dense)>(std::make_tuple(edges, dense), {}, motion));
  if (s.edges) return go(posekit::track::Tracker<Motion, Edges>(std::make_tuple(edges), {}, motion));
  return go(posekit::track::Tracker<Motion, decltype(dense)>(std::make_tuple(dense), {}, motion));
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
  app.add_option("--depth-scale", s.depth_scale, "metres per raw unit")->check(CLI::PositiveNumber);
  app.add_option("--depth-offset", s.depth_offset, "metres added to every measured pixel (after the scale)");
  app.add_option("--depth-intrinsics", s.intrinsics, "\"fx fy cx cy\" of the depth camera")->required();
  app.add_option("--depth-distortion", s.distortion, "\"k1 k2 p1 p2 k3\" of the depth camera");
  app.add_flag("--inverse-distortion", s.inverse_distortion, "the coefficients map pixels to rays (RealSense)");
  app.add_option("--depth-M-color", s.depth_M_color, "X_depth = M X_colour (file or pose string)");
  app.add_option("--init", s.init, "first frame's cMo (colour camera with --depth-M-color)")->required();
  app.add_option("--first", s.first, "first frame index")->check(CLI::NonNegativeNumber);
  app.add_option("--last", s.last, "last frame index (inclusive)");
  app.add_option("--step", s.step, "sampling step of both trackers, depth pixels")->check(CLI::Range(1, 16));
  app.add_flag("--no-velocity", s.no_velocity, "posekit predicts from the last pose (ViSP's tracker has no motion model)");
  app.add_option("--ground-truth", s.ground_truth, "printf pattern of per-frame cMo files (4x4 text)");
  app.add_option("--reference-frame", s.reference_frame, "the frame --reference is for");
  app.add_option("--reference", s.reference, "a reference cMo at --reference-frame");
  CLI11_PARSE(app, argc, argv);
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
