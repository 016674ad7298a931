// Stage 6: Huber-robust refinement of the relative pose by reprojection error (paper Eq. 5).
//
// Two-view bundle adjustment: camera A is fixed at the origin, camera B's pose b_from_a has five
// degrees of freedom (a unit quaternion for R and t on the unit sphere, so the translation scale
// stays fixed), and each surviving match has a 3D point X_j in camera A's frame, initialised by
// midpoint triangulation and parametrised by inverse depth, X_j = (u_j, v_j, 1) / rho_j, so that
// distant points stay well conditioned. The cost is
//   sum_j rho(|x_a,j - pi(K X_j)|^2) + rho(|x_b,j - pi(K (R X_j + t))|^2),
// with Huber's rho(s) = s for s <= delta^2 and 2 delta sqrt(s) - delta^2 otherwise (delta in
// pixels), minimised by Levenberg-Marquardt with the points eliminated by the Schur complement.
// Points that still reproject worse than rejection_px after the first solve are dropped and the
// problem is solved once more.
// Points that still reproject worse than rejection_px after the first solve are dropped and the
// problem is solved once more.
//
// Why not the paper's pose-only form: Eq. 5 reprojects points X_j that were triangulated with the
// very pose being refined, so those points already agree with it and the pose hardly moves;
// measurement noise in image A is never accounted for. Adjusting the points too is the maximum
// likelihood estimate under Gaussian keypoint noise (the "gold standard", HZ Sec. 11.4.1), and the
// Schur complement keeps it a 5x5 solve per iteration.
#ifndef MVFILTER_REFINE_H_
#define MVFILTER_REFINE_H_

#include <Eigen/Core>
#include <string>

#include "mvfilter/essential.h"
#include "mvfilter/types.h"

namespace mvfilter {

enum class RefineMethod {
  kTwoViewBundle,  // pose and points (default; see above for why)
  kPoseOnly,       // the paper's Eq. 5: points fixed at their triangulation, only the pose moves
};

struct RefineOptions {
  bool enabled = true;                                 // run the refinement stage at all
  RefineMethod method = RefineMethod::kTwoViewBundle;  // what moves: pose and points, or pose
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
};

// Stage 6 on its own, over the matches with use[i] = 1 that triangulate in front of both
// cameras. Throws InvalidInput on a contract violation.
RefineResult refine_pose(const Points2& x_a, const Points2& x_b, const Mask& use,
                         const Eigen::Matrix3d& K, const Pose& initial,
                         const RefineOptions& options = {});

}  // namespace mvfilter

#endif  // MVFILTER_REFINE_H_
