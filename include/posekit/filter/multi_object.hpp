#pragma once
/// \file
/// Several rigid objects tracked at once in one depth stream: one ParticleTracker with its own
/// DepthLikelihood per object (filter/particle_tracker.hpp, filter/depth_likelihood.hpp), and
/// one DepthTracker shared by all of them for the refinement of their heaviest particles.
///
/// Per frame:
///
///     prepare_hypotheses(depth)                       once: the bilateral-filtered vertex and
///                                                     normal pyramid of the frame (depth/tracker.hpp)
///     for each object i:
///       likelihood_i.prepare(depth, mesh_i, T_i)      its visible surface at its last estimate
///       filter_i.track(likelihood_i, refiner_i)       refiner_i: the shared tracker switched to mesh_i
///
/// so the frame's preparation, the costly part of ICP, is paid once whatever the number of
/// objects; each object keeps its own confidence, state and reason (Tracking / Uncertain /
/// Lost), and a Lost object searches on its own while the others track. An object whose model
/// is out of view at its estimate (DepthLikelihood::prepare fails) reports Lost with the
/// likelihood's Status and its pose kept.
///
/// **Colour** (optional): an object added with a colour frame (registered to the depth: the
/// same camera) learns its colours under its silhouette there (ColorLikelihood::learn), and on
/// frames given with a colour image its likelihood is the joint one (filter/joint_likelihood.hpp)
///
///     l = l_depth + color_weight l_colour,   x = (x_depth + color_weight x_colour) / (1 + color_weight)
///
/// so the colour carries an object through frames with no depth. Colour says where the object
/// is in the image, not how it is turned, so such an object does not explore (its filter's
/// explore_every is 0): redrawing particles widely on a frame only colour supports lets the
/// rotation wander. Give such an object a colour image on every frame: its evidence and its
/// reference x_ref are learnt on that scale.
///
/// The objects do not know of one another: each is scored against the whole frame, so another
/// object in front of it costs what any occluder costs (the likelihood's truncation).
/// add() allocates; track() allocates nothing once the first frame has sized the buffers.

#include <posekit/depth/tracker.hpp>
#include <posekit/filter/color_likelihood.hpp>
#include <posekit/filter/depth_likelihood.hpp>
#include <posekit/filter/joint_likelihood.hpp>
#include <posekit/filter/particle_tracker.hpp>

#include <memory>
#include <vector>

namespace posekit {
namespace filter {

/// The particle tracker's options for the depth likelihood: the defaults but Tracking needs
/// x >= 0.9 x_ref. At the right pose the depth evidence varies by a few per cent from frame to
/// frame, and a pose tens of degrees off a small object can keep 85 % of it (docs/filter.md,
/// "Several objects at once").
template <typename Scalar>
ParticleTrackerOptions<Scalar> depth_particle_options() {
  ParticleTrackerOptions<Scalar> o;
  o.tracking_ratio = Scalar(0.9);
  return o;
}

template <typename Scalar>
struct MultiObjectOptions {
  ParticleTrackerOptions<Scalar> tracker =
      depth_particle_options<Scalar>();       ///< every object's filter (N, recursions, refined K, motion)
  DepthLikelihoodOptions<Scalar> likelihood;  ///< every object's depth likelihood
  ColorLikelihoodOptions<Scalar> color;       ///< every object's colour likelihood (objects added with colour)
  Scalar color_weight = Scalar(0.5);          ///< the colour term's weight beside the depth's (> 0)
  depth::TrackerOptions<Scalar> icp;          ///< the shared refining tracker's (pyramid, ICP)
  int refine_level = 1;                       ///< the refinement's ICP runs the pyramid's coarsest level down to this one
  Scalar refine_min_fitness = Scalar(0.3);    ///< a refined particle fitting less than this stays where it was
};

template <typename Camera_, typename Histogram_ = track2d::ColorHistogram<16, 8>>
class MultiObjectTracker {
 public:
  using Camera = Camera_;
  using Histogram = Histogram_;
  using Scalar = typename Camera::Scalar;
  using Options = MultiObjectOptions<Scalar>;
  using Refining = depth::DepthTracker<Camera>;
  using Likelihood = JointLikelihood<DepthLikelihood<Camera>, ColorLikelihood<Camera, Histogram>>;
  using ColorView = ImageView<const track2d::Rgb8>;

  explicit MultiObjectTracker(const Camera& camera, const Options& options = Options())
      : camera_(camera), options_(options), icp_(camera, options.icp) {
    status_ = validate(options_.tracker);
    if (status_) status_ = validate(options_.likelihood);
    if (status_) status_ = validate(options_.color);
    if (status_ && !(options_.color_weight > 0 && options_.color_weight < std::numeric_limits<Scalar>::infinity()))
      status_ = Status(StatusCode::InvalidArgument, "MultiObjectOptions: color_weight must be finite and > 0");
    if (status_ && !icp_.status()) status_ = icp_.status();
    if (status_ && (options_.refine_level < 0 || options_.refine_level >= options_.icp.pyramid.levels))
      status_ = Status(StatusCode::InvalidArgument, "MultiObjectOptions: refine_level is not a level of the icp pyramid");
  }

  const Status& status() const { return status_; }
  const Options& options() const { return options_; }
  std::size_t size() const { return objects_.size(); }

  /// A new object (index size() - 1 on success) with its mesh (kept by view: it must outlive
  /// the tracker) and its first pose; with `search`, the pose is a rough guess and the first
  /// frame is a re-acquisition search about it. With `color`, the object's colours are learnt
  /// under its silhouette at that pose. The mesh's Status for a bad mesh, NonFinite /
  /// BehindCamera for a bad pose, ColorLikelihood::learn's; nothing is added then. Allocates
  /// (the object's filter).
  Status add(const render::MeshView<Scalar>& mesh, const Isometry3<Scalar>& T_camera_object, bool search = false,
             const ColorView* color = nullptr) {
    if (!status_) return status_;
    if (Status s = mesh.validate(); !s) return s;
    auto object = std::make_unique<Object>(camera_, options_, color != nullptr);
    if (Status s = object->filter.reset(T_camera_object, search); !s) return s;
    if (color) {
      if (Status s = object->likelihood.template part<1>().learn(*color, mesh, T_camera_object); !s) return s;
      object->likelihood.set_weights({Scalar(1), options_.color_weight});
      object->color = true;
    } else {
      object->likelihood.set_weights({Scalar(1), Scalar(0)});
    }
    object->mesh = mesh;
    objects_.push_back(std::move(object));
    return Status::ok();
  }

  /// Restarts object i at T (see ParticleTracker::reset). InvalidArgument for an index out of
  /// range, NonFinite / BehindCamera for a bad pose (the object unchanged).
  Status reset(std::size_t i, const Isometry3<Scalar>& T_camera_object, bool search = false) {
    if (i >= objects_.size()) return Status(StatusCode::InvalidArgument, "MultiObjectTracker::reset: no such object");
    return objects_[i]->filter.reset(T_camera_object, search);
  }

  /// One depth frame (metres, the camera's size; 0 or NaN = no measurement) for every object,
  /// and optionally the colour frame (the same camera) for the objects added with colour.
  /// InvalidArgument with no object, SizeMismatch / EmptyInput for a bad frame (no object
  /// changed). Per object, its report(i).
  Status track(const ImageView<const Scalar>& depth, const ColorView* color = nullptr) {
    if (!status_) return status_;
    if (objects_.empty()) return Status(StatusCode::InvalidArgument, "MultiObjectTracker::track: no object (call add)");
    if (Status s = depth.validate(); !s) return s;
    if (depth.width() != camera_.width() || depth.height() != camera_.height())
      return Status(StatusCode::SizeMismatch, "MultiObjectTracker::track: the depth image is not the camera's size");
    if (color) {
      if (Status s = color->validate(); !s) return s;
      if (color->width() != camera_.width() || color->height() != camera_.height())
        return Status(StatusCode::SizeMismatch, "MultiObjectTracker::track: the colour image is not the camera's size");
    }
    const bool refine =
        options_.tracker.anneal.refine > 0 && icp_.set_model(objects_.front()->mesh) && icp_.prepare_hypotheses(depth);
    for (auto& object : objects_) track_object(*object, depth, object->color ? color : nullptr, refine);
    return Status::ok();
  }

  /// Object i's last frame, its filter and its likelihood (i < size()).
  const ParticleFrameReport<Scalar>& report(std::size_t i) const { return objects_[i]->report; }
  const ParticleTracker<Scalar>& object(std::size_t i) const { return objects_[i]->filter; }
  const Likelihood& likelihood(std::size_t i) const { return objects_[i]->likelihood; }

 private:
  struct Object {
    Object(const Camera& camera, const Options& options, bool with_color)
        : filter(with_color ? without_exploration(options.tracker) : options.tracker),
          likelihood(DepthLikelihood<Camera>(camera, options.likelihood),
                     ColorLikelihood<Camera, Histogram>(camera, options.color)) {}
    ParticleTracker<Scalar> filter;
    Likelihood likelihood;
    render::MeshView<Scalar> mesh;
    ParticleFrameReport<Scalar> report;
    bool color = false;  ///< added with colour: the colour term is on

    static ParticleTrackerOptions<Scalar> without_exploration(ParticleTrackerOptions<Scalar> o) {
      o.explore_every = 0;
      return o;
    }
  };

  /// One object's frame: its cues prepared at its last estimate, then its filter. A cue that
  /// cannot be prepared (the model out of view) leaves the object Lost with its pose kept.
  void track_object(Object& o, const ImageView<const Scalar>& depth, const ColorView* color, bool refine) {
    Status prepared = o.likelihood.template part<0>().prepare(depth, o.mesh, o.filter.reference_pose());
    if (prepared && o.color) {
      prepared = color
                     ? o.likelihood.template part<1>().prepare(*color, o.mesh, o.filter.reference_pose())
                     : Status(StatusCode::EmptyInput, "MultiObjectTracker::track: an object with colour needs the colour frame");
    }
    if (!prepared) {  // nothing to weigh: the pose kept
      o.report = ParticleFrameReport<Scalar>{};
      o.report.status = prepared;
      o.report.reason = ParticleReason::NoEvidence;
      o.report.T_camera_object = o.report.T_candidate = o.filter.reference_pose();
      return;
    }
    TrackerRefiner<Refining> refiner{&icp_, options_.refine_level, options_.refine_min_fitness, &o.mesh};
    o.report = o.filter.track(o.likelihood, refine ? &refiner : nullptr);
  }

  Camera camera_;
  Options options_;
  Status status_ = Status::ok();
  Refining icp_;
  std::vector<std::unique_ptr<Object>> objects_;
};

}  // namespace filter
}  // namespace posekit
