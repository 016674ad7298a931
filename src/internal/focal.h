// A focal length from the matches: the profile likelihood of one shared focal length.
//
// The calibrated model is F(s, R, t) = K_s^-T [t]x R K_s^-1, where K_s is the given K with both
// focal lengths scaled by s = f / f_given (principal point, skew and aspect stay). With sigma the
// pair's noise and d_i the Sampson distance of match i, the negative log-likelihood of s is
//
//   L(s) = min_{R, t}  sum_i min(d_i^2, tau^2) / (2 sigma^2)  +  (ln s)^2 / (2 sigma_p^2),
//
// a truncated quadratic over all matches (MSAC: a match farther than tau costs the same wherever
// it is) plus a Gaussian prior on ln s around the given focal length (FocalOptions::prior_sd =
// sigma_p). The inner minimum is a Huber Sampson fit of R, t to the inliers of the F fitted
// without K, the better of two: started from the decomposition of K_s^T F K_s, and from the pose
// of the neighbouring point of the profile (at s = 1, from K's own model). The outer one is a grid
// over ln s in [-ln search_factor, ln search_factor], walked outwards from s = 1, then
// golden-section search in the best grid point's cell.
//
// What the profile says (FocalEstimate):
//  * the estimate s* = argmin L, and its sd: half the one-sd interval, where L stays within 1/2
//    of L(s*);
//  * observable: that interval ends inside the search range, and the data part of L rises by
//    more than 1.92 (a 95 % likelihood-ratio bound) somewhere in it. A translation without
//    rotation, optical axes that meet, a shallow scene or few matches leave L flat;
//  * evidence = L(1) - L(s*) against the given focal length: twice it is a likelihood-ratio
//    statistic, about chi-square with one degree of freedom when the given one is true;
//  * least_quadrant_evidence: the data part of the evidence in each quadrant of image A, at its
//    least. A wrong focal length moves every epipolar line, so the right one gains everywhere;
//  * explained_share = evidence / (L_data(1) - L_data(F)), with the F fitted without K in the
//    same units: the share of F's gain over K's model that the focal length accounts for. It is
//    about 1 when the focal length is all that K has wrong, and well below when deforming or
//    scattered motion gives F its gain.
#ifndef MVFILTER_INTERNAL_FOCAL_H_
#define MVFILTER_INTERNAL_FOCAL_H_

#include <Eigen/Core>

#include "mvfilter/epipolar.h"
#include "mvfilter/select.h"
#include "mvfilter/types.h"

namespace mvfilter {
namespace internal {

// The given K with both focal lengths scaled by `scale`.
Eigen::Matrix3d scale_focal(const Eigen::Matrix3d& K, double scale);

// The profile of L over the focal length. `uncalibrated` is an F fitted without K, with its
// inlier mask; sigma_px the pair's noise and truncation_px tau; given_pose (may be null) the
// calibrated model's pose under K, a start for the fit at the given focal length. Fills every
// field of the result but `used`; *pose is the pose at the estimate (unchanged when nothing was
// estimated).
FocalEstimate estimate_focal(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& K,
                             const EpipolarResult& uncalibrated, double sigma_px,
                             double truncation_px, const FocalOptions& options,
                             const EssentialOptions& essential, const Pose* given_pose, Pose* pose);

}  // namespace internal
}  // namespace mvfilter

#endif  // MVFILTER_INTERNAL_FOCAL_H_
