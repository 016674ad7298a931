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
// 1e-10 relative (worst 2.5e-10 on 20000 random matrices), far finer than any use of the
// five-point solutions (noisy data, refits after RANSAC), and the iteration stops about one
// sweep per block earlier than at machine epsilon (5 % fewer instructions per five-point solve;
// the random-problem shares in five_point_test.cc unchanged).
constexpr double kDeflation = 1e-12;

// Francis' implicit double-shift QR (Golub & Van Loan, Algorithm 7.5.1) on one upper Hessenberg
// matrix, restricted to the active window since only eigenvalues are needed: 1x1 and 2x2 blocks
// deflate off the bottom, complex pairs are skipped. The iteration is split into its steps
// (start a sweep, one bulge-chasing reflector, end the sweep) so that two matrices can be
// iterated in step (real_eigenvalues_pair): each reflector waits on its own square root and
// division, and the other matrix's reflector fills that wait.
class FrancisQr {
 public:
  FrancisQr(Eigen::Matrix<double, 10, 10>& H, double* roots) : H_(H), roots_(roots) {}

  // Takes the blocks that have deflated off the bottom, then sets up the next sweep; false once
  // every eigenvalue is out or the iteration failed (result() tells which).
  bool start_sweep() {
    Eigen::Matrix<double, 10, 10>& H = H_;
    while (hi_ >= 0) {
      // Deflation: the lowest l whose subdiagonal entry is negligible.
      int l = hi_;
      for (; l > 0; --l) {
        const double scale = std::abs(H(l - 1, l - 1)) + std::abs(H(l, l));
        if (std::abs(H(l, l - 1)) <= kDeflation * (scale > 0.0 ? scale : 1.0)) {
          H(l, l - 1) = 0.0;
          break;
        }
      }
      if (l == hi_) {  // 1x1 block
        roots_[count_++] = H(hi_, hi_);
        --hi_;
        iterations_ = 0;
        continue;
      }
      if (l == hi_ - 1) {  // 2x2 block
        const double a = H(hi_ - 1, hi_ - 1), b = H(hi_ - 1, hi_), c = H(hi_, hi_ - 1),
                     d = H(hi_, hi_);
        const double p = 0.5 * (a - d);
        const double q = p * p + b * c;
        if (q >= 0.0) {
          const double z = std::sqrt(q);
          roots_[count_++] = 0.5 * (a + d) + z;
          roots_[count_++] = 0.5 * (a + d) - z;
        }
        hi_ -= 2;
        iterations_ = 0;
        continue;
      }
      if (++iterations_ > 100) {
        failed_ = true;
        return false;
      }
      const int hi = hi_;
      // Shifts: the eigenvalues of the trailing 2x2 (exceptional ones now and then).
      double s, t;
      if (iterations_ % 11 == 10) {
        const double e = std::abs(H(hi, hi - 1)) + std::abs(H(hi - 1, hi - 2));
        s = 1.5 * e + H(hi, hi);
        t = e * e;
      } else {
        s = H(hi - 1, hi - 1) + H(hi, hi);
        t = H(hi - 1, hi - 1) * H(hi, hi) - H(hi - 1, hi) * H(hi, hi - 1);
      }
      // First column of (H - s1 I)(H - s2 I) = H^2 - s H + t I, three non-zeros.
      x_ = H(l, l) * H(l, l) + H(l, l + 1) * H(l + 1, l) - s * H(l, l) + t;
      y_ = H(l + 1, l) * (H(l, l) + H(l + 1, l + 1) - s);
      z_ = H(l + 1, l) * H(l + 2, l + 1);
      l_ = l;
      k_ = l;
      return true;
    }
    return false;
  }

  // Whether the sweep has a 3x3 reflector left to chase.
  bool chasing() const { return k_ <= hi_ - 2; }

  // The next Householder reflector P = I - beta v v^T mapping (x, y, z) onto the first axis.
  void chase() {
    Eigen::Matrix<double, 10, 10>& H = H_;
    const int k = k_++, l = l_, hi = hi_;
    const double x = x_, y = y_, z = z_;
    const double norm = std::sqrt(x * x + y * y + z * z);
    if (norm > 0.0) {
      const double alpha = x > 0.0 ? -norm : norm;
      const double v0 = x - alpha, v1 = y, v2 = z;
      const double beta = 2.0 / (v0 * v0 + v1 * v1 + v2 * v2);
      const int c0 = std::max(l, k - 1);
      for (int j = c0; j <= hi; ++j) {  // P from the left, rows k..k+2
        const double dot = beta * (v0 * H(k, j) + v1 * H(k + 1, j) + v2 * H(k + 2, j));
        H(k, j) -= dot * v0;
        H(k + 1, j) -= dot * v1;
        H(k + 2, j) -= dot * v2;
      }
      const int r1 = std::min(k + 3, hi);
      for (int i = l; i <= r1; ++i) {  // P from the right, columns k..k+2
        const double dot = beta * (H(i, k) * v0 + H(i, k + 1) * v1 + H(i, k + 2) * v2);
        H(i, k) -= dot * v0;
        H(i, k + 1) -= dot * v1;
        H(i, k + 2) -= dot * v2;
      }
    }
    x_ = H(k + 1, k);
    y_ = H(k + 2, k);
    if (k < hi - 2) z_ = H(k + 3, k);
  }

  // The last reflector of the sweep, 2x2, on rows/columns hi-1, hi.
  void end_sweep() {
    Eigen::Matrix<double, 10, 10>& H = H_;
    const int l = l_, hi = hi_;
    const double x = x_, y = y_;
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

  // The number of real eigenvalues written, or -1 when QR did not converge.
  int result() const { return failed_ ? -1 : count_; }

 private:
  Eigen::Matrix<double, 10, 10>& H_;
  double* roots_;
  int count_ = 0, hi_ = 9, iterations_ = 0;
  bool failed_ = false;
  int l_ = 0, k_ = 0;             // the sweep's window start and next reflector
  double x_ = 0, y_ = 0, z_ = 0;  // the next reflector's vector
};

}  // namespace

int hessenberg_real_eigenvalues(Eigen::Matrix<double, 10, 10>& H, double* roots) {
  FrancisQr qr(H, roots);
  while (qr.start_sweep()) {
    while (qr.chasing()) qr.chase();
    qr.end_sweep();
  }
  return qr.result();
}

namespace {

// The two-matrix form of hessenberg_real_eigenvalues.
void hessenberg_real_eigenvalues_pair(Eigen::Matrix<double, 10, 10>& H_1, double* roots_1,
                                      Eigen::Matrix<double, 10, 10>& H_2, double* roots_2,
                                      int* num_1, int* num_2) {
  FrancisQr a(H_1, roots_1), b(H_2, roots_2);
  bool sweep_a = a.start_sweep(), sweep_b = b.start_sweep();
  while (sweep_a || sweep_b) {
    // Reflector by reflector, alternating: a's and b's chains are independent.
    while ((sweep_a && a.chasing()) || (sweep_b && b.chasing())) {
      if (sweep_a && a.chasing()) a.chase();
      if (sweep_b && b.chasing()) b.chase();
    }
    if (sweep_a) {
      a.end_sweep();
      sweep_a = a.start_sweep();
    }
    if (sweep_b) {
      b.end_sweep();
      sweep_b = b.start_sweep();
    }
  }
  *num_1 = a.result();
  *num_2 = b.result();
}

}  // namespace

// The real eigenvalues of M, via its Hessenberg form.
int real_eigenvalues(const Eigen::Matrix<double, 10, 10>& M, double* roots) {
  Eigen::Matrix<double, 10, 10> H = M;
  to_hessenberg(&H);
  return std::max(hessenberg_real_eigenvalues(H, roots), 0);
}

void real_eigenvalues_pair(const Eigen::Matrix<double, 10, 10>& M_1, double* roots_1,
                           const Eigen::Matrix<double, 10, 10>& M_2, double* roots_2, int* num_1,
                           int* num_2) {
  Eigen::Matrix<double, 10, 10> H_1 = M_1, H_2 = M_2;
  to_hessenberg(&H_1);
  to_hessenberg(&H_2);
  hessenberg_real_eigenvalues_pair(H_1, roots_1, H_2, roots_2, num_1, num_2);
  *num_1 = std::max(*num_1, 0);
  *num_2 = std::max(*num_2, 0);
}

}  // namespace internal
}  // namespace mvfilter
