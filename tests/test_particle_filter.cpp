// filter/particle_filter.hpp: the Karcher mean on SE(3), systematic and residual resampling,
// the filter's determinism and its convergence on a known likelihood, with and without
// annealing, and bad input.
#include "support.hpp"
#include "two_object_scene.hpp"

#include <posekit/depth/synthetic.hpp>
#include <posekit/filter/depth_likelihood.hpp>
#include <posekit/filter/multi_object.hpp>
#include <posekit/filter/particle_filter.hpp>

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <vector>

using namespace posekit;
using namespace posekit::filter;

namespace {
template <typename S>
Vector6<S> twist(double a, double b, double c, double d, double e, double f) {
  return (Vector6<S>() << S(a), S(b), S(c), S(d), S(e), S(f)).finished();
}

/// log p(z | x) of a pose measured with Gaussian noise in the tangent space at the truth.
template <typename S>
struct GaussianPose {
  using State = PoseParticle<S>;
  Isometry3<S> truth;
  Vector6<S> sigma;
  S log_likelihood(const State& x) const {
    const Vector6<S> e = se3::log(Isometry3<S>(truth.inverse() * x.T)).cwiseQuotient(sigma);
    return S(-0.5) * e.squaredNorm();
  }
};

template <typename S>
double rotation_deg(const Isometry3<S>& a, const Isometry3<S>& b) {
  return double(se3::rotation_distance(a, b)) * 180 / kPi;
}
}  // namespace

TEMPLATE_TEST_CASE("karcher_mean: the mean of poses spread symmetrically about T0 is T0, with their covariance",
                   "[filter][particle]", float, double) {
  using S = TestType;
  Isometry3<S> T0 = se3::exp(twist<S>(0.1, -0.2, 0.6, 0.3, -0.5, 1.2));
  std::vector<PoseParticle<S>> p;
  std::vector<S> w;
  Matrix6<double> expected = Matrix6<double>::Zero();
  const std::vector<Vector6<S>> offsets = {twist<S>(0.02, 0, 0, 0.1, 0, 0), twist<S>(0, 0.03, 0.01, 0, 0.2, 0),
                                           twist<S>(0, 0, 0.02, 0.05, 0.05, 0.3)};
  for (const Vector6<S>& d : offsets)
    for (S sign : {S(1), S(-1)}) {
      PoseParticle<S> q;
      q.T = T0 * se3::exp(Vector6<S>(sign * d));
      p.push_back(q);
      w.push_back(S(1));
      expected += d.template cast<double>() * d.template cast<double>().transpose() / 6.0;  // each of the 6 weighs 1/6
    }
  Isometry3<S> mean;
  Matrix6<S> C;
  REQUIRE(karcher_mean(p.data(), w.data(), p.size(), mean, &C));
  const double tol = std::is_same<S, float>::value ? 1e-5 : 1e-10;
  CHECK(se3::log(Isometry3<S>(mean * T0.inverse())).norm() < S(tol));
  CHECK((C.template cast<double>() - expected).norm() < 1e3 * tol);
  // Two poses weighted 1 : 3 on one geodesic: the mean is three quarters of the way.
  const Vector6<S> xi = twist<S>(0.05, 0.01, -0.02, 0.2, -0.1, 0.4);
  PoseParticle<S> a, b;
  a.T = T0;
  b.T = T0 * se3::exp(xi);
  const PoseParticle<S> two[2] = {a, b};
  const S weights[2] = {S(1), S(3)};
  REQUIRE(karcher_mean(two, weights, 2, mean));
  CHECK(se3::log(Isometry3<S>(mean * (T0 * se3::exp(Vector6<S>(S(0.75) * xi))).inverse())).norm() < S(10 * tol));
  const S zero[2] = {S(0), S(0)};
  CHECK(karcher_mean(two, zero, 2, mean).code() == StatusCode::EmptyInput);
  CHECK(karcher_mean<S>(nullptr, nullptr, 0, mean).code() == StatusCode::EmptyInput);
}

TEST_CASE("systematic resampling draws each particle floor or ceil of N w times, residual at least floor", "[filter][particle]") {
  const std::size_t n = 50;
  Random random(3);
  std::vector<double> w(n);
  double sum = 0;
  for (std::size_t i = 0; i < n; ++i) sum += (w[i] = (i % 7 == 0) ? 5.0 + random.uniform() : random.uniform());
  for (double& v : w) v /= sum;
  std::vector<std::size_t> out(n);
  for (int trial = 0; trial < 20; ++trial) {
    SystematicResampling{}.resample(w.data(), n, random, out.data());
    std::vector<int> count(n, 0);
    for (std::size_t j : out) ++count[j];
    for (std::size_t i = 0; i < n; ++i) {
      CHECK(count[i] >= int(std::floor(double(n) * w[i])));
      CHECK(count[i] <= int(std::ceil(double(n) * w[i])));
    }
    ResidualResampling{}.resample(w.data(), n, random, out.data());
    std::fill(count.begin(), count.end(), 0);
    for (std::size_t j : out) ++count[j];
    int total = 0;
    for (std::size_t i = 0; i < n; ++i) {
      CHECK(count[i] >= int(std::floor(double(n) * w[i])));
      total += count[i];
    }
    CHECK(total == int(n));
  }
  // Unbiased: over many draws each particle's share approaches its weight.
  std::vector<double> share(n, 0);
  const int draws = 4000;
  for (int t = 0; t < draws; ++t) {
    ResidualResampling{}.resample(w.data(), n, random, out.data());
    for (std::size_t j : out) share[j] += 1.0 / (double(n) * draws);
  }
  for (std::size_t i = 0; i < n; ++i) CHECK(std::abs(share[i] - w[i]) < 0.003);
}

TEMPLATE_TEST_CASE("the pose filter converges on a moving pose from 5 cm / 12 deg away, faster when annealed",
                   "[filter][particle]", float, double) {
  using S = TestType;
  const Vector6<S> step = twist<S>(0.004, -0.002, 0.003, 0.01, 0.015, -0.01);  // per frame
  const Isometry3<S> start_truth = se3::exp(twist<S>(0.05, 0.02, 0.5, 0.2, -0.3, 0.1));
  Se3Diffusion<S> motion;
  motion.sigma = twist<S>(0.01, 0.01, 0.01, 0.03, 0.03, 0.03);
  auto run = [&](int recursions, std::vector<double>& mm, std::vector<double>& deg) {
    PoseParticleFilter<S> filter;
    REQUIRE(filter.status());
    PoseParticle<S> start;
    start.T = se3::exp(twist<S>(0.03, -0.03, 0.025, 0.12, 0.1, -0.12)) * start_truth;  // ~5 cm, ~12 deg
    REQUIRE(filter.reset(start));
    AnnealOptions<S> anneal_options;
    anneal_options.recursions = recursions;
    Isometry3<S> truth = start_truth;
    for (int k = 0; k < 15; ++k) {
      truth = se3::exp(step) * truth;
      const GaussianPose<S> likelihood{truth, twist<S>(0.004, 0.004, 0.004, 0.01, 0.01, 0.01)};
      const AnnealReport<S> r = anneal(filter, motion, likelihood, anneal_options);
      REQUIRE(r.status);
      Isometry3<S> mean;
      REQUIRE(karcher_mean(filter.particles().data(), filter.weights().data(), filter.size(), mean));
      mm.push_back(double((mean.translation() - truth.translation()).norm()) * 1000);
      deg.push_back(rotation_deg(mean, truth));
    }
  };
  std::vector<double> mm1, deg1, mm3, deg3;
  run(1, mm1, deg1);
  run(3, mm3, deg3);
  CAPTURE(mm1, deg1, mm3, deg3);
  WARN("frame 2: " << mm1[2] << " mm / " << deg1[2] << " deg with one recursion, " << mm3[2] << " mm / " << deg3[2]
                   << " deg with three; frames 10-14, the worst: " << *std::max_element(mm1.begin() + 10, mm1.end()) << " mm / "
                   << *std::max_element(deg1.begin() + 10, deg1.end()) << " deg and "
                   << *std::max_element(mm3.begin() + 10, mm3.end()) << " mm / "
                   << *std::max_element(deg3.begin() + 10, deg3.end()) << " deg");
  // Both end near the truth (the likelihood's sigma is 4 mm / 0.6 deg; 200 particles in 6-D).
  for (int k = 10; k < 15; ++k) {
    CHECK(mm1[std::size_t(k)] < 12);
    CHECK(deg1[std::size_t(k)] < 1.5);
    CHECK(mm3[std::size_t(k)] < 5);
    CHECK(deg3[std::size_t(k)] < 1.0);
  }
  // Annealing's shrinking noise closes the start's gap in fewer frames.
  CHECK(mm3[2] < mm1[2]);
  CHECK(deg3[2] < deg1[2]);
}

TEST_CASE("the particle filter is deterministic for a seed, and refuses bad input with the state unchanged",
          "[filter][particle][status]") {
  using S = double;
  const GaussianPose<S> likelihood{Isometry3<S>::Identity(), Vector6<S>::Constant(0.01)};
  Se3Diffusion<S> motion;
  motion.velocity_gain = S(0.5);
  motion.zoom_sigma = S(0.01);
  PoseParticle<S> start;
  start.T.translation() = Vector3<S>(0, 0, 0.5);
  PoseParticleFilter<S> a, b;
  REQUIRE(a.reset(start));
  REQUIRE(b.reset(start));
  for (int k = 0; k < 3; ++k) {
    REQUIRE(anneal(a, motion, likelihood).status);
    REQUIRE(anneal(b, motion, likelihood).status);
  }
  for (std::size_t i = 0; i < a.size(); ++i) CHECK(a.particles()[i].T.isApprox(b.particles()[i].T, 0));

  // A likelihood that rules out everything: NumericalFailure, the weights unchanged.
  struct Impossible {
    using State = PoseParticle<S>;
    S log_likelihood(const State&) const { return -std::numeric_limits<S>::infinity(); }
  };
  const std::vector<S> before = a.weights();
  CHECK(a.weigh(Impossible{}).code() == StatusCode::NumericalFailure);
  CHECK(a.weights() == before);
  CHECK(a.weigh(likelihood, S(0)).code() == StatusCode::InvalidArgument);
  CHECK(a.weigh(likelihood, std::numeric_limits<S>::quiet_NaN()).code() == StatusCode::InvalidArgument);
  CHECK(a.weights() == before);
  std::vector<PoseParticle<S>> three(3);
  CHECK(a.reset(three.data(), three.size()).code() == StatusCode::SizeMismatch);
  AnnealOptions<S> bad;
  bad.recursions = 0;
  CHECK(anneal(a, motion, likelihood, bad).status.code() == StatusCode::InvalidArgument);
  ParticleFilterOptions<S> none;
  none.particles = 0;
  PoseParticleFilter<S> empty(none);
  CHECK(empty.status().code() == StatusCode::InvalidArgument);
  CHECK(empty.reset(start).code() == StatusCode::InvalidArgument);
  // Effective sample size: N for equal weights.
  REQUIRE(a.reset(start));
  CHECK(a.effective_sample_size() == Approx(double(a.size())));
}

TEMPLATE_TEST_CASE("DepthLikelihood peaks at the true pose, and the filter with it finds the synthetic part from 3 cm / 8 deg",
                   "[filter][particle][depth]", float, double) {
  using S = TestType;
  typename depth::SyntheticSequence<S>::Options so;
  so.occluder = false;
  depth::SyntheticSequence<S> seq(so);
  Image<S> frame;
  Isometry3<S> truth;
  REQUIRE(seq.frame(10, frame, truth));
  DepthLikelihood<camera::PinholeCamera<S>> likelihood(seq.camera());
  const Isometry3<S> off = se3::exp(twist<S>(0.02, -0.015, 0.015, 0.08, -0.08, 0.06)) * truth;  // ~3 cm, ~8 deg
  REQUIRE(likelihood.prepare(frame.view(), seq.model().view(), off));
  PoseParticle<S> at_truth, at_off;
  at_truth.T = truth;
  at_off.T = off;
  CHECK(likelihood.log_likelihood(at_truth) > likelihood.log_likelihood(at_off) + S(5));
  for (int axis = 0; axis < 6; ++axis) {  // 1 cm or 3 deg along any axis costs likelihood
    Vector6<S> d = Vector6<S>::Zero();
    d(axis) = axis < 3 ? S(0.01) : S(0.05);
    PoseParticle<S> moved;
    moved.T = truth * se3::exp(d);
    CHECK(likelihood.log_likelihood(moved) < likelihood.log_likelihood(at_truth));
  }
  // The filter on this frame alone: five frames' worth of annealed recursions from `off`.
  PoseParticleFilter<S> pf;
  PoseParticle<S> start;
  start.T = off;
  REQUIRE(pf.reset(start));
  Se3Diffusion<S> motion;
  motion.sigma = twist<S>(0.01, 0.01, 0.01, 0.04, 0.04, 0.04);
  AnnealOptions<S> options;
  options.recursions = 4;
  Isometry3<S> mean = off;
  for (int round = 0; round < 5; ++round) {
    REQUIRE(likelihood.prepare(frame.view(), seq.model().view(), mean));
    REQUIRE(anneal(pf, motion, likelihood, options).status);
    REQUIRE(karcher_mean(pf.particles().data(), pf.weights().data(), pf.size(), mean));
  }
  const double mm = double((mean.translation() - truth.translation()).norm()) * 1000, deg = rotation_deg(mean, truth);
  WARN("the depth likelihood's filter from 3 cm / 8 deg: " << mm << " mm / " << deg << " deg after 5 x 4 recursions");
  CHECK(mm < 5);
  CHECK(deg < 3);  // a particle filter's resolution: the refinement below reaches ICP's
  // The same with the 5 heaviest particles refined by the depth tracker's ICP per recursion.
  depth::DepthTracker<camera::PinholeCamera<S>> tracker(seq.camera());
  REQUIRE(tracker.set_model(seq.model().view()));
  REQUIRE(tracker.prepare_hypotheses(frame.view()));
  TrackerRefiner<decltype(tracker)> refiner{&tracker, 0, S(0.3)};
  options.refine = 5;
  REQUIRE(pf.reset(start));
  mean = off;
  std::size_t refined = 0;
  for (int round = 0; round < 2; ++round) {
    REQUIRE(likelihood.prepare(frame.view(), seq.model().view(), mean));
    const AnnealReport<S> r = anneal(pf, motion, likelihood, options, &refiner);
    REQUIRE(r.status);
    refined += r.refined;
    REQUIRE(karcher_mean(pf.particles().data(), pf.weights().data(), pf.size(), mean));
  }
  const double refined_mm = double((pf.best().T.translation() - truth.translation()).norm()) * 1000;
  const double refined_deg = rotation_deg(pf.best().T, truth);
  WARN("with 5 particles refined per recursion: the best " << refined_mm << " mm / " << refined_deg
                                                           << " deg after 2 x 4 recursions (" << refined << " refinements)");
  CHECK(refined > 20);
  // In 2 rounds instead of 5, nearer than the filter without refinement; the likelihood's
  // resolution, not ICP's, now bounds the weights' choice.
  CHECK(refined_deg < deg);
  CHECK(refined_mm < 2);
  CHECK(refined_deg < 1.5);
  // Before prepare, and after a failed one, nothing is likely.
  DepthLikelihood<camera::PinholeCamera<S>> fresh(seq.camera());
  CHECK(fresh.log_likelihood(at_truth) == -std::numeric_limits<S>::infinity());
  Image<S> small(10, 10, S(1));
  CHECK(fresh.prepare(small.view(), seq.model().view(), truth).code() == StatusCode::SizeMismatch);
  Isometry3<S> behind = truth;
  behind.translation().z() = S(-1);
  CHECK(fresh.prepare(frame.view(), seq.model().view(), behind).code() == StatusCode::TooFewCorrespondences);
  CHECK(fresh.log_likelihood(at_truth) == -std::numeric_limits<S>::infinity());
  // A refiner with its own model switches the shared tracker to it and refines against the
  // same prepared frame: from the truth moved 1 cm, the part is found again.
  const render::Mesh<S> other = render::make_box<S>(Vector3<S>(S(0.05), S(0.05), S(0.05)));
  REQUIRE(tracker.set_model(other.view()));
  const render::MeshView<S> part = seq.model().view();
  TrackerRefiner<decltype(tracker)> switching{&tracker, 0, S(0.3), &part};
  PoseParticle<S> moved;
  moved.T = truth;
  moved.T.translation().x() += S(0.01);
  REQUIRE(switching.refine(moved));
  CHECK(tracker.model().vertices == part.vertices);
  CHECK(double((moved.T.translation() - truth.translation()).norm()) * 1000 < 3);
}

TEMPLATE_TEST_CASE("MultiObjectTracker follows two objects at once from 1.5 cm / 5 deg off, sharing the frame's preparation",
                   "[filter][particle][depth]", float, double) {
  using S = TestType;
  posekit_test::TwoObjectScene<S> scene;
  const camera::PinholeCamera<S> camera(scene.pinhole);
  MultiObjectOptions<S> o;
  o.tracker.filter.particles = 200;
  o.tracker.anneal.refine = 3;
  MultiObjectTracker<camera::PinholeCamera<S>> tracker(camera, o);
  REQUIRE(tracker.status());
  const Isometry3<S> off[2] = {se3::exp(twist<S>(0.01, -0.008, 0.008, 0.05, -0.05, 0.04)) * scene.pose(0, 0),
                               se3::exp(twist<S>(-0.01, 0.008, -0.008, -0.05, 0.04, 0.05)) * scene.pose(1, 0)};
  Image<S> depth;
  scene.frame(0, depth);
  CHECK(tracker.track(depth.view()).code() == StatusCode::InvalidArgument);  // no object yet
  REQUIRE(tracker.add(scene.part.view(), off[0]));
  REQUIRE(tracker.add(scene.block.view(), off[1]));
  std::size_t refined = 0;
  for (int k = 0; k < 6; ++k) {
    scene.frame(k, depth);
    REQUIRE(tracker.track(depth.view()));
    for (std::size_t i = 0; i < 2; ++i) refined += tracker.report(i).refined;
  }
  for (std::size_t i = 0; i < 2; ++i) {
    const Isometry3<S>& T = tracker.report(i).T_camera_object;
    const Isometry3<S> truth = scene.pose(int(i), 5);
    const double mm = double((T.translation() - truth.translation()).norm()) * 1000, deg = rotation_deg(T, truth);
    INFO("object " << i << ": " << mm << " mm / " << deg << " deg after 6 frames, " << to_string(tracker.report(i).reason));
    CHECK(mm < 3);
    CHECK(deg < 1.5);
    CHECK(tracker.report(i).state == TrackingState::Tracking);
  }
  CHECK(refined > 0);  // the shared tracker refined both objects' particles
  // Bad input: the objects and their reports unchanged.
  const Isometry3<S> before = tracker.report(1).T_camera_object;
  Image<S> small(320, 240, S(1));
  CHECK(tracker.track(small.view()).code() == StatusCode::SizeMismatch);
  Isometry3<S> behind = off[0];
  behind.translation().z() = S(-0.5);
  CHECK(tracker.add(scene.part.view(), behind).code() == StatusCode::BehindCamera);
  CHECK(tracker.size() == 2);
  CHECK(tracker.reset(2, off[0]).code() == StatusCode::InvalidArgument);
  CHECK(tracker.reset(0, behind).code() == StatusCode::BehindCamera);
  CHECK(tracker.report(1).T_camera_object.isApprox(before));
  // An object out of view: Lost with the likelihood's reason, its pose kept; the other tracks.
  Isometry3<S> away = scene.pose(0, 6);
  away.translation().x() = S(3);
  REQUIRE(tracker.reset(0, away));
  scene.frame(6, depth);
  REQUIRE(tracker.track(depth.view()));
  CHECK(tracker.report(0).state == TrackingState::Lost);
  CHECK(tracker.report(0).status.code() == StatusCode::TooFewCorrespondences);
  CHECK(tracker.report(0).T_camera_object.isApprox(away));
  CHECK(tracker.report(1).state == TrackingState::Tracking);
  // Bad options are refused at construction.
  MultiObjectOptions<S> bad = o;
  bad.likelihood.truncation = S(0);
  CHECK(MultiObjectTracker<camera::PinholeCamera<S>>(camera, bad).status().code() == StatusCode::InvalidArgument);
  bad = o;
  bad.refine_level = 7;
  CHECK(MultiObjectTracker<camera::PinholeCamera<S>>(camera, bad).status().code() == StatusCode::InvalidArgument);
}
