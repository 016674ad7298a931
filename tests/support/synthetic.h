// Synthetic two-view scenes with known truth, shared by the tests, the demo and the benchmarks.
#ifndef MVFILTER_EXAMPLES_COMMON_SYNTHETIC_H_
#define MVFILTER_EXAMPLES_COMMON_SYNTHETIC_H_

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "mvfilter/essential.h"
#include "mvfilter/types.h"

namespace mvfilter {
namespace synthetic {

struct SceneOptions {
  int num_points = 500;          // matches, outliers included
  double noise_px = 0.0;         // Gaussian keypoint noise per coordinate, both images, pixels
  double outlier_ratio = 0.0;    // fraction of matches replaced by random points in image B
  double min_outlier_px = 5.0;   // an outlier lies at least this far from its true epipolar line
  double nonrigid_ratio = 0.0;   // fraction of matches moved by a small non-rigid displacement
  double nonrigid_min_px = 1.0;  // size of that displacement in image B, pixels
  double nonrigid_max_px = 4.0;
  Eigen::Vector3d rotation = Eigen::Vector3d(0.02, -0.03, 0.01);  // axis-angle, radians
  Eigen::Vector3d translation = Eigen::Vector3d(0.3, 0.05, 0.1);  // b_from_a, depth units
  double min_depth = 3.0;                                         // scene depth range in camera A
  double max_depth = 8.0;
  int width = 640;
  int height = 480;
  double focal_scale = 1.0;  // the camera: default_K() with both focal lengths scaled by this
  std::uint64_t seed = 1;
};

struct Scene {
  Eigen::Matrix3d K;
  Pose b_from_a;                     // truth, |t| = 1
  Eigen::Matrix3d F;                 // truth, unit norm
  Points2 x_a, x_b;                  // observed (noisy) matches
  Points2 x_b_true;                  // noise-free projection of the rigid point in B
  std::vector<Eigen::Vector3d> X_a;  // 3D points in camera A's frame
  Mask is_outlier;                   // 1 = a mismatch or a non-rigid match
  std::vector<int> kind;             // kRigid, kMismatch or kNonRigid per match
};

enum Kind { kRigid = 0, kMismatch = 1, kNonRigid = 2 };

Eigen::Matrix3d default_K();
// K with both focal lengths scaled by `factor` (a wrong calibration, or a second camera).
Eigen::Matrix3d focal_scaled(Eigen::Matrix3d K, double factor);
Eigen::Matrix3d rotation_from_axis_angle(const Eigen::Vector3d& axis_angle);
Scene make_scene(const SceneOptions& options);

// Angle between two rotations, degrees; angle between two directions, degrees.
double rotation_error_deg(const Eigen::Matrix3d& R1, const Eigen::Matrix3d& R2);
double direction_error_deg(const Eigen::Vector3d& t1, const Eigen::Vector3d& t2);

}  // namespace synthetic
}  // namespace mvfilter

#endif  // MVFILTER_EXAMPLES_COMMON_SYNTHETIC_H_
