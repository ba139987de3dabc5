#pragma once
/// \file
/// A depth likelihood for the pose particle filter (filter/particle_filter.hpp): the model's
/// visible surface, sampled once per frame at a reference pose (the filter's mean), moved by
/// each particle's pose and compared with the depth frame where it projects.
///
/// For the model points p_j (object frame, j < M) and a particle's T:
///
///     q_j = T p_j,   r_j = z(pi(q_j)) - q_j.z                        (measured minus predicted depth)
///     c_j = 1                     when q_j leaves the image or r_j > gap (the sensor saw through
///                                  where the model should be: the depth tracker's free-space test)
///     c_j = min(r_j^2, tau^2) / tau^2   otherwise (truncated: an occluder in front costs at most 1)
///     c_j = 1/2                   where the frame has no measurement
///     l(T) = -sharpness * mean_j c_j
///
/// so l is in [-sharpness, 0] whatever M, and `sharpness` sets how peaked the weights are;
/// evidence(x) = mean_j (1 - c_j) with the unmeasured points counting 0 (no depth, no
/// evidence). The particles' poses may be in another camera's frame
/// (a colour camera's, for RGB-D): `set_sensor_pose(T_depth_particle)` and every pose is
/// taken to the depth camera first, T_depth_object = T_depth_particle T.
/// `TrackerRefiner` refines particles by a DepthTracker's ICP (Choi & Christensen's refinement).
/// Nothing is allocated by log_likelihood(); prepare() allocates only when the frame grows.

#include <posekit/depth/tracker.hpp>
#include <posekit/filter/particle_filter.hpp>
#include <posekit/render/renderer.hpp>

#include <algorithm>
#include <cmath>
#include <vector>

namespace posekit {
namespace filter {

template <typename Scalar>
struct DepthLikelihoodOptions {
  std::size_t points = 300;          ///< model points sampled (on a pixel grid of the render)
  Scalar truncation = Scalar(0.01);  ///< tau, metres
  Scalar gap = Scalar(0.02);         ///< metres: live depth this far behind the model is seen through
  Scalar sharpness = Scalar(150);    ///< the log-likelihood's scale
};

template <typename Scalar>
Status validate(const DepthLikelihoodOptions<Scalar>& o) {
  if (o.points < 6 || !(o.truncation > 0) || !(o.gap > 0) || !(o.sharpness > 0))
    return Status(StatusCode::InvalidArgument, "DepthLikelihoodOptions: points >= 6, truncation, gap and sharpness > 0");
  return Status::ok();
}

template <typename Camera_>
class DepthLikelihood {
 public:
  using Camera = Camera_;
  using Scalar = typename Camera::Scalar;
  using State = PoseParticle<Scalar>;
  using Options = DepthLikelihoodOptions<Scalar>;

  explicit DepthLikelihood(const Camera& camera, const Options& options = Options()) : camera_(camera), options_(options) {}
  const Options& options() const { return options_; }

  /// The frame (`depth` in metres, the camera's size; 0 or NaN = no measurement, kept by view:
  /// it must outlive the calls to log_likelihood) and the model's points visible at
  /// T_reference. SizeMismatch / EmptyInput for a bad image, InvalidArgument for bad options,
  /// the renderer's Status for a bad mesh or pose, TooFewCorrespondences when fewer than 6
  /// model points are visible.
  Status prepare(const ImageView<const Scalar>& depth, const render::MeshView<Scalar>& mesh,
                 const Isometry3<Scalar>& T_reference) {
    ready_ = false;
    if (Status s = validate(options_); !s) return s;
    if (Status s = depth.validate(); !s) return s;
    if (depth.width() != camera_.width() || depth.height() != camera_.height())
      return Status(StatusCode::SizeMismatch, "DepthLikelihood: the depth image is not the camera's size");
    const Isometry3<Scalar> T_depth_reference = T_depth_particle_ * T_reference;
    if (Status s = renderer_.render(mesh, camera_.projection(), T_depth_reference, maps_); !s) return s;
    render::sample_surface(maps_, Isometry3<Scalar>(T_depth_reference.inverse()), options_.points, points_);
    if (points_.size() < 6) return Status(StatusCode::TooFewCorrespondences, "DepthLikelihood: the model is not in view");
    depth_ = depth;
    ready_ = true;
    return Status::ok();
  }

  /// The depth camera from the particles' camera (identity by default). NonFinite (unchanged)
  /// for a non-finite pose. Call before prepare().
  Status set_sensor_pose(const Isometry3<Scalar>& T_depth_particle) {
    if (!T_depth_particle.matrix().allFinite())
      return Status(StatusCode::NonFinite, "DepthLikelihood::set_sensor_pose: the pose is not finite");
    T_depth_particle_ = T_depth_particle;
    return Status::ok();
  }

  /// l(T) above; -inf before a successful prepare().
  Scalar log_likelihood(const State& x) const {
    if (!ready_) return -std::numeric_limits<Scalar>::infinity();
    return -options_.sharpness * Scalar(cost(x.T) / double(points_.size()));
  }

  /// The mean of 1 - c_j over the points with a measurement (0 for the others), in [0, 1]:
  /// 1 when every point lands on its measured depth, 0 on a frame with no depth there.
  Scalar evidence(const State& x) const {
    if (!ready_) return Scalar(0);
    double missing = 0;
    const double c = cost(x.T, &missing);
    return Scalar(std::max(0.0, 1 - (c + missing) / double(points_.size())));
  }

  /// The model points sampled by the last prepare() (object frame).
  const std::vector<Vector3<Scalar>>& points() const { return points_; }

 private:
  /// sum_j c_j at T (particle frame).
  /// `missing`, when given, gets the cost of the points without a measurement (1/2 each).
  double cost(const Isometry3<Scalar>& T_particle, double* missing = nullptr) const {
    const Isometry3<Scalar> T = T_depth_particle_ * T_particle;
    const Scalar tau2 = options_.truncation * options_.truncation;
    const Matrix3<Scalar> R = T.linear();
    const Vector3<Scalar> t = T.translation();
    double cost = 0;
    for (const Vector3<Scalar>& p : points_) {
      const Vector3<Scalar> q = R * p + t;
      Vector2<Scalar> pixel;
      if (!(q.z() > Scalar(0)) || !camera_.project(q, pixel)) {
        cost += 1;
        continue;
      }
      const int u = static_cast<int>(pixel.x() + Scalar(0.5)), v = static_cast<int>(pixel.y() + Scalar(0.5));
      if (u < 0 || v < 0 || u >= depth_.width() || v >= depth_.height()) {
        cost += 1;
        continue;
      }
      const Scalar z = depth_(u, v);
      if (!depth::valid_depth(z)) {
        cost += 0.5;
        if (missing) *missing += 0.5;
        continue;
      }
      const Scalar r = z - q.z();
      cost += r > options_.gap ? 1.0 : double(std::min(r * r, tau2) / tau2);
    }
    return cost;
  }

  Camera camera_;
  Options options_;
  render::Renderer<Scalar> renderer_;
  render::RenderMaps<Scalar> maps_;
  std::vector<Vector3<Scalar>> points_;
  ImageView<const Scalar> depth_;
  Isometry3<Scalar> T_depth_particle_ = Isometry3<Scalar>::Identity();
  bool ready_ = false;
};

/// A Refiner for ParticleFilter::refine_best / anneal: moves a particle's T by the tracker's
/// own ICP (DepthTracker::refine_hypothesis, coarsest level down to `level`) against the frame
/// its prepare_hypotheses() holds; a fit below min_fitness leaves the particle where it was.
/// With `model` set, the tracker is switched to that mesh first (DepthTracker::set_model keeps
/// a view, and the prepared frame stays): several objects' filters then share one tracker and
/// one preparation of the frame (its filtered pyramid), each refining against its own model.
template <typename Tracker>
struct TrackerRefiner {
  using Scalar = typename Tracker::Scalar;
  Tracker* tracker = nullptr;
  int level = 1;
  Scalar min_fitness = Scalar(0.3);
  const render::MeshView<Scalar>* model = nullptr;  ///< this object's mesh (nullptr: the tracker's own)

  template <typename State>
  bool refine(State& particle) const {
    depth::HypothesisFit<Scalar> fit;
    if (tracker == nullptr) return false;
    if (model != nullptr && tracker->model().vertices != model->vertices && !tracker->set_model(*model)) return false;
    if (!tracker->refine_hypothesis(particle.T, level, fit) || fit.fitness < min_fitness) return false;
    particle.T = fit.T_camera_object;
    return true;
  }
};

}  // namespace filter
}  // namespace posekit
