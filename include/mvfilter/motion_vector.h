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
#ifndef MVFILTER_MOTION_VECTOR_H_
#define MVFILTER_MOTION_VECTOR_H_

#include <Eigen/Core>
#include <string>
#include <vector>

#include "mvfilter/rotation_compensation.h"
#include "mvfilter/types.h"

namespace mvfilter {

enum class LambdaPolicy {
  kFixed,       // lambda = MotionVectorOptions::lambda
  kPairMean,    // lambda = mean |cos alpha| over this pair's determined epipolar inliers
  kCalibrated,  // lambda = MotionVectorOptions::calibrated_lambda, from calibrate_lambda()
};

const char* to_string(LambdaPolicy policy);

struct MotionVectorOptions {
  LambdaPolicy lambda_policy = LambdaPolicy::kPairMean;
  double lambda = 0.95;                  // threshold on |cos alpha| for kFixed, in [0, 1]
  double calibrated_lambda = -1.0;       // for kCalibrated, in [0, 1]; -1 = not calibrated
  double min_motion_px = 0.5;            // |MV| below this is undetermined, pixels (>= 0)
  double min_epipole_distance_px = 1.0;  // x_b this close to a finite e is undetermined, pixels
  bool keep_undetermined = true;         // keep the matches that cannot be tested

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
  double lambda = 0.0;                // the threshold that was applied
  int num_tested = 0;                 // candidates
  int num_kept = 0;
  int num_rejected = 0;
  int num_undetermined = 0;
};

// Stage 5 on its own, over the matches with candidates[i] = 1 (an empty mask means all).
// Throws InvalidInput on a contract violation.
MotionVectorResult motion_vector_test(const CompensationResult& compensated, const Points2& x_b,
                                      const Eigen::Vector3d& epipole, const Mask& candidates,
                                      const MotionVectorOptions& options = {});

}  // namespace mvfilter

#endif  // MVFILTER_MOTION_VECTOR_H_
