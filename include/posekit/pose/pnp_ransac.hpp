#pragma once
/// \file
/// Pose from 2D-3D correspondences with no initial guess: P3P hypotheses (pose/p3p.hpp) on the
/// camera model's bearings (so distortion is honoured), scored by the squared reprojection
/// error in pixels under solve::Ransac (MSAC, adaptive, seeded), each new best refined by
/// `refine_pnp` on its inliers (LO-RANSAC), and the inlier set recomputed at the returned pose.
///
///     e_i^2(T) = |pi(T X_i) - u_i|^2   (pixels^2; +inf for a point at or behind the camera)

#include <posekit/camera/camera.hpp>
#include <posekit/pose/p3p.hpp>
#include <posekit/pose/pnp.hpp>
#include <posekit/solve/ransac.hpp>

#include <cstddef>
#include <limits>
#include <vector>

namespace posekit::pose {

/// solve::Ransac's problem for PnP. Views the points and pixels (they must outlive it); holds
/// their bearings and the refinement's problem and scratch, allocated at construction, so
/// estimate() on it allocates nothing after its first call (the refinement keeps no cost
/// history).
template <typename CameraModel>
class PnpRansacProblem {
 public:
  using Scalar = typename CameraModel::Scalar;
  using Hypothesis = Isometry3<Scalar>;
  static constexpr int kSampleSize = 3;
  static constexpr int kMaxHypotheses = 4;

  PnpRansacProblem(const CameraModel& camera, const Vector3<Scalar>* points_object, const Vector2<Scalar>* pixels, std::size_t n,
                   const PnpOptions<Scalar>& refine_options = PnpOptions<Scalar>())
      : camera_(camera),
        points_(points_object),
        pixels_(pixels),
        n_(n),
        refine_options_(refine_options),
        refine_problem_(camera, nullptr, nullptr, 0) {
    refine_options_.solver.record_cost_history = false;
    bearings_.resize(n_);
    usable_.resize(n_);
    scratch_points_.resize(n_);
    scratch_pixels_.resize(n_);
    refine_problem_.set_points(scratch_points_.data(), scratch_pixels_.data(), n_);
    for (std::size_t i = 0; i < n_; ++i) {
      Vector3<Scalar> ray = Vector3<Scalar>::UnitZ();
      usable_[i] = points_[i].allFinite() && pixels_[i].allFinite() && camera_.ray(pixels_[i], ray).is_ok();
      bearings_[i] = usable_[i] ? Vector3<Scalar>(ray.normalized()) : Vector3<Scalar>::UnitZ();
    }
  }

  /// Ok, or the camera's InvalidArgument, EmptyInput, TooFewCorrespondences (< 4 usable
  /// items: P3P's hypotheses need a fourth point to be told apart), NonFinite (a point or
  /// pixel), InvalidArgument (a pixel with no ray).
  Status validate() const {
    if (Status c = camera_.validate(); !c) return c;
    if (n_ == 0 || points_ == nullptr || pixels_ == nullptr) return Status(StatusCode::EmptyInput, "PnP RANSAC: no points");
    if (n_ < 4) return Status(StatusCode::TooFewCorrespondences, "PnP RANSAC needs at least 4 points");
    for (std::size_t i = 0; i < n_; ++i) {
      if (!points_[i].allFinite() || !pixels_[i].allFinite())
        return Status(StatusCode::NonFinite, "PnP RANSAC: a point or pixel is NaN or Inf");
      if (!usable_[i]) return Status(StatusCode::InvalidArgument, "PnP RANSAC: a pixel has no ray through the camera model");
    }
    return Status::ok();
  }

  std::size_t size() const { return n_; }

  int solve(const std::size_t* sample, Hypothesis* out) {
    const std::array<Vector3<Scalar>, 3> y{bearings_[sample[0]], bearings_[sample[1]], bearings_[sample[2]]};
    const std::array<Vector3<Scalar>, 3> X{points_[sample[0]], points_[sample[1]], points_[sample[2]]};
    if (!p3p(y, X, solutions_)) return 0;
    for (int k = 0; k < solutions_.count; ++k) out[k] = solutions_.T_camera_object[std::size_t(k)];
    return solutions_.count;
  }

  Scalar squared_error(const Hypothesis& T_camera_object, std::size_t i) const {
    Vector2<Scalar> pixel;
    if (!camera_.project_unbounded(T_camera_object * points_[i], pixel)) return std::numeric_limits<Scalar>::infinity();
    return (pixel - pixels_[i]).squaredNorm();
  }

  /// LO: refine_pnp's solve (Tukey, Levenberg-Marquardt, MAD-scaled IRLS) on the listed inliers;
  /// false when it is not usable.
  bool refine(const std::size_t* inliers, std::size_t m, Hypothesis& T_camera_object) {
    for (std::size_t j = 0; j < m; ++j) {
      scratch_points_[j] = points_[inliers[j]];
      scratch_pixels_[j] = pixels_[inliers[j]];
    }
    Isometry3<Scalar> T = T_camera_object;
    refine_problem_.set_points(scratch_points_.data(), scratch_pixels_.data(), m);
    const solve::IrlsSummary<Scalar> refined =
        solve::irls(solve::LevenbergMarquardt<Scalar>(refine_options_.solver), refine_problem_, T, refine_options_.irls);
    if (!refined.usable()) return false;
    T_camera_object = T;
    return true;
  }

 private:
  CameraModel camera_;
  const Vector3<Scalar>* points_;
  const Vector2<Scalar>* pixels_;
  std::size_t n_;
  PnpOptions<Scalar> refine_options_;
  ReprojectionProblem<CameraModel, robust::Tukey<Scalar>> refine_problem_;  ///< refine_pnp's, over the scratch
  std::vector<Vector3<Scalar>> bearings_;
  std::vector<bool> usable_;
  std::vector<Vector3<Scalar>> scratch_points_;
  std::vector<Vector2<Scalar>> scratch_pixels_;
  P3PSolutions<Scalar> solutions_;
};

/// The one-call case: T_camera_object from n correspondences with no guess (written only on
/// Ok; see solve::Ransac::estimate for the other Statuses, and PnpRansacProblem::validate for
/// bad input). `inliers`, when given, receives one flag per point at the returned pose.
template <typename CameraModel, typename Scalar = typename CameraModel::Scalar>
Status solve_pnp_ransac(const CameraModel& camera, const Vector3<Scalar>* points_object, const Vector2<Scalar>* pixels,
                        std::size_t n, Isometry3<Scalar>& T_camera_object, solve::RansacSummary<Scalar>& summary,
                        const solve::RansacOptions<Scalar>& options = solve::RansacOptions<Scalar>(),
                        std::vector<std::uint8_t>* inliers = nullptr) {
  PnpRansacProblem<CameraModel> problem(camera, points_object, pixels, n);
  if (Status s = problem.validate(); !s) {
    summary = solve::RansacSummary<Scalar>();
    return summary.status = s;
  }
  solve::Ransac<PnpRansacProblem<CameraModel>> ransac(options);
  const Status s = ransac.estimate(problem, T_camera_object, summary);
  if (s && inliers) *inliers = ransac.inliers();
  return s;
}

}  // namespace posekit::pose
