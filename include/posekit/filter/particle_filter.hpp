#pragma once
/// \file
/// A particle filter (sequential importance resampling; Gordon, Salmond & Smith 1993) with
/// annealed recursions on one frame (Deutscher, Blake & Reid 2000), and its parts for poses on
/// SE(3): diffusion in the tangent space with an optional first-order autoregressive velocity
/// (Choi & Christensen 2012) and "zoom" noise along the viewing ray (BLORT, Mörwald et al.
/// 2010), systematic and residual resampling, and the weighted Karcher mean with its tangent
/// covariance. References: docs/references.md.
///
/// Per frame, `anneal(filter, motion, likelihood, options)` runs R recursions r = 0..R-1:
///
///     x_i <- propagate(x_i)              motion noise times shrink^r
///     w_i <- w_i exp(beta_r l(x_i))      l = log-likelihood, beta_r = beta_0^((R-1-r)/(R-1)), beta_{R-1} = 1
///     (refine the K heaviest, re-weigh)  optional: Refiner::refine(State&) -> bool
///     resample                           always between recursions; after the last when
///                                        ESS = 1 / sum w_i^2 < resample_below * N
///
/// **The contracts** (duck-typed; checked by static_asserts with a sentence):
///
///     Motion:     void propagate(State&, Random&) const;   Motion scaled(Scalar factor) const;
///     Likelihood: Scalar log_likelihood(const State&) const;  // -inf: impossible; the frame's
///                                                             // preparation done before, once
///     Resampler:  void resample(const Scalar* weights, std::size_t n, Random&, std::size_t* out) const;
///
/// Fixed capacity: the constructor allocates; nothing else does. The random source is
/// core/random.hpp's (the same sequence from the same seed on every platform).

#include <posekit/core/random.hpp>
#include <posekit/core/se3.hpp>
#include <posekit/core/status.hpp>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <type_traits>
#include <utility>
#include <vector>

namespace posekit {
namespace filter {

/// A pose hypothesis: T_camera_object and its last per-frame motion, a right increment in the
/// object's frame (T_k = T_{k-1} exp(velocity); translation first, metres and radians per
/// frame), so rotation noise turns the object about its own origin.
template <typename Scalar_>
struct PoseParticle {
  using Scalar = Scalar_;
  Isometry3<Scalar> T = Isometry3<Scalar>::Identity();
  Vector6<Scalar> velocity = Vector6<Scalar>::Zero();
};

/// Motion on SE(3) (Choi & Christensen 2012): velocity <- a velocity + w,
/// T <- T exp(velocity), w ~ N(0, diag(sigma^2)) in the object's frame;
/// then, with zoom_sigma > 0, T's translation moves by n ~ N(0, zoom_sigma^2) along its own
/// direction (the viewing ray: depth is what a monocular likelihood fixes worst).
template <typename Scalar>
struct Se3Diffusion {
  Vector6<Scalar> sigma =
      (Vector6<Scalar>() << Scalar(0.005), Scalar(0.005), Scalar(0.005), Scalar(0.02), Scalar(0.02), Scalar(0.02))
          .finished();       ///< per frame: metres, then radians
  Scalar velocity_gain = 0;  ///< a in [0, 1]: 0 is a random walk
  Scalar zoom_sigma = 0;     ///< metres along the viewing ray

  void propagate(PoseParticle<Scalar>& p, Random& random) const {
    Vector6<Scalar> w;
    for (int k = 0; k < 6; ++k) w(k) = sigma(k) * Scalar(random.normal());
    p.velocity = velocity_gain * p.velocity + w;
    p.T = p.T * se3::exp(p.velocity);
    if (zoom_sigma > 0) {
      const Scalar norm = p.T.translation().norm();
      if (norm > Scalar(0)) p.T.translation() *= Scalar(1) + zoom_sigma * Scalar(random.normal()) / norm;
    }
  }
  /// The same motion with every sigma times `factor` (annealing's shrinking noise).
  Se3Diffusion scaled(Scalar factor) const {
    Se3Diffusion m = *this;
    m.sigma *= factor;
    m.zoom_sigma *= factor;
    return m;
  }
};

/// Systematic resampling (Kitagawa 1996): one uniform offset u, the points (u + j) / n, so a
/// particle of weight w is drawn floor(n w) or ceil(n w) times.
struct SystematicResampling {
  template <typename Scalar>
  void resample(const Scalar* weights, std::size_t n, Random& random, std::size_t* out) const {
    const double step = 1.0 / double(n);
    double u = random.uniform() * step, cumulative = double(weights[0]);
    std::size_t i = 0;
    for (std::size_t j = 0; j < n; ++j, u += step) {
      while (u > cumulative && i + 1 < n) cumulative += double(weights[++i]);
      out[j] = i;
    }
  }
};

/// Residual resampling (Liu & Chen 1998): floor(n w_i) copies of each particle, the remaining
/// draws systematic on the residual weights n w_i - floor(n w_i).
struct ResidualResampling {
  template <typename Scalar>
  void resample(const Scalar* weights, std::size_t n, Random& random, std::size_t* out) const {
    std::size_t j = 0;
    double residual_sum = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const auto copies = static_cast<std::size_t>(double(n) * double(weights[i]));
      for (std::size_t c = 0; c < copies && j < n; ++c) out[j++] = i;
      residual_sum += double(n) * double(weights[i]) - double(copies);
    }
    const std::size_t rest = n - j;
    if (rest == 0) return;
    const double step = residual_sum / double(rest);
    double u = random.uniform() * step, cumulative = 0;
    std::size_t i = 0;
    cumulative = double(n) * double(weights[0]) - std::floor(double(n) * double(weights[0]));
    for (; j < n; ++j, u += step) {
      while (u > cumulative && i + 1 < n) {
        ++i;
        cumulative += double(n) * double(weights[i]) - std::floor(double(n) * double(weights[i]));
      }
      out[j] = i;
    }
  }
};

template <typename Scalar>
struct ParticleFilterOptions {
  std::size_t particles = 200;  ///< the fixed capacity N
  double resample_below = 0.5;  ///< resample when ESS < this times N (0: never, 1: always)
  std::uint64_t seed = 1;       ///< the random source's
};

template <typename Scalar>
Status validate(const ParticleFilterOptions<Scalar>& o) {
  if (o.particles < 1 || !(o.resample_below >= 0 && o.resample_below <= 1))
    return Status(StatusCode::InvalidArgument, "ParticleFilterOptions: particles >= 1 and resample_below in [0, 1]");
  return Status::ok();
}

/// The filter over any State (a PoseParticle, a 2D window, ...). Weights are kept normalised.
template <typename State_, typename Scalar_ = typename State_::Scalar, typename Resampler = SystematicResampling>
class ParticleFilter;

/// The usual pose filter.
template <typename Scalar>
using PoseParticleFilter = ParticleFilter<PoseParticle<Scalar>, Scalar>;

template <typename State_, typename Scalar_, typename Resampler>
class ParticleFilter {
 public:
  using State = State_;
  using Scalar = Scalar_;
  using Options = ParticleFilterOptions<Scalar>;

  explicit ParticleFilter(const Options& options = Options()) : options_(options), random_(options.seed) {
    status_ = validate(options_);
    const std::size_t n = status_ ? options_.particles : 0;
    particles_.resize(n);
    scratch_.resize(n);
    weights_.assign(n, n ? Scalar(1) / Scalar(n) : Scalar(0));
    log_weights_.resize(n);
    likelihoods_.assign(n, Scalar(0));
    indices_.resize(n);
  }

  const Status& status() const { return status_; }
  const Options& options() const { return options_; }
  std::size_t size() const { return particles_.size(); }
  const std::vector<State>& particles() const { return particles_; }
  const std::vector<Scalar>& weights() const { return weights_; }
  Random& random() { return random_; }

  /// Every particle `state`, equal weights, the random source re-seeded.
  Status reset(const State& state) {
    if (!status_) return status_;
    std::fill(particles_.begin(), particles_.end(), state);
    std::fill(weights_.begin(), weights_.end(), Scalar(1) / Scalar(size()));
    random_.seed(options_.seed);
    return Status::ok();
  }

  /// The particles given (exactly size() of them: SizeMismatch otherwise), equal weights.
  Status reset(const State* states, std::size_t count) {
    if (!status_) return status_;
    if (states == nullptr || count != size())
      return Status(StatusCode::SizeMismatch, "ParticleFilter::reset: give exactly as many states as particles");
    std::copy(states, states + count, particles_.begin());
    std::fill(weights_.begin(), weights_.end(), Scalar(1) / Scalar(size()));
    random_.seed(options_.seed);
    return Status::ok();
  }

  /// Every `every`-th particle (0, every, 2 every, ...) replaced by a draw of `motion` about
  /// `centre`, all weights equal: a wider proposal mixed into the particles (exploration).
  template <typename Motion>
  void scatter(const State& centre, const Motion& motion, std::size_t every) {
    if (!status_ || every == 0) return;
    for (std::size_t i = 0; i < size(); i += every) {
      particles_[i] = centre;
      motion.propagate(particles_[i], random_);
    }
    std::fill(weights_.begin(), weights_.end(), Scalar(1) / Scalar(size()));
  }

  /// x_i <- a draw from the motion model given x_i.
  template <typename Motion>
  void predict(const Motion& motion) {
    for (State& p : particles_) motion.propagate(p, random_);
  }

  /// w_i <- w_i exp(beta l(x_i)), normalised. NumericalFailure (weights unchanged) when no
  /// particle has a finite log-likelihood; a NaN counts as impossible.
  template <typename Likelihood>
  Status weigh(const Likelihood& likelihood, Scalar beta = Scalar(1)) {
    if (!status_) return status_;
    if (!(beta > Scalar(0)) || !std::isfinite(double(beta)))
      return Status(StatusCode::InvalidArgument, "ParticleFilter::weigh: beta must be positive and finite");
    Scalar top = -std::numeric_limits<Scalar>::infinity();
    for (std::size_t i = 0; i < size(); ++i) {
      const Scalar l = likelihood.log_likelihood(particles_[i]);
      likelihoods_[i] = l;
      const Scalar lw = std::isfinite(double(l)) && weights_[i] > Scalar(0) ? std::log(weights_[i]) + beta * l
                                                                            : -std::numeric_limits<Scalar>::infinity();
      log_weights_[i] = lw;
      top = std::max(top, lw);
    }
    if (!std::isfinite(double(top)))
      return Status(StatusCode::NumericalFailure, "ParticleFilter::weigh: no particle has a finite likelihood");
    normalise(top);
    return Status::ok();
  }

  /// Refinement (Choi & Christensen 2012): the `count` heaviest particles are moved by
  /// `refiner.refine(State&)` (true when it moved one; e.g. a few IRLS steps of a posekit
  /// problem from the particle) and re-weighed by `likelihood` at beta: w_i <- w_i exp(beta
  /// (l(x_i') - l(x_i))). Call after weigh() with the same likelihood and beta. Returns how
  /// many were refined.
  template <typename Refiner, typename Likelihood>
  std::size_t refine_best(Refiner& refiner, std::size_t count, const Likelihood& likelihood, Scalar beta = Scalar(1)) {
    count = std::min(count, size());
    if (count == 0 || !status_) return 0;
    for (std::size_t i = 0; i < size(); ++i) indices_[i] = i;
    std::partial_sort(indices_.begin(), indices_.begin() + std::ptrdiff_t(count), indices_.end(),
                      [&](std::size_t a, std::size_t b) { return weights_[a] > weights_[b]; });
    std::size_t refined = 0;
    for (std::size_t i = 0; i < size(); ++i)
      log_weights_[i] = weights_[i] > 0 ? std::log(weights_[i]) : -std::numeric_limits<Scalar>::infinity();
    for (std::size_t k = 0; k < count; ++k) {
      const std::size_t i = indices_[k];
      if (!refiner.refine(particles_[i])) continue;
      ++refined;
      const Scalar l = likelihood.log_likelihood(particles_[i]);
      log_weights_[i] = std::isfinite(double(l)) && std::isfinite(double(likelihoods_[i]))
                            ? log_weights_[i] + beta * (l - likelihoods_[i])
                            : (std::isfinite(double(l)) ? beta * l : -std::numeric_limits<Scalar>::infinity());
      likelihoods_[i] = l;
    }
    Scalar top = -std::numeric_limits<Scalar>::infinity();
    for (std::size_t i = 0; i < size(); ++i) top = std::max(top, log_weights_[i]);
    if (std::isfinite(double(top))) normalise(top);
    return refined;
  }

  /// The log-likelihoods of the last weigh() (or refine_best()), per particle.
  const std::vector<Scalar>& log_likelihoods() const { return likelihoods_; }

  /// ESS = 1 / sum w_i^2, from 1 (one particle holds all) to N (equal weights).
  Scalar effective_sample_size() const {
    double s = 0;
    for (Scalar w : weights_) s += double(w) * double(w);
    return s > 0 ? Scalar(1 / s) : Scalar(0);
  }

  /// Draws N particles by the weights (the Resampler), equal weights after.
  void resample() {
    if (size() == 0) return;
    Resampler{}.resample(weights_.data(), size(), random_, indices_.data());
    for (std::size_t j = 0; j < size(); ++j) scratch_[j] = particles_[indices_[j]];
    particles_.swap(scratch_);
    std::fill(weights_.begin(), weights_.end(), Scalar(1) / Scalar(size()));
  }

  /// resample() when ESS < resample_below N; true when it did.
  bool resample_if_needed() {
    if (effective_sample_size() >= Scalar(options_.resample_below) * Scalar(size())) return false;
    resample();
    return true;
  }

  /// The particle of the largest weight.
  const State& best() const {
    return particles_[static_cast<std::size_t>(std::max_element(weights_.begin(), weights_.end()) - weights_.begin())];
  }

 private:
  /// weights_ from log_weights_ (top: their maximum, finite).
  void normalise(Scalar top) {
    double sum = 0;
    for (std::size_t i = 0; i < size(); ++i) sum += std::exp(double(log_weights_[i] - top));
    for (std::size_t i = 0; i < size(); ++i) weights_[i] = Scalar(std::exp(double(log_weights_[i] - top)) / sum);
  }

  Options options_;
  Status status_ = Status::ok();
  Random random_;
  std::vector<State> particles_, scratch_;
  std::vector<Scalar> weights_, log_weights_, likelihoods_;
  std::vector<std::size_t> indices_;
};

template <typename Scalar>
struct AnnealOptions {
  int recursions = 1;                 ///< R, on the same frame
  Scalar noise_shrink = Scalar(0.5);  ///< the motion's sigmas times this per recursion (BLORT)
  Scalar first_beta = Scalar(0.25);   ///< beta_0; beta rises geometrically to 1 at the last recursion
  std::size_t refine = 0;             ///< per recursion, the heaviest this many refined (with a refiner)
};

/// What anneal() did on a frame.
template <typename Scalar>
struct AnnealReport {
  Status status;
  Scalar effective_sample_size = 0;  ///< after the last weighing, before its resampling
  bool resampled = false;            ///< after the last recursion
  std::size_t refined = 0;           ///< particles the refiner moved, over the recursions
};

/// One frame of the filter: R annealed recursions (see the file comment). The likelihood's
/// State must be the filter's. A failed weighing stops the frame and is returned.
/// No refinement (anneal's default).
struct NoRefiner {
  template <typename State>
  bool refine(State&) const {
    return false;
  }
};

namespace detail {
template <typename Likelihood, typename = void>
struct has_begin_recursion : std::false_type {};
template <typename Likelihood>
struct has_begin_recursion<Likelihood, std::void_t<decltype(std::declval<Likelihood&>().begin_recursion(0, 1))>>
    : std::true_type {};
}  // namespace detail

/// A non-const Likelihood with `void begin_recursion(int r, int R)` is told each recursion
/// before its weighing (e.g. EdgeLikelihood's shrinking spread).
template <typename Filter, typename Motion, typename LikelihoodRef, typename Refiner = NoRefiner>
AnnealReport<typename Filter::Scalar> anneal(Filter& filter, const Motion& motion, LikelihoodRef&& likelihood,
                                             const AnnealOptions<typename Filter::Scalar>& options = {},
                                             Refiner* refiner = nullptr) {
  using Scalar = typename Filter::Scalar;
  using Likelihood = std::remove_reference_t<LikelihoodRef>;
  static_assert(
      std::is_same<decltype(std::declval<const Likelihood&>().log_likelihood(std::declval<const typename Filter::State&>())),
                   Scalar>::value,
      "posekit::filter::anneal: the Likelihood must provide `Scalar log_likelihood(const State&) const` "
      "for the filter's State and Scalar (filter/particle_filter.hpp)");
  static_assert(std::is_same<decltype(std::declval<const Motion&>().scaled(Scalar(1))), Motion>::value,
                "posekit::filter::anneal: the Motion must provide `void propagate(State&, Random&) const` and "
                "`Motion scaled(Scalar) const` (filter/particle_filter.hpp)");
  AnnealReport<Scalar> report;
  if (options.recursions < 1 || !(options.noise_shrink > 0) || !(options.first_beta > 0 && options.first_beta <= 1)) {
    report.status =
        Status(StatusCode::InvalidArgument, "AnnealOptions: recursions >= 1, noise_shrink > 0 and first_beta in (0, 1]");
    return report;
  }
  const int R = options.recursions;
  Scalar shrink = Scalar(1);
  for (int r = 0; r < R; ++r, shrink *= options.noise_shrink) {
    filter.predict(motion.scaled(shrink));
    if constexpr (detail::has_begin_recursion<Likelihood>::value) likelihood.begin_recursion(r, R);
    const Scalar beta = R == 1 ? Scalar(1) : std::pow(options.first_beta, Scalar(R - 1 - r) / Scalar(R - 1));
    if (Status s = filter.weigh(likelihood, beta); !s) {
      report.status = s;
      return report;
    }
    if (refiner && options.refine > 0) report.refined += filter.refine_best(*refiner, options.refine, likelihood, beta);
    report.effective_sample_size = filter.effective_sample_size();
    if (r + 1 < R)
      filter.resample();
    else
      report.resampled = filter.resample_if_needed();
  }
  report.status = Status::ok();
  return report;
}

template <typename Scalar>
struct KarcherOptions {
  int max_iterations = 20;
  Scalar tolerance = Scalar(1e-9);  ///< stop when the step's norm (metres + radians) is below this
};

/// The weighted Karcher mean on SE(3) (Karcher 1977; the group-exponential mean, Pennec &
/// Arsigny 2013): M <- M exp(sum_i w_i log(M^-1 T_i)) from the heaviest particle, until the
/// step is below tolerance; and the weighted covariance sum_i w_i xi_i xi_i^T of
/// xi_i = log(M^-1 T_i) (in the mean object's frame, translation first). The fixed point
/// sum_i w_i log(M^-1 T_i) = 0 is the same with left increments (log(T_i M^-1) = Ad_M
/// log(M^-1 T_i)). Weights need not be normalised.
/// EmptyInput for no particles or zero total weight; NotConverged when the iterations ran out
/// (the mean then is the last iterate).
template <typename Scalar>
Status karcher_mean(const PoseParticle<Scalar>* particles, const Scalar* weights, std::size_t n, Isometry3<Scalar>& mean,
                    Matrix6<Scalar>* covariance = nullptr, const KarcherOptions<Scalar>& options = {}) {
  double total = 0;
  std::size_t heaviest = 0;
  for (std::size_t i = 0; i < n; ++i) {
    total += double(weights[i]);
    if (weights[i] > weights[heaviest]) heaviest = i;
  }
  if (n == 0 || !(total > 0)) return Status(StatusCode::EmptyInput, "karcher_mean: no particles or no weight");
  Isometry3<double> M = particles[heaviest].T.template cast<double>();
  bool converged = false;
  for (int it = 0; it < options.max_iterations && !converged; ++it) {
    Vector6<double> step = Vector6<double>::Zero();
    const Isometry3<double> M_inv = M.inverse();
    for (std::size_t i = 0; i < n; ++i)
      step += double(weights[i]) / total * se3::log(Isometry3<double>(M_inv * particles[i].T.template cast<double>()));
    M = se3::normalized(Isometry3<double>(M * se3::exp(step)));
    converged = step.norm() < double(options.tolerance);
  }
  mean = M.template cast<Scalar>();
  if (covariance) {
    Matrix6<double> C = Matrix6<double>::Zero();
    const Isometry3<double> M_inv = M.inverse();
    for (std::size_t i = 0; i < n; ++i) {
      const Vector6<double> xi = se3::log(Isometry3<double>(M_inv * particles[i].T.template cast<double>()));
      C += double(weights[i]) / total * xi * xi.transpose();
    }
    *covariance = C.template cast<Scalar>();
  }
  return converged ? Status::ok() : Status(StatusCode::NotConverged, "karcher_mean: the iterations ran out");
}

}  // namespace filter
}  // namespace posekit
