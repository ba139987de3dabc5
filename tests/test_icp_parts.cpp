// icp/: rejectors, projective association, user-written parts.
#include "icp_test_support.hpp"

#include <limits>
#include <random>
#include <tuple>
#include <vector>

TEST_CASE("Rejectors: distance, normal angle and their composition", "[icp][rejector]") {
  using S = double;
  Cloud<S> source, target;
  for (int i = 0; i < 10; ++i) {
    source.points.emplace_back(i, 0, 0);
    target.points.emplace_back(i, 0, 0);
    source.normals.emplace_back(0, 0, 1);
    target.normals.emplace_back(i % 2 == 0 ? Vector3<S>(0, 0, 1) : Vector3<S>(0, 1, 0));  // odd ones at 90 deg
  }
  const CloudView<S> sv = source.view(), tv = target.view();
  const PairContext<S> ctx{sv, tv, Matrix3<S>::Identity(), Vector3<S>::Zero(), Vector3<S>::Zero()};
  auto kept = [&](const auto& rejector) {  // the sources kept of pairs i -> i at squared distance 0.01 i
    std::vector<std::size_t> out;
    const auto gate = rejector.gate(ctx);
    for (std::size_t i = 0; i < 10; ++i)
      if (gate(Correspondence<S>{i, i, S(i) * S(0.01)})) out.push_back(i);
    return out;
  };
  CHECK(kept(NoRejection{}).size() == 10);
  CHECK(kept(MaxDistanceRejector{0.2}) == std::vector<std::size_t>{0, 1, 2, 3, 4});  // d^2 <= 0.04
  REQUIRE(NormalAngleRejector{}.check(sv, tv));
  CHECK(kept(NormalAngleRejector{}) == std::vector<std::size_t>{0, 2, 4, 6, 8});
  // Turned by 90 deg about x, the source normal z becomes -y: the odd targets' y, unoriented.
  const PairContext<S> turned{sv, tv, Eigen::AngleAxis<S>(S(M_PI / 2), Vector3<S>::UnitX()).toRotationMatrix(),
                              Vector3<S>::Zero(), Vector3<S>::Zero()};
  const auto odd = NormalAngleRejector{0.1, true}.gate(turned);
  CHECK(odd(Correspondence<S>{1, 1, 0}));
  CHECK_FALSE(odd(Correspondence<S>{2, 2, 0}));
  CHECK_FALSE(NormalAngleRejector{0.1, false}.gate(turned)(Correspondence<S>{1, 1, 0}));

  Rejectors<NormalAngleRejector, MaxDistanceRejector> both(NormalAngleRejector{}, MaxDistanceRejector{0.2});
  CHECK(kept(both) == std::vector<std::size_t>{0, 2, 4});
  both.get<MaxDistanceRejector>().max_distance = 0.25;  // d^2 <= 0.0625: i <= 6
  CHECK(kept(both) == std::vector<std::size_t>{0, 2, 4, 6});

  Cloud<S> bare;
  bare.points = target.points;
  CHECK(both.check(sv, bare.view()).code() == StatusCode::InvalidArgument);  // no normals
  CHECK(MaxDistanceRejector{-1}.check(sv, tv).code() == StatusCode::InvalidArgument);
  CHECK(NormalAngleRejector{0}.check(sv, tv).code() == StatusCode::InvalidArgument);
}

TEMPLATE_TEST_CASE("Projective association finds the pixel's point, and projective ICP tracks a small camera motion",
                   "[icp][projective]", float, double) {
  using S = TestType;
  using Cam = camera::Camera<camera::Pinhole<S>>;
  const Cam cam(camera::Pinhole<S>(S(160), S(160), S(79.5), S(59.5), 160, 120));
  Cloud<S> target = render_scene<S>(cam, Isometry3<S>::Identity());
  const Isometry3<S> T_true = pose_from<S>({S(0.01), S(-0.015), S(0.005)}, {S(0.01), S(-0.005), S(0.008)});
  // The source frame is the moved camera: p_target = T_true p_source.
  Cloud<S> source = render_scene<S>(cam, T_true.inverse());
  geometry::KdTree<S> tree(geometry::make_view(target.points));
  PrepareOptions po;
  REQUIRE(prepare_cloud(target, tree, po));

  typename ProjectiveAssociation<Cam>::Options options;
  options.max_distance = S(0.01);
  ProjectiveAssociation<Cam> association(cam, options);
  REQUIRE(association.set_target(target.view()));
  geometry::Neighbor<S> nb;
  const std::size_t j = 60 * 160 + 80;
  REQUIRE(target.points[j].allFinite());
  REQUIRE(association.find(target.points[j], nb));
  CHECK(nb.index == j);
  CHECK(nb.squared_distance == S(0));
  CHECK_FALSE(association.find(Vector3<S>(0, 0, -1), nb));  // behind the camera

  association.options().max_distance = S(0.02);  // silhouette pairs (sphere rim to wall) are farther
  Icp<PointToPlane<S>, ProjectiveAssociation<Cam>, robust::L2<S>, solve::GaussNewton<S>, NormalAngleRejector> icp(
      association, robust::L2<S>{}, NormalAngleRejector{0.5, true});
  icp.solver().options().max_iterations = 30;
  {
    geometry::KdTree<S> stree(geometry::make_view(source.points));
    REQUIRE(prepare_cloud(source, stree, po));
  }
  REQUIRE(icp.set_target(target.view()));
  Isometry3<S> T = Isometry3<S>::Identity();
  const Report<S> report = icp.align(source.view(), T);
  const auto [deg, dt] = pose_error(T, T_true);
  INFO(to_string(report.termination) << " " << report.status.message() << " " << report.iterations << " it, " << deg << " deg, "
                                     << dt * 1000 << " mm");
  REQUIRE(report.converged());
  CHECK(report.iterations < 30);
  CHECK(deg < 0.05);
  CHECK(dt < 0.001);

  // Without a rejector, and a tighter distance.
  association.options().max_distance = S(0.01);
  Icp<PointToPlane<S>, ProjectiveAssociation<Cam>> fused(association);
  fused.solver().options().max_iterations = 30;
  REQUIRE(fused.set_target(target.view()));
  Isometry3<S> T_fused = Isometry3<S>::Identity();
  const Report<S> fused_report = fused.align(source.view(), T_fused);
  const auto [deg_fused, dt_fused] = pose_error(T_fused, T_true);
  INFO("no rejector: " << to_string(fused_report.termination) << " " << fused_report.iterations << " it, " << deg_fused
                       << " deg, " << dt_fused * 1000 << " mm, fitness " << fused_report.fitness);
  REQUIRE(fused_report.converged());
  CHECK(deg_fused < 0.05);
  CHECK(dt_fused < 0.001);
  CHECK(fused_report.fitness > S(0.8));

  Cloud<S> unorganised;
  unorganised.points = target.points;
  CHECK(association.set_target(unorganised.view()).code() == StatusCode::SizeMismatch);
}

TEMPLATE_TEST_CASE("Projective association with a search window finds the nearest valid point of the window", "[icp][projective]",
                   float, double) {
  using S = TestType;
  using Cam = camera::Camera<camera::Pinhole<S>>;
  const Cam cam(camera::Pinhole<S>(S(160), S(160), S(79.5), S(59.5), 160, 120));
  const Cloud<S> target = render_scene<S>(cam, Isometry3<S>::Identity());
  const CloudView<S> view = target.view();
  constexpr int kRadius = 2;
  const S max_distance = S(0.02);
  typename ProjectiveAssociation<Cam>::Options options;
  options.window_radius = kRadius;
  options.max_distance = max_distance;
  ProjectiveAssociation<Cam> association(cam, options);
  REQUIRE(association.set_target(view));
  std::mt19937 rng(7);
  std::uniform_int_distribution<std::size_t> pick(0, target.points.size() - 1);
  std::normal_distribution<S> jitter(S(0), S(0.01));
  int checked = 0, found_some = 0;
  for (int trial = 0; trial < 500; ++trial) {
    const std::size_t j0 = pick(rng);
    if (!target.points[j0].allFinite()) continue;
    const Vector3<S> p = target.points[j0] + draw3<S>(jitter, rng);
    // The oracle: every valid pixel of the window around p's projection.
    Vector2<S> pixel;
    if (!cam.project(p, pixel)) continue;
    const int u0 = std::min(int(pixel.x() + S(0.5)), 159), v0 = std::min(int(pixel.y() + S(0.5)), 119);
    S best = max_distance * max_distance;
    std::size_t best_j = kNoMatch;
    for (int v = std::max(0, v0 - kRadius); v <= std::min(119, v0 + kRadius); ++v)
      for (int u = std::max(0, u0 - kRadius); u <= std::min(159, u0 + kRadius); ++u) {
        const std::size_t j = std::size_t(v) * 160 + std::size_t(u);
        if (!target.points[j].allFinite()) continue;
        const S d2 = (target.points[j] - p).squaredNorm();
        if (d2 < best) {
          best = d2;
          best_j = j;
        }
      }
    geometry::Neighbor<S> a;
    const bool found = association.find(p, a);
    REQUIRE(found == (best_j != kNoMatch));
    ++checked;
    if (!found) continue;
    ++found_some;
    CHECK(a.index == best_j);
    CHECK(a.squared_distance == best);
  }
  CHECK(checked > 300);
  CHECK(found_some > 100);
  geometry::Neighbor<S> nb;
  CHECK_FALSE(association.find(Vector3<S>(0, 0, -1), nb));  // behind the camera
  CHECK_FALSE(association.find(Vector3<S>(10, 0, 1), nb));  // outside the image
}

namespace {
/// find_block() of blocks longer and shorter than icp::kBlock against find() point by point,
/// and against the per-point projection of a camera with zero distortion (the plain pinhole's
/// vectorised arithmetic must equal the general path), on points inside and outside the
/// image, behind the camera, on the camera plane, and with NaN or Inf coordinates.
template <typename S>
void check_find_block(const camera::Pinhole<S>& pinhole) {
  using Plain = camera::Camera<camera::Pinhole<S>>;
  using Distorted = camera::Camera<camera::Pinhole<S>, camera::BrownConrady<S>>;
  const Cloud<S> target = render_scene<S>(Plain(pinhole), Isometry3<S>::Identity());
  typename ProjectiveAssociation<Plain>::Options options;
  options.max_distance = S(100);  // every valid pixel a point lands on matches
  ProjectiveAssociation<Plain> plain(Plain(pinhole), options);
  ProjectiveAssociation<Distorted> general(Distorted(pinhole, camera::BrownConrady<S>()),
                                           typename ProjectiveAssociation<Distorted>::Options{options.max_distance, 0});
  REQUIRE(plain.set_target(target.view()));
  REQUIRE(general.set_target(target.view()));
  std::mt19937 rng(11);
  std::uniform_real_distribution<S> lateral(S(-1.2), S(1.2)), depth(S(-0.5), S(3));
  const S nan = std::numeric_limits<S>::quiet_NaN(), inf = std::numeric_limits<S>::infinity();
  std::vector<Vector3<S>> points;
  for (int i = 0; i < 997; ++i) {
    const S x = lateral(rng);
    const S y = lateral(rng);
    points.emplace_back(x, y, depth(rng));
  }
  for (const Vector3<S>& odd : {Vector3<S>(nan, 0, 1), Vector3<S>(0, nan, 1), Vector3<S>(0, 0, nan), Vector3<S>(inf, 0, 1),
                                Vector3<S>(0, 0, inf), Vector3<S>(0, 0, 0), Vector3<S>(S(0.1), 0, 0), Vector3<S>(0, 0, -inf)})
    points.insert(points.begin() + std::ptrdiff_t(points.size() / 2), odd);
  std::size_t matched = 0, unmatched = 0;
  for (std::size_t b = 0; b < points.size(); b += 50) {
    const std::size_t n = std::min<std::size_t>(50, points.size() - b);
    std::vector<geometry::Neighbor<S>> block(n), other(n);
    std::vector<std::size_t> slots(n), other_slots(n);
    plain.locate_block(points.data() + b, n, slots.data());
    plain.find_block(points.data() + b, slots.data(), n, block.data());
    general.locate_block(points.data() + b, n, other_slots.data());
    general.find_block(points.data() + b, other_slots.data(), n, other.data());
    for (std::size_t k = 0; k < n; ++k) {
      geometry::Neighbor<S> one;
      const bool found = plain.find(points[b + k], one);
      INFO("point " << points[b + k].transpose());
      REQUIRE(block[k].index == (found ? one.index : kNoMatch));
      REQUIRE(other[k].index == block[k].index);
      (found ? matched : unmatched) += 1;
    }
  }
  CHECK(matched > 100);
  CHECK(unmatched > 200);
}
}  // namespace

TEMPLATE_TEST_CASE("Projective association: find_block finds as find does, and as the general camera path does",
                   "[icp][projective]", float, double) {
  check_find_block(camera::Pinhole<TestType>(TestType(160), TestType(160), TestType(79.5), TestType(59.5), 160, 120));
}

namespace {
/// A user's own association: brute-force nearest neighbour (the oracle of the kd-tree).
template <typename S>
struct BruteForceAssociation : PointwiseAssociation<BruteForceAssociation<S>> {
  using Scalar = S;
  CloudView<S> target;
  S max_distance = S(0.05);
  Status set_target(const CloudView<S>& t) {
    target = t;
    return Status::ok();
  }
  bool find(const Vector3<S>& p, geometry::Neighbor<S>& out) const {
    S best = max_distance * max_distance;
    bool found = false;
    for (std::size_t j = 0; j < target.size(); ++j) {
      if (!target.points.valid(j)) continue;
      const S d2 = (target.points[j] - p).squaredNorm();
      if (d2 < best) {
        best = d2;
        out = {j, d2};
        found = true;
      }
    }
    return found;
  }
};
/// A user's own metric: point-to-plane with the plane distance scaled by 2 (same minimiser).
template <typename S>
struct ScaledPointToPlane {
  using Scalar = S;
  static constexpr int kResidualDim = 1;
  static constexpr bool kNeedsSourceNormals = false;
  static constexpr bool kNeedsTargetNormals = true;
  static constexpr bool kNeedsCovariances = false;
  bool evaluate(const PairContext<S>& c, std::size_t, const Vector3<S>& p, std::size_t j, Eigen::Matrix<S, 1, 1>& r,
                Eigen::Matrix<S, 1, 6>* J) const {
    const Vector3<S> n = c.target.normals[j];
    if (!n.allFinite()) return false;
    r(0) = S(2) * n.dot(p - c.target.points[j]);
    if (J) *J = S(2) * n.transpose() * point_jacobian<S>(p - c.pivot);
    return true;
  }
};
}  // namespace

TEST_CASE("A user-written metric and a user-written association drop in", "[icp][policy]") {
  using S = double;
  static_assert(is_metric_v<ScaledPointToPlane<S>> && is_association_v<BruteForceAssociation<S>>);
  static_assert(!is_metric_v<BruteForceAssociation<S>> && !is_association_v<PointToPlane<S>>);
  std::mt19937 rng(8);
  const Isometry3<S> T_true = pose_from<S>({0.1, 0.1, -0.1}, {0.01, 0.0, 0.02});
  BlobPair<S> pair = make_blob_pair<S>(rng, T_true, 1500, 500, 0.0003);
  prepare<S>(pair.target, Vector3<S>::Zero());
  const Isometry3<S> start = pose_from<S>({0.1, 0, 0}, {0.01, 0, 0}) * T_true;

  Icp<ScaledPointToPlane<S>, BruteForceAssociation<S>> user;
  REQUIRE(user.set_target(pair.target.view()));
  Isometry3<S> T_user = start;
  REQUIRE(user.align(pair.source.view(), T_user).usable());

  auto builtin = kd_icp<KdIcp<PointToPlane<S>>>(0.05);
  REQUIRE(builtin.set_target(pair.target.view()));
  Isometry3<S> T_builtin = start;
  REQUIRE(builtin.align(pair.source.view(), T_builtin).usable());

  CHECK(pose_error(T_user, T_true).first < 0.3);
  CHECK(pose_error(T_user, T_builtin).first < 1e-6);
  CHECK(pose_error(T_user, T_builtin).second < 1e-8);
}
