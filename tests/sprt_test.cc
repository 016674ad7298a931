// The SPRT state of RANSAC (internal/sprt.h): when it acts, its threshold A, and how it learns
// the consistency rate of bad models.
#include "internal/sprt.h"

#include <gtest/gtest.h>

#include <cmath>

namespace mvfilter {
namespace internal {
namespace {

// Round-off of the fixed-point iteration for A: it stops at a relative change of 1e-9.
constexpr double kFixedPointTol = 1e-8;

// Inactive until the best model's inlier ratio epsilon exceeds 1.5 delta (delta = 0.05 at the
// start): a guessed epsilon would reject true structures smaller than the guess.
TEST(Sprt, ActsOnlyOnceEpsilonClearlyExceedsDelta) {
  Sprt sprt(100.0);
  EXPECT_FALSE(sprt.active());
  EXPECT_EQ(sprt.pass_probability(), 1.0);
  sprt.set_epsilon(0.07);  // below 1.5 * 0.05
  EXPECT_FALSE(sprt.active());
  sprt.set_epsilon(0.3);
  EXPECT_TRUE(sprt.active());
  EXPECT_LT(sprt.inlier_step(), 0.0);   // an inlier speaks for a good model
  EXPECT_GT(sprt.outlier_step(), 0.0);  // an outlier against it
  sprt.set_epsilon(1.0);                // every datum an inlier: nothing to test
  EXPECT_FALSE(sprt.active());
}

// A solves A = K1 + 1 + log A with K1 = t_M C (Chum & Matas 2008), and a good model survives
// with probability 1 - 1/A.
TEST(Sprt, ThresholdIsTheFixedPointOfTheCostModel) {
  const double solve_cost = 200.0, epsilon = 0.4, delta = 0.05;
  Sprt sprt(solve_cost);
  sprt.set_epsilon(epsilon);
  ASSERT_TRUE(sprt.active());
  const double c =
      (1 - delta) * std::log((1 - delta) / (1 - epsilon)) + delta * std::log(delta / epsilon);
  const double a = std::exp(sprt.log_a());
  EXPECT_NEAR(a, solve_cost * c + 1.0 + std::log(a), kFixedPointTol * a);
  EXPECT_NEAR(sprt.pass_probability(), 1.0 - 1.0 / a, 1e-12);
  // A costlier solver makes a wrong rejection dearer: a higher threshold.
  Sprt costly(10 * solve_cost);
  costly.set_epsilon(epsilon);
  EXPECT_GT(costly.log_a(), sprt.log_a());
}

// delta is the pooled consistency rate of the rejected models, clamped to [0.01, 0.5].
TEST(Sprt, DeltaIsTheRateSeenInRejectedModels) {
  Sprt sprt(100.0);
  sprt.record_rejection(100, 20);
  EXPECT_DOUBLE_EQ(sprt.delta(), 0.2);
  sprt.record_rejection(100, 0);
  EXPECT_DOUBLE_EQ(sprt.delta(), 0.1);
  sprt.record_rejection(10000, 0);
  EXPECT_DOUBLE_EQ(sprt.delta(), 0.01);
  Sprt wide(100.0);
  wide.record_rejection(10, 9);
  EXPECT_DOUBLE_EQ(wide.delta(), 0.5);
}

}  // namespace
}  // namespace internal
}  // namespace mvfilter
