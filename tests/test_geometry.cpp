// geometry/: point-cloud views, the kd-tree against a brute-force oracle, closed-form alignment.
#include "support.hpp"

#include <posekit/geometry/alignment.hpp>
#include <posekit/geometry/kdtree.hpp>
#include <posekit/geometry/normals.hpp>
#include <posekit/geometry/point_cloud.hpp>
#include <posekit/geometry/voxel_grid.hpp>

#include <catch2/catch.hpp>

#include <algorithm>
#include <array>
#include <map>
#include <vector>

using namespace posekit;
using namespace posekit::geometry;
using namespace posekit_test;

namespace {
template <typename S>
std::vector<Vector3<S>> random_cloud(std::mt19937& rng, int n, double extent = 1.0) {
  std::uniform_real_distribution<double> u(-extent, extent);
  std::vector<Vector3<S>> v;
  for (int i = 0; i < n; ++i) v.push_back(draw3<S>(u, rng));
  return v;
}
struct UserPoint {  // a user's own point type: xyz plus other fields
  float x, y, z, intensity;
  int label;
};
}  // namespace

TEST_CASE("PointCloudView reads a user's struct array by stride and skips invalid points", "[geometry]") {
  std::vector<UserPoint> pts{{1, 2, 3, 0.5f, 7}, {4, 5, 6, 0.1f, 8}, {std::nanf(""), 0, 0, 0, 9}};
  static_assert(sizeof(UserPoint) % sizeof(float) == 0, "stride in floats");
  PointCloudView<float> view(&pts[0].x, pts.size(), sizeof(UserPoint) / sizeof(float));
  REQUIRE(view.size() == 3);
  CHECK(view[1] == Vector3<float>(4, 5, 6));
  CHECK(view.valid(0));
  CHECK_FALSE(view.valid(2));
  CHECK(view.count_valid() == 2);
  CHECK(view.validate().is_ok());
  CHECK(PointCloudView<float>().validate() == StatusCode::EmptyInput);
  CHECK(PointCloudView<float>(&pts[0].x, 3, 2).validate() == StatusCode::InvalidArgument);
  std::vector<Vector3<float>> all_nan(4, Vector3<float>::Constant(std::nanf("")));
  CHECK(make_view(all_nan).validate() == StatusCode::EmptyInput);
  Eigen::Matrix<double, 3, Eigen::Dynamic> M = Eigen::Matrix<double, 3, Eigen::Dynamic>::Random(3, 5);
  CHECK(make_view(M)[4] == Vector3<double>(M.col(4)));
}

TEMPLATE_TEST_CASE("kd-tree bounded nearest neighbour and k-NN agree with brute force", "[geometry][kdtree]", float, double) {
  using S = TestType;
  std::mt19937 rng(61);
  auto cloud = random_cloud<S>(rng, 2000);
  cloud[17] = Vector3<S>::Constant(std::numeric_limits<S>::quiet_NaN());  // invalid points are not indexed
  cloud[900].y() = std::numeric_limits<S>::infinity();
  const auto view = make_view(cloud);
  KdTree<S> tree(view);
  REQUIRE(tree.status().is_ok());
  CHECK(tree.size() == 1998);
  const auto queries = random_cloud<S>(rng, 500, 1.3);
  int found = 0, missed = 0;
  // nanoflann sums the squared coordinates in its own order: equal up to rounding.
  const double eps = std::is_same_v<S, float> ? 1e-5 : 1e-13;
  for (const auto& q : queries) {
    for (S bound : {S(0.02), S(0.08), S(0.5), std::numeric_limits<S>::infinity()}) {
      // Oracle: the smallest squared distance among valid points strictly within the bound.
      S best = std::numeric_limits<S>::max();
      for (std::size_t i = 0; i < cloud.size(); ++i) {
        if (!view.valid(i)) continue;
        best = std::min(best, (cloud[i] - q).squaredNorm());
      }
      const bool exists = best < bound * bound;
      if (std::abs(double(best) - double(bound) * double(bound)) < 1e-4 * double(best)) continue;  // on the boundary
      Neighbor<S> nn;
      const bool got = tree.nearest(q, bound, nn);
      REQUIRE(got == exists);
      if (got) {
        CHECK(nn.squared_distance == Approx(best).epsilon(eps));
        CHECK((cloud[nn.index] - q).squaredNorm() == Approx(best).epsilon(eps));
        ++found;
      } else {
        ++missed;
      }
    }
    // k-NN, closest first, against a sorted oracle.
    std::vector<S> all;
    for (std::size_t i = 0; i < cloud.size(); ++i)
      if (view.valid(i)) all.push_back((cloud[i] - q).squaredNorm());
    std::sort(all.begin(), all.end());
    std::size_t idx[8];
    S d2[8];
    REQUIRE(tree.k_nearest(q, 8, idx, d2) == 8);
    for (int j = 0; j < 8; ++j) {
      CHECK(d2[j] == Approx(all[std::size_t(j)]).epsilon(eps));
      CHECK((cloud[idx[j]] - q).squaredNorm() == Approx(d2[j]).epsilon(eps));
    }
  }
  CHECK(found > 0);
  CHECK(missed > 0);  // both branches of the bound are exercised
  Neighbor<S> nn;
  CHECK_FALSE(tree.nearest(Vector3<S>::Constant(std::numeric_limits<S>::quiet_NaN()), S(1), nn));
  CHECK_FALSE(tree.nearest(queries[0], S(0), nn));
  CHECK_FALSE(tree.nearest(queries[0], S(-1), nn));
}

TEST_CASE("kd-tree over an empty or all-invalid cloud reports EmptyInput and finds nothing", "[geometry][kdtree]") {
  std::vector<Vector3<double>> none;
  KdTree<double> empty(make_view(none));
  CHECK(empty.status() == StatusCode::EmptyInput);
  Neighbor<double> nn;
  CHECK_FALSE(empty.nearest(Vector3<double>::Zero(), 1.0, nn));
  std::vector<Vector3<double>> nans(3, Vector3<double>::Constant(std::nan("")));
  KdTree<double> invalid(make_view(nans));
  CHECK(invalid.status() == StatusCode::EmptyInput);
  std::size_t idx[2];
  double d2[2];
  CHECK(invalid.k_nearest(Vector3<double>::Zero(), 2, idx, d2) == 0);
}

TEMPLATE_TEST_CASE("closed-form alignment recovers known transforms, with and without scale", "[geometry][alignment]", float,
                   double) {
  using S = TestType;
  std::mt19937 rng(62);
  for (int trial = 0; trial < 20; ++trial) {
    const Isometry3<S> T_true = random_pose<S>(rng, 3.1, 2.0);
    // Far from the origin (1 km): the two-pass double accumulation keeps float precise.
    const Vector3<S> offset = trial % 2 ? Vector3<S>(S(1000), S(-500), S(300)) : Vector3<S>::Zero();
    auto src = random_cloud<S>(rng, 100);
    for (auto& p : src) p += offset;
    std::vector<Vector3<S>> dst;
    const S c_true = S(1.7);
    for (const auto& p : src) dst.push_back(T_true * p);
    AlignmentResult<S> r;
    REQUIRE(align_points(make_view(src), make_view(dst), r).is_ok());
    CHECK(r.pairs == 100);
    // float input 1 km out carries ~1e-4 m of rounding per coordinate; the fit is that good.
    const double tol = std::is_same_v<S, float> ? (trial % 2 ? 3e-5 : 2e-6) : 1e-9;
    INFO("trial " << trial << " rot " << se3::rotation_distance(r.T_target_source, T_true) << " trans "
                  << se3::translation_distance(r.T_target_source, T_true));
    CHECK(se3::rotation_distance(r.T_target_source, T_true) < tol);
    CHECK(se3::translation_distance(r.T_target_source, T_true) < tol * (1 + offset.norm()));
    // With scale: q = c R p + t.
    std::vector<Vector3<S>> scaled;
    for (const auto& p : src) scaled.push_back(c_true * (T_true.linear() * p) + T_true.translation());
    REQUIRE(align_points(make_view(src), make_view(scaled), r, true).is_ok());
    CHECK(double(r.scale) == Approx(1.7).epsilon(tol));
    CHECK(se3::rotation_distance(r.T_target_source, T_true) < tol);
  }
}

TEST_CASE("closed-form alignment matches Eigen's umeyama under noise and honours weights", "[geometry][alignment]") {
  std::mt19937 rng(63);
  std::normal_distribution<double> g(0, 0.01);
  auto src = random_cloud<double>(rng, 200);
  const Isometry3<double> T_true = random_pose<double>(rng, 1.0, 0.5);
  std::vector<Vector3<double>> dst;
  Eigen::Matrix3Xd A(3, 200), B(3, 200);
  for (std::size_t i = 0; i < src.size(); ++i) {
    dst.push_back(T_true * src[i] + draw3<double>(g, rng));
    A.col(long(i)) = src[i];
    B.col(long(i)) = dst[i];
  }
  AlignmentResult<double> r;
  REQUIRE(align_points(make_view(src), make_view(dst), r).is_ok());
  const Isometry3<double> T_eigen(Eigen::umeyama(A, B, false));
  CHECK(se3::rotation_distance(r.T_target_source, T_eigen) < 1e-12);
  CHECK(se3::translation_distance(r.T_target_source, T_eigen) < 1e-12);
  CHECK(r.rmse == Approx(0.01 * std::sqrt(3.0)).epsilon(0.15));
  // Zero weight on 50 corrupted pairs: the result equals the clean 150-pair fit.
  std::vector<double> w(200, 1.0);
  auto corrupted = dst;
  for (int i = 0; i < 50; ++i) {
    corrupted[std::size_t(i)] += Vector3<double>(5, -3, 2);
    w[std::size_t(i)] = 0.0;
  }
  AlignmentResult<double> weighted, clean;
  REQUIRE(align_points(make_view(src), make_view(corrupted), weighted, false, w.data()).is_ok());
  const std::vector<Vector3<double>> src_tail(src.begin() + 50, src.end()), dst_tail(dst.begin() + 50, dst.end());
  REQUIRE(align_points(make_view(src_tail), make_view(dst_tail), clean).is_ok());
  CHECK(weighted.pairs == 150);
  CHECK(se3::rotation_distance(weighted.T_target_source, clean.T_target_source) < 1e-12);
}

TEST_CASE("closed-form alignment bad input: a Status and no output", "[geometry][alignment][status]") {
  std::mt19937 rng(64);
  auto src = random_cloud<double>(rng, 10);
  AlignmentResult<double> r;
  r.scale = -42;
  std::vector<Vector3<double>> shorter(src.begin(), src.begin() + 9);
  CHECK(align_points(make_view(src), make_view(shorter), r) == StatusCode::SizeMismatch);
  std::vector<Vector3<double>> none;
  CHECK(align_points(make_view(none), make_view(none), r) == StatusCode::EmptyInput);
  std::vector<Vector3<double>> two(src.begin(), src.begin() + 2);
  CHECK(align_points(make_view(two), make_view(two), r) == StatusCode::TooFewCorrespondences);
  std::vector<Vector3<double>> line;
  for (int i = 0; i < 10; ++i) line.emplace_back(0.1 * i, 0.2 * i, -0.1 * i);
  CHECK(align_points(make_view(line), make_view(line), r) == StatusCode::Degenerate);
  auto with_nan = src;
  for (int i = 0; i < 8; ++i) with_nan[std::size_t(i)].x() = std::nan("");
  CHECK(align_points(make_view(with_nan), make_view(src), r) == StatusCode::TooFewCorrespondences);
  CHECK(r.scale == -42);
}

TEMPLATE_TEST_CASE("PCA normals: exact on a plane, radial on a sphere, oriented to the viewpoint", "[geometry][normals]", float,
                   double) {
  using S = TestType;
  std::mt19937 rng(65);
  std::uniform_real_distribution<double> u(-1, 1);
  // A tilted plane through (0, 0, 2), seen from the origin.
  const Vector3<S> n_true = Vector3<S>(S(0.2), S(-0.3), S(1)).normalized();
  const Matrix3<S> basis = rotation_from_z<S>(n_true);
  std::vector<Vector3<S>> plane;
  for (int i = 0; i < 500; ++i) {
    const double x = u(rng);
    plane.push_back(basis * Vector3<S>(S(x), S(u(rng)), 0) + Vector3<S>(0, 0, S(2)));
  }
  plane[3] = Vector3<S>::Constant(std::numeric_limits<S>::quiet_NaN());
  const auto view = make_view(plane);
  const KdTree<S> tree(view);
  std::vector<Vector3<S>> normals;
  std::vector<S> curvature;
  REQUIRE(estimate_normals(view, tree, 10, Vector3<S>::Zero(), normals, &curvature).is_ok());
  REQUIRE(normals.size() == plane.size());
  CHECK_FALSE(normals[3].allFinite());
  for (std::size_t i = 0; i < plane.size(); ++i) {
    if (i == 3) continue;
    CHECK(double(normals[i].dot(-n_true)) == Approx(1.0).epsilon(std::is_same_v<S, float> ? 1e-4 : 1e-9));  // faces the origin
    CHECK(curvature[i] < S(1e-4));
  }
  // A unit sphere seen from outside: normals point outward (toward a far viewpoint they face it).
  std::vector<Vector3<S>> sphere;
  for (int i = 0; i < 3000; ++i) sphere.push_back(random_unit<S>(rng));
  const auto sview = make_view(sphere);
  const KdTree<S> stree(sview);
  REQUIRE(estimate_normals(sview, stree, 12, Vector3<S>(0, 0, 0), normals).is_ok());
  // The PCA plane is the tangent at the neighbourhood's centroid, not at p: with 12 neighbours
  // (patch radius ~0.13 rad) an off-centre p sees its normal tilted by up to a few degrees.
  int inward = 0;
  std::vector<double> errors_deg;
  for (std::size_t i = 0; i < sphere.size(); ++i) {
    errors_deg.push_back(std::acos(std::min(1.0, std::abs(double(normals[i].dot(sphere[i]))))) * 180 / kPi);
    inward += normals[i].dot(sphere[i]) < 0 ? 1 : 0;  // viewpoint at the centre: all inward
  }
  std::sort(errors_deg.begin(), errors_deg.end());
  CHECK(errors_deg[errors_deg.size() / 2] < 1.5);
  CHECK(errors_deg.back() < 8.0);
  CHECK(inward == int(sphere.size()));
  CHECK(estimate_normals(view, tree, 2, Vector3<S>::Zero(), normals) == StatusCode::InvalidArgument);
  CHECK(estimate_normals(view, tree, 10, Vector3<S>::Constant(std::numeric_limits<S>::infinity()), normals) ==
        StatusCode::InvalidArgument);
  const KdTree<S> unbuilt;
  CHECK(estimate_normals(view, unbuilt, 10, Vector3<S>::Zero(), normals) == StatusCode::EmptyInput);
}

TEMPLATE_TEST_CASE("voxel downsampling gives one centroid per occupied voxel", "[geometry][voxel]", float, double) {
  using S = TestType;
  std::mt19937 rng(66);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Vector3<S>> cloud;
  for (int i = 0; i < 4000; ++i) cloud.push_back(draw3<S>(u, rng));
  cloud.push_back(Vector3<S>::Constant(std::numeric_limits<S>::quiet_NaN()));
  std::vector<Vector3<S>> out;
  REQUIRE(voxel_downsample(make_view(cloud), S(0.25), out).is_ok());
  // Oracle: group by floor(p / 0.25) with a std::map.
  std::map<std::array<long, 3>, std::pair<Eigen::Vector3d, int>> groups;
  for (const auto& p : cloud) {
    if (!p.allFinite()) continue;
    const std::array<long, 3> key{long(std::floor(double(p.z()) / 0.25)), long(std::floor(double(p.y()) / 0.25)),
                                  long(std::floor(double(p.x()) / 0.25))};
    auto& g = groups[key];
    if (g.second == 0) g.first.setZero();
    g.first += p.template cast<double>();
    ++g.second;
  }
  REQUIRE(out.size() == groups.size());  // 8^3 = 512 voxels, all occupied
  CHECK(out.size() == 512u);
  std::size_t k = 0;
  for (const auto& [key, g] : groups) {  // both ordered by (z, y, x)
    CHECK(relative_error(out[k++].template cast<double>(), (g.first / g.second).eval()) < 1e-5);
  }
  CHECK(voxel_downsample(make_view(cloud), S(0), out) == StatusCode::InvalidArgument);
  CHECK(voxel_downsample(make_view(cloud), S(1e-9), out) == StatusCode::InvalidArgument);
  std::vector<Vector3<S>> none;
  CHECK(voxel_downsample(make_view(none), S(0.1), out) == StatusCode::EmptyInput);
}
