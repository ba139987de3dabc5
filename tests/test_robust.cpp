// robust/: kernels against their classical formulas, derivatives, 95% efficiency; MAD; Vacchetti.
#include "support.hpp"

#include <posekit/robust/kernels.hpp>
#include <posekit/robust/multi_hypothesis.hpp>
#include <posekit/robust/scale.hpp>

#include <catch2/catch.hpp>

#include <functional>
#include <vector>

using namespace posekit;
using namespace posekit::robust;
using namespace posekit_test;

namespace {
// Classical rho(r) and w(r) = psi(r)/r with threshold a (Zhang 1997), in double.
struct Classical {
  std::function<double(double, double)> rho, w;
};
const Classical kL2{[](double r, double) { return r * r / 2; }, [](double, double) { return 1.0; }};
const Classical kHuber{[](double r, double a) { return std::abs(r) <= a ? r * r / 2 : a * (std::abs(r) - a / 2); },
                       [](double r, double a) { return std::abs(r) <= a ? 1.0 : a / std::abs(r); }};
const Classical kTukey{[](double r, double a) {
                         const double t = 1 - (r / a) * (r / a);
                         return std::abs(r) <= a ? a * a / 6 * (1 - t * t * t) : a * a / 6;
                       },
                       [](double r, double a) {
                         const double t = 1 - (r / a) * (r / a);
                         return std::abs(r) <= a ? t * t : 0.0;
                       }};
const Classical kCauchy{[](double r, double a) { return a * a / 2 * std::log(1 + (r / a) * (r / a)); },
                        [](double r, double a) { return 1 / (1 + (r / a) * (r / a)); }};
const Classical kGeman{[](double r, double a) { return r * r / 2 / (1 + (r / a) * (r / a)); },
                       [](double r, double a) { return 1 / std::pow(1 + (r / a) * (r / a), 2); }};
const Classical kWelsch{[](double r, double a) { return a * a / 2 * (1 - std::exp(-(r / a) * (r / a))); },
                        [](double r, double a) { return std::exp(-(r / a) * (r / a)); }};
const Classical kTruncated{[](double r, double a) { return std::abs(r) <= a ? r * r / 2 : a * a / 2; },
                           [](double r, double a) { return std::abs(r) <= a ? 1.0 : 0.0; }};

template <typename K>
void check_kernel(const K& kernel, const Classical& ref, double tol) {
  using S = typename K::Scalar;
  const double a = kernel.threshold();
  for (double r : {0.0, 0.1, 0.5, 1.0, a * 0.999, a, a * 1.001, 2 * a, 10 * a, 1e3}) {
    INFO("r = " << r << ", a = " << a);
    const S s = S(r * r);
    CHECK(0.5 * kernel.rho(s) == Approx(ref.rho(r, a)).epsilon(tol).margin(tol));
    CHECK(kernel.weight(s) == Approx(ref.w(r, a)).epsilon(tol).margin(tol));
  }
  // rho(0) = 0, rho'(0) = 1: every kernel is least squares near zero.
  CHECK(kernel.rho(S(0)) == S(0));
  CHECK(kernel.weight(S(0)) == Approx(1.0));
  // weight = d rho / d s and d2rho = d weight / d s, by central differences away from kinks.
  for (double r : {0.3, 0.7 * a, 1.6 * a, 4 * a}) {
    const double s = r * r, h = (std::is_same_v<S, float> ? 1e-2 : 1e-4) * s;
    const double drho_num = (double(kernel.rho(S(s + h))) - double(kernel.rho(S(s - h)))) / (2 * h);
    const double d2_num = (double(kernel.weight(S(s + h))) - double(kernel.weight(S(s - h)))) / (2 * h);
    INFO("derivatives at r = " << r);
    CHECK(kernel.weight(S(s)) == Approx(drho_num).epsilon(std::is_same_v<S, float> ? 2e-2 : 1e-6).margin(1e-6));
    CHECK(kernel.d2rho(S(s)) ==
          Approx(d2_num).epsilon(std::is_same_v<S, float> ? 5e-2 : 1e-5).margin(std::is_same_v<S, float> ? 1e-3 : 1e-8));
    const auto v = kernel.evaluate(S(s));
    CHECK(v.rho == kernel.rho(S(s)));
    CHECK(v.weight == kernel.weight(S(s)));
    CHECK(v.d2rho == kernel.d2rho(S(s)));
  }
}

// Asymptotic efficiency at the Gaussian, E[x psi(x)]^2 / E[psi(x)^2] (psi = r w(r)), by the
// midpoint rule on [-12, 12].
template <typename K>
double gaussian_efficiency(const K& kernel) {
  const int n = 200000;
  const double L = 12, h = 2 * L / n;
  double num = 0, den = 0;
  for (int i = 0; i < n; ++i) {
    const double x = -L + (i + 0.5) * h;
    const double phi = std::exp(-x * x / 2) / std::sqrt(2 * kPi);
    const double psi = x * double(kernel.weight(typename K::Scalar(x * x)));
    num += x * psi * phi * h;
    den += psi * psi * phi * h;
  }
  return num * num / den;
}
}  // namespace

static_assert(is_kernel_v<Tukey<double>> && is_kernel_v<Huber<float>> && is_kernel_v<L2<double>>, "kernels");
static_assert(!is_kernel_v<double>, "a scalar is not a kernel");

TEMPLATE_TEST_CASE("kernels match their classical formulas, derivatives and weights", "[robust]", float, double) {
  using S = TestType;
  const double tol = std::is_same_v<S, float> ? 1e-5 : 1e-12;
  check_kernel(L2<S>{}, kL2, tol);
  check_kernel(Huber<S>{}, kHuber, tol);
  check_kernel(Tukey<S>{}, kTukey, tol);
  check_kernel(Cauchy<S>{}, kCauchy, tol);
  check_kernel(GemanMcClure<S>{}, kGeman, tol);
  check_kernel(Welsch<S>{}, kWelsch, tol);
  check_kernel(Truncated<S>{}, kTruncated, tol);
  // Scaled: the threshold is c * scale.
  const auto t = Tukey<S>{}.with_scale(S(2.5));
  CHECK(t.threshold() == Approx(4.6851 * 2.5));
  check_kernel(t, kTukey, tol);
  check_kernel(Huber<S>(S(0.5)).with_scale(S(3)), kHuber, tol);
}

TEST_CASE("kernel values at the tuning constant", "[robust]") {
  const double c = 4.6851;
  CHECK(Tukey<double>{}.rho(c * c) == Approx(c * c / 3));
  CHECK(Tukey<double>{}.weight(c * c) == 0.0);
  CHECK(Huber<double>{}.rho(1.345 * 1.345) == Approx(1.345 * 1.345));
  CHECK(Huber<double>{}.weight(1.345 * 1.345) == 1.0);
  CHECK(Cauchy<double>{}.weight(2.3849 * 2.3849) == Approx(0.5));
  CHECK(GemanMcClure<double>{}.weight(3.7874 * 3.7874) == Approx(0.25));
  CHECK(Welsch<double>{}.weight(2.9846 * 2.9846) == Approx(std::exp(-1.0)));
  CHECK(Truncated<double>{}.rho(2.7954 * 2.7954 * 4) == Approx(2.7954 * 2.7954));
}

TEST_CASE("default tuning constants give 95% asymptotic efficiency at the Gaussian", "[robust]") {
  CHECK(gaussian_efficiency(L2<double>{}) == Approx(1.0).epsilon(1e-6));
  CHECK(gaussian_efficiency(Huber<double>{}) == Approx(0.95).epsilon(1e-3));
  CHECK(gaussian_efficiency(Tukey<double>{}) == Approx(0.95).epsilon(1e-3));
  CHECK(gaussian_efficiency(Cauchy<double>{}) == Approx(0.95).epsilon(1e-3));
  CHECK(gaussian_efficiency(GemanMcClure<double>{}) == Approx(0.95).epsilon(1e-3));
  CHECK(gaussian_efficiency(Welsch<double>{}) == Approx(0.95).epsilon(1e-3));
  CHECK(gaussian_efficiency(Truncated<double>{}) == Approx(0.95).epsilon(1e-3));
}

TEMPLATE_TEST_CASE("MAD scale: known answers, Gaussian consistency and bad input", "[robust][scale]", float, double) {
  using S = TestType;
  std::vector<S> scratch;
  const std::vector<S> v{S(1), S(2), S(3), S(4), S(100)};  // median 3, |dev| = 2 1 0 1 97 -> median 1
  auto r = mad_scale(v, scratch);
  REQUIRE(r);
  CHECK(*r == Approx(1.4826));
  const std::vector<S> even{S(-4), S(1), S(2), S(8)};  // median 1.5; |dev| 5.5 .5 .5 6.5 -> 3
  CHECK(*mad_scale(even, scratch) == Approx(1.4826 * 3.0));
  CHECK(*mad_scale(even, scratch, Center::Zero) == Approx(1.4826 * 3.0));  // |r| = 4 1 2 8 -> 3
  // 50% breakdown: 40% wild outliers barely move it; Gaussian sigma 2 is recovered.
  std::mt19937 rng(21);
  std::normal_distribution<double> g(0, 2);
  std::vector<S> samples(20000);
  for (auto& x : samples) x = S(g(rng));
  for (std::size_t i = 0; i < samples.size() * 4 / 10; ++i) samples[i] = S(1e4 + double(i));
  std::vector<S> clean(samples.begin() + 8000, samples.end());
  CHECK(*mad_scale(clean, scratch, Center::Zero) == Approx(2.0).epsilon(0.05));
  // With 40% at 1e4 the median |r| is the inliers' 83rd percentile: ~2x sigma, not the outliers' scale.
  const double contaminated = *mad_scale(samples, scratch, Center::Zero);
  CHECK(contaminated > 2.0);
  CHECK(contaminated < 6.0);
  CHECK(mad_scale(std::vector<S>{}, scratch).status() == StatusCode::EmptyInput);
  CHECK(mad_scale(std::vector<S>{S(1), std::numeric_limits<S>::quiet_NaN()}, scratch).status() == StatusCode::NonFinite);
  std::vector<S> m{S(5), S(1), S(3)};
  CHECK(*median_in_place(m.data(), m.size()) == S(3));
}

TEMPLATE_TEST_CASE("multi-hypothesis Tukey picks the candidate of least rho (Vacchetti eq. 11-12)", "[robust]", float, double) {
  using S = TestType;
  const Tukey<S> tukey{};
  const S candidates[] = {S(-6.0), S(2.5), S(-1.0), S(3.0)};
  auto h = select_hypothesis(tukey, candidates, 4);
  REQUIRE(h);
  CHECK(h->index == 2);
  CHECK(h->residual == S(-1.0));
  CHECK(h->rho == Approx(double(tukey.rho(S(1)))));
  CHECK(h->weight == Approx(double(tukey.weight(S(1)))));
  // rho* = min_i rho(r_i) over all candidates.
  double min_rho = 1e30;
  for (S r : candidates) min_rho = std::min(min_rho, double(tukey.rho(r * r)));
  CHECK(h->rho == Approx(min_rho));
  // All beyond the threshold: equal rho, the nearest is kept, weight 0 (rejected).
  const S far[] = {S(30), S(-12), S(50)};
  h = select_hypothesis(tukey, far, 3);
  REQUIRE(h);
  CHECK(h->index == 1);
  CHECK(h->weight == S(0));
  // NaN candidates are skipped; none finite, or none at all, is a Status.
  const S with_nan[] = {std::numeric_limits<S>::quiet_NaN(), S(0.5)};
  CHECK(select_hypothesis(tukey, with_nan, 2)->index == 1);
  const S only_nan[] = {std::numeric_limits<S>::quiet_NaN()};
  CHECK(select_hypothesis(tukey, only_nan, 1).status() == StatusCode::NonFinite);
  CHECK(select_hypothesis(tukey, candidates, 0).status() == StatusCode::EmptyInput);
  // Works with any kernel.
  CHECK(select_hypothesis(Huber<S>{}, candidates, 4)->index == 2);
}
