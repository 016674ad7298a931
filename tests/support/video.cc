#include "video.h"

#include <Eigen/Dense>
#include <cmath>
#include <opencv2/imgproc.hpp>

namespace mvfilter {
namespace synthetic {

SyntheticVideo::SyntheticVideo(const VideoOptions& options) : options_(options) {
  const double f = 0.8 * options.width;
  K_ << f, 0, 0.5 * (options.width - 1), 0, f, 0.5 * (options.height - 1), 0, 0, 1;
  // Texture at two scales, so that ORB finds corners on every pyramid level; drawn larger than
  // the view so that a moving camera still sees texture at the borders.
  cv::RNG rng(options.seed);
  const int margin = options.width / 4;
  const cv::Size size(options.width + 2 * margin, options.height + 2 * margin);
  cv::Mat fine(size, CV_32F), coarse(size, CV_32F);
  rng.fill(fine, cv::RNG::UNIFORM, 0.0, 1.0);
  rng.fill(coarse, cv::RNG::UNIFORM, 0.0, 1.0);
  cv::GaussianBlur(fine, fine, cv::Size(0, 0), 1.5);
  cv::GaussianBlur(coarse, coarse, cv::Size(0, 0), 6.0);
  cv::normalize(fine, fine, 0, 1, cv::NORM_MINMAX);
  cv::normalize(coarse, coarse, 0, 1, cv::NORM_MINMAX);
  texture_ = 40.0f + 120.0f * fine + 90.0f * coarse;
}

double SyntheticVideo::depth(double u, double v) const {
  return 5.0 + 1.5 * std::sin(u / 97.0 + 0.3) * std::cos(v / 71.0 - 0.2);
}

cv::Mat SyntheticVideo::render(const Pose& camera_from_zero) const {
  // Inverse warp: for each pixel x of the camera, the camera-0 pixel u whose surface point
  // projects to x, found by a fixed-point iteration u <- u + (x - project(u)), which converges
  // for the small motions of video.
  const int w = options_.width, h = options_.height;
  const int margin = w / 4;
  const Eigen::Matrix3d K_inv = K_.inverse();
  cv::Mat map_x(h, w, CV_32F), map_y(h, w, CV_32F);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      Eigen::Vector2d u(x, y);
      for (int it = 0; it < 6; ++it) {
        const Eigen::Vector3d X = depth(u.x(), u.y()) * (K_inv * Eigen::Vector3d(u.x(), u.y(), 1));
        const Eigen::Vector3d p = K_ * (camera_from_zero.R * X + camera_from_zero.t);
        u += Eigen::Vector2d(x, y) - p.hnormalized();
      }
      map_x.at<float>(y, x) = static_cast<float>(u.x() + margin);
      map_y.at<float>(y, x) = static_cast<float>(u.y() + margin);
    }
  cv::Mat rendered, grey;
  cv::remap(texture_, rendered, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_REFLECT);
  rendered.convertTo(grey, CV_8U);
  return grey;
}

Pose relative_pose(const Pose& a_from_zero, const Pose& b_from_zero) {
  Pose b_from_a;
  b_from_a.R = b_from_zero.R * a_from_zero.R.transpose();
  b_from_a.t = b_from_zero.t - b_from_a.R * a_from_zero.t;
  const double n = b_from_a.t.norm();
  if (n > 0) b_from_a.t /= n;
  return b_from_a;
}

}  // namespace synthetic
}  // namespace mvfilter
