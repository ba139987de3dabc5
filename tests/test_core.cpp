// core/: SO(3) and SE(3) maths, Status/Result, ImageView/Image.
#include "support.hpp"

#include <posekit/core/image.hpp>
#include <posekit/core/se3.hpp>
#include <posekit/core/so3.hpp>
#include <posekit/core/status.hpp>

#include <catch2/catch.hpp>

#include <vector>

using namespace posekit;
using namespace posekit_test;

namespace {
// Angles at which the closed forms switch to Taylor series, near 0 and near pi.
const double kAngles[] = {0.0,    1e-12, 1e-8, 1e-5, 1e-3, 0.0999,     0.1,        0.1001,    0.1999,
                          0.2001, 0.5,   1.0,  2.0,  3.0,  kPi - 1e-3, kPi - 1e-6, kPi - 1e-9};
}  // namespace

TEMPLATE_TEST_CASE("so3 hat and vee are inverse and hat is the cross product", "[core][so3]", float, double) {
  using S = TestType;
  const Vector3<S> w(S(0.3), S(-1.2), S(2.0)), v(S(-0.7), S(0.1), S(0.5));
  CHECK(relative_error(so3::hat(w) * v, w.cross(v)) < Tol<S>::tight);
  CHECK(relative_error(so3::vee(so3::hat(w)), w) < Tol<S>::tight);
  CHECK(relative_error(so3::hat(w).transpose(), -so3::hat(w)) == 0.0);
}

TEMPLATE_TEST_CASE("so3 exp is a rotation and log inverts it, near 0 and near pi", "[core][so3]", float, double) {
  using S = TestType;
  std::mt19937 rng(1);
  for (double angle : kAngles) {
    for (int k = 0; k < 5; ++k) {
      const Vector3<S> phi = random_rotation_vector<S>(rng, angle);
      const Matrix3<S> R = so3::exp(phi);
      INFO("angle " << angle);
      CHECK(relative_error(R.transpose() * R, Matrix3<S>::Identity()) < 4 * Tol<S>::tight);
      CHECK(R.determinant() == Approx(1.0).epsilon(4 * Tol<S>::tight));
      // Against Eigen's AngleAxis, computed in double.
      const Eigen::Matrix3d R_ref = angle == 0.0
                                        ? Eigen::Matrix3d::Identity()
                                        : Eigen::AngleAxisd(angle, phi.template cast<double>().normalized()).toRotationMatrix();
      CHECK(relative_error(R.template cast<double>(), R_ref) < 4 * Tol<S>::tight);
      // log o exp = id (for angles < pi the rotation vector is unique; within rounding of pi,
      // phi and -phi are the same rotation and either is a correct answer).
      const Vector3<S> back = so3::log(R);
      const double err =
          angle > 3.0 ? std::min(relative_error(back, phi), relative_error(back, (-phi).eval())) : relative_error(back, phi);
      CHECK(err < (angle > 3.0 ? 1e3 : 4.0) * Tol<S>::tight);
      // exp o log = id always.
      CHECK(relative_error(so3::exp(back), R) < 4 * Tol<S>::tight);
    }
  }
}

TEST_CASE("so3 log at exactly pi returns an angle of pi about the right axis", "[core][so3]") {
  const Eigen::Vector3d axis = Eigen::Vector3d(1, 2, -2).normalized();
  const Eigen::Matrix3d R = Eigen::AngleAxisd(kPi, axis).toRotationMatrix();
  const Eigen::Vector3d phi = so3::log(R);
  CHECK(phi.norm() == Approx(kPi).epsilon(1e-12));
  CHECK(std::abs(phi.normalized().dot(axis)) == Approx(1.0).epsilon(1e-12));
  CHECK(relative_error(so3::exp(phi), R) < 1e-12);
}

TEMPLATE_TEST_CASE("so3 left and right Jacobians match finite differences and their inverses", "[core][so3][jacobian]", float,
                   double) {
  using S = TestType;
  std::mt19937 rng(2);
  for (double angle : kAngles) {
    if (angle > 3.0 && std::is_same_v<S, float>) continue;  // FD through log near pi is ill-conditioned in float
    const Vector3<S> phi = random_rotation_vector<S>(rng, angle);
    INFO("angle " << angle);
    // exp(phi + d) ~= exp(J_l d) exp(phi): J_l = d log(exp(phi + d) exp(phi)^T) / d d.
    const Matrix3<S> R = so3::exp(phi);
    const Matrix3<S> Jl_num = numeric_jacobian<3, 3, S>(
        [&](const Vector3<S>& d) { return so3::log((so3::exp((phi + d).eval()) * R.transpose()).eval()); },
        Vector3<S>::Zero().eval());
    const Matrix3<S> Jr_num = numeric_jacobian<3, 3, S>(
        [&](const Vector3<S>& d) { return so3::log((R.transpose() * so3::exp((phi + d).eval())).eval()); },
        Vector3<S>::Zero().eval());
    CHECK(relative_error(so3::left_jacobian(phi), Jl_num) < Tol<S>::jacobian);
    CHECK(relative_error(so3::right_jacobian(phi), Jr_num) < Tol<S>::jacobian);
    CHECK(relative_error(so3::left_jacobian(phi) * so3::left_jacobian_inverse(phi), Matrix3<S>::Identity()) <
          (angle > 3.0 ? 1e4 : 10.0) * Tol<S>::tight);
    CHECK(relative_error(so3::right_jacobian(phi) * so3::right_jacobian_inverse(phi), Matrix3<S>::Identity()) <
          (angle > 3.0 ? 1e4 : 10.0) * Tol<S>::tight);
    CHECK(relative_error(so3::right_jacobian(phi), so3::left_jacobian(phi).transpose()) < Tol<S>::tight);
  }
}

TEMPLATE_TEST_CASE("se3 exp/log round trips, near 0 and near pi", "[core][se3]", float, double) {
  using S = TestType;
  std::mt19937 rng(3);
  for (double angle : kAngles) {
    for (int k = 0; k < 5; ++k) {
      Vector6<S> xi;
      xi.template head<3>() = random_unit<S>(rng) * S(0.8);
      xi.template tail<3>() = random_rotation_vector<S>(rng, angle);
      const Isometry3<S> T = se3::exp(xi);
      INFO("angle " << angle);
      CHECK(relative_error(T.linear(), so3::exp(Vector3<S>(xi.template tail<3>()))) < Tol<S>::tight);
      const Vector6<S> back = se3::log(T);
      if (angle < 3.0) CHECK(relative_error(back, xi) < 10.0 * Tol<S>::tight);
      CHECK(relative_error(se3::exp(back).matrix(), T.matrix()) < 10 * Tol<S>::tight);
      // hat/vee and the matrix exponential: exp(hat(xi)) computed by Eigen's scaling-and-squaring.
      CHECK(relative_error(se3::vee(se3::hat(xi)), xi) == 0.0);
    }
  }
}

TEST_CASE("se3 exp agrees with the matrix exponential of hat(xi)", "[core][se3]") {
  std::mt19937 rng(4);
  for (int k = 0; k < 20; ++k) {
    Vector6<double> xi;
    xi.head<3>() = random_unit<double>(rng) * 0.7;
    xi.tail<3>() = random_rotation_vector<double>(rng, 0.15 * k);
    // Truncated power series of exp(hat(xi)) (converges fast for |xi| < 3).
    const Eigen::Matrix4d X = se3::hat(xi);
    Eigen::Matrix4d term = Eigen::Matrix4d::Identity(), sum = Eigen::Matrix4d::Identity();
    for (int n = 1; n < 40; ++n) {
      term = term * X / n;
      sum += term;
    }
    CHECK(relative_error(se3::exp(xi).matrix(), sum) < 1e-12);
  }
}

TEMPLATE_TEST_CASE("se3 adjoint moves an increment through a pose", "[core][se3]", float, double) {
  using S = TestType;
  std::mt19937 rng(5);
  for (int k = 0; k < 10; ++k) {
    const Isometry3<S> T = random_pose<S>(rng);
    Vector6<S> xi;
    xi << S(0.1), S(-0.2), S(0.3), S(0.2), S(0.1), S(-0.3);
    // T exp(xi) T^{-1} = exp(Ad(T) xi)
    const Isometry3<S> lhs = T * se3::exp(xi) * T.inverse();
    CHECK(relative_error(lhs.matrix(), se3::exp((se3::adjoint(T) * xi).eval()).matrix()) < 20 * Tol<S>::tight);
    // and hat form: Ad(T) xi = vee(T hat(xi) T^{-1})
    const Eigen::Matrix<S, 4, 4> conj = T.matrix() * se3::hat(xi) * T.inverse().matrix();
    CHECK(relative_error(se3::vee(conj), se3::adjoint(T) * xi) < 20 * Tol<S>::tight);
  }
}

TEMPLATE_TEST_CASE("se3 left and right Jacobians match finite differences and their inverses", "[core][se3][jacobian]", float,
                   double) {
  using S = TestType;
  std::mt19937 rng(6);
  for (double angle : kAngles) {
    if (angle > 3.0 && std::is_same_v<S, float>) continue;
    Vector6<S> xi;
    xi.template head<3>() = random_unit<S>(rng) * S(0.6);
    xi.template tail<3>() = random_rotation_vector<S>(rng, angle);
    INFO("angle " << angle);
    const Isometry3<S> T = se3::exp(xi);
    const Matrix6<S> Jl_num = numeric_jacobian<6, 6, S>(
        [&](const Vector6<S>& d) { return se3::log(Isometry3<S>(se3::exp((xi + d).eval()) * T.inverse())); },
        Vector6<S>::Zero().eval());
    const Matrix6<S> Jr_num = numeric_jacobian<6, 6, S>(
        [&](const Vector6<S>& d) { return se3::log(Isometry3<S>(T.inverse() * se3::exp((xi + d).eval()))); },
        Vector6<S>::Zero().eval());
    CHECK(relative_error(se3::left_jacobian(xi), Jl_num) < Tol<S>::jacobian);
    CHECK(relative_error(se3::right_jacobian(xi), Jr_num) < Tol<S>::jacobian);
    const double inv_tol = (angle > 3.0 ? 1e4 : 20.0) * Tol<S>::tight;
    CHECK(relative_error(se3::left_jacobian(xi) * se3::left_jacobian_inverse(xi), Matrix6<S>::Identity()) < inv_tol);
    CHECK(relative_error(se3::right_jacobian(xi) * se3::right_jacobian_inverse(xi), Matrix6<S>::Identity()) < inv_tol);
  }
}

TEMPLATE_TEST_CASE("se3 transform_point Jacobian matches finite differences", "[core][se3][jacobian]", float, double) {
  using S = TestType;
  std::mt19937 rng(7);
  for (int k = 0; k < 10; ++k) {
    const Isometry3<S> T = random_pose<S>(rng);
    const Vector3<S> p = random_unit<S>(rng) * S(0.5);
    Matrix36<S> J;
    se3::transform_point(T, p, &J);
    const auto J_num = numeric_pose_jacobian<3, S>([&](const Isometry3<S>& Tp) { return Vector3<S>(Tp * p); }, T);
    CHECK(relative_error(J, J_num) < Tol<S>::jacobian);
  }
}

TEMPLATE_TEST_CASE("se3 retract and local are inverse, and distances", "[core][se3]", float, double) {
  using S = TestType;
  std::mt19937 rng(8);
  const Isometry3<S> A = random_pose<S>(rng), B = random_pose<S>(rng, 2.5);
  CHECK(relative_error(se3::retract(A, se3::local(A, B)).matrix(), B.matrix()) < 50 * Tol<S>::tight);
  Vector6<S> d;
  d << S(0.1), S(0), S(0), S(0), S(0), S(0.25);
  const Isometry3<S> C = se3::retract(A, d);
  CHECK(se3::rotation_distance(A, C) == Approx(0.25).epsilon(10 * Tol<S>::tight));
  CHECK(se3::rotation_distance(A, A) == Approx(0.0).margin(10 * Tol<S>::tight));
}

TEST_CASE("Status names its code and Result carries a value or a status", "[core][status]") {
  const Status ok;
  CHECK(ok.is_ok());
  CHECK(static_cast<bool>(ok));
  const Status bad(StatusCode::BehindCamera);
  CHECK_FALSE(bad.is_ok());
  CHECK(std::string(bad.message()) == "BehindCamera");
  CHECK(std::string(Status(StatusCode::NonFinite, "x is NaN").message()) == "x is NaN");
  CHECK(bad == StatusCode::BehindCamera);
  for (auto c : {StatusCode::EmptyInput, StatusCode::NonFinite, StatusCode::TooFewCorrespondences, StatusCode::Degenerate,
                 StatusCode::NotConverged, StatusCode::BehindCamera, StatusCode::OutOfImage, StatusCode::SizeMismatch,
                 StatusCode::InvalidArgument, StatusCode::NumericalFailure})
    CHECK(std::string(to_string(c)) != "Unknown");

  Result<double> r = 2.5;
  REQUIRE(r);
  CHECK(*r == 2.5);
  Result<double> e = StatusCode::EmptyInput;
  CHECK_FALSE(e);
  CHECK(e.status() == StatusCode::EmptyInput);
  CHECK(e.value_or(-1.0) == -1.0);
  Result<double> wrong = Status::ok();  // a Result without a value can never claim Ok
  CHECK_FALSE(wrong);
  CHECK_FALSE(wrong.status().is_ok());
}

TEST_CASE("ImageView indexes with stride, sub-views share memory, Image owns", "[core][image]") {
  std::vector<int> buffer(5 * 4, 0);
  for (int i = 0; i < 20; ++i) buffer[i] = i;
  ImageView<int> view(buffer.data(), 4, 4, 5);  // rows of 5, only 4 used
  CHECK(view(0, 0) == 0);
  CHECK(view(3, 2) == 13);
  CHECK(view.row(3)[1] == 16);
  CHECK(view.contains(3, 3));
  CHECK_FALSE(view.contains(4, 0));
  CHECK_FALSE(view.contains(-1, 0));
  auto sub = view.sub_view(1, 1, 2, 2);
  sub(1, 1) = 99;
  CHECK(buffer[2 * 5 + 2] == 99);
  ImageView<const int> cview = view;  // const conversion
  CHECK(cview(2, 2) == 99);
  CHECK(view.validate().is_ok());
  CHECK(ImageView<int>().validate() == StatusCode::EmptyInput);
  CHECK(ImageView<int>(buffer.data(), 0, 3).validate() == StatusCode::EmptyInput);
  CHECK(ImageView<int>(buffer.data(), 6, 3, 5).validate() == StatusCode::InvalidArgument);

  Image<float> img(3, 2, 1.5f);
  CHECK(img.size() == 6u);
  img(2, 1) = 4.0f;
  ImageView<const float> v = img;
  CHECK(v(2, 1) == 4.0f);
  const float* before = img.data();
  img.resize(3, 2);  // same size: no reallocation
  CHECK(img.data() == before);
  img.resize(-1, 5);
  CHECK(img.empty());
}
