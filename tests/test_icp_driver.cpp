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
    Report<S> report;
    const Status s = register_clouds(geometry::make_view(pair.source.points), geometry::make_view(pair.target.points), T, o, &report);
    const auto [deg, dt] = pose_error(T, T_true);
    INFO(to_string(method) << ": " << s.message() << ", " << report.iterations << " it, " << deg << " deg, " << dt * 1000
                           << " mm");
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
    return register_clouds(geometry::make_view(pair.source.points), geometry::make_view(pair.target.points), T, o, &report);
  };
  // The deepest pyramid that still registers: one level more cannot be built (too few
  // points for normals in its voxels).
  int deepest = 0;
  for (int levels = 1; levels <= 7; ++levels) {
    Isometry3<S> T;
    Report<S> report;
    if (run(levels, false, T, report) && report.usable()) deepest = levels;
    else break;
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

TEMPLATE_TEST_CASE("The Report: exact data gives fitness 1, RMSE 0 and a full-rank information matrix", "[icp][report]",
                   float, double) {
  using S = TestType;
  std::mt19937 rng(13);
  const Isometry3<S> T_true = pose_from<S>({S(0.1), S(0), S(0)}, {S(0), S(0.01), S(0)});
  BlobPair<S> pair;
  pair.target.points = sample_blob<S>(rng, 2000);
  pair.source.points = pair.target.points;
  transform_points<S>(T_true.inverse(), pair.source.points);
  KdIcp<PointToPoint<S>, robust::L2<S>, ClosedForm<S>> icp;
  REQUIRE(icp.set_target(pair.target.view()));
  Isometry3<S> T = pose_from<S>({S(0.02), S(0), S(0.01)}, {S(0.002), S(0), S(0)}) * T_true;
  const Report<S> report = icp.align(pair.source.view(), T);
  REQUIRE(report.converged());
  CHECK(report.fitness == S(1));
  CHECK(report.inlier_rmse < S(1e-5) * S(std::is_same_v<S, float> ? 10 : 1));
  CHECK(report.correspondences == 2000);
  CHECK(report.normalized_eigenvalues.minCoeff() > S(0.01));
  CHECK(report.eigenvalues.minCoeff() > S(0));
  CHECK((report.information - report.information.transpose()).norm() <= S(1e-6) * report.information.norm());
  for (std::size_t k = 1; k < report.cost_history.size(); ++k) CHECK(report.cost_history[k] <= report.cost_history[k - 1] * S(1.0001));
}

namespace {
/// Aligns the same pair with 1 and with 2 threads: the iterations and the pose, bit for bit,
/// must agree (the accumulation sums fixed chunks in a fixed order).
template <typename IcpType>
void check_thread_independence(unsigned seed, Options<double> o) {
  using S = double;
  std::mt19937 rng(seed);
  const Isometry3<S> T_true = pose_from<S>({0.2, -0.1, 0.1}, {0.01, 0.02, 0.0});
  BlobPair<S> pair = prepared_pair<S>(rng, T_true);
  o.max_correspondence_distance = 0.05;
  Isometry3<S> T1 = pose_from<S>({0.1, 0, 0}, {0, 0, 0.01}) * T_true, T2 = T1;
  IcpType serial(o);
  o.threads = 2;
  IcpType parallel(o);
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
  check_thread_independence<KdIcp<Gicp<double>>>(17, Options<double>());
}

TEST_CASE("The general path (with a rejector) also does not depend on the thread count", "[icp][threads]") {
  Options<double> o;
  o.kernel_scale = KernelScale::Mad;
  check_thread_independence<KdIcp<PointToPlane<double>, robust::Tukey<double>, solve::GaussNewton<double>, TrimmedRejector>>(18, o);
}

namespace {
/// A prepared pair, a 10 deg + 1 cm start and options with no early stop (8 iterations), for
/// comparing the one-pass iteration with the general path.
template <typename S>
struct OnePassCase {
  Isometry3<S> T_true, start;
  BlobPair<S> pair;
  Options<S> options;
};

template <typename S>
OnePassCase<S> one_pass_case(unsigned seed) {
  std::mt19937 rng(seed);
  OnePassCase<S> c;
  c.T_true = random_pose<S>(rng, 1.0, 0.1);
  c.pair = prepared_pair<S>(rng, c.T_true);
  c.start = pose_from<S>(random_rotation_vector<S>(rng, 10.0 * M_PI / 180.0), Vector3<S>(S(0.01), 0, 0)) * c.T_true;
  c.options.max_correspondence_distance = S(0.05);
  c.options.max_iterations = 8;
  c.options.rotation_tolerance = c.options.translation_tolerance = c.options.relative_cost_tolerance = 0;
  c.options.stall_iterations = 100;
  return c;
}

/// Both ICPs from the case's start: the same iterates and the same Report.
template <typename S, typename OnePass, typename General>
void check_same_iterates(const OnePassCase<S>& c, OnePass& one_pass, General& general) {
  REQUIRE(one_pass.set_target(c.pair.target.view()));
  REQUIRE(general.set_target(c.pair.target.view()));
  Isometry3<S> T1 = c.start, T2 = c.start;
  const Report<S> r1 = one_pass.align(c.pair.source.view(), T1);
  const Report<S> r2 = general.align(c.pair.source.view(), T2);
  REQUIRE(r1.usable());
  REQUIRE(r2.usable());
  CHECK(r1.iterations == r2.iterations);
  CHECK(r1.correspondences == r2.correspondences);
  const S tol = std::is_same_v<S, float> ? S(1e-4) : S(1e-10);  // summation order differs
  for (std::size_t k = 0; k < r1.cost_history.size(); ++k)
    CHECK(std::abs(r1.cost_history[k] - r2.cost_history[k]) <= tol * r2.cost_history[k]);
  CHECK(pose_error(T1, T2).first < (std::is_same_v<S, float> ? 1e-3 : 1e-8));
  CHECK(pose_error(T1, c.T_true).first < 0.1);
  // The final evaluation is also one pass on the one-pass side: the same Report.
  CHECK(r1.inliers == r2.inliers);
  CHECK(r1.fitness == Approx(double(r2.fitness)).epsilon(1e-6));
  CHECK(r1.inlier_rmse == Approx(double(r2.inlier_rmse)).epsilon(double(tol) * 10));
  CHECK(r1.final_cost == Approx(double(r2.final_cost)).epsilon(double(tol) * 10));
  CHECK((r1.information - r2.information).norm() <= S(10) * tol * r2.information.norm());
}

TrimmedRejector keep_all() {  // needs the whole list of pairs: forces the general path
  TrimmedRejector r;
  r.keep_fraction = 1.0;
  return r;
}
}  // namespace

TEMPLATE_TEST_CASE("The one-pass iteration (no rejector, fixed scale) equals associate-then-linearise", "[icp][fused]", float,
                   double) {
  using S = TestType;
  const OnePassCase<S> c = one_pass_case<S>(19);
  KdIcp<PointToPlane<S>, robust::Huber<S>> one_pass(c.options, KdTreeAssociation<S>(), robust::Huber<S>(S(0.01)));
  KdIcp<PointToPlane<S>, robust::Huber<S>, solve::GaussNewton<S>, TrimmedRejector> general(
      c.options, KdTreeAssociation<S>(), robust::Huber<S>(S(0.01)), keep_all());
  check_same_iterates(c, one_pass, general);
}

static_assert(is_pointwise_rejector_v<NoRejection, float> && is_pointwise_rejector_v<MaxDistanceRejector, float> &&
                  is_pointwise_rejector_v<NormalAngleRejector, double> &&
                  is_pointwise_rejector_v<Rejectors<NormalAngleRejector, MaxDistanceRejector>, float>,
              "per-pair rejectors and their compositions are pointwise");
static_assert(!is_pointwise_rejector_v<TrimmedRejector, float> &&
                  !is_pointwise_rejector_v<Rejectors<NormalAngleRejector, TrimmedRejector>, float>,
              "trimming needs the whole list of pairs");

TEMPLATE_TEST_CASE("A pointwise rejector in the one-pass iteration equals it on the stored pairs", "[icp][fused]", float,
                   double) {
  using S = TestType;
  const OnePassCase<S> c = one_pass_case<S>(23);
  // A gate tighter than the association's bound, and a normal-angle gate: both pointwise.
  using Gate = Rejectors<MaxDistanceRejector, NormalAngleRejector>;
  using GateThenTrim = Rejectors<MaxDistanceRejector, NormalAngleRejector, TrimmedRejector>;
  KdIcp<PointToPlane<S>, robust::L2<S>, solve::GaussNewton<S>, Gate> one_pass(
      c.options, KdTreeAssociation<S>(), robust::L2<S>{}, Gate(MaxDistanceRejector{0.02}, NormalAngleRejector{0.7, true}));
  KdIcp<PointToPlane<S>, robust::L2<S>, solve::GaussNewton<S>, GateThenTrim> general(
      c.options, KdTreeAssociation<S>(), robust::L2<S>{},
      GateThenTrim(MaxDistanceRejector{0.02}, NormalAngleRejector{0.7, true}, keep_all()));
  check_same_iterates(c, one_pass, general);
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
  Options<S> o;
  o.max_correspondence_distance = S(0.05);

  auto expect = [&](auto& icp, const CloudView<S>& source, Isometry3<S> T, StatusCode code, Termination termination) {
    const Isometry3<S> before = T;
    const Report<S> report = icp.align(source, T);
    INFO(report.status.message());
    CHECK(report.status.code() == code);
    CHECK(report.termination == termination);
    CHECK_FALSE(report.usable());
    CHECK(std::memcmp(before.matrix().data(), T.matrix().data(), sizeof(S) * 16) == 0);
  };

  KdIcp<PointToPlane<S>> icp(o);
  // No target yet; then an empty target.
  expect(icp, pair.source.view(), start, StatusCode::EmptyInput, Termination::InvalidInput);
  CHECK(icp.set_target(CloudView<S>{}).code() == StatusCode::EmptyInput);
  REQUIRE(icp.set_target(pair.target.view()));

  // Empty and all-NaN sources.
  expect(icp, CloudView<S>{}, start, StatusCode::EmptyInput, Termination::InvalidInput);
  Cloud<S> nan_cloud;
  nan_cloud.points.assign(100, Vector3<S>::Constant(std::numeric_limits<S>::quiet_NaN()));
  expect(icp, nan_cloud.view(), start, StatusCode::EmptyInput, Termination::InvalidInput);

  // NaN / Inf in the initial guess; a non-orthonormal rotation.
  Isometry3<S> bad = start;
  bad.matrix()(0, 3) = std::numeric_limits<S>::quiet_NaN();
  expect(icp, pair.source.view(), bad, StatusCode::NonFinite, Termination::InvalidInput);
  bad = start;
  bad.matrix()(1, 1) = std::numeric_limits<S>::infinity();
  expect(icp, pair.source.view(), bad, StatusCode::NonFinite, Termination::InvalidInput);
  bad = start;
  bad.linear() *= S(2);
  expect(icp, pair.source.view(), bad, StatusCode::InvalidArgument, Termination::InvalidInput);

  // Zero / negative max distance.
  for (const S d : {S(0), S(-1), std::numeric_limits<S>::quiet_NaN()}) {
    icp.options().max_correspondence_distance = d;
    expect(icp, pair.source.view(), start, StatusCode::InvalidArgument, Termination::InvalidInput);
  }
  icp.options().max_correspondence_distance = S(0.05);

  // Fewer than 6 correspondences: 5 source points.
  Cloud<S> five;
  five.points.assign(pair.source.points.begin(), pair.source.points.begin() + 5);
  expect(icp, five.view(), T_true, StatusCode::TooFewCorrespondences, Termination::TooFewCorrespondences);
  // ... or a source far away from the target.
  Cloud<S> far = pair.source;
  for (auto& p : far.points) p += Vector3<S>(S(10), S(0), S(0));
  expect(icp, far.view(), T_true, StatusCode::TooFewCorrespondences, Termination::TooFewCorrespondences);

  // A metric's missing inputs: point-to-plane without target normals, symmetric without source normals.
  Cloud<S> bare_target;
  bare_target.points = pair.target.points;
  KdIcp<PointToPlane<S>> no_normals(o);
  REQUIRE(no_normals.set_target(bare_target.view()));
  expect(no_normals, pair.source.view(), start, StatusCode::InvalidArgument, Termination::InvalidInput);
  Cloud<S> bare_source;
  bare_source.points = pair.source.points;
  KdIcp<Symmetric<S>> symmetric(o);
  REQUIRE(symmetric.set_target(pair.target.view()));
  expect(symmetric, bare_source.view(), start, StatusCode::InvalidArgument, Termination::InvalidInput);
  KdIcp<Gicp<S>> gicp(o);
  REQUIRE(gicp.set_target(bare_target.view()));
  expect(gicp, pair.source.view(), start, StatusCode::InvalidArgument, Termination::InvalidInput);

  // Degenerate geometry: point-to-plane on one plane (3 DoF free), point-to-point on one line (1 free).
  Cloud<S> plane;
  std::uniform_real_distribution<double> u(-0.1, 0.1);
  for (int i = 0; i < 2000; ++i) plane.points.emplace_back(S(u(rng)), S(u(rng)), S(0));
  plane.normals.assign(plane.points.size(), Vector3<S>::UnitZ());
  KdIcp<PointToPlane<S>> on_plane(o);
  REQUIRE(on_plane.set_target(plane.view()));
  const Isometry3<S> small = pose_from<S>({S(0.01), S(0), S(0)}, {S(0), S(0), S(0.002)});
  expect(on_plane, plane.view(), small, StatusCode::Degenerate, Termination::Degenerate);
  Cloud<S> line;
  for (int i = 0; i < 500; ++i) line.points.emplace_back(S(u(rng)), S(0), S(0));
  KdIcp<PointToPoint<S>> on_line(o);
  REQUIRE(on_line.set_target(line.view()));
  expect(on_line, line.view(), small, StatusCode::Degenerate, Termination::Degenerate);
  KdIcp<PointToPoint<S>, robust::L2<S>, ClosedForm<S>> on_line_closed(o);
  REQUIRE(on_line_closed.set_target(line.view()));
  expect(on_line_closed, line.view(), small, StatusCode::Degenerate, Termination::Degenerate);

  // Bad options.
  KdIcp<PointToPlane<S>> bad_options(o);
  REQUIRE(bad_options.set_target(pair.target.view()));
  bad_options.options().min_correspondences = 3;
  expect(bad_options, pair.source.view(), start, StatusCode::InvalidArgument, Termination::InvalidInput);
}
