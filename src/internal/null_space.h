// The null space of a k x 9 design matrix (k < 9 epipolar constraints on the nine entries of a
// 3x3 matrix, row-major), as the minimal solvers need it: the last 9 - k columns of Q in
// A^T = QR, an orthonormal basis. Householder reflections written out for the fixed size on
// contiguous columns; Eigen's QR goes through dynamic blocks and forms all of Q, at several
// times the cost for these sizes.
#ifndef MVFILTER_INTERNAL_NULL_SPACE_H_
#define MVFILTER_INTERNAL_NULL_SPACE_H_

#include <cmath>

namespace mvfilter {
namespace internal {

// A[r] holds row r of the design matrix (column r of A^T) and is overwritten; Q[j] receives the
// j-th basis vector of the null space, j = 0 .. 8 - K.
template <int K>
void design_null_space(double (&A)[K][9], double (&Q)[9 - K][9]) {
  static_assert(K >= 1 && K < 9, "a null space needs fewer than nine constraints");
  double beta[K];
  for (int k = 0; k < K; ++k) {
    // Reflector I - beta v v^T (v stored over A[k][k..8]) mapping column k onto -sign * |x| e_k.
    double* v = A[k];
    double norm_sq = 0.0;
    for (int i = k; i < 9; ++i) norm_sq += v[i] * v[i];
    const double norm = std::sqrt(norm_sq);
    const double alpha = v[k] > 0.0 ? -norm : norm;
    v[k] -= alpha;
    const double v_sq =
        norm_sq - 2.0 * alpha * (v[k] + alpha) + alpha * alpha;  // |x - alpha e_k|^2
    beta[k] = v_sq > 0.0 ? 2.0 / v_sq : 0.0;
    for (int c = k + 1; c < K; ++c) {
      double d = 0.0;
      for (int i = k; i < 9; ++i) d += v[i] * A[c][i];
      d *= beta[k];
      for (int i = k; i < 9; ++i) A[c][i] -= d * v[i];
    }
  }
  // Q e_{K+j} = H_0 ... H_{K-1} e_{K+j}.
  for (int j = 0; j < 9 - K; ++j) {
    double* q = Q[j];
    for (int i = 0; i < 9; ++i) q[i] = i == K + j ? 1.0 : 0.0;
    for (int k = K - 1; k >= 0; --k) {
      const double* v = A[k];
      double d = 0.0;
      for (int i = k; i < 9; ++i) d += v[i] * q[i];
      d *= beta[k];
      for (int i = k; i < 9; ++i) q[i] -= d * v[i];
    }
  }
}

}  // namespace internal
}  // namespace mvfilter

#endif  // MVFILTER_INTERNAL_NULL_SPACE_H_
