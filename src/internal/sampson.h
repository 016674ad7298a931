// The Sampson distance (HZ Eq. 11.9), written out inline for the per-match loops (RANSAC
// scoring, the Sampson fit, the final pass).
#ifndef MVFILTER_INTERNAL_SAMPSON_H_
#define MVFILTER_INTERNAL_SAMPSON_H_

#include <Eigen/Core>
#include <algorithm>
#include <cstddef>
#include <limits>
#include <vector>

namespace mvfilter {
namespace internal {

// The numerator x_b^T F x_a and the squared gradient norm of the Sampson distance, pixels, from
// the coordinates of a match. T is double, or Eigen::Array2d for two matches at a time, one per
// SIMD lane; each lane runs the same operations in the same order, so its values are bit for bit
// the one-match ones (IEEE arithmetic without fused multiply-adds, as on x86-64 with SSE2; a build
// that contracts into FMAs may round the two paths differently).
template <typename T>
inline void sampson_parts(const Eigen::Matrix3d& F, const T& ax, const T& ay, const T& bx,
                          const T& by, T* num, T* den) {
  const T fa0 = F(0, 0) * ax + F(0, 1) * ay + F(0, 2);
  const T fa1 = F(1, 0) * ax + F(1, 1) * ay + F(1, 2);
  const T fa2 = F(2, 0) * ax + F(2, 1) * ay + F(2, 2);
  const T fb0 = F(0, 0) * bx + F(1, 0) * by + F(2, 0);
  const T fb1 = F(0, 1) * bx + F(1, 1) * by + F(2, 1);
  *num = bx * fa0 + by * fa1 + fa2;
  *den = fa0 * fa0 + fa1 * fa1 + fb0 * fb0 + fb1 * fb1;
}

inline void sampson_parts(const Eigen::Matrix3d& F, const Eigen::Vector2d& a,
                          const Eigen::Vector2d& b, double* num, double* den) {
  sampson_parts(F, a.x(), a.y(), b.x(), b.y(), num, den);
}

// The coordinates of two matches, one per lane.
struct MatchLanes {
  Eigen::Array2d ax, ay, bx, by;
  MatchLanes(const Eigen::Vector2d& a_0, const Eigen::Vector2d& b_0, const Eigen::Vector2d& a_1,
             const Eigen::Vector2d& b_1)
      : ax(a_0.x(), a_1.x()), ay(a_0.y(), a_1.y()), bx(b_0.x(), b_1.x()), by(b_0.y(), b_1.y()) {}
};

// Squared norm of the gradient of x_b^T F x_a with respect to (x_a, x_b), pixels.
inline double sampson_gradient_squared(const Eigen::Matrix3d& F, const Eigen::Vector2d& a,
                                       const Eigen::Vector2d& b) {
  double num, den;
  sampson_parts(F, a, b, &num, &den);
  return den;
}

// Squared Sampson distance, pixels^2; +inf where the gradient vanishes.
inline double sampson_squared(const Eigen::Matrix3d& F, const Eigen::Vector2d& a,
                              const Eigen::Vector2d& b) {
  double num, den;
  sampson_parts(F, a, b, &num, &den);
  if (!(den > 0.0)) return num == 0.0 ? 0.0 : std::numeric_limits<double>::infinity();
  return num * num / den;
}

// Squared Sampson distances of two matches, one per lane, each exactly sampson_squared's.
EIGEN_ALWAYS_INLINE void sampson_squared(const Eigen::Matrix3d& F, const MatchLanes& m,
                                         double* r2) {
  Eigen::Array2d num, den;
  sampson_parts(F, m.ax, m.ay, m.bx, m.by, &num, &den);
  const Eigen::Array2d q = num * num / den;
  if (den[0] > 0.0 && den[1] > 0.0) {  // the rule; the rest as sampson_squared has it
    r2[0] = q[0];
    r2[1] = q[1];
    return;
  }
  for (int lane = 0; lane < 2; ++lane)
    r2[lane] = den[lane] > 0.0    ? q[lane]
               : num[lane] == 0.0 ? 0.0
                                  : std::numeric_limits<double>::infinity();
}

// Sampson distances (not squared) of every match to F into out[0 .. n), two matches at a time;
// each exactly std::sqrt(sampson_squared(F, x_a[i], x_b[i])).
inline void sampson_distances(const Eigen::Matrix3d& F, const std::vector<Eigen::Vector2d>& x_a,
                              const std::vector<Eigen::Vector2d>& x_b, double* out) {
  const std::size_t n = x_a.size();
  for (std::size_t i = 0; i < n; i += 2) {
    const std::size_t j = std::min(i + 1, n - 1);
    double r2[2];
    sampson_squared(F, MatchLanes(x_a[i], x_b[i], x_a[j], x_b[j]), r2);
    const Eigen::Array2d d = Eigen::Array2d(r2[0], r2[1]).sqrt();
    out[i] = d[0];
    if (j > i) out[j] = d[1];
  }
}

}  // namespace internal
}  // namespace mvfilter

#endif  // MVFILTER_INTERNAL_SAMPSON_H_
