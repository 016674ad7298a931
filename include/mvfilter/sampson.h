// The Sampson distance (HZ Eq. 11.9), written out inline for the RANSAC scoring loops (the
// estimators in fundamental.h and five_point.h score with it).
#ifndef MVFILTER_SAMPSON_H_
#define MVFILTER_SAMPSON_H_

#include <Eigen/Core>
#include <limits>

namespace mvfilter {
namespace internal {

// The numerator x_b^T F x_a and the squared gradient norm of the Sampson distance, pixels.
inline void sampson_parts(const Eigen::Matrix3d& F, const Eigen::Vector2d& a,
                          const Eigen::Vector2d& b, double* num, double* den) {
  const double fa0 = F(0, 0) * a.x() + F(0, 1) * a.y() + F(0, 2);
  const double fa1 = F(1, 0) * a.x() + F(1, 1) * a.y() + F(1, 2);
  const double fa2 = F(2, 0) * a.x() + F(2, 1) * a.y() + F(2, 2);
  const double fb0 = F(0, 0) * b.x() + F(1, 0) * b.y() + F(2, 0);
  const double fb1 = F(0, 1) * b.x() + F(1, 1) * b.y() + F(2, 1);
  *num = b.x() * fa0 + b.y() * fa1 + fa2;
  *den = fa0 * fa0 + fa1 * fa1 + fb0 * fb0 + fb1 * fb1;
}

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

}  // namespace internal
}  // namespace mvfilter

#endif  // MVFILTER_SAMPSON_H_
