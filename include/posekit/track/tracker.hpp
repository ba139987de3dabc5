#pragma once
/// \file
/// `Tracker<Motion, Modalities...>`: one tracker for every combination of cues, on the frame
/// loop of track/frame_loop.hpp (steps 1 and 4 are the loop's, 2-3 its correction). Each frame:
///
/// 1. T_pred from the motion model (track/motion.hpp), or the caller's prior;
/// 2. every modality prepares at T_pred (renders, samples, searches);
/// 3. one robust solve of all modalities together, about a pivot (the model's centre) by
///    Gauss-Newton, in IRLS rounds: each modality re-estimates its own scale sigma_k at the
///    current pose, then minimises
///
///        E(T) = sum_k lambda_k / s_k^2 sum_i rho_k(r_ki(T)^2),   s_k = nu_k if nu_k > 0, else sigma_k
///
///    so residuals in pixels and in metres count in units of their own noise, weighted by
///    lambda_k (the modality's weight()). The noise is the cue's robust scale sigma_k unless
///    it states a fixed one, nu_k = noise() (its unit; M3T's standard deviations, or ViSP's
///    units: 1 px of an edge against 1 / f_x metres of depth): the robust scale trusts the cue
///    that fits best at the current pose, a fixed noise keeps the balance the caller set.
///    rho_k's own scale is sigma_k either way. The rounds end when every scale changed by at most
///    irls.scale_tolerance, or after irls.max_rounds; steps 2-3 repeat `rounds` times, each
///    preparing at the pose the last solve reached, until a round corrects the pose by no
///    more than the round tolerances (and the modalities' min_rounds() are done);
/// 4. each modality's evidence at the result, with the joint solve's conditioning and the
///    correction of T_pred (measured at the model's origin), judged by its own gate
///    (track/gate.hpp, whose max_step_* bound that correction); the frame's state is the best
///    of theirs (a cue that is occluded or out of range does not lose a frame the others
///    hold); the motion model accepts or loses the frame.
///
/// **The modality contract** (`is_modality_v<M, Frame>`; a part that misses a member fails to
/// compile with one sentence naming it):
///
///     using Scalar = float;                                        // or double
///     Status prepare(const Frame& frame, const Isometry3<Scalar>& T, int round);  // each round at its
///                                                                  // start pose; round 0: a new frame
///     bool active() const;                                         // has data this frame
///     Result<Scalar> update_scale(const Isometry3<Scalar>& T);     // its robust scale at T, set and returned
///     template <typename Accumulator>                              // NormalEquations or Blocked...
///     Status linearize(const Isometry3<Scalar>& T, Accumulator& ne);  // rows at that scale
///     Evidence<Scalar> evidence(const Isometry3<Scalar>& T);      // fitness, residual, see-through
///     Scalar weight() const;                                       // lambda
///     const GateOptions<Scalar>& gate() const;                     // its thresholds
///
/// Jacobians are taken w.r.t. the left increment of T = T_camera_object (core/se3.hpp); a
/// modality whose sensor is another camera holds that camera's pose in the tracker's frame.
/// Optional: `void learn(TrackingState, const Frame&, const Isometry3<Scalar>& T)`, called after
/// the state is known (appearance, keyframes), and `void reset(const Isometry3<Scalar>& T)`,
/// called by Tracker::reset (forget what was learnt; a keyframe cue takes its next at T), and
/// `int min_rounds() const`, the rounds it needs before the round tolerances may end a frame
/// (a cue that goes coarse to fine over the rounds: one per level), and `Scalar noise() const`,
/// a fixed standard deviation of its residuals (its unit) that weighs it in place of its robust
/// scale when > 0 (step 3).
/// A `Frame` is any struct with the members the modalities read (RgbdFrame: grey, depth).
/// Nothing is allocated by track() when the modalities allocate nothing.

#include <posekit/core/image.hpp>
#include <posekit/core/se3.hpp>
#include <posekit/core/status.hpp>
#include <posekit/core/traits.hpp>
#include <posekit/core/tracking_state.hpp>
#include <posekit/solve/gauss_newton.hpp>
#include <posekit/solve/irls.hpp>
#include <posekit/solve/normal_equations.hpp>
#include <posekit/solve/pivot.hpp>
#include <posekit/track/frame_loop.hpp>
#include <posekit/track/gate.hpp>
#include <posekit/track/motion.hpp>

#include <array>
#include <cmath>
#include <cstdint>
#include <tuple>
#include <utility>

namespace posekit::track {

/// The frame of an RGB-D tracker: the colour camera's grey image and the depth camera's depth
/// (metres). A modality reads only what it needs; an empty view is "not given".
template <typename Scalar, typename Pixel = std::uint8_t>
struct RgbdFrame {
  ImageView<const Pixel> grey;
  ImageView<const Scalar> depth;
};

namespace detail {
template <typename M>
using iso_of = const Isometry3<typename M::Scalar>&;
template <typename M, typename Frame>
using prepare_op = decltype(std::declval<M&>().prepare(std::declval<const Frame&>(), std::declval<iso_of<M>>(), 0));
template <typename M>
using active_op = decltype(std::declval<const M&>().active());
template <typename M>
using scale_op = decltype(std::declval<M&>().update_scale(std::declval<iso_of<M>>()));
template <typename M>
using linearize_op = decltype(std::declval<M&>().linearize(
    std::declval<iso_of<M>>(), std::declval<solve::BlockedNormalEquations<typename M::Scalar, 6>&>()));
template <typename M>
using evidence_op = decltype(std::declval<M&>().evidence(std::declval<iso_of<M>>()));
template <typename M>
using weight_op = decltype(std::declval<const M&>().weight());
template <typename M>
using gate_op = decltype(std::declval<const M&>().gate());
template <typename M, typename Frame>
using learn_op =
    decltype(std::declval<M&>().learn(TrackingState::Tracking, std::declval<const Frame&>(), std::declval<iso_of<M>>()));
template <typename M>
using reset_op = decltype(std::declval<M&>().reset(std::declval<iso_of<M>>()));
template <typename M>
using min_rounds_op = decltype(std::declval<const M&>().min_rounds());
template <typename M>
using noise_op = decltype(std::declval<const M&>().noise());
template <typename M>
using scalar_of = typename M::Scalar;

/// Checks the contract member by member, so the first missing one is named.
template <typename M, typename Frame>
constexpr bool check_modality() {
  if constexpr (!traits::is_detected_v<scalar_of, M>) {
    static_assert(traits::is_detected_v<scalar_of, M>, "posekit::track: a modality needs `using Scalar = float|double;`");
    return false;
  } else {
    constexpr bool prepare = std::is_same_v<traits::detected_t<prepare_op, M, Frame>, Status>;
    constexpr bool active = std::is_same_v<traits::detected_t<active_op, M>, bool>;
    constexpr bool scale = std::is_same_v<traits::detected_t<scale_op, M>, Result<typename M::Scalar>>;
    constexpr bool linearize = std::is_same_v<traits::detected_t<linearize_op, M>, Status>;
    constexpr bool evidence = std::is_same_v<traits::detected_t<evidence_op, M>, Evidence<typename M::Scalar>>;
    constexpr bool weight = std::is_convertible_v<traits::detected_t<weight_op, M>, typename M::Scalar>;
    constexpr bool gate = std::is_convertible_v<traits::detected_t<gate_op, M>, const GateOptions<typename M::Scalar>&>;
    static_assert(prepare,
                  "posekit::track: a modality needs `Status prepare(const Frame&, const Isometry3<Scalar>& T, int round)`");
    static_assert(active, "posekit::track: a modality needs `bool active() const`");
    static_assert(scale, "posekit::track: a modality needs `Result<Scalar> update_scale(const Isometry3<Scalar>&)`");
    static_assert(linearize, "posekit::track: a modality needs `Status linearize(const Isometry3<Scalar>&, Accumulator&)`");
    static_assert(evidence, "posekit::track: a modality needs `Evidence<Scalar> evidence(const Isometry3<Scalar>&)`");
    static_assert(weight, "posekit::track: a modality needs `Scalar weight() const`");
    static_assert(gate, "posekit::track: a modality needs `const GateOptions<Scalar>& gate() const`");
    return prepare && active && scale && linearize && evidence && weight && gate;
  }
}
}  // namespace detail

/// A modality's fixed noise, its optional `noise()` (its unit); 0 without one: the joint solve
/// weighs it by its robust scale.
template <typename M>
typename M::Scalar noise_of(const M& m) {
  if constexpr (traits::is_detected_v<detail::noise_op, M>)
    return typename M::Scalar(m.noise());
  else
    return typename M::Scalar(0);
}

/// True when M meets the modality contract for frames of type Frame (no diagnostics).
template <typename M, typename Frame>
inline constexpr bool is_modality_v =
    traits::is_detected_v<detail::scalar_of, M>&& traits::is_detected_v<detail::prepare_op, M, Frame>&&
        traits::is_detected_v<detail::active_op, M>&& traits::is_detected_v<detail::scale_op, M>&&
            traits::is_detected_v<detail::linearize_op, M>&& traits::is_detected_v<detail::evidence_op, M>&&
                traits::is_detected_v<detail::weight_op, M>&& traits::is_detected_v<detail::gate_op, M>;

template <typename Scalar>
struct TrackerOptions {
  /// Each IRLS round's Gauss-Newton solve: a few iterations (the scales are re-estimated between).
  solve::Options<Scalar> solver = [] {
    solve::Options<Scalar> o;
    o.max_iterations = 5;
    o.rotation_tolerance = o.translation_tolerance = o.relative_cost_tolerance = Scalar(1e-6);
    o.record_cost_history = false;  // keeps the frame allocation-free
    return o;
  }();
  /// Rounds and the scales' tolerance (the floors and caps are each modality's own).
  solve::IrlsOptions<Scalar> irls{4, Scalar(0), Scalar(0.02)};
  /// Prepare-and-solve rounds: the modalities prepare at T_pred, the solve corrects it; each
  /// further round prepares them again at the corrected pose (renders, samples, searches there)
  /// and solves again, so a prediction a few degrees off still gets its samples on the right faces.
  int rounds = 2;
  /// A further round is run only when the last one corrected the pose by more than either
  /// tolerance at the pivot (radians; model units, 1 mm for a model in metres); an unchanged
  /// pose would prepare the same samples again. Both 0: every round is run.
  Scalar round_rotation_tolerance = Scalar(0.25 * 3.14159265358979323846 / 180);
  Scalar round_translation_tolerance = Scalar(0.001);
};

template <typename Scalar>
Status validate(const TrackerOptions<Scalar>& o) {
  if (Status s = solve::validate(o.solver); !s) return s;
  if (o.solver.max_iterations < 1 || o.irls.max_rounds < 1 || !(o.irls.scale_tolerance >= 0) || o.rounds < 1 ||
      !(o.round_rotation_tolerance >= 0) || !(o.round_translation_tolerance >= 0))
    return Status(StatusCode::InvalidArgument,
                  "track::TrackerOptions: need solver.max_iterations, irls.max_rounds and rounds >= 1, round tolerances >= 0");
  return Status::ok();
}

/// One modality's part of a frame.
template <typename Scalar>
struct ModalityReport {
  Status status = Status(StatusCode::EmptyInput, "not prepared");  ///< of prepare(), or why it had no data
  bool active = false;                                             ///< had data and took part in the solve
  Scalar scale = 0;                                                ///< its last robust scale, its unit
  Evidence<Scalar> evidence;                                       ///< at the frame's pose
  Verdict verdict;                                                 ///< by its own gate
};

template <typename Scalar, std::size_t N>
struct TrackReport {
  Status status = Status(StatusCode::EmptyInput, "no frame tracked");
  TrackingState state = TrackingState::Lost;
  Reason reason = Reason::NotSolved;
  Isometry3<Scalar> T_camera_object = Isometry3<Scalar>::Identity();  ///< the tracker's pose after this frame
  int rounds = 0;                                                     ///< prepare-and-solve rounds run
  int irls_rounds = 0;                                                ///< IRLS rounds over the prepare-and-solve rounds
  int iterations = 0;                                                 ///< Gauss-Newton iterations over the rounds
  Scalar conditioning = 0;  ///< smallest Jacobi-scaled eigenvalue of the joint information, about the pivot
  /// The joint information at the result, H = sum_k (lambda_k / s_k^2) J_k^T W_k J_k, for left
  /// increments at the camera's origin (translation first): H^-1 approximates the pose's
  /// covariance when each cue's residuals have the spread of s_k (its fixed noise, else its
  /// robust scale). Zero when unsolved.
  Matrix6<Scalar> information = Matrix6<Scalar>::Zero();
  Scalar step_rotation = 0, step_translation = 0;  ///< the correction of the prediction (rad; at the origin)
  std::array<ModalityReport<Scalar>, N> modalities{};
};

template <typename Motion, typename... Modalities>
class Tracker {
  static_assert(sizeof...(Modalities) >= 1, "posekit::track::Tracker: give at least one modality");
  static_assert(is_motion_model_v<Motion>,
                "posekit::track::Tracker: Motion must meet the motion-model contract (track/motion.hpp)");

 public:
  using Scalar = typename Motion::Scalar;
  static constexpr std::size_t kModalities = sizeof...(Modalities);
  static_assert((std::is_same_v<typename Modalities::Scalar, Scalar> && ...),
                "posekit::track::Tracker: every modality must use the motion model's Scalar");
  using Options = TrackerOptions<Scalar>;
  using Report = TrackReport<Scalar, kModalities>;

  explicit Tracker(std::tuple<Modalities...> modalities, const Options& options = Options(), const Motion& motion = Motion())
      : modalities_(std::move(modalities)), options_(options), loop_(motion), solver_(options.solver) {
    status_ = validate(options_);
  }

  const Status& status() const { return status_; }
  const Options& options() const { return options_; }
  template <std::size_t I>
  auto& modality() {
    return std::get<I>(modalities_);
  }
  template <std::size_t I>
  const auto& modality() const {
    return std::get<I>(modalities_);
  }

  /// The point of the object (object frame) the solve's increments turn about, e.g. the
  /// centre of its bounding box (solve/pivot.hpp). NonFinite for a non-finite point.
  Status set_pivot(const Vector3<Scalar>& pivot_object) {
    if (!pivot_object.allFinite()) return Status(StatusCode::NonFinite, "track::Tracker::set_pivot: the point is not finite");
    pivot_object_ = pivot_object;
    return Status::ok();
  }

  /// Starts (or restarts) from T_camera_object. NonFinite / BehindCamera for a bad pose.
  Status reset(const Isometry3<Scalar>& T_camera_object) {
    if (!status_) return status_;
    if (!T_camera_object.matrix().allFinite())
      return Status(StatusCode::NonFinite, "track::Tracker::reset: the pose is not finite");
    if (!(T_camera_object.translation().z() > Scalar(0)))
      return Status(StatusCode::BehindCamera, "track::Tracker::reset: the model is behind the camera");
    loop_.reset(T_camera_object);
    has_pose_ = true;
    std::apply(
        [&](auto&... m) {
          (
              [&](auto& one) {
                if constexpr (traits::is_detected_v<detail::reset_op, std::decay_t<decltype(one)>>) one.reset(T_camera_object);
              }(m),
              ...);
        },
        modalities_);
    return Status::ok();
  }

  const Isometry3<Scalar>& pose() const { return loop_.pose(); }
  const Motion& motion() const { return loop_.motion(); }

  /// Tracks one frame from the motion model's prediction (or `*prior`). Returns Ok when the
  /// frame was processed, whatever its state (a frame no modality has data for, or whose solve
  /// failed, is Lost with reason NotSolved and report.status saying why); else the first
  /// modality's prepare() error, no pose, or a non-finite prior, in report.status too, with
  /// the tracker's pose unchanged and the state Lost.
  template <typename Frame>
  Status track(const Frame& frame, Report& report, const Isometry3<Scalar>* prior = nullptr) {
    static_assert((detail::check_modality<Modalities, Frame>() && ...),
                  "posekit::track::Tracker: a modality does not meet the contract (the message above names what is missing)");
    report = Report();
    report.T_camera_object = loop_.pose();
    if (Status s = check(prior); !s) return report.status = s;
    Status solved = Status::ok();
    Verdict verdict;
    const auto correct = [&](const Isometry3<Scalar>& T_pred, Correction<Scalar>& c) -> Status {
      Isometry3<Scalar> T = T_pred;
      const int needed = min_rounds();
      for (int round = 0; round < options_.rounds && solved; ++round) {
        report.rounds = round + 1;
        if (Status s = prepare_all(frame, T, round, report); !s) {
          if (round == 0) return s;  // refused: nothing was solved
          solved = s;                // a later round's failure: the frame is not solved
          break;
        }
        const Isometry3<Scalar> T_before = T;
        solved = any_active(report) ? solve(T, report) : Status(StatusCode::TooFewCorrespondences, "no modality has data");
        if (solved && round + 1 >= needed && settled(T_before, T)) break;
      }
      c.solved = solved.is_ok();
      c.T = T;
      c.information = &report.information;
      return Status::ok();
    };
    const auto judge_all = [&](const Correction<Scalar>& c, const Isometry3<Scalar>& T_pred) {
      judge(c.T, T_pred, report);
      return Verdict{report.state, report.reason};
    };
    const auto learn = [&](TrackingState state, const Isometry3<Scalar>& T) { learn_all(frame, state, T); };
    if (Status s = loop_.run(prior, verdict, correct, judge_all, learn); !s) return report.status = s;
    report.T_camera_object = loop_.pose();
    // A processed frame is Ok whatever its state; report.status keeps why the solve failed.
    report.status = solved;
    return Status::ok();
  }

 private:
  using Accumulator = solve::BlockedNormalEquations<Scalar, 6>;

  /// The rounds the modalities need before the round tolerances may end a frame: the largest
  /// of their optional `int min_rounds() const` (a cue that works coarse to fine over the
  /// rounds, such as ProjectiveDepth, needs one per level); 1 without any.
  int min_rounds() const {
    int n = 1;
    std::apply(
        [&](const auto&... m) {
          (
              [&](const auto& one) {
                if constexpr (traits::is_detected_v<detail::min_rounds_op, std::decay_t<decltype(one)>>)
                  n = std::max(n, int(one.min_rounds()));
              }(m),
              ...);
        },
        modalities_);
    return n;
  }

  /// Whether a round's correction from `before` to `after` is within the round tolerances
  /// (never with both 0).
  bool settled(const Isometry3<Scalar>& before, const Isometry3<Scalar>& after) const {
    const Scalar r = options_.round_rotation_tolerance, t = options_.round_translation_tolerance;
    if (!(r > 0) && !(t > 0)) return false;
    Evidence<Scalar> step;
    step_at(Isometry3<Scalar>(after * before.inverse()), Vector3<Scalar>(before * pivot_object_), step);
    return step.step_rotation <= r && step.step_translation <= t;
  }

  /// The modalities as one Problem (solve/problem.hpp): each linearised at its scale, rows
  /// weighted by lambda_k / s_k^2 (the fixed noise, else the scale).
  struct Joint {
    using Scalar = typename Tracker::Scalar;
    Tracker& tracker;
    Report& report;
    Status linearize(const Isometry3<Scalar>& T, solve::NormalEquations<Scalar, 6>& ne) {
      Status result = Status(StatusCode::TooFewCorrespondences, "track::Tracker: no modality has data");
      for_each_modality([&](auto& m, ModalityReport<Scalar>& r) {
        if (!r.active) return;
        tracker.accumulator_.set_zero();
        if (Status s = m.linearize(T, tracker.accumulator_); !s) {
          if (!result) result = s;
          return;
        }
        const solve::NormalEquations<Scalar, 6>& part = tracker.accumulator_.finish();
        const Scalar nu = noise_of(m);
        const Scalar spread = nu > 0 ? nu : r.scale;
        const Scalar f = m.weight() / (spread * spread);
        ne.H += f * part.H;
        ne.g += f * part.g;
        ne.cost += f * part.cost;
        ne.count += part.count;
        ne.inliers += part.inliers;
        ne.weight_sum += f * part.weight_sum;
        result = Status::ok();
      });
      return result;
    }
    template <typename F>
    void for_each_modality(F&& f) {
      tracker.for_each(report, f);
    }
  };

  template <typename F>
  void for_each(Report& report, F&& f) {
    std::apply([&](auto&... m) { for_each_indexed(report, f, m...); }, modalities_);
  }
  template <typename F, typename... Ms>
  void for_each_indexed(Report& report, F& f, Ms&... m) {
    std::size_t i = 0;
    (f(m, report.modalities[i++]), ...);
  }

  Status check(const Isometry3<Scalar>* prior) const {
    if (!status_) return status_;
    if (!has_pose_) return Status(StatusCode::InvalidArgument, "track::Tracker::track: no pose (call reset)");
    if (prior && !prior->matrix().allFinite())
      return Status(StatusCode::NonFinite, "track::Tracker::track: the prior is not finite");
    return Status::ok();
  }

  template <typename Frame>
  Status prepare_all(const Frame& frame, const Isometry3<Scalar>& T, int round, Report& report) {
    Status first = Status::ok();
    for_each(report, [&](auto& m, ModalityReport<Scalar>& r) {
      if (!first) return;
      r.status = m.prepare(frame, T, round);
      if (!r.status) first = r.status;
      r.active = r.status.is_ok() && m.active();
      if (r.status && !r.active) r.status = Status(StatusCode::TooFewCorrespondences, "no data this frame");
    });
    return first;
  }

  static bool any_active(const Report& report) {
    for (const ModalityReport<Scalar>& r : report.modalities)
      if (r.active) return true;
    return false;
  }

  /// Step 3: IRLS rounds of the joint problem about the pivot; T written when Ok.
  Status solve(Isometry3<Scalar>& T, Report& report) {
    Joint joint{*this, report};
    const Vector3<Scalar> pivot = T * pivot_object_;
    solve::PivotedProblem<Joint> about(joint, pivot);
    Isometry3<Scalar> T_c = about.to_pivot(T);
    std::array<Scalar, kModalities> previous{};
    for (int round = 0; round < options_.irls.max_rounds; ++round) {
      if (!update_scales(about.from_pivot(T_c), report))
        return Status(StatusCode::TooFewCorrespondences, "no modality could estimate its scale");
      solver_.solve(about, T_c, summary_);
      ++report.irls_rounds;
      report.iterations += summary_.iterations;
      if (!summary_.usable()) return summary_.status;
      bool settled = round > 0;
      for (std::size_t k = 0; k < kModalities; ++k) {
        const ModalityReport<Scalar>& r = report.modalities[k];
        if (r.active && !(std::abs(r.scale - previous[k]) <= options_.irls.scale_tolerance * previous[k])) settled = false;
        previous[k] = r.scale;
      }
      if (settled) break;
    }
    T = about.from_pivot(T_c);
    report.conditioning = summary_.normalized_eigenvalues(0);
    // About the camera's origin: delta = Ad_P delta_c, so H = Ad_P^-T H_c Ad_P^-1 (solve/pivot.hpp).
    Isometry3<Scalar> P_inverse = Isometry3<Scalar>::Identity();
    P_inverse.translation() = -pivot;
    const Matrix6<Scalar> Ad = se3::adjoint(P_inverse);
    report.information = Ad.transpose() * summary_.information * Ad;
    return Status::ok();
  }

  /// Each active modality's scale at T; one that cannot give one leaves the solve.
  bool update_scales(const Isometry3<Scalar>& T, Report& report) {
    bool any = false;
    for_each(report, [&](auto& m, ModalityReport<Scalar>& r) {
      if (!r.active) return;
      const Result<Scalar> sigma = m.update_scale(T);
      if (!sigma || !(*sigma > 0) || !std::isfinite(*sigma)) {
        r.active = false;
        r.status = sigma ? Status(StatusCode::Degenerate, "the modality's scale is not positive") : sigma.status();
        return;
      }
      r.scale = *sigma;
      any = true;
    });
    return any;
  }

  /// Step 4 of a solved frame: every modality's evidence and verdict; the frame's state and reason.
  void judge(const Isometry3<Scalar>& T, const Isometry3<Scalar>& T_pred, Report& report) {
    Evidence<Scalar> step;
    step_at(Isometry3<Scalar>(T * T_pred.inverse()), Vector3<Scalar>(T_pred.translation()), step);
    report.step_rotation = step.step_rotation;
    report.step_translation = step.step_translation;
    bool judged = false;
    for_each(report, [&](auto& m, ModalityReport<Scalar>& r) {
      if (!r.active) return;
      r.evidence = m.evidence(T);
      r.evidence.conditioning = report.conditioning;
      r.evidence.step_rotation = step.step_rotation;
      r.evidence.step_translation = step.step_translation;
      r.verdict = ConfidenceGate<Scalar>(m.gate()).judge(r.evidence);
      if (!judged || better(r.verdict.state, report.state)) {
        report.state = r.verdict.state;
        report.reason = r.verdict.reason;
        judged = true;
      }
    });
  }

  static bool better(TrackingState a, TrackingState b) {
    const auto rank = [](TrackingState s) { return s == TrackingState::Tracking ? 2 : s == TrackingState::Uncertain ? 1 : 0; };
    return rank(a) > rank(b);
  }

  template <typename Frame>
  void learn_all(const Frame& frame, TrackingState state, const Isometry3<Scalar>& T) {
    std::apply(
        [&](auto&... m) {
          (
              [&](auto& one) {
                if constexpr (traits::is_detected_v<detail::learn_op, std::decay_t<decltype(one)>, Frame>)
                  one.learn(state, frame, T);
              }(m),
              ...);
        },
        modalities_);
  }

  std::tuple<Modalities...> modalities_;
  Options options_;
  FrameLoop<Motion> loop_;
  solve::GaussNewton<Scalar> solver_;
  solve::Summary<Scalar> summary_;
  Accumulator accumulator_;
  Vector3<Scalar> pivot_object_ = Vector3<Scalar>::Zero();
  Status status_ = Status::ok();
  bool has_pose_ = false;
};

}  // namespace posekit::track
