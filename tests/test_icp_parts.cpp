// icp/: rejectors, projective association, user-written parts.
#include "icp_test_support.hpp"

#include <limits>
#include <random>
#include <tuple>
#include <vector>

TEST_CASE("Rejectors: distance, normal angle, trimming and their composition", "[icp][rejector]") {
  using S = double;
  Cloud<S> source, target;
  for (int i = 0; i < 10; ++i) {
    source.points.emplace_back(i, 0, 0);
    target.points.emplace_back(i, 0, 0);
    source.normals.emplace_back(0, 0, 1);
    target.normals.emplace_back(i % 2 == 0 ? Vector3<S>(0, 0, 1) : Vector3<S>(0, 1, 0));  // odd ones at 90 deg
  }
  const CloudView<S> sv = source.view(), tv = target.view();
  const Isometry3<S> I = Isometry3<S>::Identity();
  const RejectionContext<S> ctx{sv, tv, I};
  std::vector<Correspondence<S>> pairs;
  auto fill = [&] {
    pairs.clear();
    for (std::size_t i = 0; i < 10; ++i) pairs.push_back({i, i, S(i) * S(0.01)});  // distance^2 grows with i
  };

  fill();
  CHECK(MaxDistanceRejector{0.2}.apply(ctx, pairs.data(), pairs.size()) == 5);  // d^2 <= 0.04: i <= 4
  CHECK(pairs[4].source == 4);

  fill();
  REQUIRE(NormalAngleRejector{}.check(sv, tv));
  const std::size_t kept = NormalAngleRejector{}.apply(ctx, pairs.data(), pairs.size());
  CHECK(kept == 5);
  for (std::size_t k = 0; k < kept; ++k) CHECK(pairs[k].source % 2 == 0);

  fill();
  const std::size_t trimmed = TrimmedRejector{0.3}.apply(ctx, pairs.data(), pairs.size());
  CHECK(trimmed == 3);
  for (std::size_t k = 0; k < trimmed; ++k) CHECK(pairs[k].source < 3);

  fill();
  Rejectors<NormalAngleRejector, TrimmedRejector> both(NormalAngleRejector{}, TrimmedRejector{0.4});
  const std::size_t n_both = both.apply(ctx, pairs.data(), pairs.size());
  CHECK(n_both == 2);  // 5 even ones, then the best 40%: sources 0 and 2
  for (std::size_t k = 0; k < n_both; ++k) CHECK((pairs[k].source == 0 || pairs[k].source == 2));

  Cloud<S> bare;
  bare.points = target.points;
  CHECK(both.check(sv, bare.view()).code() == StatusCode::InvalidArgument);  // no normals
  CHECK(TrimmedRejector{0.0}.check(sv, tv).code() == StatusCode::InvalidArgument);
  CHECK(MaxDistanceRejector{-1}.check(sv, tv).code() == StatusCode::InvalidArgument);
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

  ProjectiveAssociation<Cam> association(cam);
  REQUIRE(association.set_target(target.view()));
  geometry::Neighbor<S> nb;
  const std::size_t j = 60 * 160 + 80;
  REQUIRE(target.points[j].allFinite());
  REQUIRE(association.find(target.points[j], S(0.01), nb));
  CHECK(nb.index == j);
  CHECK(nb.squared_distance == S(0));
  CHECK_FALSE(association.find(Vector3<S>(0, 0, -1), S(1), nb));  // behind the camera

  Options<S> o;
  o.max_correspondence_distance = S(0.02);  // silhouette pairs (sphere rim to wall) are farther
  o.max_iterations = 30;
  Icp<PointToPlane<S>, ProjectiveAssociation<Cam>, robust::L2<S>, solve::GaussNewton<S>, NormalAngleRejector> icp(
      association, o, robust::L2<S>{}, NormalAngleRejector{0.5, true});
  {
    geometry::KdTree<S> stree(geometry::make_view(source.points));
    REQUIRE(prepare_cloud(source, stree, po));
  }
  REQUIRE(icp.set_target(target.view()));
  Isometry3<S> T = Isometry3<S>::Identity();
  const Report<S> report = icp.align(source.view(), T);
  const auto [deg, dt] = pose_error(T, T_true);
  INFO(to_string(report.termination) << " " << report.status.message() << " " << report.iterations << " it, " << deg << " deg, " << dt * 1000 << " mm");
  REQUIRE(report.converged());
  CHECK(report.iterations < 30);
  CHECK(deg < 0.05);
  CHECK(dt < 0.001);

  // Without a rejector the iteration is one pass (association located and prefetched ahead).
  Options<S> o_fused = o;
  o_fused.max_correspondence_distance = S(0.01);
  Icp<PointToPlane<S>, ProjectiveAssociation<Cam>> fused(association, o_fused);
  REQUIRE(fused.set_target(target.view()));
  Isometry3<S> T_fused = Isometry3<S>::Identity();
  const Report<S> fused_report = fused.align(source.view(), T_fused);
  const auto [deg_fused, dt_fused] = pose_error(T_fused, T_true);
  INFO("one pass: " << to_string(fused_report.termination) << " " << fused_report.iterations << " it, " << deg_fused
                    << " deg, " << dt_fused * 1000 << " mm, fitness " << fused_report.fitness);
  REQUIRE(fused_report.converged());
  CHECK(deg_fused < 0.05);
  CHECK(dt_fused < 0.001);
  CHECK(fused_report.fitness > S(0.8));

  Cloud<S> unorganised;
  unorganised.points = target.points;
  CHECK(association.set_target(unorganised.view()).code() == StatusCode::SizeMismatch);
}

TEMPLATE_TEST_CASE("Projective association with a search window finds the nearest valid point of the window",
                   "[icp][projective]", float, double) {
  using S = TestType;
  using Cam = camera::Camera<camera::Pinhole<S>>;
  const Cam cam(camera::Pinhole<S>(S(160), S(160), S(79.5), S(59.5), 160, 120));
  const Cloud<S> target = render_scene<S>(cam, Isometry3<S>::Identity());
  const CloudView<S> view = target.view();
  constexpr int kRadius = 2;
  typename ProjectiveAssociation<Cam>::Options options;
  options.window_radius = kRadius;
  ProjectiveAssociation<Cam> association(cam, options);
  REQUIRE(association.set_target(view));
  std::mt19937 rng(7);
  std::uniform_int_distribution<std::size_t> pick(0, target.points.size() - 1);
  std::normal_distribution<S> jitter(S(0), S(0.01));
  int checked = 0, found_some = 0;
  for (int trial = 0; trial < 500; ++trial) {
    const std::size_t j0 = pick(rng);
    if (!target.points[j0].allFinite()) continue;
    const Vector3<S> p = target.points[j0] + Vector3<S>(jitter(rng), jitter(rng), jitter(rng));
    // The oracle: every valid pixel of the window around p's projection.
    Vector2<S> pixel;
    if (!cam.project(p, pixel)) continue;
    const int u0 = std::min(int(pixel.x() + S(0.5)), 159), v0 = std::min(int(pixel.y() + S(0.5)), 119);
    const S max_distance = S(0.02);
    S best = max_distance * max_distance;
    std::size_t best_j = kNoSlot;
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
    const std::size_t slot = association.locate(p);
    REQUIRE(slot == std::size_t(v0) * 160 + std::size_t(u0));
    geometry::Neighbor<S> a, b;
    const bool found = association.find(p, max_distance, a);
    REQUIRE(found == (best_j != kNoSlot));
    REQUIRE(association.find_located(slot, p, max_distance, b) == found);
    ++checked;
    if (!found) continue;
    ++found_some;
    CHECK(a.index == best_j);
    CHECK(b.index == best_j);
    CHECK(a.squared_distance == best);
  }
  CHECK(checked > 300);
  CHECK(found_some > 100);
  geometry::Neighbor<S> nb;
  CHECK(association.locate(Vector3<S>(0, 0, -1)) == kNoSlot);  // behind the camera
  CHECK(association.locate(Vector3<S>(10, 0, 1)) == kNoSlot);  // outside the image
  CHECK_FALSE(association.find_located(kNoSlot, Vector3<S>(0, 0, 1), S(1), nb));
}

namespace {
/// locate_block() against locate() point by point, on points inside and outside the image,
/// behind the camera, on the camera plane, and with NaN or Inf coordinates.
template <typename Cam>
void check_locate_block(const Cam& cam) {
  using S = typename Cam::Scalar;
  const Cloud<S> target = render_scene<S>(camera::Camera<camera::Pinhole<S>>(cam.projection()), Isometry3<S>::Identity());
  ProjectiveAssociation<Cam> association(cam);
  REQUIRE(association.set_target(target.view()));
  std::mt19937 rng(11);
  std::uniform_real_distribution<S> lateral(S(-1.2), S(1.2)), depth(S(-0.5), S(3));
  const S nan = std::numeric_limits<S>::quiet_NaN(), inf = std::numeric_limits<S>::infinity();
  std::vector<Vector3<S>> points;
  for (int i = 0; i < 997; ++i) points.emplace_back(lateral(rng), lateral(rng), depth(rng));
  for (const Vector3<S>& odd : {Vector3<S>(nan, 0, 1), Vector3<S>(0, nan, 1), Vector3<S>(0, 0, nan), Vector3<S>(inf, 0, 1),
                                Vector3<S>(0, 0, inf), Vector3<S>(0, 0, 0), Vector3<S>(S(0.1), 0, 0), Vector3<S>(0, 0, -inf)})
    points.insert(points.begin() + std::ptrdiff_t(points.size() / 2), odd);
  std::size_t inside = 0, outside = 0;
  for (std::size_t b = 0; b < points.size(); b += 150) {  // more than a 64-point block, and a last short one
    const std::size_t n = std::min<std::size_t>(150, points.size() - b);
    std::vector<S> x(n), y(n), z(n);
    for (std::size_t k = 0; k < n; ++k) std::tie(x[k], y[k], z[k]) = std::make_tuple(points[b + k].x(), points[b + k].y(), points[b + k].z());
    std::vector<std::size_t> slots(n, 0);
    association.locate_block(x.data(), y.data(), z.data(), n, slots.data());
    for (std::size_t k = 0; k < n; ++k) {
      const Vector3<S>& p = points[b + k];
      const std::size_t expected = p.allFinite() ? association.locate(p) : kNoSlot;
      INFO("point " << p.transpose());
      REQUIRE(slots[k] == expected);
      (expected == kNoSlot ? outside : inside) += 1;
    }
  }
  CHECK(inside > 200);
  CHECK(outside > 200);
}
}  // namespace

TEMPLATE_TEST_CASE("Projective association: locate_block locates as locate does, point by point", "[icp][projective]", float,
                   double) {
  using S = TestType;
  const camera::Pinhole<S> pinhole(S(160), S(160), S(79.5), S(59.5), 160, 120);
  SECTION("distortion-free pinhole (the branch-free path)") { check_locate_block(camera::Camera<camera::Pinhole<S>>(pinhole)); }
  SECTION("with lens distortion (locate per point)") {
    check_locate_block(camera::Camera<camera::Pinhole<S>, camera::BrownConrady<S>>(
        pinhole, camera::BrownConrady<S>(S(-0.28), S(0.09), S(0.0012), S(-0.0007), S(-0.01))));
  }
}

namespace {
/// A user's own association: brute-force nearest neighbour (the oracle of the kd-tree).
template <typename S>
struct BruteForceAssociation {
  using Scalar = S;
  CloudView<S> target;
  Status set_target(const CloudView<S>& t) {
    target = t;
    return Status::ok();
  }
  bool find(const Vector3<S>& p, S max_distance, geometry::Neighbor<S>& out) const {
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
  bool evaluate(const Isometry3<S>& T, const Vector3<S>& pivot, const CloudView<S>& source, std::size_t i,
                const CloudView<S>& target, std::size_t j, Eigen::Matrix<S, 1, 1>& r, Eigen::Matrix<S, 1, 6>* J) const {
    const Vector3<S> n = target.normals[j];
    if (!n.allFinite()) return false;
    const Vector3<S> p = T * Vector3<S>(source.points[i]);
    r(0) = S(2) * n.dot(p - target.points[j]);
    if (J) *J = S(2) * n.transpose() * point_jacobian<S>(p - pivot);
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
  Options<S> o;
  o.max_correspondence_distance = 0.05;
  const Isometry3<S> start = pose_from<S>({0.1, 0, 0}, {0.01, 0, 0}) * T_true;

  Icp<ScaledPointToPlane<S>, BruteForceAssociation<S>> user(o);
  REQUIRE(user.set_target(pair.target.view()));
  Isometry3<S> T_user = start;
  REQUIRE(user.align(pair.source.view(), T_user).usable());

  KdIcp<PointToPlane<S>> builtin(o);
  REQUIRE(builtin.set_target(pair.target.view()));
  Isometry3<S> T_builtin = start;
  REQUIRE(builtin.align(pair.source.view(), T_builtin).usable());

  CHECK(pose_error(T_user, T_true).first < 0.3);
  CHECK(pose_error(T_user, T_builtin).first < 1e-6);
  CHECK(pose_error(T_user, T_builtin).second < 1e-8);
}
