#pragma once
/// \file
/// The edge residual and the robust edge-alignment problem (S1 sec. 3.1-3.3).
///
/// A control point with object point X, sampling pixel p and unit edge normal n, matched to
/// the image edge m' = p + d n (search.hpp), has the signed distance along the normal
///
///     l(T) = n . (pi(T X) - m') = n . (pi(T X) - p) - d                     (S1 eq. 2-3)
///     J_l  = n^T J_pixel_point(T X) [I_3, -hat(T X)]                         (1x6, eq. 4)
///
/// with the left increment T' = exp(delta) T, delta = (rho, phi) (core/se3.hpp). RAPiD
/// (Harris & Stennett 1990) solves sum_i (l_i + J_i delta)^2 -> min once per frame
/// (eq. 4-5): the Gauss-Newton step of `EdgeProblem` with the L2 kernel. The robust versions
/// minimise sum_i rho(l_i^2) by IRLS with Huber or Tukey (eq. 6-9); with several hypotheses
/// d_i1 .. d_iK per control point, the multi-hypothesis estimator (eq. 10-12,
/// robust/multi_hypothesis.hpp) uses, at every linearisation, the hypothesis with the smallest
/// rho(l_ij^2).
///
/// `EdgeProblem` meets the scaled-Problem contract (solve/problem.hpp), so every posekit
/// solver and solve::irls drive it. Nothing is allocated after construction. The geometric
/// part of each measurement at T (l without d, and J_l) is kept for the last pose: an IRLS
/// round's scale, its solve's first linearisation and the evidence at the result are all at the
/// pose the previous solve ended on, and reuse it.

#include <posekit/core/se3.hpp>
#include <posekit/core/status.hpp>
#include <posekit/edge/search.hpp>
#include <posekit/robust/kernels.hpp>
#include <posekit/robust/multi_hypothesis.hpp>
#include <posekit/robust/scale.hpp>
#include <posekit/solve/normal_equations.hpp>

#include <cmath>
#include <vector>

namespace posekit {
namespace edge {

/// l = n . (pi(T X) - p) - d for one control point and one hypothesis offset d, with the 1x6
/// Jacobian w.r.t. the left increment when asked. Ok, or the camera's BehindCamera / NonFinite
/// (then nothing is written).
template <typename CameraModel, typename Scalar = typename CameraModel::Scalar>
Status edge_residual(const CameraModel& camera, const ControlPoint<Scalar>& point, const Isometry3<Scalar>& T_camera_object,
                     Scalar offset, Scalar& residual, Eigen::Matrix<Scalar, 1, 6>* J_residual_pose = nullptr) {
  Matrix36<Scalar> J_point_pose;
  const Vector3<Scalar> p_camera =
      se3::transform_point(T_camera_object, point.point_object, J_residual_pose ? &J_point_pose : nullptr);
  Vector2<Scalar> pixel;
  Matrix23<Scalar> J_pixel_point;
  if (const Status s = camera.project_unbounded(p_camera, pixel, J_residual_pose ? &J_pixel_point : nullptr); !s) return s;
  residual = point.normal.dot(pixel - point.pixel) - offset;
  if (J_residual_pose) *J_residual_pose = point.normal.transpose() * J_pixel_point * J_point_pose;
  return Status::ok();
}

/// Each site's appearance at T from the matched points (nearest hypothesis within
/// match_distance pixels): the sign and strength |g_n| of that hypothesis. Sites with no matched
/// point keep what they had (an occluded stretch keeps its memory).
template <typename CameraModel, typename Scalar = typename CameraModel::Scalar>
void learn_appearance(const CameraModel& camera, const std::vector<ControlPoint<Scalar>>& points,
                      const std::vector<EdgeMeasurement<Scalar>>& measurements, const Isometry3<Scalar>& T_camera_object,
                      Scalar match_distance, EdgeAppearance<Scalar>& appearance) {
  for (const EdgeMeasurement<Scalar>& m : measurements) {
    const ControlPoint<Scalar>& cp = points[static_cast<std::size_t>(m.point)];
    const std::ptrdiff_t site = appearance.site(cp);
    if (site < 0) continue;
    Scalar base = 0;
    if (!edge_residual(camera, cp, T_camera_object, Scalar(0), base)) continue;
    const int best = nearest_hypothesis(m, base);
    if (!(std::abs(base - m.offset[static_cast<std::size_t>(best)]) <= match_distance)) continue;
    appearance.sign[static_cast<std::size_t>(site)] = m.sign[static_cast<std::size_t>(best)];
    appearance.strength[static_cast<std::size_t>(site)] = m.strength[static_cast<std::size_t>(best)];
  }
}

/// Robust multi-hypothesis edge alignment over the measurements of one search.
template <typename CameraModel, typename Kernel = robust::Tukey<typename CameraModel::Scalar>>
class EdgeProblem {
 public:
  using Scalar = typename CameraModel::Scalar;
  static_assert(robust::is_kernel_v<Kernel>,
                "posekit::edge::EdgeProblem: Kernel must provide Scalar, rho(s), "
                "weight(s) and d2rho(s) (see robust/kernels.hpp)");
  static_assert(std::is_same_v<typename Kernel::Scalar, Scalar>,
                "posekit::edge::EdgeProblem: the Kernel's Scalar must match the camera's");

  explicit EdgeProblem(const CameraModel& camera, const Kernel& kernel = Kernel{}) : camera_(camera), kernel_(kernel) {}

  /// Views the control points and their measurements (not copied: they must outlive the
  /// problem's use). Sizes the scale scratch once for `capacity` measurements.
  /// Call it again after changing either (the geometry kept for the last pose is dropped).
  void set(const std::vector<ControlPoint<Scalar>>& points, const std::vector<EdgeMeasurement<Scalar>>& measurements) {
    points_ = &points;
    measurements_ = &measurements;
    if (residuals_.size() < measurements.size()) reserve(measurements.size());
    has_geometry_ = false;
  }
  void reserve(std::size_t capacity) {
    residuals_.resize(std::max(capacity, residuals_.size()));
    scratch_.resize(residuals_.size());
    geometry_.resize(residuals_.size());
  }

  /// The camera the control points were sampled with (a pyramid level's, for coarse rounds).
  void set_camera(const CameraModel& camera) {
    camera_ = camera;
    has_geometry_ = false;
  }

  const Kernel& kernel() const noexcept { return kernel_; }
  Kernel& kernel() noexcept { return kernel_; }
  void set_scale(Scalar sigma) { kernel_.scale = sigma; }

  /// Problem contract. Measurements whose point projects behind the camera contribute
  /// nothing. EmptyInput without measurements, TooFewCorrespondences with fewer than 6 usable.
  /// (Any accumulator with add_robust: NormalEquations, BlockedNormalEquations.)
  template <typename Accumulator>
  Status linearize(const Isometry3<Scalar>& T_camera_object, Accumulator& ne) {
    if (points_ == nullptr || measurements_ == nullptr || measurements_->empty())
      return Status(StatusCode::EmptyInput, "EdgeProblem: no measurements");
    std::size_t used = 0;
    const Geometry* geometry = geometry_at(T_camera_object);
    for (const EdgeMeasurement<Scalar>& m : *measurements_) {
      const Geometry& g = *geometry++;
      if (!g.usable) continue;
      Scalar r[kMaxHypotheses];
      for (int j = 0; j < m.count; ++j) r[j] = g.base - m.offset[static_cast<std::size_t>(j)];
      const auto best = robust::select_hypothesis(kernel_, r, static_cast<std::size_t>(m.count));
      if (!best) continue;
      ne.add_robust(kernel_, g.J, Eigen::Matrix<Scalar, 1, 1>(best->residual));
      ++used;
    }
    if (used < 6) return Status(StatusCode::TooFewCorrespondences, "EdgeProblem: fewer than 6 usable measurements");
    return Status::ok();
  }

  /// Scaled-problem contract: 1.4826 * median |l| of each measurement's nearest hypothesis.
  Result<Scalar> estimate_scale(const Isometry3<Scalar>& T_camera_object) {
    if (points_ == nullptr || measurements_ == nullptr || measurements_->empty())
      return Status(StatusCode::EmptyInput, "EdgeProblem: no measurements");
    const std::size_t n = nearest_residuals(T_camera_object);
    if (n < 6) return Status(StatusCode::TooFewCorrespondences, "EdgeProblem: fewer than 6 usable measurements");
    return robust::mad_scale(residuals_.data(), n, scratch_, robust::Center::Zero);
  }

  /// Measurements whose nearest hypothesis lies within `max_distance` pixels at T (for a
  /// kernel whose rho grows with |l|, as every posekit kernel, that is the chosen hypothesis),
  /// and the RMS of those distances in pixels. `score`, if given, gets the soft count
  /// sum (1 - (l / max_distance)^2)^2 over the matched (Tukey's weight at a fixed scale): it
  /// prefers a tighter fit among poses that match about as many points.
  std::size_t count_matched(const Isometry3<Scalar>& T_camera_object, Scalar max_distance, Scalar* rms = nullptr,
                            Scalar* score = nullptr) {
    std::size_t matched = 0;
    Scalar sum = 0, soft = 0;
    const std::size_t n = (points_ && measurements_) ? nearest_residuals(T_camera_object) : 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (!(residuals_[i] <= max_distance)) continue;
      ++matched;
      sum += residuals_[i] * residuals_[i];
      const Scalar u = residuals_[i] / max_distance;
      soft += (Scalar(1) - u * u) * (Scalar(1) - u * u);
    }
    if (rms) *rms = matched > 0 ? std::sqrt(sum / Scalar(matched)) : Scalar(0);
    if (score) *score = soft;
    return matched;
  }

 private:
  /// One measurement's l without its offset d (pixels) and J_l at the kept pose.
  struct Geometry {
    Scalar base = 0;
    Eigen::Matrix<Scalar, 1, 6> J = Eigen::Matrix<Scalar, 1, 6>::Zero();
    bool usable = false;  ///< the point projects (edge_residual was Ok)
  };

  /// Each measurement's Geometry at T, computed unless T is (bit for bit) the kept pose.
  const Geometry* geometry_at(const Isometry3<Scalar>& T) {
    if (!(has_geometry_ && T.matrix() == geometry_pose_)) {
      if (geometry_.size() < measurements_->size()) reserve(measurements_->size());
      Geometry* g = geometry_.data();
      for (const EdgeMeasurement<Scalar>& m : *measurements_) {
        g->usable = edge_residual(camera_, (*points_)[static_cast<std::size_t>(m.point)], T, Scalar(0), g->base, &g->J).is_ok();
        ++g;
      }
      geometry_pose_ = T.matrix();
      has_geometry_ = true;
    }
    return geometry_.data();
  }

  std::size_t nearest_residuals(const Isometry3<Scalar>& T) {
    std::size_t n = 0;
    const Geometry* geometry = geometry_at(T);
    for (const EdgeMeasurement<Scalar>& m : *measurements_) {
      const Geometry& g = *geometry++;
      if (!g.usable) continue;
      residuals_[n++] = std::abs(g.base - m.offset[static_cast<std::size_t>(nearest_hypothesis(m, g.base))]);
    }
    return n;
  }

  CameraModel camera_;
  Kernel kernel_;
  const std::vector<ControlPoint<Scalar>>* points_ = nullptr;
  const std::vector<EdgeMeasurement<Scalar>>* measurements_ = nullptr;
  std::vector<Scalar> residuals_;
  std::vector<Scalar> scratch_;
  std::vector<Geometry> geometry_;  ///< per measurement, at geometry_pose_
  Eigen::Matrix<Scalar, 4, 4> geometry_pose_ = Eigen::Matrix<Scalar, 4, 4>::Zero();
  bool has_geometry_ = false;
};

}  // namespace edge
}  // namespace posekit
