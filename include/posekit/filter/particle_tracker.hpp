#pragma once
/// \file
/// A pose tracker made of the particle filter (filter/particle_filter.hpp): per frame, annealed
/// recursions, the estimate, a confidence mapped to Tracking / Uncertain / Lost with its reason,
/// and re-acquisition while Lost.
///
/// **Estimate.** The weighted Karcher mean M of the particles, or the heaviest particle B when
/// the likelihood's evidence (below) is higher at B: a posterior split over two modes has its
/// mean between them, on neither.
///
/// **Confidence** (after BLORT, Mörwald et al. 2010). The likelihood's evidence at the
/// estimate, x in [0, 1] (the fraction of the model's predicted measurements that the frame
/// shows there; DepthLikelihood / EdgeLikelihood::evidence), low-pass filtered:
///
///     c_k = (1 - rate) c_{k-1} + rate x_k         (c restarts at x on the first frame and after a loss)
///     Lost       when x < lost_below                                     (reason NoEvidence), and
///                while searching, until x >= reacquire_ratio x_ref        (NotReacquired)
///     Tracking   when x >= tracking_above, c >= tracking_above, x >= tracking_ratio x_ref
///                and ESS >= min_effective_particles                      (Confident)
///     Uncertain  otherwise (WeakEvidence, Degenerate for a collapsed ESS, Reacquired on the
///                first frame found again after a loss)
///
/// x_ref is the object's own evidence: that of the first frame passing the absolute
/// thresholds, then following Tracking frames at reference_rate (a wrong pose on a textured
/// object can find half the edge contrast the right one finds; the ratio tells them apart).
///
/// A Lost frame reports the last pose that was not Lost, so nothing drifts while the object
/// is gone; each Lost frame's search looks about the kept pose carried on by the last
/// frame-to-frame motion (as a constant-velocity prediction would). **Exploration:** after an
/// Uncertain frame, every explore_every-th particle is redrawn about the estimate from the
/// wide `search` diffusion, so a filter settled on a wrong mode can still find the right one. **Re-acquisition:** every Lost frame redraws all
/// particles about the search centre (or about a prior the caller gives, such as a
/// detection) from the wide `search` diffusion and runs `search_recursions` recursions; the
/// first frame whose evidence reaches reacquire_ratio x_ref (and lost_below) is Uncertain
/// ("reacquired"), and Tracking when the next ones confirm it.
///
/// The Likelihood is prepared by the caller, once per frame, at reference_pose() (the last
/// estimate): the contract is anneal()'s plus `Scalar evidence(const State&) const` in [0, 1].
/// Nothing is allocated after construction (the filter's fixed capacity).

#include <posekit/core/se3.hpp>
#include <posekit/core/status.hpp>
#include <posekit/core/tracking_state.hpp>
#include <posekit/filter/particle_filter.hpp>

#include <type_traits>
#include <utility>

namespace posekit {
namespace filter {

/// Why a frame got its state (Confident for Tracking).
enum class ParticleReason { Confident, WeakEvidence, Degenerate, Reacquired, NoEvidence, NotReacquired, NotStarted };

constexpr const char* to_string(ParticleReason r) noexcept {
  switch (r) {
    case ParticleReason::Confident: return "confident";
    case ParticleReason::WeakEvidence: return "weak evidence";
    case ParticleReason::Degenerate: return "particles collapsed";
    case ParticleReason::Reacquired: return "reacquired";
    case ParticleReason::NoEvidence: return "no evidence";
    case ParticleReason::NotReacquired: return "searching";
    case ParticleReason::NotStarted: return "not started";
  }
  return "unknown";
}

template <typename Scalar>
struct ParticleTrackerOptions {
  ParticleFilterOptions<Scalar> filter;  ///< N, resampling, seed
  Se3Diffusion<Scalar> motion;           ///< per frame while tracking
  AnnealOptions<Scalar> anneal = [] {
    AnnealOptions<Scalar> a;
    a.recursions = 3;
    return a;
  }();
  Scalar confidence_rate = Scalar(0.5);  ///< the low-pass filter's rate
  Scalar tracking_above = Scalar(0.5);   ///< evidence and confidence for Tracking
  Scalar lost_below = Scalar(0.15);      ///< evidence below this: Lost
  Scalar tracking_ratio = Scalar(0.8);   ///< Tracking also needs x >= this times x_ref
  Scalar reference_rate = Scalar(0.1);   ///< x_ref follows Tracking frames' evidence at this rate
  Scalar reacquire_ratio = Scalar(0.7);  ///< a search finds the object when x >= this times x_ref
  std::size_t explore_every = 2;         ///< after an Uncertain frame, every this-th particle redrawn widely (0: never)
  /// ESS below this: Uncertain (Degenerate). 0 (off) by default: annealed recursions on a sharp
  /// likelihood end near ESS = 1 on good frames too.
  Scalar min_effective_particles = Scalar(0);
  /// While Lost: the spread the particles are redrawn with about the last pose (metres,
  /// radians), and the recursions run.
  Se3Diffusion<Scalar> search = [] {
    Se3Diffusion<Scalar> d;
    d.sigma << Scalar(0.02), Scalar(0.02), Scalar(0.02), Scalar(0.2), Scalar(0.2), Scalar(0.2);
    return d;
  }();
  int search_recursions = 6;
};

/// The options the tools run (track_edges, track_rgbd --particles, bench/filter_vs_visp): N
/// particles, R recursions, the K heaviest refined per recursion, and motion noise per frame of
/// 5 mm (each translation axis) and 0.03 rad (each rotation axis), for an object followed
/// through a video at its frame rate.
template <typename Scalar>
ParticleTrackerOptions<Scalar> video_options(std::size_t particles, int recursions, std::size_t refine) {
  ParticleTrackerOptions<Scalar> o;
  o.filter.particles = particles;
  o.anneal.recursions = recursions;
  o.anneal.refine = refine;
  o.motion.sigma << Scalar(0.005), Scalar(0.005), Scalar(0.005), Scalar(0.03), Scalar(0.03), Scalar(0.03);
  return o;
}

template <typename Scalar>
Status validate(const ParticleTrackerOptions<Scalar>& o) {
  if (Status s = validate(o.filter); !s) return s;
  if (!o.motion.sigma.allFinite() || !o.search.sigma.allFinite() || (o.motion.sigma.array() < 0).any() ||
      (o.search.sigma.array() < 0).any() || !std::isfinite(double(o.motion.zoom_sigma)) || !(o.motion.zoom_sigma >= 0))
    return Status(StatusCode::InvalidArgument, "ParticleTrackerOptions: motion and search sigmas must be finite and >= 0");
  if (!(o.confidence_rate > 0 && o.confidence_rate <= 1) || !(o.lost_below >= 0) || !(o.tracking_above >= o.lost_below) ||
      !(o.tracking_above <= 1) || !(o.tracking_ratio >= 0 && o.tracking_ratio <= 1) ||
      !(o.reference_rate >= 0 && o.reference_rate <= 1) || !(o.reacquire_ratio >= 0 && o.reacquire_ratio <= 1) ||
      !(o.min_effective_particles >= 0) || o.search_recursions < 1 || o.anneal.recursions < 1)
    return Status(StatusCode::InvalidArgument,
                  "ParticleTrackerOptions: confidence_rate in (0, 1], 0 <= lost_below <= tracking_above <= 1, tracking_ratio, "
                  "reference_rate and reacquire_ratio in [0, 1], min_effective_particles >= 0, recursions >= 1");
  return Status::ok();
}

/// What a frame of the ParticleTracker gave.
template <typename Scalar>
struct ParticleFrameReport {
  Status status = Status(StatusCode::EmptyInput, "no frame tracked");
  TrackingState state = TrackingState::Lost;
  ParticleReason reason = ParticleReason::NotStarted;
  Isometry3<Scalar> T_camera_object = Isometry3<Scalar>::Identity();  ///< the estimate (Lost: the last pose kept)
  /// The frame's own estimate whatever the state: on a Lost frame, where its search found the
  /// most evidence (for a caller that can confirm it, e.g. by IRLS, then recentre()).
  Isometry3<Scalar> T_candidate = Isometry3<Scalar>::Identity();
  Matrix6<Scalar> covariance = Matrix6<Scalar>::Zero();  ///< the particles' spread about the mean (tangent, translation first)
  Scalar evidence = 0;                                   ///< x at the estimate, [0, 1]
  Scalar confidence = 0;                                 ///< c, [0, 1]
  Scalar reference_evidence = 0;                         ///< x_ref (0: not yet known)
  Scalar effective_sample_size = 0;                      ///< after the last weighing
  std::size_t refined = 0;                               ///< particles moved by the refiner
  bool searched = false;                                 ///< the frame was a re-acquisition search
};

template <typename Scalar_>
class ParticleTracker {
 public:
  using Scalar = Scalar_;
  using Options = ParticleTrackerOptions<Scalar>;
  using Filter = PoseParticleFilter<Scalar>;

  explicit ParticleTracker(const Options& options = Options()) : options_(options), filter_(options.filter) {
    status_ = validate(options_);
  }

  const Status& status() const { return status_; }
  const Options& options() const { return options_; }
  const Filter& filter() const { return filter_; }

  /// Every particle at T (zero velocity), the confidence restarted. With `search`, T is a
  /// rough guess: the first frame is a re-acquisition search about it. NonFinite /
  /// BehindCamera for a bad pose (the state unchanged).
  Status reset(const Isometry3<Scalar>& T_camera_object, bool search = false) {
    if (!status_) return status_;
    if (!T_camera_object.matrix().allFinite())
      return Status(StatusCode::NonFinite, "ParticleTracker::reset: the pose is not finite");
    if (!(T_camera_object.translation().z() > Scalar(0)))
      return Status(StatusCode::BehindCamera, "ParticleTracker::reset: the model is behind the camera");
    PoseParticle<Scalar> p;
    p.T = T_camera_object;
    filter_.reset(p);
    estimate_ = search_centre_ = T_camera_object;
    velocity_.setZero();
    lost_ = search;
    fresh_ = true;
    uncertain_ = false;
    reference_ = 0;
    started_ = true;
    return Status::ok();
  }

  /// A better estimate of this frame's pose from elsewhere (e.g. an IRLS tracker that confirmed
  /// it): every particle moved to T (velocity zeroed), the estimate set; the confidence, its
  /// reference and the state's history kept. NonFinite / BehindCamera as reset().
  Status recentre(const Isometry3<Scalar>& T_camera_object) {
    if (!status_) return status_;
    if (!T_camera_object.matrix().allFinite())
      return Status(StatusCode::NonFinite, "ParticleTracker::recentre: the pose is not finite");
    if (!(T_camera_object.translation().z() > Scalar(0)))
      return Status(StatusCode::BehindCamera, "ParticleTracker::recentre: the model is behind the camera");
    PoseParticle<Scalar> p;
    p.T = T_camera_object;
    filter_.reset(p);
    estimate_ = search_centre_ = T_camera_object;
    lost_ = false;
    return Status::ok();
  }

  /// Where the caller prepares this frame's likelihood: the last estimate (Lost: the last pose kept).
  const Isometry3<Scalar>& reference_pose() const { return estimate_; }
  bool lost() const { return lost_; }

  /// One frame. `prior` (optional), while Lost, centres the search instead of the last pose.
  /// InvalidArgument before reset(); a failed weighing (no particle with a finite likelihood,
  /// e.g. an unprepared likelihood) is returned with the state Lost and the estimate kept.
  template <typename Likelihood, typename Refiner = NoRefiner>
  ParticleFrameReport<Scalar> track(Likelihood& likelihood, Refiner* refiner = nullptr,
                                    const Isometry3<Scalar>* prior = nullptr) {
    static_assert(std::is_same<decltype(std::declval<const Likelihood&>().evidence(std::declval<const PoseParticle<Scalar>&>())),
                               Scalar>::value,
                  "posekit::filter::ParticleTracker: the Likelihood must provide `Scalar evidence(const State&) const` in "
                  "[0, 1] besides anneal()'s log_likelihood (filter/particle_tracker.hpp)");
    ParticleFrameReport<Scalar> report;
    report.T_camera_object = estimate_;
    if (!status_) return report.status = status_, report;
    if (!started_) return report.status = Status(StatusCode::InvalidArgument, "ParticleTracker::track: call reset first"), report;
    if (prior && !prior->matrix().allFinite())
      return report.status = Status(StatusCode::NonFinite, "ParticleTracker::track: the prior is not finite"), report;
    const bool search = lost_;
    AnnealOptions<Scalar> anneal_options = options_.anneal;
    redraw(search, prior, anneal_options);
    const AnnealReport<Scalar> a =
        anneal(filter_, search ? options_.search.scaled(Scalar(0.5)) : options_.motion, likelihood, anneal_options, refiner);
    report.searched = search;
    report.refined = a.refined;
    report.effective_sample_size = a.effective_sample_size;
    if (!a.status) {
      report.status = a.status;
      report.reason = ParticleReason::NoEvidence;
      return report;
    }
    // NotConverged leaves the last iterate, which the comparison with the heaviest particle's
    // evidence below then judges like any mean.
    Isometry3<Scalar> mean = estimate_;
    karcher_mean(filter_.particles().data(), filter_.weights().data(), filter_.size(), mean, &report.covariance);
    const PoseParticle<Scalar>& best = filter_.best();
    PoseParticle<Scalar> at_mean;
    at_mean.T = mean;
    const Scalar x_mean = likelihood.evidence(at_mean), x_best = likelihood.evidence(best);
    const Isometry3<Scalar> T = x_best > x_mean ? best.T : mean;
    report.T_candidate = se3::normalized(T);
    const Scalar x = std::max(x_mean, x_best);
    confidence_ = fresh_ || lost_ ? x : (Scalar(1) - options_.confidence_rate) * confidence_ + options_.confidence_rate * x;
    report.evidence = x;
    report.confidence = confidence_;
    report.reference_evidence = reference_;
    report.status = Status::ok();
    const bool not_found = search && x < options_.reacquire_ratio * reference_;
    if (x < options_.lost_below || not_found) {  // nothing supports the estimate: keep the last pose
      report.state = TrackingState::Lost;
      report.reason = x < options_.lost_below ? ParticleReason::NoEvidence : ParticleReason::NotReacquired;
      lost_ = true;
      fresh_ = false;
      uncertain_ = false;
      return report;
    }
    if (reference_ <= 0 && x >= options_.tracking_above) reference_ = x;
    const bool reacquired = lost_;
    lost_ = false;
    const Isometry3<Scalar> T_new = se3::normalized(T);
    velocity_ = fresh_ || reacquired ? Vector6<Scalar>::Zero() : se3::log(Isometry3<Scalar>(estimate_.inverse() * T_new));
    fresh_ = false;
    estimate_ = T_new;
    search_centre_ = estimate_;
    report.T_camera_object = estimate_;
    judge(reacquired, x, a.effective_sample_size, report);
    uncertain_ = report.state != TrackingState::Tracking;
    report.reference_evidence = reference_;  // after this frame's update
    return report;
  }

 private:
  /// Before a frame's recursions: a search redraws every particle about where the object
  /// would be now (or the prior), widely, with search_recursions; after an Uncertain frame,
  /// exploration redraws every explore_every-th one about the estimate.
  void redraw(bool search, const Isometry3<Scalar>* prior, AnnealOptions<Scalar>& anneal_options) {
    if (search) {
      search_centre_ = se3::normalized(Isometry3<Scalar>(search_centre_ * se3::exp(velocity_)));
      PoseParticle<Scalar> centre;
      centre.T = prior ? *prior : search_centre_;
      filter_.reset(centre);
      filter_.predict(options_.search);
      anneal_options.recursions = options_.search_recursions;
    } else if (uncertain_ && options_.explore_every > 0) {
      PoseParticle<Scalar> centre;
      centre.T = estimate_;
      filter_.scatter(centre, options_.search, options_.explore_every);
    }
  }

  /// The state of a frame that is not Lost (see the file comment), x_ref updated on Tracking.
  void judge(bool reacquired, Scalar x, Scalar ess, ParticleFrameReport<Scalar>& report) {
    if (reacquired) {
      report.state = TrackingState::Uncertain;
      report.reason = ParticleReason::Reacquired;
    } else if (ess < options_.min_effective_particles) {
      report.state = TrackingState::Uncertain;
      report.reason = ParticleReason::Degenerate;
    } else if (x >= options_.tracking_above && confidence_ >= options_.tracking_above &&
               x >= options_.tracking_ratio * reference_) {
      report.state = TrackingState::Tracking;
      report.reason = ParticleReason::Confident;
      reference_ += options_.reference_rate * (x - reference_);
    } else {
      report.state = TrackingState::Uncertain;
      report.reason = ParticleReason::WeakEvidence;
    }
  }

  Options options_;
  Status status_ = Status::ok();
  Filter filter_;
  Isometry3<Scalar> estimate_ = Isometry3<Scalar>::Identity();
  Scalar confidence_ = 0;
  Scalar reference_ = 0;  ///< x_ref (0: not yet known)
  /// The last frame-to-frame motion (right increment, estimate_k = estimate_{k-1} exp(v)) and
  /// where a search looks: the kept pose carried on by it, a frame per Lost frame.
  Vector6<Scalar> velocity_ = Vector6<Scalar>::Zero();
  Isometry3<Scalar> search_centre_ = Isometry3<Scalar>::Identity();
  bool lost_ = false, fresh_ = true, started_ = false, uncertain_ = false;
};

/// A frame the filter led and a local tracker (IRLS, ICP) refined from its estimate, merged:
/// Tracking when both call it so, else Uncertain; the pose is the tracker's when it calls it
/// Tracking (and the filter is recentred there when the likelihood's evidence is higher than at
/// the filter's own estimate), the filter's when not. `T` holds the tracker's pose on entry and
/// the frame's on return. For a frame the filter called Lost see confirm_candidate().
template <typename Scalar, typename Likelihood>
TrackingState merge_refined(ParticleTracker<Scalar>& filter, const Likelihood& likelihood,
                            const ParticleFrameReport<Scalar>& filtered, TrackingState tracker_state, Isometry3<Scalar>& T) {
  if (tracker_state != TrackingState::Tracking) {
    T = filtered.T_camera_object;
    return TrackingState::Uncertain;
  }
  if (filtered.state != TrackingState::Tracking) {
    PoseParticle<Scalar> at;
    at.T = T;
    if (likelihood.evidence(at) > filtered.evidence) filter.recentre(T);
    return TrackingState::Uncertain;
  }
  return TrackingState::Tracking;
}

/// A searching frame (reason NotReacquired) whose candidate a local tracker refined to T with
/// `tracker_state`: true, and the filter recentred at T, when the tracker calls it Tracking and
/// the likelihood's evidence there reaches the filter's re-acquisition threshold
/// (reacquire_ratio x_ref).
template <typename Scalar, typename Likelihood>
bool confirm_candidate(ParticleTracker<Scalar>& filter, const Likelihood& likelihood, const ParticleFrameReport<Scalar>& filtered,
                       TrackingState tracker_state, const Isometry3<Scalar>& T) {
  if (tracker_state != TrackingState::Tracking) return false;
  PoseParticle<Scalar> at;
  at.T = T;
  if (likelihood.evidence(at) < filter.options().reacquire_ratio * filtered.reference_evidence) return false;
  return filter.recentre(T).is_ok();
}

}  // namespace filter
}  // namespace posekit
