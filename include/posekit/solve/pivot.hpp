#pragma once
/// \file
/// Increments about a point: a Problem adaptor whose left increments turn about a pivot c
/// (e.g. the object's centre in the camera frame) instead of the frame's origin.
///
/// A left increment exp(delta) T turns about the origin of T's output frame. For an object
/// 0.6 m in front of a camera, a turn by phi about the camera's axis also moves the object
/// sideways by 0.6 phi, so a turn of the object about its own centre is a large rotation and an
/// opposite translation at once: two columns of J nearly parallel, and after Jacobi scaling an
/// eigenvalue of H that is small only because of where the origin is (docs/solve.md, "Steps
/// about a pivot"). The adaptor solves for T_c = Translation(-c) T, whose increments
/// T = Translation(c) exp(delta) T_c turn about c. With P = Translation(c),
///
///     P exp(delta) P^-1 = exp(Ad_P delta),   Ad_P = [ I  [c]x ; 0  I ]   (delta = (rho, phi)),
///
/// so J_c = J Ad_P and the normal equations map as H_c = Ad_P^T H Ad_P, g_c = Ad_P^T g
/// (cost and counts unchanged; the SE(3) adjoint as in se3::adjoint, Barfoot 2017). Nothing else
/// changes: the same minimum, the same cost at every T; only the coordinates of the step.
///
///     solve::PivotedProblem<MyProblem> about_centre(problem, T * object_centre);
///     Isometry3<double> T_c = about_centre.to_pivot(T);
///     solver.solve(about_centre, T_c, summary);      // or solve::irls(solver, about_centre, T_c)
///     T = about_centre.from_pivot(T_c);
#include <posekit/core/so3.hpp>
#include <posekit/core/status.hpp>
#include <posekit/core/types.hpp>
#include <posekit/solve/normal_equations.hpp>
#include <posekit/solve/problem.hpp>

#include <utility>

namespace posekit {
namespace solve {

/// T_c = Translation(-c) T: the pose in coordinates whose left increments turn about c.
template <typename Scalar>
Isometry3<Scalar> to_pivot(const Isometry3<Scalar>& T, const Vector3<Scalar>& c) {
  Isometry3<Scalar> T_c = T;
  T_c.translation() -= c;
  return T_c;
}
/// T = Translation(c) T_c.
template <typename Scalar>
Isometry3<Scalar> from_pivot(const Isometry3<Scalar>& T_c, const Vector3<Scalar>& c) {
  Isometry3<Scalar> T = T_c;
  T.translation() += c;
  return T;
}

template <typename Problem>
class PivotedProblem {
  static_assert(is_problem_v<Problem>,
                "posekit::solve::PivotedProblem: the Problem must provide `using Scalar = float|double;` and "
                "`Status linearize(const Isometry3<Scalar>& T, NormalEquations<Scalar, 6>& ne)` (see solve/problem.hpp)");

 public:
  using Scalar = typename Problem::Scalar;

  /// `pivot`: the point the increments turn about, in T's output frame (e.g. camera).
  PivotedProblem(Problem& problem, const Vector3<Scalar>& pivot) : problem_(problem), pivot_(pivot) {}

  const Vector3<Scalar>& pivot() const { return pivot_; }
  Isometry3<Scalar> to_pivot(const Isometry3<Scalar>& T) const { return solve::to_pivot(T, pivot_); }
  Isometry3<Scalar> from_pivot(const Isometry3<Scalar>& T_c) const { return solve::from_pivot(T_c, pivot_); }

  /// The wrapped problem's normal equations at T = Translation(c) T_c, in pivot coordinates.
  Status linearize(const Isometry3<Scalar>& T_c, NormalEquations<Scalar, 6>& ne) {
    const Status s = problem_.linearize(from_pivot(T_c), ne);
    if (s) to_pivot_coordinates(ne);
    return s;
  }

  /// The scaled-problem contract, when the wrapped problem has it (solve::irls).
  template <typename P = Problem>
  auto estimate_scale(const Isometry3<Scalar>& T_c) -> decltype(std::declval<P&>().estimate_scale(T_c)) {
    return problem_.estimate_scale(from_pivot(T_c));
  }
  template <typename P = Problem>
  auto set_scale(Scalar sigma) -> decltype(std::declval<P&>().set_scale(sigma)) {
    return problem_.set_scale(sigma);
  }

 private:
  /// H <- A^T H A, g <- A^T g with A = [I [c]x; 0 I]: only the rotation block's rows and
  /// columns change, phi-part += [c]x^T (rho-part) = -[c]x (rho-part).
  void to_pivot_coordinates(NormalEquations<Scalar, 6>& ne) const {
    const Matrix3<Scalar> C = so3::hat(pivot_);
    const Matrix3<Scalar> H_rr = ne.H.template topLeftCorner<3, 3>();
    const Matrix3<Scalar> H_rp = ne.H.template topRightCorner<3, 3>();
    const Matrix3<Scalar> H_rp_c = H_rp + H_rr * C;  // H_rho,phi of J A
    ne.H.template bottomRightCorner<3, 3>() += C.transpose() * H_rp + H_rp.transpose() * C + C.transpose() * H_rr * C;
    ne.H.template topRightCorner<3, 3>() = H_rp_c;
    ne.H.template bottomLeftCorner<3, 3>() = H_rp_c.transpose();
    ne.g.template tail<3>() += C.transpose() * ne.g.template head<3>();
  }

  Problem& problem_;
  Vector3<Scalar> pivot_;
};

}  // namespace solve
}  // namespace posekit
