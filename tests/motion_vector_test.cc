#include "mvfilter/motion_vector.h"

#include <gtest/gtest.h>

#include <cmath>

namespace mvfilter {
namespace {

constexpr double kTol = 1e-12;

CompensationResult as_compensated(const Points2& x_a_rotated) {
  return CompensationResult{x_a_rotated, Mask(x_a_rotated.size(), 1)};
}

TEST(AbsCosAlpha, AngleToTheLineThroughTheEpipole) {
  const Eigen::Vector3d e_inf(1, 0, 0);  // epipole at infinity, horizontal motion
  double c = -1;
  ASSERT_TRUE(abs_cos_alpha(Point2(100, 100), Point2(110, 100), e_inf, 0.5, 1.0, &c));
  EXPECT_NEAR(c, 1.0, kTol);
  ASSERT_TRUE(abs_cos_alpha(Point2(100, 100), Point2(110, 103), e_inf, 0.5, 1.0, &c));
  EXPECT_NEAR(c, 10.0 / std::sqrt(109.0), kTol);
  ASSERT_TRUE(abs_cos_alpha(Point2(100, 100), Point2(90, 100), e_inf, 0.5, 1.0, &c));
  EXPECT_NEAR(c, 1.0, kTol);  // |cos| ignores the direction along the line
  ASSERT_TRUE(abs_cos_alpha(Point2(100, 100), Point2(100, 104), e_inf, 0.5, 1.0, &c));
  EXPECT_NEAR(c, 0.0, kTol);

  // Finite epipole at (320, 240): the line from x_b to e.
  const Eigen::Vector3d e(640, 480, 2);
  ASSERT_TRUE(abs_cos_alpha(Point2(400, 240), Point2(420, 250), e, 0.5, 1.0, &c));
  const Eigen::Vector2d mv(20, 10), to_e = Eigen::Vector2d(320, 240) - Eigen::Vector2d(420, 250);
  EXPECT_NEAR(c, std::abs(mv.dot(to_e)) / (mv.norm() * to_e.norm()), kTol);
}

TEST(AbsCosAlpha, UndeterminedCases) {
  double c = 0.25;
  // Motion vector shorter than min_motion_px.
  EXPECT_FALSE(
      abs_cos_alpha(Point2(100, 100), Point2(100.3, 100), Eigen::Vector3d(1, 0, 0), 0.5, 1.0, &c));
  // Zero motion vector even with min_motion_px = 0.
  EXPECT_FALSE(
      abs_cos_alpha(Point2(100, 100), Point2(100, 100), Eigen::Vector3d(1, 0, 0), 0.0, 0.0, &c));
  // x_b within 1 px of a finite epipole at (320, 240).
  EXPECT_FALSE(abs_cos_alpha(Point2(300, 240), Point2(320.5, 240), Eigen::Vector3d(320, 240, 1),
                             0.5, 1.0, &c));
  EXPECT_EQ(c, 0.25);  // untouched
}

TEST(MotionVectorTest, VerdictsAndLambdaPolicies) {
  const Eigen::Vector3d e(1, 0, 0);
  const Points2 x_a = {Point2(0, 0), Point2(0, 10), Point2(0, 20), Point2(0, 30), Point2(0, 40)};
  const Points2 x_b = {Point2(10, 0), Point2(10, 13), Point2(0.1, 20), Point2(5, 35),
                       Point2(3, 40)};
  const Mask candidates = {1, 1, 1, 1, 0};
  MotionVectorOptions o;
  o.lambda_policy = LambdaPolicy::kFixed;
  o.lambda = 0.9;
  MotionVectorResult r = motion_vector_test(as_compensated(x_a), x_b, e, candidates, o);
  EXPECT_EQ(r.verdicts[0], Verdict::kKept);
  EXPECT_EQ(r.verdicts[1], Verdict::kKept);  // 10/sqrt(109) = 0.958
  EXPECT_EQ(r.verdicts[2], Verdict::kUndetermined);
  EXPECT_EQ(r.verdicts[3], Verdict::kMotionVectorOutlier);  // cos 45 deg
  EXPECT_EQ(r.verdicts[4], Verdict::kEpipolarOutlier);      // not a candidate
  EXPECT_EQ(r.keep, (Mask{1, 1, 1, 0, 0}));
  EXPECT_EQ(r.num_tested, 4);
  EXPECT_EQ(r.num_kept, 3);
  EXPECT_EQ(r.num_rejected, 1);
  EXPECT_EQ(r.num_undetermined, 1);
  EXPECT_DOUBLE_EQ(r.lambda, 0.9);

  o.keep_undetermined = false;
  r = motion_vector_test(as_compensated(x_a), x_b, e, candidates, o);
  EXPECT_EQ(r.keep[2], 0);

  o.lambda_policy = LambdaPolicy::kPairMean;
  r = motion_vector_test(as_compensated(x_a), x_b, e, candidates, o);
  const double mean = (1.0 + 10.0 / std::sqrt(109.0) + std::sqrt(0.5)) / 3.0;
  EXPECT_NEAR(r.lambda, mean, kTol);
  EXPECT_EQ(r.verdicts[0], Verdict::kKept);
  EXPECT_EQ(r.verdicts[1], Verdict::kKept);
  EXPECT_EQ(r.verdicts[3], Verdict::kMotionVectorOutlier);

  o.lambda_policy = LambdaPolicy::kCalibrated;
  o.calibrated_lambda = 0.99;
  r = motion_vector_test(as_compensated(x_a), x_b, e, candidates, o);
  EXPECT_DOUBLE_EQ(r.lambda, 0.99);
  EXPECT_EQ(r.verdicts[1], Verdict::kMotionVectorOutlier);
}

TEST(MotionVectorTest, InvalidCompensationIsUndetermined) {
  CompensationResult c{{Point2(0, 0)}, {0}};
  const MotionVectorResult r =
      motion_vector_test(c, {Point2(10, 0)}, Eigen::Vector3d(1, 0, 0), {}, {}, 0.5);
  EXPECT_EQ(r.verdicts[0], Verdict::kUndetermined);
}

// Noise-calibrated test, e at infinity along x (sideways motion, rigid MV = +x direction).
TEST(MotionVectorTest, NoiseCalibratedOffsetAndSign) {
  const Eigen::Vector3d e(1, 0, 0);
  const double sigma = 0.5, k = 3.0;  // offsets beyond k sigma sqrt(2) = 2.12 px are outliers
  const Points2 x_a = {Point2(0, 0),  Point2(0, 10), Point2(0, 20),
                       Point2(0, 30), Point2(0, 40), Point2(0, 50)};
  const Points2 x_b = {
      Point2(20, 0.5),    // long MV, 0.5 px off the line: kept (the paper's angle would pass too)
      Point2(0.4, 11.0),  // short MV, 1 px off: kept (its angle is 68 deg: the paper flags it)
      Point2(3, 23.0),    // 3 px off: outlier
      Point2(-12, 30),    // on the line but backwards: outlier (negative depth)
      Point2(-1, 40),     // backwards by less than the noise: kept
      Point2(0, 50)};     // no motion at all: kept (a point at infinity)
  MotionVectorOptions o;  // kNoiseCalibrated
  const MotionVectorResult r = motion_vector_test(as_compensated(x_a), x_b, e, {}, o, sigma);
  EXPECT_EQ(r.verdicts[0], Verdict::kKept);
  EXPECT_EQ(r.verdicts[1], Verdict::kKept);
  EXPECT_EQ(r.verdicts[2], Verdict::kMotionVectorOutlier);
  EXPECT_EQ(r.verdicts[3], Verdict::kMotionVectorOutlier);
  EXPECT_EQ(r.verdicts[4], Verdict::kKept);
  EXPECT_EQ(r.verdicts[5], Verdict::kKept);
  EXPECT_EQ(r.num_backward, 1);
  EXPECT_DOUBLE_EQ(r.sigma_px, sigma);
  // lambda_i = sqrt(1 - (k sigma sqrt(2) / |MV|)^2): 0 for short motion vectors.
  EXPECT_NEAR(r.lambda_i[0], std::sqrt(1 - std::pow(k * sigma * std::sqrt(2) / x_b[0].norm(), 2)),
              1e-9);
  EXPECT_EQ(r.lambda_i[1], 0.0);
  o.signed_direction = false;
  EXPECT_EQ(motion_vector_test(as_compensated(x_a), x_b, e, {}, o, sigma).verdicts[3],
            Verdict::kKept);
  // Noise scales: the 3 px offset of match 2 is within k sigma sqrt(2) * 1.5 = 3.18 px of a
  // keypoint 1.5 times noisier, and the scale stretches lambda_i's bound the same way.
  o.signed_direction = true;
  const std::vector<double> scales = {2.0, 1.0, 1.5, 1.0, 1.0, 1.0};
  const MotionVectorResult rs =
      motion_vector_test(as_compensated(x_a), x_b, e, {}, o, sigma, scales);
  EXPECT_EQ(rs.verdicts[2], Verdict::kKept);
  EXPECT_EQ(rs.verdicts[3], Verdict::kMotionVectorOutlier);
  EXPECT_NEAR(rs.lambda_i[0],
              std::sqrt(1 - std::pow(2.0 * k * sigma * std::sqrt(2) / x_b[0].norm(), 2)), 1e-9);
  EXPECT_THROW(motion_vector_test(as_compensated(x_a), x_b, e, {}, o, sigma, {1.0, 1.0}),
               InvalidInput);
}

TEST(EstimateNoiseSigma, IsTheScaledMedianWithAFloor) {
  // Half-normal |N(0, 1)| has median 0.6745: 1.4826 * median recovers sigma.
  std::vector<double> d = {0.6745, 0.6745, 0.6745, 100.0, 0.1, 2.0};
  EXPECT_NEAR(estimate_noise_sigma(d, 10.0, 0.01), 1.0, 1e-3);  // 100 is outside the window
  EXPECT_DOUBLE_EQ(estimate_noise_sigma({0.0, 0.0, 0.0}, 10.0, 0.1), 0.1);
  EXPECT_DOUBLE_EQ(estimate_noise_sigma({}, 10.0, 0.2), 0.2);
  // With noise scales the median and the window apply to d / s: these are the same distances
  // from keypoints twice as noisy (100 / 2 = 50 is still outside the window).
  std::vector<double> d2;
  for (double v : d) d2.push_back(2.0 * v);
  EXPECT_NEAR(estimate_noise_sigma(d2, 10.0, 0.01, std::vector<double>(d2.size(), 2.0)), 1.0, 1e-3);
  EXPECT_THROW(estimate_noise_sigma(d2, 10.0, 0.01, {1.0}), InvalidInput);
  EXPECT_THROW(estimate_noise_sigma(d2, 10.0, 0.01, std::vector<double>(d2.size(), -1.0)),
               InvalidInput);
}

TEST(MotionVectorOptions, Validate) {
  std::string why;
  MotionVectorOptions o;
  EXPECT_TRUE(o.validate(&why));
  o.lambda_policy = LambdaPolicy::kCalibrated;
  EXPECT_FALSE(o.validate(&why));
  EXPECT_NE(why.find("calibrated_lambda"), std::string::npos);
  o = MotionVectorOptions{};
  o.lambda = 1.5;
  EXPECT_FALSE(o.validate(&why));
  EXPECT_THROW(motion_vector_test(as_compensated({Point2(0, 0)}), {Point2(1, 0)},
                                  Eigen::Vector3d(1, 0, 0), {}, o),
               InvalidInput);
  EXPECT_THROW(motion_vector_test(as_compensated({Point2(0, 0)}), {Point2(1, 0)},
                                  Eigen::Vector3d::Zero(), {}, {}, 0.5),
               InvalidInput);
  // The noise-calibrated test needs a noise level.
  EXPECT_THROW(motion_vector_test(as_compensated({Point2(0, 0)}), {Point2(1, 0)},
                                  Eigen::Vector3d(1, 0, 0), {}, MotionVectorOptions{}, 0.0),
               InvalidInput);
}

}  // namespace
}  // namespace mvfilter
