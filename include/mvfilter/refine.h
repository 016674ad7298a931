// Stage 6: Huber-robust refinement of the relative pose (paper Eq. 5), three methods.
//
// kSampson (default): the pose alone, five degrees of freedom (R, and t on the unit sphere),
// minimising sum_j rho(r_j^2) over the Sampson distances r_j of the survivors to
// F = K^-T [t]x R K^-1, by Levenberg-Marquardt with an analytic Jacobian. The Sampson distance is
// the first-order approximation of the two-view reprojection error with both images' points
// adjusted (HZ Sec. 11.4.3), so this is the maximum-likelihood pose under Gaussian keypoint noise
// to first order, without a 3D point per match: a 5x5 solve per iteration and about a hundred
// flops per match. On the synthetic scenes it matches the bundle adjustment's rotation error (see
// docs/default-mode.md) at a small fraction of its cost.
//
// kTwoViewBundle: the gold standard (HZ Sec. 11.4.1) in Ceres. Camera A is fixed at the origin,
// each match has a 3D point in camera A's frame, initialised by midpoint triangulation and
// parametrised by inverse depth, X_j = (u_j, v_j, 1) / rho_j, and the cost is
//   sum_j rho(|x_a,j - pi(K X_j)|^2) + rho(|x_b,j - pi(K (R X_j + t))|^2),
// minimised with the points eliminated by the Schur complement.
//
// kPoseOnly: the paper's Eq. 5. Points stay at their triangulation and only the pose moves. Those
// points were triangulated with the very pose being refined, so they already agree with it and
// the pose hardly moves; noise in image A is never accounted for. It is kept for paper mode.
//
// Huber's rho(s) = s for s <= delta^2 and 2 delta sqrt(s) - delta^2 otherwise (delta in pixels).
// All three solve twice: matches whose error still exceeds rejection_px after the first solve
// (Sampson distance, or reprojection error in either image) are dropped, as ORB-SLAM does.
#ifndef MVFILTER_REFINE_H_
#define MVFILTER_REFINE_H_

#include <Eigen/Core>
#include <string>

#include "mvfilter/essential.h"
#include "mvfilter/types.h"

namespace mvfilter {

enum class RefineMethod {
  kSampson,        // pose by Huber-robust Sampson distances (default; see above for why)
  kTwoViewBundle,  // pose and points by reprojection error (Ceres)
  kPoseOnly,       // the paper's Eq. 5: points fixed at their triangulation, only the pose moves
};

struct RefineOptions {
  bool enabled = true;                           // run the refinement stage at all
  RefineMethod method = RefineMethod::kSampson;  // the cost and what moves
  double huber_delta_px = 1.0;  // Huber scale delta, pixels: beyond it residuals count linearly
  int max_iterations = 10;      // Levenberg-Marquardt iterations per round
  double function_tolerance = 1e-6;  // relative cost decrease that stops the solver
  int max_points = 1000;             // matches used, evenly strided over the survivors; 0 = all
  // After a first solve, points that reproject worse than this in either image are dropped and
  // the problem is solved again (ORB-SLAM's two-round scheme), pixels; 0 = one round only.
  double rejection_px = 3.0;

  bool validate(std::string* why) const;
};

struct RefineResult {
  bool success = false;  // the solver returned a usable solution no worse than the start
  Pose b_from_a;         // refined pose (the initial one when !success)
  // Cost 1/2 sum rho(|r|^2), pixels^2, over the final point set: at the initial pose with the
  // triangulated points, and at the solution.
  double initial_cost = 0;
  double final_cost = 0;
  int iterations = 0;    // Levenberg-Marquardt iterations, both rounds
  int num_points = 0;    // matches in the final problem
  int num_rejected = 0;  // matches dropped after the first round

  // How well the matches determine the pose (kSampson, after a successful solve; false
  // otherwise). First order, under independent keypoint noise of one sigma: the covariance of the
  // five parameters is s^2 (J^T W J)^-1 at the solution, over the final point set (J the Sampson
  // distances' Jacobian, W their Huber weights, s^2 = sum w r^2 / (n - 5)); with more survivors
  // than max_points, that of the strided subset the fit used. Each block below is a
  // marginal: what the other part of the pose can trade for it is in it. In a small baseline the
  // translation's direction is what the matches leave open; the rotation shows in every point's
  // motion. It is a bound from the noise alone: deformation, a wrong K or lens distortion add
  // errors that it does not hold.
  bool has_covariance = false;
  // Of w in R_true = R exp([w]x) (w in camera A's frame), radians^2.
  Eigen::Matrix3d rotation_covariance = Eigen::Matrix3d::Zero();
  // Of the unit translation direction, in its tangent plane (rank 2, t^T C t = 0), radians^2.
  Eigen::Matrix3d translation_covariance = Eigen::Matrix3d::Zero();
  double rotation_sd_deg = 0;     // sqrt of rotation_covariance's largest eigenvalue, degrees
  double translation_sd_deg = 0;  // the same for translation_covariance
};

// Stage 6 on its own, over the matches with use[i] = 1 that triangulate in front of both
// cameras. Throws InvalidInput on a contract violation.
RefineResult refine_pose(const Points2& x_a, const Points2& x_b, const Mask& use,
                         const Eigen::Matrix3d& K, const Pose& initial,
                         const RefineOptions& options = {});

}  // namespace mvfilter

#endif  // MVFILTER_REFINE_H_
