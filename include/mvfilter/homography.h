// Degenerate motion: the homography model x_b ~ H x_a, for pure rotation (H = K R K^-1, no
// epipole) and for near-planar scenes, where the essential matrix has a twin that explains the
// matches as well (HZ Sec. 13.4, result on the planar two-fold ambiguity).
//
// H comes from RANSAC over the normalised four-point DLT (HZ Alg. 4.2) with the one-sided
// transfer error |x_b - H x_a| in pixels, refit on all inliers by least squares.
#ifndef MVFILTER_HOMOGRAPHY_H_
#define MVFILTER_HOMOGRAPHY_H_

#include <Eigen/Core>
#include <vector>

#include "mvfilter/ransac.h"
#include "mvfilter/types.h"

namespace mvfilter {

struct HomographyResult {
  Status status = Status::kEstimationFailed;
  Eigen::Matrix3d H = Eigen::Matrix3d::Identity();  // x_b ~ H x_a, unit Frobenius norm
  Mask inlier_mask;                                 // transfer error < threshold
  int num_inliers = 0;
  RansacStats ransac;
  // Pure rotation: the rotation R closest to K^-1 H K, and how many of H's inliers
  // H_R = K R K^-1 still transfers within the threshold.
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  int rotation_inliers = 0;
};

// RANSAC homography with transfer threshold max_error_px, and its closest pure rotation.
// Throws InvalidInput on a contract violation.
HomographyResult estimate_homography(const Points2& x_a, const Points2& x_b,
                                     const Eigen::Matrix3d& K, double max_error_px,
                                     const RansacOptions& options = {});

// The physical (R, t) decompositions of a calibrated homography K^-1 H K = R + t n^T (up to 4,
// each R a rotation, |t| = 1), for seeding the pose when a near-planar scene makes E ambiguous.
// A near-singular H may give none.
std::vector<Pose> decompose_homography(const Eigen::Matrix3d& H, const Eigen::Matrix3d& K);

}  // namespace mvfilter

#endif  // MVFILTER_HOMOGRAPHY_H_
