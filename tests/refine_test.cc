#include "mvfilter/refine.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <Eigen/Geometry>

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

// Per method, what the refinement must achieve from perturbed() over seeds 1-5.
// - kSampson and kTwoViewBundle move the points with the pose: within kRefinedRotDeg and
//   kRefinedDirDeg of the truth (measured: 0.02-0.09 deg, 0.2-1.0 deg).
// - kPoseOnly (the paper's Eq. 5) holds the points triangulated under the starting pose fixed,
//   and they anchor the pose near that start: the rotation error shrinks only a little (0.617 ->
//   0.575-0.583 deg, measured) and the direction error about by half (2.56 -> 0.87-1.23 deg).
constexpr double kPoseOnlyMaxRotShare = 0.97;  // of the starting rotation error
constexpr double kPoseOnlyMaxDirShare = 0.6;   // of the starting direction error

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
    EXPECT_NEAR(r.b_from_a.t.norm(), 1.0, 1e-12);
    const double rot_before = rotation_error_deg(start.R, scene.b_from_a.R);
    const double rot_after = rotation_error_deg(r.b_from_a.R, scene.b_from_a.R);
    const double dir_before = direction_error_deg(start.t, scene.b_from_a.t);
    const double dir_after = direction_error_deg(r.b_from_a.t, scene.b_from_a.t);
    if (GetParam() == RefineMethod::kPoseOnly) {
      EXPECT_LT(rot_after, kPoseOnlyMaxRotShare * rot_before) << "seed " << seed;
      EXPECT_LT(dir_after, kPoseOnlyMaxDirShare * dir_before) << "seed " << seed;
    } else {
      EXPECT_LT(rot_after, kRefinedRotDeg) << "seed " << seed << " before " << rot_before;
      EXPECT_LT(dir_after, kRefinedDirDeg) << "seed " << seed << " before " << dir_before;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Methods, RefineTest,
                         ::testing::Values(RefineMethod::kSampson, RefineMethod::kTwoViewBundle,
                                           RefineMethod::kPoseOnly));

// 10 % gross outliers (at least 3 px off their lines) among 300 matches, one round (no
// rejection, which would remove the outliers for either cost): Huber's linear tails keep the
// pose near the truth, least squares (a delta no residual reaches) is pulled away. Measured over
// seeds 1-8, rotation error, Huber against least squares: kSampson 0.06-0.45 deg against
// 0.70-4.0, kTwoViewBundle 0.17-2.3 against 0.69-5.1. The pose-only cost, with its points fixed,
// is anchored by them either way, and the two losses come within a few tenths of a degree.
constexpr double kHuberMaxShareOfL2 = 0.5;  // mean rotation error over the seeds
constexpr double kL2Delta = 1e9;            // pixels: every residual in the quadratic part

TEST(Refine, HuberBeatsLeastSquaresUnderGrossOutliers) {
  for (RefineMethod method : {RefineMethod::kSampson, RefineMethod::kTwoViewBundle}) {
    double huber_sum = 0, l2_sum = 0;
    for (std::uint64_t seed = 1; seed <= 8; ++seed) {
      SceneOptions o;
      o.num_points = 300;
      o.noise_px = 0.5;
      o.outlier_ratio = 0.1;
      o.min_outlier_px = 3.0;
      o.seed = seed;
      const auto scene = make_scene(o);
      double error[2];
      for (int l2 = 0; l2 < 2; ++l2) {
        RefineOptions ro;
        ro.method = method;
        ro.max_iterations = 30;
        ro.rejection_px = 0.0;
        if (l2) ro.huber_delta_px = kL2Delta;
        const RefineResult r = refine_pose(scene.x_a, scene.x_b, Mask(scene.x_a.size(), 1), scene.K,
                                           perturbed(scene.b_from_a), ro);
        ASSERT_TRUE(r.success) << "seed " << seed;
        error[l2] = rotation_error_deg(r.b_from_a.R, scene.b_from_a.R);
      }
      if (method == RefineMethod::kSampson) {
        EXPECT_LT(error[0], error[1]) << "seed " << seed;
      }
      huber_sum += error[0];
      l2_sum += error[1];
    }
    EXPECT_LT(huber_sum, kHuberMaxShareOfL2 * l2_sum)
        << "method " << static_cast<int>(method) << ": Huber " << huber_sum / 8 << " deg, L2 "
        << l2_sum / 8 << " deg";
  }
}

// The default two-round scheme on the same kind of scene: within twice the outlier-free bound.
TEST(Refine, HuberWithRejectionRecoversThePoseUnderOutliers) {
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

// The covariance (RefineResult::rotation_covariance, translation_covariance) against the scatter
// of the refined pose over noise draws with known truth: the mean squared Mahalanobis distance of
// the error is chi-square's mean, 3 for the rotation and 2 for the direction, when the covariance
// is right. Over kDraws draws its sd is sqrt(2 k / kDraws) (0.17 and 0.14 at 200); the bounds
// allow about four of them, and a covariance off by 30 % in scale leaves them. Measured: 2.78
// and 2.02.
constexpr int kDraws = 200;
constexpr double kRotationChiSquareLow = 2.3, kRotationChiSquareHigh = 3.8;
constexpr double kDirectionChiSquareLow = 1.45, kDirectionChiSquareHigh = 2.6;

TEST(Refine, CovarianceMatchesTheScatterOfThePoseUnderNoise) {
  double rotation_sum = 0.0, direction_sum = 0.0;
  for (int draw = 1; draw <= kDraws; ++draw) {
    SceneOptions o;
    o.num_points = 300;
    o.noise_px = 0.5;
    o.seed = static_cast<std::uint64_t>(draw);
    const auto scene = make_scene(o);
    const RefineResult r = refine_pose(scene.x_a, scene.x_b, Mask(scene.x_a.size(), 1), scene.K,
                                       perturbed(scene.b_from_a));
    ASSERT_TRUE(r.success && r.has_covariance) << "draw " << draw;
    // R_true = R exp([w]x): w = log(R^T R_true).
    const Eigen::AngleAxisd e(r.b_from_a.R.transpose() * scene.b_from_a.R);
    const Eigen::Vector3d w = e.angle() * e.axis();
    rotation_sum += w.dot(r.rotation_covariance.ldlt().solve(w));
    // The direction's error in the tangent plane at the estimate, in any orthonormal basis of it.
    const Eigen::Vector3d t = r.b_from_a.t;
    Eigen::Matrix<double, 3, 2> B;
    B.col(0) = t.unitOrthogonal();
    B.col(1) = t.cross(B.col(0));
    const Eigen::Vector2d d = B.transpose() * scene.b_from_a.t.normalized();
    const Eigen::Matrix2d C = B.transpose() * r.translation_covariance * B;
    direction_sum += d.dot(C.ldlt().solve(d));
    EXPECT_NEAR((r.translation_covariance * t).norm(), 0.0,
                1e-12 * r.translation_covariance.norm());
  }
  EXPECT_GT(rotation_sum / kDraws, kRotationChiSquareLow);
  EXPECT_LT(rotation_sum / kDraws, kRotationChiSquareHigh);
  EXPECT_GT(direction_sum / kDraws, kDirectionChiSquareLow);
  EXPECT_LT(direction_sum / kDraws, kDirectionChiSquareHigh);
}

// In a small baseline the points' parallax is small against their noise, and the translation's
// direction is the less determined part of the pose: with the baseline cut from 0.3 to 0.02 (depth
// 3-8) its sd grows by more than kSmallBaselineGrowth (measured 9-19 times, seeds 1-5), while
// the rotation's stays within kRotationSdSpread of the wide baseline's (measured within 3 %): the
// rotation shows in every point's motion, parallax or not.
constexpr double kSmallBaselineGrowth = 5.0;
constexpr double kRotationSdSpread = 1.5;

TEST(Refine, ASmallBaselineLeavesTheTranslationUndetermined) {
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    double rotation_sd[2], translation_sd[2];
    for (int small = 0; small < 2; ++small) {
      SceneOptions o;
      o.num_points = 300;
      o.noise_px = 0.5;
      o.seed = seed;
      o.translation = small ? Eigen::Vector3d(0.02, 0.0, 0.0) : Eigen::Vector3d(0.3, 0.0, 0.0);
      const auto scene = make_scene(o);
      const RefineResult r =
          refine_pose(scene.x_a, scene.x_b, Mask(scene.x_a.size(), 1), scene.K, scene.b_from_a);
      ASSERT_TRUE(r.has_covariance) << "seed " << seed;
      rotation_sd[small] = r.rotation_sd_deg;
      translation_sd[small] = r.translation_sd_deg;
    }
    EXPECT_GT(translation_sd[1], kSmallBaselineGrowth * translation_sd[0]) << "seed " << seed;
    EXPECT_LT(rotation_sd[1], kRotationSdSpread * rotation_sd[0]) << "seed " << seed;
    EXPECT_GT(rotation_sd[1], rotation_sd[0] / kRotationSdSpread) << "seed " << seed;
  }
}

TEST(Refine, OnlyTheSampsonMethodGivesACovariance) {
  SceneOptions o;
  o.noise_px = 0.5;
  const auto scene = make_scene(o);
  for (RefineMethod m : {RefineMethod::kTwoViewBundle, RefineMethod::kPoseOnly}) {
    RefineOptions ro;
    ro.method = m;
    const RefineResult r = refine_pose(scene.x_a, scene.x_b, Mask(scene.x_a.size(), 1), scene.K,
                                       perturbed(scene.b_from_a), ro);
    EXPECT_TRUE(r.success);
    EXPECT_FALSE(r.has_covariance);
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
