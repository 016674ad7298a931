#include "internal/real_eigenvalues.h"

#include <algorithm>
#include <cmath>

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

namespace {

// A subdiagonal entry below this relative size deflates. The eigenvalues come out within about
// 1e-10 relative, far finer than any use of the five-point solutions (noisy data, refits after
// RANSAC), and the iteration stops about one sweep per block earlier than at machine epsilon.
constexpr double kDeflation = 1e-12;

}  // namespace

// Francis' implicit double-shift QR (Golub & Van Loan, Algorithm 7.5.1), restricted to the active
// window since only eigenvalues are needed: 1x1 and 2x2 blocks deflate off the bottom, complex
// pairs are skipped.
int hessenberg_real_eigenvalues(Eigen::Matrix<double, 10, 10>& H, double* roots) {
  int count = 0, iterations = 0;
  for (int hi = 9; hi >= 0;) {
    // Deflation: the lowest l whose subdiagonal entry is negligible.
    int l = hi;
    for (; l > 0; --l) {
      const double scale = std::abs(H(l - 1, l - 1)) + std::abs(H(l, l));
      if (std::abs(H(l, l - 1)) <= kDeflation * (scale > 0.0 ? scale : 1.0)) {
        H(l, l - 1) = 0.0;
        break;
      }
    }
    if (l == hi) {  // 1x1 block
      roots[count++] = H(hi, hi);
      --hi;
      iterations = 0;
      continue;
    }
    if (l == hi - 1) {  // 2x2 block: real eigenvalues only
      const double a = H(hi - 1, hi - 1), b = H(hi - 1, hi), c = H(hi, hi - 1), d = H(hi, hi);
      const double p = 0.5 * (a - d);
      const double q = p * p + b * c;
      if (q >= 0.0) {
        const double z = std::sqrt(q);
        roots[count++] = 0.5 * (a + d) + z;
        roots[count++] = 0.5 * (a + d) - z;
      }
      hi -= 2;
      iterations = 0;
      continue;
    }
    if (++iterations > 100) return -1;
    // Shifts: the eigenvalues of the trailing 2x2 (exceptional ones now and then).
    double s, t;
    if (iterations % 11 == 10) {
      const double e = std::abs(H(hi, hi - 1)) + std::abs(H(hi - 1, hi - 2));
      s = 1.5 * e + H(hi, hi);
      t = e * e;
    } else {
      s = H(hi - 1, hi - 1) + H(hi, hi);
      t = H(hi - 1, hi - 1) * H(hi, hi) - H(hi - 1, hi) * H(hi, hi - 1);
    }
    // First column of (H - s1 I)(H - s2 I) = H^2 - s H + t I, three non-zeros.
    double x = H(l, l) * H(l, l) + H(l, l + 1) * H(l + 1, l) - s * H(l, l) + t;
    double y = H(l + 1, l) * (H(l, l) + H(l + 1, l + 1) - s);
    double z = H(l + 1, l) * H(l + 2, l + 1);
    // Chase the bulge with 3x3 Householder reflectors P = I - beta v v^T mapping (x, y, z) onto
    // the first axis.
    for (int k = l; k <= hi - 2; ++k) {
      const double norm = std::sqrt(x * x + y * y + z * z);
      if (norm > 0.0) {
        const double alpha = x > 0.0 ? -norm : norm;
        const double v0 = x - alpha, v1 = y, v2 = z;
        const double beta = 2.0 / (v0 * v0 + v1 * v1 + v2 * v2);
        for (int j = std::max(l, k - 1); j <= hi; ++j) {  // P from the left, rows k..k+2
          const double dot = beta * (v0 * H(k, j) + v1 * H(k + 1, j) + v2 * H(k + 2, j));
          H(k, j) -= dot * v0;
          H(k + 1, j) -= dot * v1;
          H(k + 2, j) -= dot * v2;
        }
        for (int i = l; i <= std::min(k + 3, hi); ++i) {  // P from the right, columns k..k+2
          const double dot = beta * (H(i, k) * v0 + H(i, k + 1) * v1 + H(i, k + 2) * v2);
          H(i, k) -= dot * v0;
          H(i, k + 1) -= dot * v1;
          H(i, k + 2) -= dot * v2;
        }
      }
      x = H(k + 1, k);
      y = H(k + 2, k);
      if (k < hi - 2) z = H(k + 3, k);
    }
    // The last reflector of the sweep, 2x2, on rows and columns hi - 1, hi.
    const double norm = std::sqrt(x * x + y * y);
    if (norm > 0.0) {
      const double alpha = x > 0.0 ? -norm : norm;
      const double v0 = x - alpha, v1 = y;
      const double beta = 2.0 / (v0 * v0 + v1 * v1);
      for (int j = hi - 2; j <= hi; ++j) {
        const double dot = beta * (v0 * H(hi - 1, j) + v1 * H(hi, j));
        H(hi - 1, j) -= dot * v0;
        H(hi, j) -= dot * v1;
      }
      for (int i = l; i <= hi; ++i) {
        const double dot = beta * (H(i, hi - 1) * v0 + H(i, hi) * v1);
        H(i, hi - 1) -= dot * v0;
        H(i, hi) -= dot * v1;
      }
    }
  }
  return count;
}

// The real eigenvalues of M, via its Hessenberg form.
int real_eigenvalues(const Eigen::Matrix<double, 10, 10>& M, double* roots) {
  Eigen::Matrix<double, 10, 10> H = M;
  to_hessenberg(&H);
  return std::max(hessenberg_real_eigenvalues(H, roots), 0);
}

}  // namespace internal
}  // namespace mvfilter
