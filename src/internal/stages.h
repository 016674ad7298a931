// The stages' bodies without their contract checks. Each public stage function checks its input
// (sizes, finiteness, K, options; internal/checks.h) and then runs its core; select() checks the
// pair once and runs the cores, so that one call does not scan the same matches for finiteness
// once per stage. A core's input must satisfy the contract of its public function.
#ifndef MVFILTER_INTERNAL_STAGES_H_
#define MVFILTER_INTERNAL_STAGES_H_

#include <Eigen/Core>
#include <vector>

#include "mvfilter/epipolar.h"
#include "mvfilter/essential.h"
#include "mvfilter/homography.h"
#include "mvfilter/motion_vector.h"
#include "mvfilter/refine.h"
#include "mvfilter/rotation_compensation.h"
#include "mvfilter/types.h"

namespace mvfilter {
namespace internal {

// The cores that write into a result overwrite every field of it and reuse its per-match
// storage, so that a caller that keeps the result from call to call (select()'s per-thread
// workspace) does not allocate it again.

// Resets *result to a default-constructed one (no per-match values), keeping the storage of its
// per-match vectors.
void clear_keeping_storage(EpipolarResult* result);

// estimate_epipolar; K may be null (the eight-point path). initial_F, when given, is a model that
// RANSAC scores before drawing samples (pixels, x_b^T F x_a = 0).
void estimate_epipolar_core(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d* K,
                            const EpipolarOptions& options, const std::vector<double>& distances,
                            const Eigen::Matrix3d* initial_F, EpipolarResult* result);
EpipolarResult estimate_epipolar_core(const Points2& x_a, const Points2& x_b,
                                      const Eigen::Matrix3d* K, const EpipolarOptions& options,
                                      const std::vector<double>& distances,
                                      const Eigen::Matrix3d* initial_F = nullptr);

// Scores result->F on every match: its Sampson distances, and the inliers below epsilon_px.
void score_epipolar(const Points2& x_a, const Points2& x_b, double epsilon_px,
                    EpipolarResult* result);

EssentialResult recover_pose_core(const Eigen::Matrix3d& F, const Eigen::Matrix3d& K,
                                  const Points2& x_a, const Points2& x_b, const Mask& inliers,
                                  const EssentialOptions& options);

HomographyResult estimate_homography_core(const Points2& x_a, const Points2& x_b,
                                          const Eigen::Matrix3d& K, double max_error_px,
                                          const RansacOptions& options);

// compensate_rotation; R is still checked (a cheap 3x3 test that guards against a bad pose).
void compensate_rotation_core(const Points2& x_a, const Eigen::Matrix3d& K,
                              const Eigen::Matrix3d& R, CompensationResult* result);

// motion_vector_test. With verdicts_only, for a caller that needs only the survivors (the
// refinement's input), kNoiseCalibrated fills verdicts, keep and the counts alone and leaves
// abs_cos_alpha and lambda_i empty (the other policies' lambda is made of every |cos alpha|, so
// they fill everything).
void motion_vector_core(const CompensationResult& compensated, const Points2& x_b,
                        const Eigen::Vector3d& epipole, const Mask& candidates,
                        const MotionVectorOptions& options, double sigma_px,
                        const std::vector<double>& noise_scales, bool verdicts_only,
                        MotionVectorResult* result);

// with_covariance = false skips RefineResult's covariance (a fit whose pose is only compared).
RefineResult refine_pose_core(const Points2& x_a, const Points2& x_b, const Mask& use,
                              const Eigen::Matrix3d& K, const Pose& initial,
                              const RefineOptions& options, bool with_covariance = true);

}  // namespace internal
}  // namespace mvfilter

#endif  // MVFILTER_INTERNAL_STAGES_H_
