#include "internal/estimators.h"
#include "mvfilter/epipolar.h"
#include "mvfilter/solvers.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>

#include "synthetic.h"

namespace mvfilter {
namespace {

using namespace internal;  // the RANSAC loop, estimators and kernels under test

using synthetic::make_scene;
using synthetic::SceneOptions;

// Noise-free data in double precision: epipolar residuals at round-off level.
constexpr double kExactSampsonPx = 1e-7;
// |F - F_true| after sign alignment, both unit norm, noise-free.
constexpr double kExactMatrixTol = 1e-6;
// Outliers lie >= 5 px from their true epipolar line, but F is estimated from noisy points and
// its error grows away from the data, so a few per cent may still fall within epsilon.
constexpr double kMinOutlierRecall = 0.98;
// With 0.5 px noise the inliers' Sampson distances are chi(2) * 0.5 px/sqrt(2)-ish: a mean well
// under the noise level.
constexpr double kNoisyMeanSampsonPx = 0.6;

double aligned_difference(const Eigen::Matrix3d& A, const Eigen::Matrix3d& B) {
  return std::min((A - B).norm(), (A + B).norm());
}

TEST(EightPoint, NoiseFreeIsExact) {
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    SceneOptions o;
    o.num_points = 50;
    o.seed = seed;
    const auto scene = make_scene(o);
    Eigen::Matrix3d F;
    ASSERT_TRUE(eight_point(scene.x_a, scene.x_b, &F)) << "seed " << seed;
    EXPECT_LT(aligned_difference(F, scene.F), kExactMatrixTol) << "seed " << seed;
    for (std::size_t i = 0; i < scene.x_a.size(); ++i)
      EXPECT_LT(sampson_distance(F, scene.x_a[i], scene.x_b[i]), kExactSampsonPx);
    EXPECT_NEAR(F.determinant(), 0.0, 1e-12);
  }
}

TEST(EightPoint, MinimalSampleIsExact) {
  SceneOptions o;
  o.num_points = 8;
  const auto scene = make_scene(o);
  FundamentalEstimator est(scene.x_a, scene.x_b);
  ASSERT_TRUE(est.valid());
  std::vector<Eigen::Matrix3d> models;
  const int sample[8] = {0, 1, 2, 3, 4, 5, 6, 7};
  est.solve_minimal(sample, &models);
  ASSERT_EQ(models.size(), 1u);
  for (int i = 0; i < 8; ++i) EXPECT_LT(std::sqrt(est.squared_error(models[0], i)), 1e-6);
}

TEST(EightPoint, NoisyNominal) {
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    SceneOptions o;
    o.noise_px = 0.5;
    o.seed = seed;
    const auto scene = make_scene(o);
    Eigen::Matrix3d F;
    ASSERT_TRUE(eight_point(scene.x_a, scene.x_b, &F));
    double sum = 0;
    for (std::size_t i = 0; i < scene.x_a.size(); ++i)
      sum += sampson_distance(F, scene.x_a[i], scene.x_b[i]);
    EXPECT_LT(sum / scene.x_a.size(), kNoisyMeanSampsonPx) << "seed " << seed;
  }
}

TEST(EightPoint, DegenerateInputIsRefused) {
  const Points2 same(20, Point2(10, 10));
  Eigen::Matrix3d F;
  EXPECT_FALSE(eight_point(same, same, &F));
  const Points2 seven(7, Point2(1, 2));
  EXPECT_FALSE(eight_point(seven, seven, &F));
}

TEST(SampsonDistance, EqualsTheOffsetFromTheEpipolarLineForPureSidewaysMotion) {
  // Pure x translation with K = I-like: epipolar lines are horizontal, so the Sampson distance of
  // a match displaced by dy in B is dy / sqrt(2) (the error is shared between both images).
  Eigen::Matrix3d F;
  F << 0, 0, 0, 0, 0, -1, 0, 1, 0;  // [t]x with t = (1, 0, 0)
  const Point2 a(100, 50), b(180, 53);
  EXPECT_NEAR(sampson_distance(F, a, b), 3.0 / std::sqrt(2.0), 1e-12);
}

TEST(EstimateFundamental, SeparatesInliersFromOutliers) {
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

TEST(EstimateFundamental, StatusesAndContract) {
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
