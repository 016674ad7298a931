// The stages' bodies without their contract checks. Each public stage function checks its input
// (sizes, finiteness, K, options; internal/checks.h) and then runs its core; select() checks the
// pair once and runs the cores, so that a call does not scan the same matches for finiteness
// seven more times (about 1 % of a call at 2000 matches). A core's input must satisfy the
// contract of its public function.
#ifndef MVFILTER_INTERNAL_STAGES_H_
#define MVFILTER_INTERNAL_STAGES_H_

#include <Eigen/Core>
#include <vector>

#include "mvfilter/essential.h"
#include "mvfilter/fundamental.h"
#include "mvfilter/homography.h"
#include "mvfilter/motion_vector.h"
#include "mvfilter/refine.h"
#include "mvfilter/rotation_compensation.h"
#include "mvfilter/types.h"

namespace mvfilter {
namespace internal {

// estimate_fundamental; K may be null (the eight-point path).
EpipolarResult estimate_fundamental_core(const Points2& x_a, const Points2& x_b,
                                         const Eigen::Matrix3d* K, const EpipolarOptions& options,
                                         const std::vector<double>& distances);

// recover_pose. With winner_only, the rotation that leads on the first kWinnerDecidePoints
// inliers is counted on the rest alone when the other cannot catch up: the winner, num_in_front
// and in_front are those of the full vote, but the losing rotation's two votes may count only
// those first inliers.
constexpr std::size_t kWinnerDecidePoints = 256;
EssentialResult recover_pose_core(const Eigen::Matrix3d& F, const Eigen::Matrix3d& K,
                                  const Points2& x_a, const Points2& x_b, const Mask& inliers,
                                  const EssentialOptions& options, bool winner_only = false);

HomographyResult estimate_homography_core(const Points2& x_a, const Points2& x_b,
                                          const Eigen::Matrix3d& K, double max_error_px,
                                          const RansacOptions& options);

// compensate_rotation; R is still checked (a cheap 3x3 test that guards against a bad pose).
CompensationResult compensate_rotation_core(const Points2& x_a, const Eigen::Matrix3d& K,
                                            const Eigen::Matrix3d& R);

// motion_vector_test. With verdicts_only under LambdaPolicy::kNoiseCalibrated, only verdicts,
// keep and the counts are filled (abs_cos_alpha and lambda_i are left empty, lambda 0), for a
// caller that only needs the survivors; the other policies need every |cos alpha| for lambda
// and fill all outputs.
MotionVectorResult motion_vector_core(const CompensationResult& compensated, const Points2& x_b,
                                      const Eigen::Vector3d& epipole, const Mask& candidates,
                                      const MotionVectorOptions& options, double sigma_px,
                                      const std::vector<double>& noise_scales, bool verdicts_only);

RefineResult refine_pose_core(const Points2& x_a, const Points2& x_b, const Mask& use,
                              const Eigen::Matrix3d& K, const Pose& initial,
                              const RefineOptions& options);

}  // namespace internal
}  // namespace mvfilter

#endif  // MVFILTER_INTERNAL_STAGES_H_
