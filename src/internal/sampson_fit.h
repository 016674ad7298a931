// Robust least squares of Sampson distances over the essential manifold (5 parameters), with an
// analytic Jacobian and no allocation beyond the caller's index list.
//
// The Sampson distance r = x_b^T F x_a / |grad| with F = K^-T [t]x R K^-1 is the first-order
// approximation of the two-view reprojection error (HZ Sec. 11.4.3), so minimising it is the
// maximum-likelihood pose to first order, without a 3D point per match. The pose moves as
// R <- R exp([w]x) and t <- normalize(t + a u + b v), with (u, v) a basis of the tangent plane of
// the unit sphere at t. The Jacobian is dr/dF (1x9, per match) times dF/dtheta (9x5, per
// iteration). Levenberg-Marquardt with iteratively reweighted Huber weights.
#ifndef MVFILTER_INTERNAL_SAMPSON_FIT_H_
#define MVFILTER_INTERNAL_SAMPSON_FIT_H_

#include <Eigen/Core>
#include <vector>

#include "mvfilter/essential.h"
#include "mvfilter/types.h"

namespace mvfilter {
namespace internal {

struct SampsonFitOptions {
  double huber_delta_px = 0.0;  // Huber scale, pixels; <= 0 = plain least squares
  int max_iterations = 10;
  double function_tolerance = 1e-8;  // relative cost decrease that counts as converged
};

struct SampsonFitResult {
  Pose pose;                // the start when nothing improved
  double initial_cost = 0;  // 1/2 sum rho(r^2), pixels^2
  double final_cost = 0;
  int iterations = 0;  // accepted steps
  bool improved = false;
};

// Fits over the matches index[0 .. count). K_inv = K^-1.
SampsonFitResult fit_sampson(const Points2& x_a, const Points2& x_b, const int* index, int count,
                             const Eigen::Matrix3d& K_inv, const Pose& start,
                             const SampsonFitOptions& options);

// 1/2 sum rho(r^2) of the Sampson distances of index[0 .. count) under `pose` (Huber with
// delta > 0, plain squares otherwise), pixels^2.
double sampson_cost(const Points2& x_a, const Points2& x_b, const int* index, int count,
                    const Eigen::Matrix3d& K_inv, const Pose& pose, double huber_delta_px);

// The basis (u, v) of the tangent plane of the unit sphere at a unit t in which the fit moves t:
// u = t.unitOrthogonal(), v = t x u, as the columns.
Eigen::Matrix<double, 3, 2> tangent_basis(const Eigen::Vector3d& t);

// The Gauss-Newton information of the Sampson distances of index[0 .. count) at `pose`, in the
// fit's five parameters (w of R exp([w]x), then a, b of t + a u + b v, (u, v) = tangent_basis(t)):
// sum_i w_i J_i J_i^T, w_i the Huber weights (delta <= 0: all 1). *weighted_squares receives sum_i
// w_i r_i^2, pixels^2.
Eigen::Matrix<double, 5, 5> sampson_information(const Points2& x_a, const Points2& x_b,
                                                const int* index, int count,
                                                const Eigen::Matrix3d& K_inv, const Pose& pose,
                                                double huber_delta_px, double* weighted_squares);

// The pose's F in pixels (unscaled): K^-T [t]x R K^-1.
Eigen::Matrix3d pixel_fundamental(const Pose& pose, const Eigen::Matrix3d& K_inv);

}  // namespace internal
}  // namespace mvfilter

#endif  // MVFILTER_INTERNAL_SAMPSON_FIT_H_
