// The README's C++ snippet, compiled from README.md itself (extract_cpp.cmake) and run on two
// rendered frames with a known pose.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <opencv2/core.hpp>

#include "mvfilter/select.h"
#include "synthetic.h"
#include "video.h"

mvfilter::Selection readme_cpp_snippet(const cv::Mat& image_a, const cv::Mat& image_b,
                                       const Eigen::Matrix3d& K);

namespace mvfilter {
namespace {

constexpr double kMaxRotationErrorDeg = 0.15;
constexpr double kMinKeptShare = 0.9;  // a rigid scene

TEST(Readme, TheCppSnippetRunsAsShown) {
  const synthetic::SyntheticVideo video;
  Pose a, b;
  b.R = Eigen::AngleAxisd(0.5 * M_PI / 180.0, Eigen::Vector3d::UnitX()).toRotationMatrix();
  b.t = b.R * Eigen::Vector3d(-0.1, 0.0, 0.0);
  const Selection s = readme_cpp_snippet(video.render(a), video.render(b), video.K());
  ASSERT_EQ(s.status, Status::kOk);
  EXPECT_GE(s.counts.kept, kMinKeptShare * s.counts.matches);
  EXPECT_LT(synthetic::rotation_error_deg(s.R, synthetic::relative_pose(a, b).R),
            kMaxRotationErrorDeg);
}

}  // namespace
}  // namespace mvfilter
