#pragma once
/// \file
/// `NormalEquations<Scalar, N>`: the accumulator every posekit problem linearises into.
///
/// For residuals r_i(x) with Jacobians J_i = d r_i / d delta and weights w_i, the Gauss-Newton
/// model of 0.5 sum_i rho(|r_i + J_i delta|^2) at delta = 0 is described by
///
///     H = sum_i w_i J_i^T J_i,   g = sum_i w_i J_i^T r_i,   cost = 0.5 sum_i rho(|r_i|^2)
///
/// and the step solves H delta = -g. With a robust kernel, w_i = rho'(|r_i|^2) (IRLS; Zhang
/// 1997): the weights are recomputed at every linearisation. Accumulators merge with
/// `+=`, so a parallel loop reduces per-thread partial sums (the result then depends on the
/// thread count only through floating-point summation order).
///
/// Fixed-size storage: nothing here allocates.

#include <posekit/core/types.hpp>
#include <posekit/robust/kernels.hpp>

namespace posekit {
namespace solve {

template <typename Scalar_, int N = 6>
struct NormalEquations {
  using Scalar = Scalar_;
  static constexpr int kDim = N;
  using MatrixN = Eigen::Matrix<Scalar, N, N>;
  using VectorN = Eigen::Matrix<Scalar, N, 1>;

  MatrixN H = MatrixN::Zero();  ///< sum w J^T J (both triangles filled)
  VectorN g = VectorN::Zero();  ///< sum w J^T r
  Scalar cost = 0;              ///< 0.5 sum rho(|r|^2)
  int count = 0;                ///< residual blocks added
  int inliers = 0;              ///< residual blocks added with a positive weight
  Scalar weight_sum = 0;        ///< sum of the weights

  void set_zero() {
    H.setZero();
    g.setZero();
    cost = 0;
    count = 0;
    inliers = 0;
    weight_sum = 0;
  }

  /// Adds one residual block r (M x 1) with Jacobian J (M x N) and weight w:
  /// H += w J^T J, g += w J^T r, cost += 0.5 w |r|^2.
  template <typename DerivedJ, typename DerivedR>
  void add(const Eigen::MatrixBase<DerivedJ>& J, const Eigen::MatrixBase<DerivedR>& r, Scalar weight = Scalar(1)) {
    static_assert(DerivedJ::ColsAtCompileTime == N,
                  "posekit::solve::NormalEquations::add: J must have N columns (one per degree of freedom)");
    static_assert(DerivedR::ColsAtCompileTime == 1, "posekit::solve::NormalEquations::add: r must be a column vector");
    add_weighted(J, r, weight, Scalar(0.5) * weight * r.squaredNorm());
  }

  /// Adds one residual block through a robust kernel (the RobustFactor decorator of
  /// small_gicp): s = |r|^2, weight rho'(s), cost 0.5 rho(s).
  template <typename Kernel, typename DerivedJ, typename DerivedR>
  void add_robust(const Kernel& kernel, const Eigen::MatrixBase<DerivedJ>& J, const Eigen::MatrixBase<DerivedR>& r) {
    static_assert(robust::is_kernel_v<Kernel>,
                  "posekit::solve::NormalEquations::add_robust: Kernel must provide Scalar, rho(s), weight(s) and "
                  "d2rho(s) (see robust/kernels.hpp)");
    static_assert(DerivedJ::ColsAtCompileTime == N,
                  "posekit::solve::NormalEquations::add_robust: J must have N columns (one per degree of freedom)");
    const Scalar s = r.squaredNorm();
    add_weighted(J, r, kernel.weight(s), Scalar(0.5) * kernel.rho(s));
  }

  /// Adds one residual block whose kernel was applied by the caller: weight w = rho'(s) and
  /// cost 0.5 rho. For estimators that choose among candidates first, e.g. the
  /// multi-hypothesis Tukey of robust/multi_hypothesis.hpp (weight and rho of the chosen one).
  template <typename DerivedJ, typename DerivedR>
  void add_with_cost(const Eigen::MatrixBase<DerivedJ>& J, const Eigen::MatrixBase<DerivedR>& r, Scalar weight, Scalar rho) {
    static_assert(DerivedJ::ColsAtCompileTime == N,
                  "posekit::solve::NormalEquations::add_with_cost: J must have N columns (one per degree of freedom)");
    add_weighted(J, r, weight, Scalar(0.5) * rho);
  }

  /// Merges another accumulator (parallel reduction).
  NormalEquations& operator+=(const NormalEquations& other) {
    H += other.H;
    g += other.g;
    cost += other.cost;
    count += other.count;
    inliers += other.inliers;
    weight_sum += other.weight_sum;
    return *this;
  }

 private:
  template <typename DerivedJ, typename DerivedR>
  void add_weighted(const Eigen::MatrixBase<DerivedJ>& J, const Eigen::MatrixBase<DerivedR>& r, Scalar weight, Scalar cost_term) {
    ++count;
    cost += cost_term;
    if (weight > Scalar(0)) {
      if constexpr (DerivedJ::RowsAtCompileTime != Eigen::Dynamic) {
        // w J^T J as (w J)^T J: M x N multiplications for the weight, not N x N.
        const Eigen::Matrix<Scalar, DerivedJ::RowsAtCompileTime, N, Eigen::RowMajor> wJ = weight * J;
        H.noalias() += wJ.transpose() * J;
        g.noalias() += wJ.transpose() * r;
      } else {
        H.noalias() += weight * (J.transpose() * J);
        g.noalias() += weight * (J.transpose() * r);
      }
      ++inliers;
      weight_sum += weight;
    }
  }
};

/// A NormalEquations fed in blocks: rows are buffered (column-major, kBlock of them) and
/// summed into H and g a block at a time, as N (N + 3) / 2 dot products over the block's rows
/// (27 for N = 6) with kLanes independent partial sums each. The per-row outer product of
/// NormalEquations::add (N x N multiply-adds, each entry waiting for the previous row's)
/// becomes vector arithmetic across rows: the same sums in another order (results differ from
/// NormalEquations' by rounding only, and depend on nothing but the order rows are added in).
/// Same add_robust / add_with_cost / add interface; finish() gives the sums. Fixed-size
/// storage (3.3 KB for float, 6.7 KB for double): nothing allocates.
template <typename Scalar_, int N = 6>
class BlockedNormalEquations {
 public:
  using Scalar = Scalar_;
  static constexpr int kBlock = 64;  ///< rows buffered before they are summed
  static constexpr int kLanes = 8;   ///< independent partial sums per entry
  static_assert(kBlock % kLanes == 0, "kBlock must be a multiple of kLanes");

  /// Starts empty (the rows of a previous use are dropped).
  void set_zero() {
    ne_.set_zero();
    rows_ = 0;
  }

  template <typename Kernel, typename DerivedJ, typename DerivedR>
  POSEKIT_ALWAYS_INLINE void add_robust(const Kernel& kernel, const Eigen::MatrixBase<DerivedJ>& J,
                                        const Eigen::MatrixBase<DerivedR>& r) {
    const Scalar s = r.squaredNorm();
    add_rows(J, r, kernel.weight(s), Scalar(0.5) * kernel.rho(s));
  }
  template <typename DerivedJ, typename DerivedR>
  POSEKIT_ALWAYS_INLINE void add_with_cost(const Eigen::MatrixBase<DerivedJ>& J, const Eigen::MatrixBase<DerivedR>& r,
                                           Scalar weight, Scalar rho) {
    add_rows(J, r, weight, Scalar(0.5) * rho);
  }
  template <typename DerivedJ, typename DerivedR>
  POSEKIT_ALWAYS_INLINE void add(const Eigen::MatrixBase<DerivedJ>& J, const Eigen::MatrixBase<DerivedR>& r,
                                 Scalar weight = Scalar(1)) {
    add_rows(J, r, weight, Scalar(0.5) * weight * r.squaredNorm());
  }

  /// The sums of every row added since set_zero().
  const NormalEquations<Scalar, N>& finish() {
    flush();
    return ne_;
  }

 private:
  template <typename DerivedJ, typename DerivedR>
  POSEKIT_ALWAYS_INLINE void add_rows(const Eigen::MatrixBase<DerivedJ>& J, const Eigen::MatrixBase<DerivedR>& r, Scalar weight,
                                      Scalar cost_term) {
    static_assert(DerivedJ::ColsAtCompileTime == N,
                  "posekit::solve::BlockedNormalEquations: J must have N columns (one per degree of freedom)");
    static_assert(int(DerivedJ::RowsAtCompileTime) != Eigen::Dynamic &&
                      int(DerivedJ::RowsAtCompileTime) == int(DerivedR::RowsAtCompileTime),
                  "posekit::solve::BlockedNormalEquations: J and r need a fixed number of rows");
    ++ne_.count;
    ne_.cost += cost_term;
    if (!(weight > Scalar(0))) return;
    ++ne_.inliers;
    ne_.weight_sum += weight;
    for (int i = 0; i < DerivedJ::RowsAtCompileTime; ++i) {
      if (rows_ == kBlock) flush();
      for (int c = 0; c < N; ++c) {
        column_[c][rows_] = J(i, c);
        weighted_[c][rows_] = weight * J(i, c);
      }
      column_[N][rows_] = r(i);
      ++rows_;
    }
  }

  /// H += sum_k w_k a_k a_k^T and g += sum_k w_k a_k r_k over the buffered rows.
  void flush() {
    if (rows_ == 0) return;
    const int padded = (rows_ + kLanes - 1) / kLanes * kLanes;
    for (int k = rows_; k < padded; ++k)
      for (int c = 0; c <= N; ++c) {
        column_[c][k] = Scalar(0);
        if (c < N) weighted_[c][k] = Scalar(0);
      }
    for (int a = 0; a < N; ++a) {
      for (int b = a; b <= N; ++b) {
        const Scalar* wa = weighted_[a];
        const Scalar* vb = column_[b];
        Scalar lane[kLanes] = {};
        for (int k = 0; k < padded; k += kLanes)
          for (int l = 0; l < kLanes; ++l) lane[l] += wa[k + l] * vb[k + l];
        Scalar sum = 0;
        for (int l = 0; l < kLanes; ++l) sum += lane[l];
        if (b < N) {
          ne_.H(a, b) += sum;
          if (b != a) ne_.H(b, a) += sum;
        } else {
          ne_.g(a) += sum;
        }
      }
    }
    rows_ = 0;
  }

  NormalEquations<Scalar, N> ne_;
  alignas(32) Scalar column_[N + 1][kBlock] = {};  ///< per column of [J r]: the rows
  alignas(32) Scalar weighted_[N][kBlock] = {};    ///< per column of J: w times the rows
  int rows_ = 0;
};

}  // namespace solve
}  // namespace posekit
