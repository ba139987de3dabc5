// camera/: pinhole, Brown-Conrady, the composed Camera; Jacobians against finite differences.
#include "support.hpp"

#include <posekit/camera/camera.hpp>

#include <catch2/catch.hpp>

using namespace posekit;
using namespace posekit::camera;
using namespace posekit_test;

namespace {
template <typename S>
Pinhole<S> kinect_like() {
  return Pinhole<S>(S(525), S(520), S(319.5), S(239.5), 640, 480);
}
template <typename S>
BrownConrady<S> lens() {
  return BrownConrady<S>(S(-0.28), S(0.09), S(0.0012), S(-0.0007), S(-0.01));
}

/// A user-written distortion policy (equidistant fisheye, Kannala-Brandt with k_i = 0:
/// theta_d = theta = atan r), to show another model plugs into Camera untouched.
template <typename Scalar_>
struct Equidistant {
  using Scalar = Scalar_;
  Status validate() const { return Status::ok(); }
  Vector2<Scalar> distort(const Vector2<Scalar>& m, Matrix2<Scalar>* J) const {
    const Scalar r = m.norm();
    if (r < Scalar(1e-8)) {
      if (J) J->setIdentity();
      return m;
    }
    const Scalar theta = std::atan(r), f = theta / r;
    if (J) {
      const Scalar df_dr = (Scalar(1) / (Scalar(1) + r * r) - f) / r;  // d(theta/r)/dr
      *J = f * Matrix2<Scalar>::Identity() + (df_dr / r) * (m * m.transpose());
    }
    return f * m;
  }
  Status undistort(const Vector2<Scalar>& md, Vector2<Scalar>& m) const {
    const Scalar theta = md.norm();
    if (!(theta < Scalar(1.5))) return StatusCode::NotConverged;
    m = theta < Scalar(1e-8) ? md : Vector2<Scalar>(md * (std::tan(theta) / theta));
    return Status::ok();
  }
};

/// Central differences of a camera model's project_unbounded at p.
template <typename Model, typename S>
Matrix23<S> projection_jacobian_fd(const Model& model, const Vector3<S>& p) {
  return numeric_jacobian<2, 3, S>(
      [&](const Vector3<S>& q) {
        Vector2<S> v = Vector2<S>::Zero();
        model.project_unbounded(q, v);
        return v;
      },
      p);
}

/// max relative difference between a model's analytic 2x3 Jacobian at p and central differences.
template <typename Model, typename S>
double projection_jacobian_error(const Model& model, const Vector3<S>& p) {
  Vector2<S> u = Vector2<S>::Zero();
  Matrix23<S> J = Matrix23<S>::Zero();
  REQUIRE(model.project_unbounded(p, u, &J).is_ok());
  return relative_error(J, projection_jacobian_fd(model, p));
}
}  // namespace

static_assert(is_projection_v<Pinhole<double>>, "Pinhole meets the projection contract");
static_assert(is_distortion_v<BrownConrady<float>>, "BrownConrady meets the distortion contract");
static_assert(is_distortion_v<InverseBrownConrady<double>>, "InverseBrownConrady meets the distortion contract");
static_assert(is_distortion_v<Equidistant<double>>, "a user's model meets the distortion contract");
static_assert(!is_distortion_v<Pinhole<double>>, "a projection is not a distortion");
static_assert(!is_projection_v<BrownConrady<double>>, "a distortion is not a projection");

TEMPLATE_TEST_CASE("pinhole projects a known point and unprojects it back", "[camera]", float, double) {
  using S = TestType;
  const auto cam = kinect_like<S>();
  REQUIRE(cam.validate().is_ok());
  Vector2<S> u = Vector2<S>::Zero();
  REQUIRE(cam.project(Vector3<S>(S(0.1), S(-0.2), S(2.0)), u).is_ok());
  CHECK(u.x() == Approx(525.0 * 0.05 + 319.5).epsilon(1e-6));
  CHECK(u.y() == Approx(520.0 * -0.1 + 239.5).epsilon(1e-6));
  Vector3<S> p = Vector3<S>::Zero();
  REQUIRE(cam.unproject(u, S(2.0), p).is_ok());
  CHECK(relative_error(p, Vector3<S>(S(0.1), S(-0.2), S(2.0))) < 10 * Tol<S>::tight);
}

TEMPLATE_TEST_CASE("pinhole Jacobian matches finite differences", "[camera][jacobian]", float, double) {
  using S = TestType;
  const auto cam = kinect_like<S>();
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> xy(-0.5, 0.5), z(0.5, 3.0);
  for (int k = 0; k < 20; ++k) {
    const double x = xy(rng);
    const double y = xy(rng);
    const Vector3<S> p(S(x), S(y), S(z(rng)));
    CHECK(projection_jacobian_error(cam, p) < Tol<S>::jacobian * 100);  // pixel units: J ~ 1e3
  }
}

TEMPLATE_TEST_CASE("pinhole and camera report BehindCamera, OutOfImage and NonFinite and write nothing", "[camera][status]",
                   float, double) {
  using S = TestType;
  const auto pin = kinect_like<S>();
  const BrownConradyCamera<S> cam(pin, lens<S>());
  const Vector2<S> sentinel(S(-7), S(-7));
  Matrix23<S> J = Matrix23<S>::Constant(S(42));
  for (const auto& p : {Vector3<S>(0, 0, 0), Vector3<S>(S(0.1), 0, S(-1)), Vector3<S>(S(0.1), 0, S(1e-9))}) {
    Vector2<S> u = sentinel;
    CHECK(pin.project(p, u, &J) == StatusCode::BehindCamera);
    CHECK(cam.project(p, u, &J) == StatusCode::BehindCamera);
    CHECK(u == sentinel);
  }
  Vector2<S> u = sentinel;
  CHECK(pin.project(Vector3<S>(S(2), 0, S(1)), u, &J) == StatusCode::OutOfImage);  // u = 1369.5
  CHECK(cam.project(Vector3<S>(0, S(-0.6), S(1)), u, &J) == StatusCode::OutOfImage);
  CHECK(pin.project(Vector3<S>(std::numeric_limits<S>::quiet_NaN(), 0, 1), u) == StatusCode::NonFinite);
  CHECK(cam.project(Vector3<S>(0, std::numeric_limits<S>::infinity(), 1), u) == StatusCode::NonFinite);
  CHECK(u == sentinel);
  CHECK(J == Matrix23<S>::Constant(S(42)));
  // The last in-image pixel centre and the first outside (pixel convention: [-0.5, w - 0.5)).
  CHECK(pin.in_image(Vector2<S>(S(-0.5), S(0))));
  CHECK_FALSE(pin.in_image(Vector2<S>(S(639.5), S(0))));
  Vector3<S> p = Vector3<S>::Zero();
  CHECK(pin.unproject(Vector2<S>(10, 10), S(0), p) == StatusCode::BehindCamera);
  CHECK(cam.unproject(Vector2<S>(10, 10), std::numeric_limits<S>::quiet_NaN(), p) == StatusCode::NonFinite);
}

TEMPLATE_TEST_CASE("composed camera: normalize is (x/z, y/z) before the lens, its Jacobian the finite difference", "[camera]",
                   float, double) {
  using S = TestType;
  const BrownConradyCamera<S> cam(kinect_like<S>(), lens<S>());
  const Vector3<S> p(S(0.12), S(-0.07), S(0.9));
  Vector2<S> m = Vector2<S>::Zero();
  Matrix23<S> J = Matrix23<S>::Zero();
  REQUIRE(cam.normalize(p, m, &J));
  CHECK(relative_error(m, Vector2<S>(p.x() / p.z(), p.y() / p.z())) < Tol<S>::tight);
  const Matrix23<S> numeric = numeric_jacobian<2, 3, S>(
      [&](const Vector3<S>& q) {
        Vector2<S> v = Vector2<S>::Zero();
        cam.normalize(q, v);
        return v;
      },
      p);
  CHECK(relative_error(J, numeric) < Tol<S>::jacobian);
  // What project_unbounded refuses before its lens, normalize refuses, writing nothing.
  const Vector2<S> sentinel(S(-7), S(-7));
  m = sentinel;
  CHECK(cam.normalize(Vector3<S>(S(0.1), 0, S(-1)), m, &J) == StatusCode::BehindCamera);
  CHECK(cam.normalize(Vector3<S>(0, std::numeric_limits<S>::quiet_NaN(), 1), m, &J) == StatusCode::NonFinite);
  CHECK(m == sentinel);
  CHECK(relative_error(J, numeric) < Tol<S>::jacobian);
}

TEMPLATE_TEST_CASE("pinhole validate rejects bad intrinsics", "[camera][status]", float, double) {
  using S = TestType;
  auto cam = kinect_like<S>();
  cam.fx = S(0);
  CHECK(cam.validate() == StatusCode::InvalidArgument);
  cam = kinect_like<S>();
  cam.cy = std::numeric_limits<S>::quiet_NaN();
  CHECK(cam.validate() == StatusCode::InvalidArgument);
  cam = kinect_like<S>();
  cam.width = 0;
  CHECK(cam.validate() == StatusCode::InvalidArgument);
  BrownConrady<S> d = lens<S>();
  d.k2 = std::numeric_limits<S>::infinity();
  CHECK(BrownConradyCamera<S>(kinect_like<S>(), d).validate() == StatusCode::InvalidArgument);
}

TEMPLATE_TEST_CASE("Brown-Conrady distortion Jacobian matches finite differences", "[camera][jacobian]", float, double) {
  using S = TestType;
  const auto d = lens<S>();
  for (double x = -0.6; x <= 0.6; x += 0.15) {
    for (double y = -0.45; y <= 0.45; y += 0.15) {
      const Vector2<S> m(static_cast<S>(x), static_cast<S>(y));
      Matrix2<S> J = Matrix2<S>::Zero();
      d.distort(m, &J);
      const auto J_num = numeric_jacobian<2, 2, S>([&](const Vector2<S>& q) { return d.distort(q); }, m);
      CHECK(relative_error(J, J_num) < Tol<S>::jacobian);
    }
  }
}

TEMPLATE_TEST_CASE("Brown-Conrady undistort inverts distort and reports failure", "[camera]", float, double) {
  using S = TestType;
  const auto d = lens<S>();
  for (double x = -0.6; x <= 0.6; x += 0.1) {
    for (double y = -0.45; y <= 0.45; y += 0.1) {
      const Vector2<S> m(static_cast<S>(x), static_cast<S>(y));
      Vector2<S> back = Vector2<S>::Zero();
      REQUIRE(d.undistort(d.distort(m), back).is_ok());
      CHECK(relative_error(back, m) < 100 * Tol<S>::tight);
    }
  }
  // Beyond the fold of a strongly barrel model (k1 = -0.5: x_d(x) peaks at x = 0.816, x_d = 0.544)
  // a distorted point has no preimage.
  BrownConrady<S> barrel(S(-0.5), 0, 0, 0, 0);
  Vector2<S> m(S(9), S(9));
  CHECK(barrel.undistort(Vector2<S>(S(0.7), 0), m) == StatusCode::NotConverged);
  CHECK(m == Vector2<S>(S(9), S(9)));
  BrownConrady<S> one_step = lens<S>();
  one_step.undistort_max_iterations = 1;
  CHECK(one_step.undistort(Vector2<S>(S(0.5), S(0.4)), m) == StatusCode::NotConverged);
  CHECK(d.undistort(Vector2<S>(std::numeric_limits<S>::quiet_NaN(), 0), m) == StatusCode::NonFinite);
}

TEMPLATE_TEST_CASE("inverse Brown-Conrady: deprojection is the polynomial, projection inverts it, Jacobians match",
                   "[camera][jacobian]", float, double) {
  using S = TestType;
  // The depth camera of ../shared/data/visp_castel_rgbd (an SR300's coefficients).
  const InverseBrownConrady<S> d(S(0.165056542), S(-0.0508309528), S(0.00435937941), S(0.00541406544), S(0.250085592));
  const BrownConrady<S>& P = d.polynomial;
  for (double x = -0.6; x <= 0.6; x += 0.15) {
    for (double y = -0.45; y <= 0.45; y += 0.15) {
      const Vector2<S> m_d(static_cast<S>(x), static_cast<S>(y));
      // undistort is the polynomial itself, written out as the data's SOURCE.md gives it.
      const double r2 = x * x + y * y, f = 1 + 0.165056542 * r2 - 0.0508309528 * r2 * r2 + 0.250085592 * r2 * r2 * r2;
      const double xu = x * f + 2 * 0.00435937941 * x * y + 0.00541406544 * (r2 + 2 * x * x);
      const double yu = y * f + 2 * 0.00541406544 * x * y + 0.00435937941 * (r2 + 2 * y * y);
      Vector2<S> m = Vector2<S>::Zero();
      REQUIRE(d.undistort(m_d, m).is_ok());
      CHECK(std::abs(double(m.x()) - xu) < 1e2 * Tol<S>::tight);
      CHECK(std::abs(double(m.y()) - yu) < 1e2 * Tol<S>::tight);
      // distort inverts it, with the inverse Jacobian.
      Matrix2<S> J = Matrix2<S>::Zero();
      const Vector2<S> back = d.distort(m, &J);
      CHECK(relative_error(back, m_d) < 1e3 * Tol<S>::tight);
      const auto J_num = numeric_jacobian<2, 2, S>([&](const Vector2<S>& q) { return d.distort(q); }, m);
      CHECK(relative_error(J, J_num) < 10 * Tol<S>::jacobian);
      Matrix2<S> J_P = Matrix2<S>::Zero();
      P.distort(m_d, &J_P);
      CHECK(relative_error(Matrix2<S>(J * J_P), Matrix2<S>(Matrix2<S>::Identity())) < 1e2 * Tol<S>::tight);
    }
  }
  // Composed: project and unproject are inverse; the 2x3 Jacobian matches; a point whose
  // inversion fails projects to NonFinite, writing nothing.
  const InverseBrownConradyCamera<S> cam(Pinhole<S>(S(476.05), S(476.05), S(311.48), S(246.28), 640, 480), d);
  for (int u = 40; u < 640; u += 120)
    for (int v = 30; v < 480; v += 90) {
      Vector3<S> p = Vector3<S>::Zero();
      REQUIRE(cam.unproject(Vector2<S>(S(u), S(v)), S(0.3), p).is_ok());
      Vector2<S> px = Vector2<S>::Zero();
      REQUIRE(cam.project(p, px).is_ok());
      CHECK(std::abs(double(px.x()) - u) < 1e5 * Tol<S>::tight);
      CHECK(std::abs(double(px.y()) - v) < 1e5 * Tol<S>::tight);
      CHECK(projection_jacobian_error(cam, p) < 100 * Tol<S>::jacobian);
    }
  InverseBrownConrady<S> one_step = d;
  one_step.polynomial.undistort_max_iterations = 1;
  const InverseBrownConradyCamera<S> bad(Pinhole<S>(S(476.05), S(476.05), S(311.48), S(246.28), 640, 480), one_step);
  Vector2<S> px(S(7), S(7));
  CHECK(bad.project(Vector3<S>(S(0.2), S(0.15), S(0.5)), px) == StatusCode::NonFinite);
  CHECK(px == Vector2<S>(S(7), S(7)));
}

TEMPLATE_TEST_CASE("composed camera: project Jacobian through distortion, and pose chain", "[camera][jacobian]", float, double) {
  using S = TestType;
  const BrownConradyCamera<S> cam(kinect_like<S>(), lens<S>());
  const Camera<Pinhole<S>, Equidistant<S>> fisheye(kinect_like<S>());
  std::mt19937 rng(12);
  std::uniform_real_distribution<double> xy(-0.4, 0.4), z(0.8, 3.0);
  for (int k = 0; k < 20; ++k) {
    const double x = xy(rng);
    const double y = xy(rng);
    const Vector3<S> p(S(x), S(y), S(z(rng)));
    CHECK(projection_jacobian_error(cam, p) < 100 * Tol<S>::jacobian);
    CHECK(projection_jacobian_error(fisheye, p) < 100 * Tol<S>::jacobian);

    Vector2<S> u = Vector2<S>::Zero();
    Matrix23<S> J = Matrix23<S>::Zero();
    REQUIRE(fisheye.project_unbounded(p, u, &J).is_ok());
    Vector3<S> back = Vector3<S>::Zero();
    REQUIRE(fisheye.unproject(u, p.z(), back).is_ok());
    CHECK(relative_error(back, p) < 1e3 * Tol<S>::tight);

    // d pixel / d (left pose increment) = J_pixel_point * [I, -hat(T X)]
    const Isometry3<S> T = se3::exp(Vector6<S>(S(0.01), S(-0.02), S(0.03), S(0.05), S(-0.04), S(0.02)));
    const Vector3<S> X = T.inverse() * p;
    Matrix36<S> J_point_pose;
    se3::transform_point(T, X, &J_point_pose);
    cam.project_unbounded(p, u, &J);
    const Matrix26<S> J_pixel_pose = J * J_point_pose;
    const auto J_pose_num = numeric_pose_jacobian<2, S>(
        [&](const Isometry3<S>& Tp) {
          Vector2<S> v = Vector2<S>::Zero();
          cam.project_unbounded(Vector3<S>(Tp * X), v);
          return v;
        },
        T);
    CHECK(relative_error(J_pixel_pose, J_pose_num) < 100 * Tol<S>::jacobian);
  }
}

TEMPLATE_TEST_CASE("composed camera unproject inverts project through the distortion", "[camera]", float, double) {
  using S = TestType;
  const BrownConradyCamera<S> cam(kinect_like<S>(), lens<S>());
  for (int x = 0; x < 640; x += 80) {
    for (int y = 0; y < 480; y += 60) {
      Vector3<S> p = Vector3<S>::Zero();
      REQUIRE(cam.unproject(Vector2<S>(S(x), S(y)), S(1.7), p).is_ok());
      Vector2<S> u = Vector2<S>::Zero();
      REQUIRE(cam.project(p, u).is_ok());
      CHECK(std::abs(double(u.x()) - x) < 1e5 * Tol<S>::tight);
      CHECK(std::abs(double(u.y()) - y) < 1e5 * Tol<S>::tight);
    }
  }
}
