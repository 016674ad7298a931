#include "mvfilter/refine.h"

#include <gtest/gtest.h>

#include "synthetic.h"

namespace mvfilter {
namespace {

using synthetic::direction_error_deg;
using synthetic::make_scene;
using synthetic::rotation_error_deg;
using synthetic::rotation_from_axis_angle;
using synthetic::SceneOptions;

// A perturbation of ~0.6 deg in R and ~3 deg in t is well inside LM's basin; after refinement the
// pose must be within these of the truth with 0.5 px noise and 300 points.
constexpr double kRefinedRotDeg = 0.15;
constexpr double kRefinedDirDeg = 2.0;

Pose perturbed(const Pose& truth) {
  Pose p;
  p.R = rotation_from_axis_angle(Eigen::Vector3d(0.006, -0.008, 0.004)) * truth.R;
  p.t = (truth.t + Eigen::Vector3d(0.03, -0.04, 0.02)).normalized();
  return p;
}

class RefineTest : public ::testing::TestWithParam<RefineMethod> {};

TEST_P(RefineTest, LowersTheCostAndMovesTowardsTheTruth) {
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    SceneOptions o;
    o.num_points = 300;
    o.noise_px = 0.5;
    o.seed = seed;
    const auto scene = make_scene(o);
    const Pose start = perturbed(scene.b_from_a);
    RefineOptions ro;
    ro.method = GetParam();
    ro.max_iterations = 30;
    const RefineResult r =
        refine_pose(scene.x_a, scene.x_b, Mask(scene.x_a.size(), 1), scene.K, start, ro);
    ASSERT_TRUE(r.success) << "seed " << seed;
    EXPECT_LT(r.final_cost, r.initial_cost) << "seed " << seed;
    EXPECT_EQ(r.num_points + r.num_rejected, 300);
    EXPECT_LT(r.num_rejected, 40) << "seed " << seed;  // the perturbed start costs a few points
    const double rot_before = rotation_error_deg(start.R, scene.b_from_a.R);
    const double rot_after = rotation_error_deg(r.b_from_a.R, scene.b_from_a.R);
    EXPECT_NEAR(r.b_from_a.t.norm(), 1.0, 1e-12);
    if (GetParam() == RefineMethod::kTwoViewBundle) {
      // Bundle adjustment re-estimates the points, so it can leave the starting pose's basin.
      EXPECT_LT(rot_after, kRefinedRotDeg) << "seed " << seed << " before " << rot_before;
      EXPECT_LT(direction_error_deg(r.b_from_a.t, scene.b_from_a.t), kRefinedDirDeg)
          << "seed " << seed;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Methods, RefineTest,
                         ::testing::Values(RefineMethod::kTwoViewBundle, RefineMethod::kPoseOnly));

TEST(Refine, HuberLimitsTheInfluenceOfGrossOutliers) {
  SceneOptions o;
  o.num_points = 300;
  o.noise_px = 0.5;
  o.outlier_ratio = 0.1;
  o.min_outlier_px = 3.0;
  const auto scene = make_scene(o);
  RefineOptions ro;
  ro.max_iterations = 30;
  const RefineResult r = refine_pose(scene.x_a, scene.x_b, Mask(scene.x_a.size(), 1), scene.K,
                                     perturbed(scene.b_from_a), ro);
  ASSERT_TRUE(r.success);
  EXPECT_LT(rotation_error_deg(r.b_from_a.R, scene.b_from_a.R), 2 * kRefinedRotDeg);
}

// A refinement on an even subsample of 100 of 500 matches still brings the perturbed start to
// the truth: 100 points at 0.5 px pin the pose well within twice the 300-point bounds.
TEST(Refine, SubsamplesToMaxPoints) {
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    SceneOptions o;
    o.num_points = 500;
    o.noise_px = 0.5;
    o.seed = seed;
    const auto scene = make_scene(o);
    RefineOptions ro;
    ro.max_points = 100;
    ro.max_iterations = 30;
    const RefineResult r =
        refine_pose(scene.x_a, scene.x_b, Mask(500, 1), scene.K, perturbed(scene.b_from_a), ro);
    ASSERT_TRUE(r.success) << "seed " << seed;
    EXPECT_EQ(r.num_points + r.num_rejected, 100) << "seed " << seed;
    EXPECT_LT(r.final_cost, r.initial_cost) << "seed " << seed;
    EXPECT_LT(rotation_error_deg(r.b_from_a.R, scene.b_from_a.R), 2 * kRefinedRotDeg)
        << "seed " << seed;
    EXPECT_LT(direction_error_deg(r.b_from_a.t, scene.b_from_a.t), 2 * kRefinedDirDeg)
        << "seed " << seed;
  }
}

TEST(Refine, TooFewPointsLeavesThePose) {
  const auto scene = make_scene(SceneOptions{});
  Mask use(scene.x_a.size(), 0);
  use[0] = use[1] = 1;
  const RefineResult r = refine_pose(scene.x_a, scene.x_b, use, scene.K, scene.b_from_a);
  EXPECT_FALSE(r.success);
  EXPECT_EQ(r.b_from_a.R, scene.b_from_a.R);
  EXPECT_THROW(refine_pose(scene.x_a, scene.x_b, Mask(2, 1), scene.K, scene.b_from_a),
               InvalidInput);
  RefineOptions bad;
  bad.huber_delta_px = 0;
  EXPECT_THROW(refine_pose(scene.x_a, scene.x_b, use, scene.K, scene.b_from_a, bad), InvalidInput);
}

}  // namespace
}  // namespace mvfilter
