// pf_vs_pcl: posekit's particle filter with the depth likelihood beside PCL's
// KLDAdaptiveParticleFilterOMPTracker on the depth frames of visp_rbt_rgbd_sequence, from the
// same first pose, in one run, one thread. Built only when Debian's libpcl-dev is installed
// (optional; never needed by the library or its tests).
//
//   pf_vs_pcl --data ../shared/data/visp_rbt_rgbd_sequence --object dragon [--first 0 --last 98]
//       [--particles 600] [--refine 0] [--pcl-particles 600] [--voxel 0.005]
//   pf_vs_pcl --data ... --two-objects [--refine 5]     (posekit only: one object, then both at once)
//
// PCL runs its tracking tutorial's settings (step noise 0.015 m and 0.015 * sqrt(40) rad per
// axis, KLD delta 0.99 / epsilon 0.2 / bins 0.1, at most 1000 particles, 600 to start, the
// approximate nearest-pair distance coherence of 1 cm through an octree) on the scene's depth
// points down-sampled by an approximate voxel grid, with the voxel scaled to the objects (5 mm
// against the tutorial's 1 cm for 8-10 cm objects); its reference cloud is the model's surface
// seen at the first pose, down-sampled alike. posekit runs filter::ParticleTracker with
// DepthLikelihood (300 points) and, with --refine K, its K heaviest particles refined by the
// DepthTracker's ICP. Errors are against the board's ground truth cMo_k = grid[k] grid[0]^-1
// cMo_0 (SOURCE.md; accurate to 1-3 cm / a few degrees): the object origin's distance and the
// rotation angle, median and 90th percentile.

#include <posekit/depth/tracker.hpp>
#include <posekit/filter/depth_likelihood.hpp>
#include <posekit/filter/multi_object.hpp>
#include <posekit/filter/particle_tracker.hpp>

#include "../examples/io/cli.hpp"
#include "../examples/io/mesh_io.hpp"
#include "../examples/io/rgbd_io.hpp"

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <pcl/filters/approximate_voxel_grid.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/search/octree.h>
#include <pcl/tracking/approx_nearest_pair_point_cloud_coherence.h>
#include <pcl/tracking/distance_coherence.h>
#include <pcl/tracking/kld_adaptive_particle_filter_omp.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

namespace {
using Scalar = float;
using Camera = posekit::camera::PinholeCamera<Scalar>;
using Pose = posekit::Isometry3<double>;
using Cloud = pcl::PointCloud<pcl::PointXYZ>;

double median(std::vector<double> v, double q = 0.5) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, std::size_t(q * double(v.size())))];
}

Pose from_json(const nlohmann::json& m) {
  Pose T = Pose::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) T.linear()(r, c) = m[r][c].get<double>();
    T.translation()(r) = m[r][3].get<double>();
  }
  return T;
}

struct Errors {
  std::vector<double> mm, deg, ms;
  void add(const Pose& T, const Pose& truth, double t_ms) {
    mm.push_back((T.translation() - truth.translation()).norm() * 1000);
    deg.push_back(posekit::so3::angle(posekit::so3::log(Eigen::Matrix3d(T.linear() * truth.linear().transpose()))) * 180 /
                  posekit::kPi);
    ms.push_back(t_ms);
  }
  void print(const char* who, double base_ms) const {
    std::printf("  %-26s %8.2f ms per frame (%6.3fx PCL's)   error median %5.1f mm / %4.2f deg, p90 %5.1f mm / %4.2f deg\n", who,
                median(ms), base_ms > 0 ? median(ms) / base_ms : 0.0, median(mm), median(deg), median(mm, 0.9), median(deg, 0.9));
  }
};

/// The depth frame's points (camera frame), every valid pixel, then the approximate voxel grid.
void scene_cloud(const posekit::Image<Scalar>& depth, const posekit::camera::Pinhole<Scalar>& p, double voxel, Cloud& out) {
  Cloud::Ptr all(new Cloud);
  all->reserve(std::size_t(depth.width()) * std::size_t(depth.height()));
  for (int y = 0; y < depth.height(); ++y)
    for (int x = 0; x < depth.width(); ++x) {
      const Scalar z = depth(x, y);
      if (!(z > Scalar(0.1) && z < Scalar(1.5))) continue;  // the tutorial's pass-through, to the desk's range
      all->push_back(pcl::PointXYZ((Scalar(x) - p.cx) / p.fx * z, (Scalar(y) - p.cy) / p.fy * z, z));
    }
  pcl::ApproximateVoxelGrid<pcl::PointXYZ> grid;
  grid.setLeafSize(float(voxel), float(voxel), float(voxel));
  grid.setInputCloud(all);
  grid.filter(out);
}

/// PCL's tracker with its tutorial's settings (see the file comment), one thread.
pcl::tracking::KLDAdaptiveParticleFilterOMPTracker<pcl::PointXYZ, pcl::tracking::ParticleXYZRPY>::Ptr make_pcl(
    int particles, const Cloud::Ptr& reference, const Pose& T0) {
  using Particle = pcl::tracking::ParticleXYZRPY;
  auto tracker = pcl::make_shared<pcl::tracking::KLDAdaptiveParticleFilterOMPTracker<pcl::PointXYZ, Particle>>(1);
  std::vector<double> step(6, 0.015 * 0.015);
  for (int k = 3; k < 6; ++k) step[std::size_t(k)] *= 40.0;
  Particle bins;
  bins.x = bins.y = bins.z = bins.roll = bins.pitch = bins.yaw = 0.1f;
  tracker->setMaximumParticleNum(1000);
  tracker->setDelta(0.99);
  tracker->setEpsilon(0.2);
  tracker->setBinSize(bins);
  tracker->setStepNoiseCovariance(step);
  tracker->setInitialNoiseCovariance(std::vector<double>(6, 0.00001));
  tracker->setInitialNoiseMean(std::vector<double>(6, 0.0));
  tracker->setIterationNum(1);
  tracker->setParticleNum(particles);
  tracker->setResampleLikelihoodThr(0.00);
  tracker->setUseNormal(false);
  auto coherence = pcl::make_shared<pcl::tracking::ApproxNearestPairPointCloudCoherence<pcl::PointXYZ>>();
  coherence->addPointCoherence(pcl::make_shared<pcl::tracking::DistanceCoherence<pcl::PointXYZ>>());
  coherence->setSearchMethod(pcl::make_shared<pcl::search::Octree<pcl::PointXYZ>>(0.01));
  coherence->setMaximumDistance(0.01);
  tracker->setCloudCoherence(coherence);
  tracker->setReferenceCloud(reference);
  tracker->setTrans(Eigen::Affine3f(T0.cast<float>().matrix()));
  return tracker;
}
/// --two-objects: posekit's filters for the cube alone, the dragon alone and both at once
/// (filter::MultiObjectTracker: one frame preparation shared by the objects' ICP refinement);
/// ms per frame of the whole frame (all objects) and each object's errors.
int two_objects(const std::string& data, const Camera& camera, int first, int last, int particles, int refine) {
  std::ifstream tags_file(data + "/apriltag_data.json");
  if (!tags_file) return std::fprintf(stderr, "pf_vs_pcl: %s/apriltag_data.json: cannot read\n", data.c_str()), 1;
  const nlohmann::json grid = nlohmann::json::parse(tags_file)["grid"];
  const Pose g0_inv = from_json(grid[std::size_t(0)]).inverse();
  std::vector<posekit::Image<Scalar>> frames;
  std::string error;
  for (int k = first; k <= last; ++k) {
    frames.emplace_back();
    char path[64];
    std::snprintf(path, sizeof path, "/depth/depth_image_%04d.png", k);
    if (!posekit_examples::read_depth(data + path, 0.001f, frames.back(), error))
      return std::fprintf(stderr, "pf_vs_pcl: %s\n", error.c_str()), 1;
  }
  const char* const names[2] = {"cube", "dragon"};
  posekit::render::Mesh<Scalar> meshes[2];
  Pose starts[2];
  for (int i = 0; i < 2; ++i) {
    const std::string object = data + "/models/" + names[i] + "/" + names[i] + ".obj",
                      init = data + "/init/" + names[i] + ".json";
    if (!posekit_examples::read_mesh(object, meshes[i], error)) return std::fprintf(stderr, "pf_vs_pcl: %s\n", error.c_str()), 1;
    posekit_examples::turn_y_up_to_z_up(meshes[i]);
    std::ifstream in(init);
    if (!in) return std::fprintf(stderr, "pf_vs_pcl: %s: cannot read\n", init.c_str()), 1;
    starts[i] = from_json(nlohmann::json::parse(in));
  }
  const std::vector<int> sets[3] = {{0}, {1}, {0, 1}};
  double ms_alone[2] = {0, 0};
  for (int set = 0; set < 3; ++set) {
    posekit::filter::MultiObjectOptions<Scalar> o;
    o.tracker.filter.particles = std::size_t(particles);
    o.tracker.anneal.refine = std::size_t(refine);
    posekit::filter::MultiObjectTracker<Camera> tracker(camera, o);
    for (int i : sets[set])
      if (!tracker.add(meshes[i].view(), starts[i].cast<Scalar>())) return std::fprintf(stderr, "pf_vs_pcl: bad start\n"), 1;
    std::vector<Errors> errors(sets[set].size());
    std::vector<double> ms;
    for (std::size_t f = 0; f < frames.size(); ++f) {
      const auto t0 = std::chrono::steady_clock::now();
      if (!tracker.track(posekit::ImageView<const Scalar>(frames[f].view())))
        return std::fprintf(stderr, "pf_vs_pcl: frame %zu: not tracked\n", f), 1;
      ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
      const Pose g = from_json(grid[std::size_t(first) + f]) * g0_inv;
      for (std::size_t j = 0; j < errors.size(); ++j)
        errors[j].add(tracker.report(j).T_camera_object.cast<double>(), g * starts[sets[set][j]], ms.back());
    }
    const double m = median(ms);
    if (set < 2) ms_alone[set] = m;
    std::printf("%-14s %7.2f ms per frame%s", set < 2 ? names[set] : "both at once", m, set == 2 ? "" : "\n");
    if (set == 2)
      std::printf("  (%.2fx the cube's, %.2fx the dragon's, %.2fx their sum)\n", m / ms_alone[0], m / ms_alone[1],
                  m / (ms_alone[0] + ms_alone[1]));
    for (std::size_t j = 0; j < errors.size(); ++j)
      std::printf("    %-8s error median %5.1f mm / %4.2f deg, p90 %5.1f mm / %4.2f deg\n", names[sets[set][j]],
                  median(errors[j].mm), median(errors[j].deg), median(errors[j].mm, 0.9), median(errors[j].deg, 0.9));
  }
  return 0;
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"posekit's particle filter (depth likelihood) beside PCL's KLD particle-filter tracker"};
  std::string data, object = "dragon";
  int first = 0, last = 98, particles = 600, refine = 0, pcl_particles = 600;
  double voxel = 0.005;
  app.add_option("--data", data, "the visp_rbt_rgbd_sequence directory")->required();
  app.add_option("--object", object, "cube or dragon")->check(CLI::IsMember({"cube", "dragon"}));
  app.add_option("--first", first)->check(posekit_examples::non_negative());
  app.add_option("--last", last)->check(posekit_examples::non_negative());
  app.add_option("--particles", particles, "posekit's particles")->check(CLI::Range(1, 100000));
  app.add_option("--refine", refine, "posekit: particles refined by ICP per recursion")->check(CLI::Range(0, 1000));
  app.add_option("--pcl-particles", pcl_particles, "PCL's starting particles")->check(CLI::Range(1, 1000));
  app.add_option("--voxel", voxel, "PCL's voxel, metres")->check(CLI::Range(0.001, 0.05));
  bool two = false;
  app.add_flag("--two-objects", two, "posekit only: the cube, the dragon, and both at once sharing the frame's preparation");
  if (const int code = posekit_examples::parse(app, argc, argv); code >= 0) return code;

  std::string error;
  posekit::render::Mesh<Scalar> mesh;
  if (!posekit_examples::read_mesh(data + "/models/" + object + "/" + object + ".obj", mesh, error)) {
    std::fprintf(stderr, "pf_vs_pcl: %s\n", error.c_str());
    return 1;
  }
  posekit_examples::turn_y_up_to_z_up(mesh);  // the frame of init/*.json (SOURCE.md)
  std::ifstream init_file(data + "/init/" + object + ".json"), tags_file(data + "/apriltag_data.json");
  if (!init_file || !tags_file) {
    std::fprintf(stderr, "pf_vs_pcl: %s: no init/%s.json or apriltag_data.json\n", data.c_str(), object.c_str());
    return 1;
  }
  const Pose T0 = from_json(nlohmann::json::parse(init_file));
  const nlohmann::json grid = nlohmann::json::parse(tags_file)["grid"];
  const Pose g0_inv = from_json(grid[std::size_t(0)]).inverse();
  const posekit::camera::Pinhole<Scalar> pinhole(Scalar(607.178466796875), Scalar(607.2342529296875), Scalar(321.39129638671875),
                                                 Scalar(241.91822814941406), 640, 480);
  const Camera camera(pinhole);
  if (two) return two_objects(data, camera, first, last, particles, refine);

  // PCL's reference: the model's surface seen at the first pose, object frame, down-sampled.
  posekit::render::Renderer<Scalar> renderer;
  posekit::render::RenderMaps<Scalar> maps;
  renderer.render(mesh.view(), pinhole, T0.cast<Scalar>(), maps);
  Cloud::Ptr seen(new Cloud), reference(new Cloud);
  const Pose T0_inv = T0.inverse();
  for (int y = 0; y < 480; ++y)
    for (int x = 0; x < 640; ++x)
      if (maps.face(x, y) >= 0) {
        const Eigen::Vector3d p = T0_inv * maps.vertex(x, y).cast<double>();
        seen->push_back(pcl::PointXYZ(float(p.x()), float(p.y()), float(p.z())));
      }
  pcl::ApproximateVoxelGrid<pcl::PointXYZ> grid_filter;
  grid_filter.setLeafSize(float(voxel), float(voxel), float(voxel));
  grid_filter.setInputCloud(seen);
  grid_filter.filter(*reference);
  auto theirs = make_pcl(pcl_particles, reference, T0);

  posekit::filter::ParticleTrackerOptions<Scalar> o = posekit::filter::depth_particle_options<Scalar>();
  o.filter.particles = std::size_t(particles);
  o.anneal.refine = std::size_t(refine);
  posekit::filter::ParticleTracker<Scalar> ours(o);
  posekit::filter::DepthLikelihood<Camera> likelihood(camera);
  posekit::depth::DepthTracker<Camera> icp(camera);
  icp.set_model(mesh.view());
  icp.reset(T0.cast<Scalar>());
  posekit::filter::TrackerRefiner<posekit::depth::DepthTracker<Camera>> refiner{&icp, 1, Scalar(0.3)};
  ours.reset(T0.cast<Scalar>());

  Errors e_ours, e_pcl, e_prep;
  posekit::Image<Scalar> depth;
  Cloud::Ptr scene(new Cloud);
  for (int k = first; k <= last; ++k) {
    char path[64];
    std::snprintf(path, sizeof path, "/depth/depth_image_%04d.png", k);
    if (!posekit_examples::read_depth(data + path, 0.001f, depth, error)) {
      std::fprintf(stderr, "pf_vs_pcl: %s\n", error.c_str());
      return 1;
    }
    const Pose truth = from_json(grid[std::size_t(k)]) * g0_inv * T0;
    auto t0 = std::chrono::steady_clock::now();
    const posekit::ImageView<const Scalar> view(depth.view());
    if (likelihood.prepare(view, mesh.view(), ours.reference_pose()) && (refine == 0 || icp.prepare_hypotheses(view)))
      ours.track(likelihood, refine > 0 ? &refiner : nullptr);
    auto t1 = std::chrono::steady_clock::now();
    scene_cloud(depth, pinhole, voxel, *scene);
    auto t2 = std::chrono::steady_clock::now();
    theirs->setInputCloud(scene);
    theirs->compute();
    auto t3 = std::chrono::steady_clock::now();
    const Eigen::Affine3f result = theirs->toEigenMatrix(theirs->getResult());
    e_ours.add(ours.reference_pose().cast<double>(), truth, std::chrono::duration<double, std::milli>(t1 - t0).count());
    e_pcl.add(Pose(result.matrix().cast<double>()), truth, std::chrono::duration<double, std::milli>(t3 - t2).count());
    e_prep.ms.push_back(std::chrono::duration<double, std::milli>(t2 - t1).count());
  }
  std::printf(
      "%s, frames %d-%d, one thread; PCL's scene cloud %zu points (voxel %.3f m, built in %.2f ms median, not counted), "
      "reference %zu points\n",
      object.c_str(), first, last, scene->size(), voxel, median(e_prep.ms), reference->size());
  e_pcl.print("PCL KLD particle filter", median(e_pcl.ms));
  char name[64];
  std::snprintf(name, sizeof name, "posekit, %d particles%s", particles, refine > 0 ? " + ICP" : "");
  e_ours.print(name, median(e_pcl.ms));
  return 0;
}
