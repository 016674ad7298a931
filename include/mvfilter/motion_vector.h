// Stage 5: the motion-vector test, paper Eq. 3.
//
// After rotation compensation (stage 4) a rigid point moves along the line through the epipole
// e = K t. With the motion vector MV = x_b - x_a' and l = x_b x e the line through x_b and e
// (homogeneous; its direction is d = (l_2, -l_1)):
//   |cos alpha| = |MV . d| / (|MV| |d|),
// and a match is an outlier when |cos alpha| < lambda. The line form stays defined when e is at
// infinity (t_z = 0, sideways motion), where the Euclidean vector x_b - e of the paper is not.
//
// A match has no direction to test when |MV| < min_motion_px, or when x_b lies within
// min_epipole_distance_px of a finite epipole (|l_12| < |e_z| * min_epipole_distance_px). It is
// kUndetermined, and keep_undetermined decides whether it is kept.
//
// The noise-calibrated test (LambdaPolicy::kNoiseCalibrated, the default mode). The angle of a
// short MV is noise, so a fixed lambda flags rigid matches. With keypoint noise sigma per
// coordinate in both images, the rigid direction is g = e_xy - e_z x_a' (MV = g / z_b for a point
// at depth z_b > 0 in B), and the perpendicular offset of x_b from the line (x_a', e),
//   perp = |MV x g| / |g| = |MV| sin(alpha'),
// is Gaussian with standard deviation sigma_perp = sigma sqrt(1 + s^2), s = |x_b - e| / |x_a' - e|
// (s = 1 when e is at infinity). A match is an outlier when perp > k sigma_perp, i.e. when
// |cos alpha'| < lambda_i = sqrt(1 - (k sigma_perp / |MV|)^2): the angle only decides once |MV|
// exceeds k sigma_perp. For Gaussian noise the false-positive rate of this test is
// 2 (1 - Phi(k)): 4.6 % at k = 2, 0.27 % at k = 3, 0.006 % at k = 4.
// Signed direction: a rigid point in front of both cameras moves along +g (away from the epipole
// for forward motion, towards it for backward motion). MV . g / |g| < -k sqrt(2) sigma means
// negative depth, so the match is an outlier too; |cos alpha| throws this sign away.
// The pose's uncertainty: the rotation that compensates x_a is an estimate, and its error moves
// x_a' by f times the angle, the same for neighbouring matches. Under select(), with
// rotation_uncertainty, the refined rotation's covariance C (RefineResult) adds the covariance V
// of that move to x_a''s noise: s^2 n^T V n to sigma_perp^2 and g^T V g to the 2 sigma^2 of the
// signed test (n, g the unit normal and direction of the line). A pair whose rotation the matches
// pin down (a wide baseline, many matches) has a V far below the keypoint noise; in a weakly
// determined one (a camera that pans, a nominal K) the test no longer rejects the background for
// the rotation's error (docs/video.md, "The rotation's uncertainty").
#ifndef MVFILTER_MOTION_VECTOR_H_
#define MVFILTER_MOTION_VECTOR_H_

#include <Eigen/Core>
#include <string>
#include <vector>

#include "mvfilter/rotation_compensation.h"
#include "mvfilter/types.h"

namespace mvfilter {

enum class LambdaPolicy {
  kFixed,            // lambda = MotionVectorOptions::lambda
  kPairMean,         // lambda = mean |cos alpha| over this pair's determined epipolar inliers
  kCalibrated,       // lambda = MotionVectorOptions::calibrated_lambda, from calibrate_lambda()
  kNoiseCalibrated,  // per-match lambda_i from the pair's noise sigma and |MV| (see above)
};

const char* to_string(LambdaPolicy policy);

struct MotionVectorOptions {
  LambdaPolicy lambda_policy = LambdaPolicy::kNoiseCalibrated;
  double lambda = 0.95;                  // threshold on |cos alpha| for kFixed, in [0, 1]
  double calibrated_lambda = -1.0;       // for kCalibrated, in [0, 1]; -1 = not calibrated
  double min_motion_px = 0.5;            // |MV| below this is undetermined, pixels (>= 0)
  double min_epipole_distance_px = 1.0;  // x_b this close to a finite e is undetermined, pixels
  bool keep_undetermined = true;         // keep the matches that cannot be tested
  double noise_k = 3.0;                  // kNoiseCalibrated: offsets beyond k sigma are outliers
  double noise_floor_px = 0.1;           // kNoiseCalibrated: sigma never below this, pixels
  bool signed_direction = true;          // kNoiseCalibrated: also reject backward motion vectors
  // kNoiseCalibrated in select(): the uncertainty of the refined rotation
  // (RefineResult::rotation_covariance), which moves every compensated point, adds to each match's
  // noise (see the header). Off for a pair, on for video (video_select_options()).
  // motion_vector_test() on its own has no pose covariance.
  bool rotation_uncertainty = false;

  bool validate(std::string* why) const;
};

// |cos alpha| of one match (Eq. 3). Returns false, leaving *abs_cos untouched, when the match has
// no direction to test. `e` is the homogeneous epipole K t.
bool abs_cos_alpha(const Point2& x_a_rotated, const Point2& x_b, const Eigen::Vector3d& e,
                   double min_motion_px, double min_epipole_distance_px, double* abs_cos);

struct MotionVectorResult {
  std::vector<double> abs_cos_alpha;  // per match; NaN where not tested or undetermined
  std::vector<Verdict> verdicts;      // kEpipolarOutlier where not a candidate
  Mask keep;                          // 1 = kept by this stage
  std::vector<double> lambda_i;       // per match: the |cos| threshold applied; NaN if untested
  double lambda = 0.0;                // the threshold applied (kNoiseCalibrated: median lambda_i)
  double sigma_px = 0.0;              // the noise sigma used by kNoiseCalibrated
  int num_tested = 0;                 // candidates
  int num_kept = 0;
  int num_rejected = 0;
  int num_undetermined = 0;
  int num_backward = 0;  // rejected for a motion vector pointing the wrong way along the line
};

// Robust keypoint noise sigma per coordinate, pixels, from Sampson distances (whose standard
// deviation is sigma for rigid matches): 1.4826 * median(d) over the matches with d < window_px,
// never below floor_px. Returns floor_px when no distance is in the window.
// With noise_scales (one per distance, > 0; empty = all 1), match i's noise is sigma * s_i
// (keypoints found at a coarser pyramid level, see orb_noise_scales() in matching.h): the median
// and the window then apply to d_i / s_i, and the result is the sigma of a scale-1 keypoint.
double estimate_noise_sigma(const std::vector<double>& sampson_px, double window_px,
                            double floor_px, const std::vector<double>& noise_scales = {});

// Stage 5 on its own, over the matches with candidates[i] = 1 (an empty mask means all).
// sigma_px is the keypoint noise for LambdaPolicy::kNoiseCalibrated (ignored otherwise);
// noise_scales (empty, or one value > 0 per match) makes it sigma_px * s_i for match i.
// Throws InvalidInput on a contract violation.
MotionVectorResult motion_vector_test(const CompensationResult& compensated, const Points2& x_b,
                                      const Eigen::Vector3d& epipole, const Mask& candidates,
                                      const MotionVectorOptions& options = {},
                                      double sigma_px = 0.0,
                                      const std::vector<double>& noise_scales = {});

}  // namespace mvfilter

#endif  // MVFILTER_MOTION_VECTOR_H_
