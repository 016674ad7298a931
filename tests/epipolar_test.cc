#include "mvfilter/epipolar.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>

#include "synthetic.h"

namespace mvfilter {
namespace {

using synthetic::make_scene;
using synthetic::SceneOptions;

// Outliers lie >= 5 px from their true epipolar line, but F is estimated from noisy points and
// its error grows away from the data, so a few per cent may still fall within epsilon.
constexpr double kMinOutlierRecall = 0.98;

TEST(SampsonDistance, EqualsTheOffsetFromTheEpipolarLineForPureSidewaysMotion) {
  // Pure x translation with K = I-like: epipolar lines are horizontal, so the Sampson distance of
  // a match displaced by dy in B is dy / sqrt(2) (the error is shared between both images).
  Eigen::Matrix3d F;
  F << 0, 0, 0, 0, 0, -1, 0, 1, 0;  // [t]x with t = (1, 0, 0)
  const Point2 a(100, 50), b(180, 53);
  EXPECT_NEAR(sampson_distance(F, a, b), 3.0 / std::sqrt(2.0), 1e-12);
}

TEST(EstimateEpipolar, SeparatesInliersFromOutliers) {
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    SceneOptions o;
    o.noise_px = 0.5;
    o.outlier_ratio = 0.3;
    o.seed = seed;
    const auto scene = make_scene(o);
    EpipolarOptions eo;
    eo.ransac.seed = seed;
    const EpipolarResult r = estimate_epipolar(scene.x_a, scene.x_b, eo);
    ASSERT_EQ(r.status, Status::kOk);
    int flagged_outliers = 0, kept_inliers = 0, inliers = 0;
    for (std::size_t i = 0; i < scene.x_a.size(); ++i) {
      if (scene.is_outlier[i]) {
        flagged_outliers += r.inlier_mask[i] == 0;
      } else {
        ++inliers;
        kept_inliers += r.inlier_mask[i];
      }
    }
    EXPECT_GE(flagged_outliers, kMinOutlierRecall * 150) << "seed " << seed;
    // 1.5 px on a Sampson distance of 0.5 px noise keeps about 98 % of the inliers.
    EXPECT_GT(kept_inliers, 0.95 * inliers) << "seed " << seed;
    EXPECT_EQ(r.num_inliers, kept_inliers + 150 - flagged_outliers);
    EXPECT_EQ(r.sampson_px.size(), scene.x_a.size());
  }
}

TEST(EstimateEpipolar, StatusesAndContract) {
  const Points2 five(5, Point2(1, 2));
  EXPECT_EQ(estimate_epipolar(five, five).status, Status::kTooFewMatches);
  const Points2 same(50, Point2(3, 4));
  EXPECT_EQ(estimate_epipolar(same, same).status, Status::kDegenerate);
  EXPECT_THROW(estimate_epipolar(Points2(9), Points2(10)), InvalidInput);
  EpipolarOptions bad;
  bad.epsilon_px = -1;
  EXPECT_THROW(estimate_epipolar(five, five, bad), InvalidInput);
}

}  // namespace
}  // namespace mvfilter
