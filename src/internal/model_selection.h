// Model selection between the epipolar model and a homography (the paper has none): a pure
// rotation has no epipole, and a near-planar scene leaves E with a twin that explains the
// matches as well (HZ Sec. 13.4). Both are decided on the epipolar inliers of the RANSAC F.
#ifndef MVFILTER_INTERNAL_MODEL_SELECTION_H_
#define MVFILTER_INTERNAL_MODEL_SELECTION_H_

#include <Eigen/Core>

#include "mvfilter/epipolar.h"
#include "mvfilter/select.h"
#include "mvfilter/types.h"

namespace mvfilter {
namespace internal {

// A transfer error |x_b - H x_a| is a 2D residual with noise from both images (variance 2 sigma^2
// per coordinate); the Sampson distance is a 1D one with variance sigma^2. The same 95 % acceptance
// under Gaussian noise needs a transfer threshold sqrt(2 chi2_2(0.95) / chi2_1(0.95)) =
// sqrt(2 * 5.991 / 3.841) = 1.766 times epsilon; with epsilon itself, a pure rotation at 0.5 px
// noise would pass only 89 % of its matches.
constexpr double kTransferPerSampson = 1.766;

enum class Scene {
  kGeneral,       // the epipolar model stands
  kNearPlanar,    // a homography holds planar_share of the epipolar inliers
  kPureRotation,  // K R K^-1 transfers pure_rotation_share of them
};

struct ModelSelection {
  Scene scene = Scene::kGeneral;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();  // kPureRotation: R of H = K R K^-1
  // kNearPlanar: the pose, among E's and the homography's decompositions, whose refined pose has
  // the most epipolar inliers in front of both cameras.
  Pose seed;
};

// Fits a homography to the epipolar inliers and decides the scene; `from_e` is the pose that
// stage 3 recovered from the RANSAC F.
ModelSelection select_model(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& K,
                            const EpipolarResult& epipolar, const Pose& from_e,
                            const Options& options);

// The homography-consistency test of a pure rotation: x_b within kTransferPerSampson epsilon of
// K R K^-1 x_a.
Mask rotation_inliers(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& K,
                      const Eigen::Matrix3d& R, double epsilon_px);

}  // namespace internal
}  // namespace mvfilter

#endif  // MVFILTER_INTERNAL_MODEL_SELECTION_H_
