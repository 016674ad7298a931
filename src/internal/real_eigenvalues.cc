#include "internal/real_eigenvalues.h"

#include <algorithm>
#include <cmath>

#include "internal/sturm.h"

namespace mvfilter {
namespace internal {

// Reduction to upper Hessenberg form by stabilised elementary similarity transforms (Gaussian
// elimination with row/column pivoting; Wilkinson 1965), in place. For a 10x10 this is far
// cheaper than Householder reflections applied through dynamic blocks.
void to_hessenberg(Eigen::Matrix<double, 10, 10>* A) {
  Eigen::Matrix<double, 10, 10>& a = *A;
  constexpr int n = 10;
  for (int m = 1; m < n - 1; ++m) {
    int pivot = m;
    for (int i = m + 1; i < n; ++i)
      if (std::abs(a(i, m - 1)) > std::abs(a(pivot, m - 1))) pivot = i;
    if (pivot != m) {
      a.row(pivot).swap(a.row(m));
      a.col(pivot).swap(a.col(m));
    }
    const double x = a(m, m - 1);
    if (x == 0.0) continue;
    for (int i = m + 1; i < n; ++i) {
      const double y = a(i, m - 1) / x;
      if (y == 0.0) continue;
      a(i, m - 1) = 0.0;
      for (int j = m; j < n; ++j) a(i, j) -= y * a(m, j);
      for (int j = 0; j < n; ++j) a(j, m) += y * a(j, i);
    }
  }
}

// det(x I - H) of an upper Hessenberg H, coefficients ascending (c[10] = 1). With p_k the
// characteristic polynomial of H's leading k x k block, expanding det(x I - H_k) along its last
// column gives
//   p_k = (x - h_kk) p_{k-1} - sum_{i < k} h_ik (h_{i+1,i} ... h_{k,k-1}) p_{i-1}
// (1-based), about n^3 / 6 multiply-adds in all.
void hessenberg_characteristic_polynomial(const Eigen::Matrix<double, 10, 10>& H, double* c) {
  constexpr int n = 10;
  double p[n + 1][n + 1] = {};  // p[k][j]: coefficient of x^j in p_k
  p[0][0] = 1.0;
  for (int k = 1; k <= n; ++k) {
    const int m = k - 1;  // H's row and column added at this step, 0-based
    for (int j = 0; j < k; ++j) {
      p[k][j + 1] += p[k - 1][j];
      p[k][j] -= H(m, m) * p[k - 1][j];
    }
    double chain = 1.0;  // h_{i+1,i} ... h_{m,m-1}
    for (int i = m - 1; i >= 0; --i) {
      chain *= H(i + 1, i);
      const double f = H(i, m) * chain;
      if (f == 0.0) continue;
      for (int j = 0; j <= i; ++j) p[k][j] -= f * p[i][j];
    }
  }
  std::copy(p[n], p[n] + n + 1, c);
}

// The real eigenvalues of M: the real roots of its characteristic polynomial, from the
// Hessenberg form.
int real_eigenvalues(const Eigen::Matrix<double, 10, 10>& M, double* roots) {
  Eigen::Matrix<double, 10, 10> H = M;
  to_hessenberg(&H);
  double c[11];
  hessenberg_characteristic_polynomial(H, c);
  return real_roots(c, 10, roots);
}

}  // namespace internal
}  // namespace mvfilter
