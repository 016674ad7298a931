// Synthetic video with known truth: a textured surface with relief, filmed by a moving pinhole
// camera, for the tests and benchmarks of the sequence front end.
#ifndef MVFILTER_TESTS_SUPPORT_VIDEO_H_
#define MVFILTER_TESTS_SUPPORT_VIDEO_H_

#include <Eigen/Core>
#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

#include "mvfilter/types.h"

namespace mvfilter {
namespace synthetic {

// The surface is Z = depth(u, v) in camera 0's frame over its image (u, v), 3.5-6.5 units deep
// (a rigid, curved organ-like relief), carrying a blurred random texture.
struct VideoOptions {
  int width = 640;
  int height = 480;
  std::uint64_t seed = 1;
};

class SyntheticVideo {
 public:
  explicit SyntheticVideo(const VideoOptions& options = {});
  // The frame seen by a camera at pose `camera_from_zero` (X_cam = R X_0 + t), 8-bit grey.
  cv::Mat render(const Pose& camera_from_zero) const;
  const Eigen::Matrix3d& K() const { return K_; }
  double depth(double u, double v) const;

 private:
  VideoOptions options_;
  Eigen::Matrix3d K_;
  cv::Mat texture_;  // camera 0's view of the surface, CV_32F
};

// The pose b_from_a between two camera poses given relative to camera 0, with |t| = 1 (t = 0
// when the camera did not move).
Pose relative_pose(const Pose& a_from_zero, const Pose& b_from_zero);

}  // namespace synthetic
}  // namespace mvfilter

#endif  // MVFILTER_TESTS_SUPPORT_VIDEO_H_
