// PnP with no guess, posekit beside OpenCV in the same run, as success rates over many random
// trials (not a Google Benchmark: the figure is a fraction, and each trial is its own scene).
//
//   pnp_study [--trials N] [--ransac-trials M]
//
// 1. Minimal and non-minimal solvers, noise-free, double (N trials, default 100 000): a random
//    rotation, points uniform in [-1, 1]^2 x [2, 6] in the camera frame; posekit's P3P (Lambda
//    Twist) against cv::solveP3P (SOLVEPNP_P3P, Gao et al.; SOLVEPNP_AP3P, Ke & Roumeliotis),
//    and posekit's EPnP and SQPnP against cv::solvePnP (SOLVEPNP_EPNP, SOLVEPNP_SQPNP) on 10 points. Per solver: the median
//    rotation error of the best returned solution, the fraction of trials with a solution within
//    1e-6 rad and 1e-6 of the scene's size, and the time per call (one thread).
// 2. RANSAC (M trials per outlier fraction, default 100): 200 correspondences
//    (tests/pnp_scene.hpp), 1 px noise on the inliers, 10 / 30 / 50 / 70 / 90 % gross outliers
//    20-200 px off; posekit's solve_pnp_ransac (confidence 0.99, 8 px, at most 10 000 samples)
//    against cv::solvePnPRansac with SOLVEPNP_P3P and SOLVEPNP_EPNP at the same settings, and at
//    OpenCV's default 100 iterations. Per method: success (within 1 deg and 1 cm of the truth),
//    the median samples (posekit) and the median time per call.
// 3. Between them, n >= 6 points with 1 px of noise and no outliers (10 x M trials per row):
//    EPnP and SQPnP, alone and followed by refine_pnp, against OpenCV's EPnP, iterative and SQPnP
//    solvers.
// Run single-threaded: OMP_NUM_THREADS=1 (cv::setNumThreads(1) is called).
#include "pnp_scene.hpp"

#include <posekit/pose/epnp.hpp>
#include <posekit/pose/p3p.hpp>
#include <posekit/pose/pnp_ransac.hpp>
#include <posekit/pose/sqpnp.hpp>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <random>
#include <string>
#include <vector>

using namespace posekit;

namespace {

using Clock = std::chrono::steady_clock;

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(v.size() / 2), v.end());
  return v[v.size() / 2];
}

double rotation_error(const Matrix3<double>& R, const Matrix3<double>& G) { return Eigen::AngleAxisd(R.transpose() * G).angle(); }

Isometry3<double> from_opencv(const cv::Mat& rvec, const cv::Mat& tvec) {
  Isometry3<double> T = Isometry3<double>::Identity();
  cv::Mat R;
  cv::Rodrigues(rvec, R);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) T.linear()(r, c) = R.at<double>(r, c);
    T.translation()[r] = tvec.at<double>(r);
  }
  return T;
}

/// One noise-free scene of n points: the truth, camera-frame points, object points.
struct MinimalScene {
  Isometry3<double> T = Isometry3<double>::Identity();
  std::vector<Vector3<double>> camera_points, object_points;
};

MinimalScene make_minimal_scene(std::mt19937& rng, int n) {
  std::uniform_real_distribution<double> xy(-1, 1), z(2, 6), t(-1, 1);
  MinimalScene s;
  Eigen::Quaterniond q(std::normal_distribution<double>(0, 1)(rng), std::normal_distribution<double>(0, 1)(rng),
                       std::normal_distribution<double>(0, 1)(rng), std::normal_distribution<double>(0, 1)(rng));
  s.T.linear() = q.normalized().toRotationMatrix();
  s.T.translation() = Vector3<double>(t(rng), t(rng), t(rng) + 4);
  for (int i = 0; i < n; ++i) {
    const Vector3<double> X(xy(rng), xy(rng), z(rng));
    s.camera_points.push_back(X);
    s.object_points.push_back(s.T.inverse() * X);
  }
  return s;
}

struct SolverRow {
  const char* name;
  std::vector<double> errors, ns;
  int correct = 0, trials = 0;
};

void print_row(const SolverRow& r) {
  std::printf("| %s | %.2e rad | %.5f %% | %d | %.2f us |\n", r.name, median(r.errors),
              100.0 * (r.trials - r.correct) / std::max(1, r.trials), r.trials - r.correct, median(r.ns) / 1000);
}

/// The best of `count` solutions against the truth; a trial is correct within 1e-6.
void score(SolverRow& row, const MinimalScene& s, const Isometry3<double>* solutions, int count, double ns) {
  double best = 1e9, best_t = 1e9;
  for (int k = 0; k < count; ++k) {
    const double e = rotation_error(solutions[k].linear(), s.T.linear());
    if (e < best) {
      best = e;
      best_t = (solutions[k].translation() - s.T.translation()).norm();
    }
  }
  row.errors.push_back(best);
  row.ns.push_back(ns);
  ++row.trials;
  if (best < 1e-6 && best_t < 1e-6 * 4) ++row.correct;
}

void minimal_solvers(int trials) {
  std::mt19937 rng(1);
  SolverRow lambda{"posekit P3P (Lambda Twist)", {}, {}}, gao{"OpenCV solveP3P, SOLVEPNP_P3P", {}, {}},
      ap3p{"OpenCV solveP3P, SOLVEPNP_AP3P", {}, {}}, epnp{"posekit EPnP, 10 points", {}, {}},
      cv_epnp{"OpenCV solvePnP, SOLVEPNP_EPNP, 10 points", {}, {}}, sqpnp{"posekit SQPnP, 10 points", {}, {}},
      cv_sqpnp{"OpenCV solvePnP, SOLVEPNP_SQPNP, 10 points", {}, {}};
  const cv::Matx33d K(1000, 0, 0, 0, 1000, 0, 0, 0, 1);
  std::vector<cv::Mat> rvecs, tvecs;
  for (int trial = 0; trial < trials; ++trial) {
    const MinimalScene s = make_minimal_scene(rng, 10);
    std::array<Vector3<double>, 3> y, X;
    std::vector<cv::Point3d> object;
    std::vector<cv::Point2d> image;
    std::vector<Vector3<double>> bearings;
    for (int i = 0; i < 10; ++i) {
      const Vector3<double>& P = s.camera_points[std::size_t(i)];
      bearings.push_back(P.normalized());
      object.emplace_back(s.object_points[std::size_t(i)].x(), s.object_points[std::size_t(i)].y(),
                          s.object_points[std::size_t(i)].z());
      image.emplace_back(1000 * P.x() / P.z(), 1000 * P.y() / P.z());
      if (i < 3) {
        y[std::size_t(i)] = bearings.back();
        X[std::size_t(i)] = s.object_points[std::size_t(i)];
      }
    }
    pose::P3PSolutions<double> sol;
    auto t0 = Clock::now();
    const Status st = pose::p3p(y, X, sol);
    double ns = std::chrono::duration<double, std::nano>(Clock::now() - t0).count();
    score(lambda, s, sol.T_camera_object.data(), st ? sol.count : 0, ns);

    for (int method : {cv::SOLVEPNP_P3P, cv::SOLVEPNP_AP3P}) {
      const std::vector<cv::Point3d> o3(object.begin(), object.begin() + 3);
      const std::vector<cv::Point2d> i3(image.begin(), image.begin() + 3);
      t0 = Clock::now();
      const int n = cv::solveP3P(o3, i3, K, cv::noArray(), rvecs, tvecs, method);
      ns = std::chrono::duration<double, std::nano>(Clock::now() - t0).count();
      std::vector<Isometry3<double>> T;
      for (int k = 0; k < n; ++k) T.push_back(from_opencv(rvecs[std::size_t(k)], tvecs[std::size_t(k)]));
      score(method == cv::SOLVEPNP_P3P ? gao : ap3p, s, T.data(), n, ns);
    }

    Isometry3<double> T = Isometry3<double>::Identity();
    t0 = Clock::now();
    const Status se = pose::epnp(bearings.data(), s.object_points.data(), bearings.size(), T);
    ns = std::chrono::duration<double, std::nano>(Clock::now() - t0).count();
    score(epnp, s, &T, se ? 1 : 0, ns);
    cv::Mat rvec, tvec;
    t0 = Clock::now();
    const bool ok = cv::solvePnP(object, image, K, cv::noArray(), rvec, tvec, false, cv::SOLVEPNP_EPNP);
    ns = std::chrono::duration<double, std::nano>(Clock::now() - t0).count();
    const Isometry3<double> Tc = ok ? from_opencv(rvec, tvec) : Isometry3<double>::Identity();
    score(cv_epnp, s, &Tc, ok ? 1 : 0, ns);

    t0 = Clock::now();
    const Status sq = pose::sqpnp(bearings.data(), s.object_points.data(), bearings.size(), T);
    ns = std::chrono::duration<double, std::nano>(Clock::now() - t0).count();
    score(sqpnp, s, &T, sq ? 1 : 0, ns);
    t0 = Clock::now();
    const bool ok_sq = cv::solvePnP(object, image, K, cv::noArray(), rvec, tvec, false, cv::SOLVEPNP_SQPNP);
    ns = std::chrono::duration<double, std::nano>(Clock::now() - t0).count();
    const Isometry3<double> Ts = ok_sq ? from_opencv(rvec, tvec) : Isometry3<double>::Identity();
    score(cv_sqpnp, s, &Ts, ok_sq ? 1 : 0, ns);
  }
  std::printf(
      "\n%d noise-free trials, double, one thread (a trial fails when no returned pose is within 1e-6 rad and "
      "4e-6 of the truth)\n\n",
      trials);
  std::printf("| solver | median rotation error | failed | failures | median time per call |\n|---|---|---|---|---|\n");
  for (const SolverRow* r : {&lambda, &gao, &ap3p, &epnp, &cv_epnp, &sqpnp, &cv_sqpnp}) print_row(*r);
}

/// n >= 6 with 1 px of noise (no outliers): posekit's EPnP and SQPnP, alone and followed by
/// refine_pnp, against OpenCV's EPnP, its iterative solver (DLT-initialised
/// Levenberg-Marquardt) and SQPnP, at 6, 10 and 50 points; the median rotation and translation
/// errors over the trials and the median time.
void noisy_solvers(int trials) {
  std::printf(
      "\n%d trials per row, 1 px noise on a 640x480 camera (f = 600), points in a 0.5 m box 1.6 m away, one "
      "thread\n\n",
      trials);
  std::printf("| points | solver | median rotation error | median translation error | median time |\n|---|---|---|---|---|\n");
  const cv::Matx33d K(600, 0, 320, 0, 600, 240, 0, 0, 1);
  for (const int n : {6, 10, 50}) {
    struct Row {
      const char* name;
      std::vector<double> r, t, us;
    };
    std::vector<Row> rows = {{"posekit EPnP", {}, {}, {}},         {"posekit EPnP + refine_pnp", {}, {}, {}},
                             {"posekit SQPnP", {}, {}, {}},        {"posekit SQPnP + refine_pnp", {}, {}, {}},
                             {"OpenCV SOLVEPNP_EPNP", {}, {}, {}}, {"OpenCV SOLVEPNP_ITERATIVE", {}, {}, {}},
                             {"OpenCV SOLVEPNP_SQPNP", {}, {}, {}}};
    for (int trial = 0; trial < trials; ++trial) {
      std::mt19937 rng(std::uint32_t(7000 + 131 * n + trial));
      posekit_test::PnpScene<double> scene = posekit_test::make_pnp_scene<double>(rng, n, 0.0);
      std::normal_distribution<double> noise(0, 1);
      std::vector<cv::Point3d> object;
      std::vector<cv::Point2d> image;
      std::vector<Vector3<double>> bearings;
      for (std::size_t i = 0; i < scene.pixels.size(); ++i) {
        scene.pixels[i] += Vector2<double>(noise(rng), noise(rng));
        object.emplace_back(scene.points[i].x(), scene.points[i].y(), scene.points[i].z());
        image.emplace_back(scene.pixels[i].x(), scene.pixels[i].y());
        Vector3<double> ray;
        scene.camera.ray(scene.pixels[i], ray);
        bearings.push_back(ray);
      }
      const auto add = [&](Row& row, bool ok, const Isometry3<double>& T, double us) {
        row.us.push_back(us);
        row.r.push_back(ok ? rotation_error(T.linear(), scene.T_camera_object.linear()) * 180 / kPi : 180);
        row.t.push_back(ok ? (T.translation() - scene.T_camera_object.translation()).norm() * 1000 : 1e9);
      };
      Isometry3<double> T = Isometry3<double>::Identity();
      auto t0 = Clock::now();
      bool ok = bool(pose::epnp(bearings.data(), scene.points.data(), bearings.size(), T));
      add(rows[0], ok, T, std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
      t0 = Clock::now();
      ok = bool(pose::epnp(bearings.data(), scene.points.data(), bearings.size(), T)) &&
           pose::refine_pnp(scene.camera, scene.points.data(), scene.pixels.data(), scene.points.size(), T).usable();
      add(rows[1], ok, T, std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
      t0 = Clock::now();
      ok = bool(pose::sqpnp(bearings.data(), scene.points.data(), bearings.size(), T));
      add(rows[2], ok, T, std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
      t0 = Clock::now();
      ok = bool(pose::sqpnp(bearings.data(), scene.points.data(), bearings.size(), T)) &&
           pose::refine_pnp(scene.camera, scene.points.data(), scene.pixels.data(), scene.points.size(), T).usable();
      add(rows[3], ok, T, std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
      int r = 4;
      for (const int method : {cv::SOLVEPNP_EPNP, cv::SOLVEPNP_ITERATIVE, cv::SOLVEPNP_SQPNP}) {
        cv::Mat rvec, tvec;
        t0 = Clock::now();
        ok = cv::solvePnP(object, image, K, cv::noArray(), rvec, tvec, false, method);
        const double us = std::chrono::duration<double, std::micro>(Clock::now() - t0).count();
        add(rows[std::size_t(r++)], ok, ok ? from_opencv(rvec, tvec) : T, us);
      }
    }
    for (const Row& row : rows)
      std::printf("| %d | %s | %.3f deg | %.2f mm | %.1f us |\n", n, row.name, median(row.r), median(row.t), median(row.us));
  }
}

struct RansacRow {
  std::string name;
  int success = 0, trials = 0;
  std::vector<double> us, samples;
};

void ransac(int trials) {
  std::printf("\nRANSAC, 200 correspondences, 1 px noise, confidence 0.99, 8 px, %d trials per row, one thread\n\n", trials);
  std::printf("| outliers | method | success (1 deg, 1 cm) | median samples | median time |\n|---|---|---|---|---|\n");
  const cv::Matx33d K(600, 0, 320, 0, 600, 240, 0, 0, 1);
  for (const int percent : {10, 30, 50, 70, 90}) {
    std::vector<RansacRow> rows(5);
    rows[0].name = "posekit (P3P, MSAC, LO), cap 10000";
    rows[1].name = "OpenCV P3P, 10000 iterations";
    rows[2].name = "OpenCV EPnP, 10000 iterations";
    rows[3].name = "OpenCV P3P, default 100 iterations";
    rows[4].name = "OpenCV EPnP, default 100 iterations";
    for (int trial = 0; trial < trials; ++trial) {
      std::mt19937 rng(std::uint32_t(1000 * percent + trial));
      posekit_test::PnpScene<double> scene = posekit_test::make_pnp_scene<double>(rng, 200, percent / 100.0);
      std::normal_distribution<double> noise(0, 1);
      std::vector<cv::Point3d> object;
      std::vector<cv::Point2d> image;
      for (std::size_t i = 0; i < scene.pixels.size(); ++i) {
        if (!scene.is_outlier[i]) scene.pixels[i] += Vector2<double>(noise(rng), noise(rng));
        object.emplace_back(scene.points[i].x(), scene.points[i].y(), scene.points[i].z());
        image.emplace_back(scene.pixels[i].x(), scene.pixels[i].y());
      }
      const auto judge = [&](RansacRow& row, bool ok, const Isometry3<double>& T, double us, double samples) {
        ++row.trials;
        row.us.push_back(us);
        if (samples >= 0) row.samples.push_back(samples);
        if (ok && rotation_error(T.linear(), scene.T_camera_object.linear()) < kPi / 180 &&
            (T.translation() - scene.T_camera_object.translation()).norm() < 0.01)
          ++row.success;
      };
      solve::RansacOptions<double> options;
      options.threshold = 8;
      options.seed = std::uint64_t(trial);
      solve::RansacSummary<double> summary;
      Isometry3<double> T = Isometry3<double>::Identity();
      auto t0 = Clock::now();
      const Status s = pose::solve_pnp_ransac(scene.camera, scene.points.data(), scene.pixels.data(), scene.points.size(), T,
                                              summary, options);
      judge(rows[0], bool(s), T, std::chrono::duration<double, std::micro>(Clock::now() - t0).count(), summary.iterations);
      int r = 1;
      for (const int iterations : {10000, 100})
        for (const int method : {cv::SOLVEPNP_P3P, cv::SOLVEPNP_EPNP}) {
          cv::Mat rvec, tvec, inliers;
          cv::setRNGSeed(trial);
          t0 = Clock::now();
          const bool ok =
              cv::solvePnPRansac(object, image, K, cv::noArray(), rvec, tvec, false, iterations, 8.0f, 0.99, inliers, method);
          const double us = std::chrono::duration<double, std::micro>(Clock::now() - t0).count();
          judge(rows[std::size_t(r++)], ok && !rvec.empty(), ok && !rvec.empty() ? from_opencv(rvec, tvec) : T, us, -1);
        }
    }
    for (const RansacRow& row : rows) {
      char samples[32] = "-";
      if (!row.samples.empty()) std::snprintf(samples, sizeof samples, "%.0f", median(row.samples));
      std::printf("| %d %% | %s | %d / %d | %s | %.0f us |\n", percent, row.name.c_str(), row.success, row.trials, samples,
                  median(row.us));
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  cv::setNumThreads(1);
  int trials = 100000, ransac_trials = 100;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (std::strcmp(argv[i], "--trials") == 0) trials = std::atoi(argv[i + 1]);
    if (std::strcmp(argv[i], "--ransac-trials") == 0) ransac_trials = std::atoi(argv[i + 1]);
  }
  if (trials < 1 || ransac_trials < 1) {
    std::fprintf(stderr, "pnp_study: --trials and --ransac-trials must be >= 1\n");
    return 2;
  }
  minimal_solvers(trials);
  noisy_solvers(std::max(1, ransac_trials * 10));
  ransac(ransac_trials);
  return 0;
}
