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

// The rotation's uncertainty as the motion-vector test sees it. The compensated point is
// x_a' = pi(K X) with X = R exp([w]x) K^-1 [x_a; 1] (w as in RefineResult::rotation_covariance),
// so to first order a rotation error w moves it by -J_pi [X]x R w, J_pi the projection's Jacobian
// at X. With C_B = R C R^T, the covariance in camera B's frame, the move's covariance in pixels is
//   V = A C_B A^T,  A = J_pi [X]x,
// and X = K^-1 [x_a'; 1] serves (A does not depend on where X lies on its ray). V adds to the
// offsets' variances as x_a''s own noise does (motion_vector.h): s^2 n^T V n to the
// perpendicular one's, g^T V g to the one along the line (n, g the unit normal and direction of
// the line through x_a' and the epipole).
struct RotationUncertainty {
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d covariance_b = Eigen::Matrix3d::Zero();  // C_B, radians^2
};
// V at the compensated point x_a', pixels^2.
Eigen::Matrix2d rotation_move_covariance(const RotationUncertainty& rotation,
                                         const Point2& x_a_rotated);

// motion_vector_test. With verdicts_only, for a caller that needs only the survivors (the
// refinement's input), kNoiseCalibrated fills verdicts, keep and the counts alone and leaves
// abs_cos_alpha and lambda_i empty (the other policies' lambda is made of every |cos alpha|, so
// they fill everything).
//
// With `rotation` (kNoiseCalibrated only), the uncertainty of the rotation that compensated the
// matches adds to each match's noise (see RotationUncertainty).
void motion_vector_core(const CompensationResult& compensated, const Points2& x_b,
                        const Eigen::Vector3d& epipole, const Mask& candidates,
                        const MotionVectorOptions& options, double sigma_px,
                        const std::vector<double>& noise_scales, bool verdicts_only,
                        MotionVectorResult* result, const RotationUncertainty* rotation = nullptr);

// with_covariance = false skips RefineResult's covariance (a fit whose pose is only compared).
RefineResult refine_pose_core(const Points2& x_a, const Points2& x_b, const Mask& use,
                              const Eigen::Matrix3d& K, const Pose& initial,
                              const RefineOptions& options, bool with_covariance = true);

}  // namespace internal
}  // namespace mvfilter

#endif  // MVFILTER_INTERNAL_STAGES_H_
