// icp/: register_clouds, the Report, thread independence, the one-pass iteration, bad input.
#include "icp_test_support.hpp"

TEMPLATE_TEST_CASE("register_clouds converges from 30 deg with every method", "[icp][register]", float, double) {
  using S = TestType;
  std::mt19937 rng(21);
  const Isometry3<S> T_true = pose_from<S>({S(0.3), S(0.2), S(-0.4)}, {S(0.03), S(0.01), S(-0.02)});
  BlobPair<S> pair = make_blob_pair<S>(rng, T_true, 20000, 15000, 0.0005);
  for (const Method method : {Method::PointToPoint, Method::PointToPlane, Method::Symmetric, Method::Gicp}) {
    RegistrationOptions<S> o;
    o.method = method;
    o.voxel_size = S(0.003);
    o.max_correspondence_distance = S(0.01);
    Isometry3<S> T = pose_from<S>(random_rotation_vector<S>(rng, 30.0 * M_PI / 180.0), Vector3<S>(S(0.01), 0, 0)) * T_true;
    const Report<S> report =
        register_clouds(geometry::make_view(pair.source.points), geometry::make_view(pair.target.points), T, o);
    const auto [deg, dt] = pose_error(T, T_true);
    INFO(to_string(method) << ": " << report.status.message() << ", " << report.iterations << " it, " << deg << " deg, "
                           << dt * 1000 << " mm");
    REQUIRE(report.usable());
    CHECK(deg < 0.3);
    CHECK(dt < 0.001);
  }
}

TEST_CASE("register_clouds: compare_deeper_pyramid without a buildable extra level gives the plain result", "[icp][register]") {
  using S = double;
  std::mt19937 rng(5);
  const Isometry3<S> T_true = pose_from<S>({S(0.1), S(0.05), S(-0.1)}, {S(0.01), S(0), S(0)});
  BlobPair<S> pair = make_blob_pair<S>(rng, T_true, 4000, 3000, 0.0005);
  RegistrationOptions<S> o;
  o.voxel_size = S(0.003);
  o.max_correspondence_distance = S(0.01);
  o.compare_deeper_pyramid = false;
  const Isometry3<S> start = pose_from<S>({S(0.1), S(0), S(0)}, {S(0.005), S(0), S(0)}) * T_true;
  auto run = [&](int levels, bool compare, Isometry3<S>& T, Report<S>& report) {
    o.levels = levels;
    o.compare_deeper_pyramid = compare;
    T = start;
    report = register_clouds(geometry::make_view(pair.source.points), geometry::make_view(pair.target.points), T, o);
    return report.status.is_ok();
  };
  // The deepest pyramid that still registers: one level more cannot be built (too few
  // points for normals in its voxels).
  int deepest = 0;
  for (int levels = 1; levels <= 7; ++levels) {
    Isometry3<S> T;
    Report<S> report;
    if (run(levels, false, T, report))
      deepest = levels;
    else
      break;
  }
  REQUIRE(deepest >= 2);
  REQUIRE(deepest < 7);
  Isometry3<S> T_plain, T_compared;
  Report<S> plain, compared;
  REQUIRE(run(deepest, false, T_plain, plain));
  REQUIRE(run(deepest, true, T_compared, compared));
  CHECK(T_compared.matrix() == T_plain.matrix());
  CHECK(compared.fitness == plain.fitness);
  const auto [deg, dt] = pose_error(T_compared, T_true);
  CHECK(deg < 0.3);
  CHECK(dt < 0.001);
}

TEMPLATE_TEST_CASE("The Report: exact data gives fitness 1, RMSE 0 and a full-rank information matrix", "[icp][report]", float,
                   double) {
  using S = TestType;
  std::mt19937 rng(13);
  const Isometry3<S> T_true = pose_from<S>({S(0.1), S(0), S(0)}, {S(0), S(0.01), S(0)});
  BlobPair<S> pair;
  pair.target.points = sample_blob<S>(rng, 2000);
  pair.source.points = pair.target.points;
  transform_points<S>(T_true.inverse(), pair.source.points);
  KdIcp<PointToPoint<S>> icp;
  REQUIRE(icp.set_target(pair.target.view()));
  Isometry3<S> T = pose_from<S>({S(0.02), S(0), S(0.01)}, {S(0.002), S(0), S(0)}) * T_true;
  const Report<S> report = icp.align(pair.source.view(), T);
  REQUIRE(report.converged());
  CHECK(report.fitness == S(1));
  CHECK(report.inlier_rmse < S(1e-5) * S(std::is_same_v<S, float> ? 10 : 1));
  CHECK(report.correspondences == 2000);
  CHECK(report.normalized_eigenvalues.minCoeff() > S(0.01));
  CHECK(report.rank == 6);
  CHECK((report.information - report.information.transpose()).norm() <= S(1e-6) * report.information.norm());
  // Non-increasing, to the rounding of the exact fit (a cost near 0 moves by its last bits).
  const S floor = S(1e-9) * report.cost_history.front();
  for (std::size_t k = 1; k < report.cost_history.size(); ++k)
    CHECK(report.cost_history[k] <= report.cost_history[k - 1] * S(1.0001) + floor);
}

namespace {
/// Aligns the same pair with 1 and with 2 threads: the iterations and the pose, bit for bit,
/// must agree (the passes sum fixed chunks in a fixed order).
template <typename IcpType>
void check_thread_independence(unsigned seed, const KernelSchedule<double>& schedule) {
  using S = double;
  std::mt19937 rng(seed);
  const Isometry3<S> T_true = pose_from<S>({0.2, -0.1, 0.1}, {0.01, 0.02, 0.0});
  BlobPair<S> pair = prepared_pair<S>(rng, T_true);
  Isometry3<S> T1 = pose_from<S>({0.1, 0, 0}, {0, 0, 0.01}) * T_true, T2 = T1;
  auto serial = kd_icp<IcpType>(0.05), parallel = kd_icp<IcpType>(0.05);
  serial.options().schedule = parallel.options().schedule = schedule;
  parallel.options().threads = 2;
  REQUIRE(serial.set_target(pair.target.view()));
  REQUIRE(parallel.set_target(pair.target.view()));
  const Report<S> r1 = serial.align(pair.source.view(), T1);
  const Report<S> r2 = parallel.align(pair.source.view(), T2);
  REQUIRE(r1.usable());
  CHECK(r1.iterations == r2.iterations);
  CHECK(std::memcmp(T1.matrix().data(), T2.matrix().data(), sizeof(S) * 16) == 0);
}
}  // namespace

TEST_CASE("Results do not depend on the thread count", "[icp][threads]") {
  check_thread_independence<KdIcp<Gicp<double>>>(17, KernelSchedule<double>());
}

TEST_CASE("Stored pairs (a MAD scale) and a rejector also do not depend on the thread count", "[icp][threads]") {
  KernelSchedule<double> mad;
  mad.estimate = KernelSchedule<double>::Estimate::Mad;
  check_thread_independence<KdIcp<PointToPlane<double>, robust::Tukey<double>, solve::GaussNewton<double>, NormalAngleRejector>>(
      18, mad);
}

namespace {
/// A prepared pair, a 10 deg + 1 cm start, and an Icp with no early stop (8 iterations), for
/// comparing the one-pass linearisation with the one over stored pairs.
template <typename S>
struct OnePassCase {
  Isometry3<S> T_true, start;
  BlobPair<S> pair;
};

template <typename S>
OnePassCase<S> one_pass_case(unsigned seed) {
  std::mt19937 rng(seed);
  OnePassCase<S> c;
  c.T_true = random_pose<S>(rng, 1.0, 0.1);
  c.pair = prepared_pair<S>(rng, c.T_true);
  c.start = pose_from<S>(random_rotation_vector<S>(rng, 10.0 * M_PI / 180.0), Vector3<S>(S(0.01), 0, 0)) * c.T_true;
  return c;
}

/// An Icp of the case: 8 iterations, no tolerance, no stall; with `stored`, a schedule that
/// stores the pairs first (Mad with an L2 kernel, whose scale changes nothing).
template <typename IcpType, typename S = typename IcpType::Scalar>
IcpType case_icp(bool stored, typename IcpType::Rejector rejector = typename IcpType::Rejector()) {
  IcpType icp = kd_icp<IcpType>(S(0.05), 8, typename IcpType::Kernel(), std::move(rejector));
  solve::Options<S>& o = icp.solver().options();
  o.rotation_tolerance = o.translation_tolerance = o.relative_cost_tolerance = 0;
  o.stall_iterations = 0;
  if (stored) icp.options().schedule.estimate = KernelSchedule<S>::Estimate::Mad;
  return icp;
}

/// Both ICPs from the case's start: the same iterates and the same Report.
template <typename S, typename OnePass, typename Stored>
void check_same_iterates(const OnePassCase<S>& c, OnePass& one_pass, Stored& stored) {
  REQUIRE(one_pass.set_target(c.pair.target.view()));
  REQUIRE(stored.set_target(c.pair.target.view()));
  Isometry3<S> T1 = c.start, T2 = c.start;
  const Report<S> r1 = one_pass.align(c.pair.source.view(), T1);
  const Report<S> r2 = stored.align(c.pair.source.view(), T2);
  REQUIRE(r1.usable());
  REQUIRE(r2.usable());
  CHECK(r1.iterations == r2.iterations);
  CHECK(r1.correspondences == r2.correspondences);
  const S tol = std::is_same_v<S, float> ? S(1e-4) : S(1e-10);  // the chunks, so the summation order, differ
  REQUIRE(r1.cost_history.size() == r2.cost_history.size());
  for (std::size_t k = 0; k < r1.cost_history.size(); ++k)
    CHECK(std::abs(r1.cost_history[k] - r2.cost_history[k]) <= tol * r2.cost_history[k]);
  CHECK(pose_error(T1, T2).first < (std::is_same_v<S, float> ? 1e-3 : 1e-8));
  CHECK(pose_error(T1, c.T_true).first < 0.1);
  CHECK(r1.inliers == r2.inliers);
  CHECK(r1.fitness == Approx(double(r2.fitness)).epsilon(1e-6));
  CHECK(r1.inlier_rmse == Approx(double(r2.inlier_rmse)).epsilon(double(tol) * 10));
  CHECK(r1.final_cost == Approx(double(r2.final_cost)).epsilon(double(tol) * 10));
  CHECK((r1.information - r2.information).norm() <= S(10) * tol * r2.information.norm());
}
}  // namespace

TEMPLATE_TEST_CASE("One pass over the source equals the pass over stored pairs", "[icp][pass]", float, double) {
  using S = TestType;
  const OnePassCase<S> c = one_pass_case<S>(19);
  auto one_pass = case_icp<KdIcp<PointToPlane<S>>>(false);
  auto stored = case_icp<KdIcp<PointToPlane<S>>>(true);
  check_same_iterates(c, one_pass, stored);
}

TEMPLATE_TEST_CASE("A rejector gates the same pairs in one pass and on stored pairs", "[icp][pass]", float, double) {
  using S = TestType;
  const OnePassCase<S> c = one_pass_case<S>(23);
  // A gate tighter than the association's bound, and a normal-angle gate.
  using Gate = Rejectors<MaxDistanceRejector, NormalAngleRejector>;
  using GatedIcp = KdIcp<PointToPlane<S>, robust::L2<S>, solve::GaussNewton<S>, Gate>;
  auto one_pass = case_icp<GatedIcp>(false, Gate(MaxDistanceRejector{0.02}, NormalAngleRejector{0.7, true}));
  auto stored = case_icp<GatedIcp>(true, Gate(MaxDistanceRejector{0.02}, NormalAngleRejector{0.7, true}));
  check_same_iterates(c, one_pass, stored);
  Isometry3<S> T = c.start;
  const Report<S> report = one_pass.align(c.pair.source.view(), T);
  CHECK(report.correspondences < report.valid_source);  // the gates dropped pairs
}

TEMPLATE_TEST_CASE("Bad ICP input returns its Status and leaves the pose unchanged", "[icp][status]", float, double) {
  using S = TestType;
  std::mt19937 rng(19);
  const Isometry3<S> T_true = pose_from<S>({S(0.1), S(0), S(0)}, {S(0), S(0), S(0)});
  BlobPair<S> pair = prepared_pair<S>(rng, T_true);
  const Isometry3<S> start = pose_from<S>({S(0.05), S(0.02), S(0)}, {S(0.001), S(0), S(0)});

  auto expect = [&](auto& icp, const CloudView<S>& source, Isometry3<S> T, StatusCode code) {
    const Isometry3<S> before = T;
    const Report<S> report = icp.align(source, T);
    INFO(report.status.message());
    CHECK(report.status.code() == code);
    CHECK(report.termination == solve::Termination::Failed);
    CHECK_FALSE(report.usable());
    CHECK(std::memcmp(before.matrix().data(), T.matrix().data(), sizeof(S) * 16) == 0);
  };

  auto icp = kd_icp<KdIcp<PointToPlane<S>>>(S(0.05));
  // No target yet; then an empty target.
  expect(icp, pair.source.view(), start, StatusCode::EmptyInput);
  CHECK(icp.set_target(CloudView<S>{}).code() == StatusCode::EmptyInput);
  REQUIRE(icp.set_target(pair.target.view()));

  // Empty and all-NaN sources.
  expect(icp, CloudView<S>{}, start, StatusCode::EmptyInput);
  Cloud<S> nan_cloud;
  nan_cloud.points.assign(100, Vector3<S>::Constant(std::numeric_limits<S>::quiet_NaN()));
  expect(icp, nan_cloud.view(), start, StatusCode::EmptyInput);

  // NaN / Inf in the initial guess; a non-orthonormal rotation.
  Isometry3<S> bad = start;
  bad.matrix()(0, 3) = std::numeric_limits<S>::quiet_NaN();
  expect(icp, pair.source.view(), bad, StatusCode::NonFinite);
  bad = start;
  bad.matrix()(1, 1) = std::numeric_limits<S>::infinity();
  expect(icp, pair.source.view(), bad, StatusCode::NonFinite);
  bad = start;
  bad.linear() *= S(2);
  expect(icp, pair.source.view(), bad, StatusCode::InvalidArgument);

  // Zero / negative / NaN max distance: refused by set_target, which every align() then reports.
  for (const S d : {S(0), S(-1), std::numeric_limits<S>::quiet_NaN()}) {
    auto bounded = kd_icp<KdIcp<PointToPlane<S>>>(d);
    CHECK(bounded.set_target(pair.target.view()).code() == StatusCode::InvalidArgument);
    expect(bounded, pair.source.view(), start, StatusCode::InvalidArgument);
  }

  // Fewer than 6 correspondences: 5 source points.
  Cloud<S> five;
  five.points.assign(pair.source.points.begin(), pair.source.points.begin() + 5);
  expect(icp, five.view(), T_true, StatusCode::TooFewCorrespondences);
  // ... or a source far away from the target.
  Cloud<S> far = pair.source;
  for (auto& p : far.points) p += Vector3<S>(S(10), S(0), S(0));
  expect(icp, far.view(), T_true, StatusCode::TooFewCorrespondences);

  // A metric's missing inputs: point-to-plane without target normals, symmetric without source normals.
  Cloud<S> bare_target;
  bare_target.points = pair.target.points;
  auto no_normals = kd_icp<KdIcp<PointToPlane<S>>>(S(0.05));
  REQUIRE(no_normals.set_target(bare_target.view()));
  expect(no_normals, pair.source.view(), start, StatusCode::InvalidArgument);
  Cloud<S> bare_source;
  bare_source.points = pair.source.points;
  auto symmetric = kd_icp<KdIcp<Symmetric<S>>>(S(0.05));
  REQUIRE(symmetric.set_target(pair.target.view()));
  expect(symmetric, bare_source.view(), start, StatusCode::InvalidArgument);
  auto gicp = kd_icp<KdIcp<Gicp<S>>>(S(0.05));
  REQUIRE(gicp.set_target(bare_target.view()));
  expect(gicp, pair.source.view(), start, StatusCode::InvalidArgument);

  // Degenerate geometry: point-to-plane on one plane (3 DoF free), point-to-point on one line (1 free).
  Cloud<S> plane;
  std::uniform_real_distribution<double> u(-0.1, 0.1);
  for (int i = 0; i < 2000; ++i) {
    const double x = u(rng);
    plane.points.emplace_back(S(x), S(u(rng)), S(0));
  }
  plane.normals.assign(plane.points.size(), Vector3<S>::UnitZ());
  auto on_plane = kd_icp<KdIcp<PointToPlane<S>>>(S(0.05));
  REQUIRE(on_plane.set_target(plane.view()));
  const Isometry3<S> small = pose_from<S>({S(0.01), S(0), S(0)}, {S(0), S(0), S(0.002)});
  expect(on_plane, plane.view(), small, StatusCode::Degenerate);
  Cloud<S> line;
  for (int i = 0; i < 500; ++i) line.points.emplace_back(S(u(rng)), S(0), S(0));
  auto on_line = kd_icp<KdIcp<PointToPoint<S>>>(S(0.05));
  REQUIRE(on_line.set_target(line.view()));
  expect(on_line, line.view(), small, StatusCode::Degenerate);

  // Bad options: the driver's, the schedule's, the solver's.
  auto bad_options = kd_icp<KdIcp<PointToPlane<S>>>(S(0.05));
  REQUIRE(bad_options.set_target(pair.target.view()));
  bad_options.options().min_correspondences = 3;
  expect(bad_options, pair.source.view(), start, StatusCode::InvalidArgument);
  bad_options.options().min_correspondences = 6;
  bad_options.options().schedule.anneal_factor = S(0.5);
  expect(bad_options, pair.source.view(), start, StatusCode::InvalidArgument);
  bad_options.options().schedule.anneal_factor = S(1);
  bad_options.solver().options().max_iterations = -1;
  expect(bad_options, pair.source.view(), start, StatusCode::InvalidArgument);
}
