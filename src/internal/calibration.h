// Whether the given K fits the matches. The calibrated pipeline can only return an F of the form
// K^-T [t]x R K^-1; with a wrong K (a nominal focal length, a K made for another resolution) no
// such F fits the true geometry, and rigid matches fall off their epipolar lines. COLMAP's rule
// decides: K does not fit when the calibrated model holds fewer than a share
// (Options::calibrated_share) of the inliers of an F estimated without K (7 degrees of freedom
// instead of 5).
#ifndef MVFILTER_INTERNAL_CALIBRATION_H_
#define MVFILTER_INTERNAL_CALIBRATION_H_

#include <Eigen/Core>
#include <vector>

#include "mvfilter/epipolar.h"
#include "mvfilter/types.h"

namespace mvfilter {
namespace internal {

struct CalibrationCheck {
  bool k_fits = true;
  EpipolarResult uncalibrated;  // the F estimated without K, when it was estimated
};

// `calibrated` is the RANSAC result with K under `options`. The uncalibrated F is estimated (an
// eight-point RANSAC with the same options and seed) only when the calibrated model leaves a
// band of near misses (Sampson distances in [epsilon, kNearMissBand epsilon)) of at least
// kNearMissShare of its inliers, which rigid matches under a wrong K fill. Under a fitting K the
// band holds the noise's tail and a few outliers, and the check costs a pass over the distances.
// The RANSAC draws a few times the samples that would find an F with 1 / calibrated_share times
// the calibrated inliers, on all matches; when that is more than a few thousand (many
// mismatches), it draws on the matches near the calibrated model instead and counts the winner
// on all of them (calibration.cc). Every field of *check is overwritten; the per-match storage of
// check->uncalibrated is reused.
// With always_fit, the uncalibrated F is estimated whatever the band holds (for a focal-length
// estimate, Options::focal), with at least the samples that find the calibrated model's inliers.
void check_calibration(const Points2& x_a, const Points2& x_b, const EpipolarResult& calibrated,
                       const EpipolarOptions& options, const std::vector<double>& distances,
                       double calibrated_share, bool always_fit, CalibrationCheck* check);

// The rule on its own: K fits when the calibrated model holds at least calibrated_share of the
// uncalibrated F's inliers (or no uncalibrated F was found).
bool k_fits(int calibrated_inliers, const EpipolarResult& uncalibrated, double calibrated_share);

}  // namespace internal
}  // namespace mvfilter

#endif  // MVFILTER_INTERNAL_CALIBRATION_H_
