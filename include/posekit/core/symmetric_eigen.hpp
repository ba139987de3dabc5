#pragma once
/// \file
/// `SymmetricEigen<Scalar, N>`: eigenvalues (ascending) and orthonormal eigenvectors of a small
/// symmetric matrix by the cyclic Jacobi method (Golub & Van Loan, *Matrix Computations*,
/// 4th ed., sec. 8.5): sweeps of plane rotations J_pq^T A J_pq, each zeroing A(p, q), until the
/// off-diagonal part is below the rounding of the diagonal.
///
///     off(A) = sum_{p != q} A(p, q)^2  ->  0,   A = V diag(lambda) V^T
///
/// It serves the 6x6 normal equations of the solvers and the 3x3 / 4x4 problems of geometry/
/// (normals, covariances, Horn's quaternion alignment). Jacobi is accurate in the relative
/// sense for small eigenvalues of a well-scaled matrix, which the degeneracy test needs, and
/// its code is a few lines: Eigen's SelfAdjointEigenSolver costs GCC 12 about 6 s of template
/// instantiation per Scalar in every translation unit that uses it (docs/core.md, "Measured").
/// Fixed-size: nothing is allocated. NumericalFailure for a non-finite matrix or when the
/// sweeps do not converge (they converge quadratically; the cap is never reached on finite input).

#include <posekit/core/status.hpp>
#include <posekit/core/types.hpp>

#include <cmath>
#include <limits>

namespace posekit {

template <typename Scalar, int N>
class SymmetricEigen {
 public:
  using Matrix = Eigen::Matrix<Scalar, N, N>;
  using Vector = Eigen::Matrix<Scalar, N, 1>;
  static constexpr int kMaxSweeps = 50;

  /// Decomposes the symmetric matrix A (only its upper triangle is read).
  Status compute(const Matrix& A) {
    if (!all_finite(A)) return Status(StatusCode::NumericalFailure, "SymmetricEigen: the matrix is not finite");
    Matrix M = A.template triangularView<Eigen::Upper>();
    M.template triangularView<Eigen::StrictlyLower>() = M.transpose();
    vectors_.setIdentity();
    for (int sweep = 0; sweep < kMaxSweeps; ++sweep) {
      if (off_diagonal_negligible(M)) {
        sort(M);
        return Status::ok();
      }
      for (int p = 0; p < N - 1; ++p)
        for (int q = p + 1; q < N; ++q) rotate(M, p, q);
    }
    return Status(StatusCode::NumericalFailure, "SymmetricEigen: the Jacobi sweeps did not converge");
  }

  const Vector& eigenvalues() const { return values_; }    ///< ascending
  const Matrix& eigenvectors() const { return vectors_; }  ///< column i for eigenvalue i

 private:
  /// off(M) below epsilon^2 times the squared diagonal (or exactly 0).
  static bool off_diagonal_negligible(const Matrix& M) {
    Scalar off = 0, diagonal = 0;
    for (int p = 0; p < N; ++p) {
      diagonal += M(p, p) * M(p, p);
      for (int q = p + 1; q < N; ++q) off += M(p, q) * M(p, q);
    }
    const Scalar eps = std::numeric_limits<Scalar>::epsilon();
    return off <= eps * eps * diagonal * Scalar(0.25) || off == Scalar(0);
  }

  /// The rotation J in the (p, q) plane with (J^T M J)(p, q) = 0, applied to M and to the
  /// eigenvectors (Golub & Van Loan, Alg. 8.5.1-8.5.2; the diagonal updated through t).
  void rotate(Matrix& M, int p, int q) {
    const Scalar apq = M(p, q);
    // Negligible beside the diagonal (below half an ulp of its geometric mean): zeroed as is.
    const Scalar eps = std::numeric_limits<Scalar>::epsilon();
    if (apq * apq <= Scalar(0.25) * eps * eps * std::abs(M(p, p) * M(q, q))) {
      M(p, q) = M(q, p) = Scalar(0);
      return;
    }
    const Scalar theta = (M(q, q) - M(p, p)) / (Scalar(2) * apq);
    const Scalar t = (theta >= 0 ? Scalar(1) : Scalar(-1)) / (std::abs(theta) + std::sqrt(theta * theta + Scalar(1)));
    const Scalar c = Scalar(1) / std::sqrt(t * t + Scalar(1)), s = t * c;
    M(p, p) -= t * apq;
    M(q, q) += t * apq;
    M(p, q) = M(q, p) = Scalar(0);
    for (int k = 0; k < N; ++k) {
      if (k != p && k != q) {
        const Scalar mkp = M(k, p), mkq = M(k, q);
        M(k, p) = M(p, k) = c * mkp - s * mkq;
        M(k, q) = M(q, k) = s * mkp + c * mkq;
      }
      const Scalar vkp = vectors_(k, p), vkq = vectors_(k, q);
      vectors_(k, p) = c * vkp - s * vkq;
      vectors_(k, q) = s * vkp + c * vkq;
    }
  }

  /// values_ from M's diagonal, ascending, the columns of vectors_ with them (insertion sort).
  void sort(const Matrix& M) {
    values_ = M.diagonal();
    for (int i = 1; i < N; ++i)
      for (int j = i; j > 0 && values_(j) < values_(j - 1); --j) {
        std::swap(values_(j), values_(j - 1));
        vectors_.col(j).swap(vectors_.col(j - 1));
      }
  }

  Vector values_ = Vector::Zero();
  Matrix vectors_ = Matrix::Identity();
};

}  // namespace posekit
