// The minimal solvers (solvers.h) on problems with known truth, and their RANSAC adapters
// (internal/estimators.h) on synthetic scenes.
#include "mvfilter/solvers.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "internal/estimators.h"
#include "internal/ransac_impl.h"
#include "mvfilter/epipolar.h"
#include "mvfilter/essential.h"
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

// A noisy sample's model is the textbook one (HZ Alg. 11.1): the null vector of the normalised
// design matrix by SVD, its nearest rank-2 matrix by SVD, denormalised; to round-off.
constexpr double kSameModelTol = 1e-9;

TEST(EightPoint, MinimalSampleIsTheNearestRankTwoMatrix) {
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    SceneOptions o;
    o.num_points = 40;
    o.noise_px = 1.0;
    o.seed = seed;
    const auto scene = make_scene(o);
    FundamentalEstimator est(scene.x_a, scene.x_b);
    ASSERT_TRUE(est.valid());
    const int sample[8] = {3, 5, 8, 13, 21, 26, 30, 34};
    std::vector<Eigen::Matrix3d> models;
    est.solve_minimal(sample, &models);
    ASSERT_EQ(models.size(), 1u) << "seed " << seed;

    Eigen::Matrix3d T_a, T_b;
    ASSERT_TRUE(hartley_normalization(scene.x_a, &T_a));
    ASSERT_TRUE(hartley_normalization(scene.x_b, &T_b));
    Eigen::Matrix<double, 8, 9> A;
    for (int k = 0; k < 8; ++k) {
      const Eigen::Vector3d a = T_a * scene.x_a[sample[k]].homogeneous();
      const Eigen::Vector3d b = T_b * scene.x_b[sample[k]].homogeneous();
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) A(k, 3 * r + c) = b(r) * a(c);
    }
    const Eigen::JacobiSVD<Eigen::Matrix<double, 8, 9>> null(A, Eigen::ComputeFullV);
    const Eigen::Matrix<double, 9, 1> f = null.matrixV().col(8);
    Eigen::Matrix3d F_n;
    F_n << f(0), f(1), f(2), f(3), f(4), f(5), f(6), f(7), f(8);
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(F_n, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Vector3d sv = svd.singularValues();
    sv(2) = 0.0;
    Eigen::Matrix3d expected =
        T_b.transpose() * svd.matrixU() * sv.asDiagonal() * svd.matrixV().transpose() * T_a;
    expected /= expected.norm();
    EXPECT_LT(aligned_difference(models[0], expected), kSameModelTol) << "seed " << seed;
  }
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

// Noise-free: one of the solutions is the true E to round-off; every solution satisfies the
// five epipolar constraints and the essential-matrix constraints.
constexpr double kExactE = 1e-6;
constexpr double kConstraint = 1e-8;

TEST(FivePoint, RecoversTheTrueEssentialMatrix) {
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    SceneOptions o;
    o.num_points = 5;
    o.seed = seed;
    o.rotation = Eigen::Vector3d(0.01 * (seed % 5), -0.03, 0.02);
    o.translation = Eigen::Vector3d(0.3, -0.02 * seed, seed % 3 == 0 ? 0.0 : 0.2);  // incl. t_z = 0
    const auto scene = make_scene(o);
    const Eigen::Matrix3d K_inv = scene.K.inverse();
    Eigen::Vector3d a[5], b[5];
    for (int k = 0; k < 5; ++k) {
      a[k] = K_inv * scene.x_a[k].homogeneous();
      b[k] = K_inv * scene.x_b[k].homogeneous();
    }
    std::vector<Eigen::Matrix3d> sols;
    five_point(a, b, &sols);
    ASSERT_FALSE(sols.empty()) << "seed " << seed;
    ASSERT_LE(sols.size(), 10u);
    const Eigen::Matrix3d E_true = essential_from_pose(scene.b_from_a).normalized();
    double best = 1e9;
    for (const Eigen::Matrix3d& E : sols) {
      best = std::min(best, std::min((E - E_true).norm(), (E + E_true).norm()));
      for (int k = 0; k < 5; ++k) EXPECT_LT(std::abs(b[k].dot(E * a[k])), kConstraint);
      EXPECT_LT(std::abs(E.determinant()), kConstraint);
      const Eigen::Matrix3d c = 2 * E * E.transpose() * E - (E * E.transpose()).trace() * E;
      EXPECT_LT(c.norm(), kConstraint);
    }
    EXPECT_LT(best, kExactE) << "seed " << seed;
  }
}

// Noise-free points under a pure translation along a camera axis: E = [t]x has two non-zero
// entries, which the polynomial system can represent only with its null-space basis mixed
// (five_point.cc). A camera sliding sideways over a rendered or static scene gives such pairs.
TEST(FivePoint, SolvesAPureTranslationAlongEachCameraAxis) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int axis = 0; axis < 3; ++axis)
    for (double sign : {1.0, -1.0})
      for (int trial = 0; trial < 20; ++trial) {
        Eigen::Vector3d t = Eigen::Vector3d::Zero();
        t(axis) = sign;
        Eigen::Vector3d a[5], b[5];
        for (int k = 0; k < 5; ++k) {
          const Eigen::Vector3d X(2.0 * u(rng), 1.5 * u(rng), 5.0 + 2.0 * u(rng));
          const Eigen::Vector3d Y = X + 0.2 * t;
          a[k] = X / X.z();
          b[k] = Y / Y.z();
        }
        std::vector<Eigen::Matrix3d> sols;
        five_point(a, b, &sols);
        const Eigen::Matrix3d E_true = essential_from_pose(Pose{Eigen::Matrix3d::Identity(), t});
        double best = std::numeric_limits<double>::infinity();
        for (const Eigen::Matrix3d& E : sols)
          best = std::min(best, aligned_difference(E.normalized(), E_true.normalized()));
        EXPECT_LT(best, kExactE) << "axis " << axis << " sign " << sign << " trial " << trial;
      }
}

// On a general scene (depth 3-8, 0.5 px noise, 350 inliers) the five-point pose is within this
// of the truth; measured mean 0.12 deg over 10 seeds.
constexpr double kFivePointRotDeg = 0.4;

// Numerical robustness over many random noise-free problems of four kinds (generic, sideways
// with t_z ~ 0, forward, tiny baseline): the true E must be among the solutions. The solver
// measured 98.9 % within 1e-6 and 99.98 % within 1e-3 (100000 problems); the bounds leave room.
constexpr double kRobustTight = 1e-6, kRobustLoose = 1e-3;
constexpr double kShareTight = 0.98, kShareLoose = 0.998;

// Random noise-free problems of four kinds, cycling with the problem index: generic, sideways
// with t_z ~ 0, forward, tiny baseline. One generator per test, so that its draws stay fixed.
class RandomProblems {
 public:
  explicit RandomProblems(std::uint64_t seed) : rng_(seed) {}
  // Fills a[0 .. count), b[0 .. count) with the rays of problem `it`; returns its unit-norm E.
  Eigen::Matrix3d next(int it, int count, Eigen::Vector3d* a, Eigen::Vector3d* b) {
    Eigen::Vector3d w(uniform_(rng_), uniform_(rng_), uniform_(rng_));
    w *= 0.3 * std::abs(uniform_(rng_));
    Eigen::Vector3d t(gauss_(rng_), gauss_(rng_), gauss_(rng_));
    if (it % 4 == 1) t.z() = 0.01 * gauss_(rng_);
    if (it % 4 == 2) t = Eigen::Vector3d(0.05 * gauss_(rng_), 0.05 * gauss_(rng_), 1.0);
    t.normalize();
    const double baseline = it % 4 == 3 ? 0.01 : 0.3;
    const Eigen::Matrix3d R = synthetic::rotation_from_axis_angle(w);
    for (int k = 0; k < count; ++k) {
      const Eigen::Vector3d X(uniform_(rng_), uniform_(rng_), 3.0 + 2.0 * std::abs(uniform_(rng_)));
      const Eigen::Vector3d Y = R * X + baseline * t;
      a[k] = X / X.z();
      b[k] = Y / Y.z();
    }
    return essential_from_pose(Pose{R, t}).normalized();
  }

 private:
  std::mt19937_64 rng_;
  std::normal_distribution<double> gauss_{0.0, 1.0};
  std::uniform_real_distribution<double> uniform_{-1.0, 1.0};
};

TEST(FivePoint, FindsTheTrueSolutionOnRandomProblems) {
  RandomProblems problems(7);
  constexpr int kProblems = 20000;
  int tight = 0, loose = 0;
  for (int it = 0; it < kProblems; ++it) {
    Eigen::Vector3d a[5], b[5];
    const Eigen::Matrix3d E = problems.next(it, 5, a, b);
    std::vector<Eigen::Matrix3d> sols;
    five_point(a, b, &sols);
    double best = std::numeric_limits<double>::infinity();
    for (const Eigen::Matrix3d& S : sols)
      best = std::min({best, (S.normalized() - E).norm(), (S.normalized() + E).norm()});
    tight += best < kRobustTight;
    loose += best < kRobustLoose;
  }
  EXPECT_GE(tight, kShareTight * kProblems);
  EXPECT_GE(loose, kShareLoose * kProblems);
}

// Seven-point: over the same four kinds of random noise-free problems, the true E (a valid F
// of the seven) must be among the one to three solutions, each of which has det F = 0 and fits
// the seven correspondences. Measured: 100 % within 1e-6 on 100000 problems.
constexpr double kSevenShareTight = 0.995;
constexpr double kRankTwo = 1e-9;

TEST(SevenPoint, FindsTheTrueSolutionOnRandomProblems) {
  RandomProblems problems(11);
  constexpr int kProblems = 20000;
  int tight = 0;
  for (int it = 0; it < kProblems; ++it) {
    Eigen::Vector3d a[7], b[7];
    const Eigen::Matrix3d E = problems.next(it, 7, a, b);
    std::vector<Eigen::Matrix3d> sols;
    seven_point(a, b, &sols);
    ASSERT_GE(sols.size(), 1u);
    ASSERT_LE(sols.size(), 3u);
    double best = std::numeric_limits<double>::infinity();
    for (const Eigen::Matrix3d& S : sols) {
      EXPECT_NEAR(S.norm(), 1.0, kConstraint);
      EXPECT_LT(std::abs(S.determinant()), kRankTwo);
      for (int k = 0; k < 7; ++k) EXPECT_LT(std::abs(b[k].dot(S * a[k])), kConstraint);
      best = std::min({best, (S - E).norm(), (S + E).norm()});
    }
    tight += best < kRobustTight;
  }
  EXPECT_GE(tight, kSevenShareTight * kProblems);
}

// RANSAC with a calibrated estimator on general scenes (30 % outliers, 0.5 px noise): the inlier
// mask agrees with the truth and the recovered rotation is close.
template <typename Estimator>
void expect_ransac_separates_outliers_and_recovers_the_pose() {
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    SceneOptions o;
    o.noise_px = 0.5;
    o.outlier_ratio = 0.3;
    o.seed = seed;
    const auto scene = make_scene(o);
    Estimator est(scene.x_a, scene.x_b, scene.K);
    RansacOptions ro;
    ro.seed = seed;
    Eigen::Matrix3d F;
    Mask mask;
    const RansacStats stats = ransac(est, 1.5, ro, &F, &mask);
    ASSERT_TRUE(stats.success);
    int agree = 0;
    for (std::size_t i = 0; i < mask.size(); ++i) agree += mask[i] == !scene.is_outlier[i];
    EXPECT_GT(agree, 0.97 * mask.size()) << "seed " << seed;
    const EssentialResult pose = recover_pose(F, scene.K, scene.x_a, scene.x_b, mask);
    ASSERT_EQ(pose.status, Status::kOk);
    EXPECT_LT(synthetic::rotation_error_deg(pose.b_from_a.R, scene.b_from_a.R), kFivePointRotDeg)
        << "seed " << seed;
  }
}

TEST(SevenPointEssentialEstimator, RansacSeparatesOutliersAndRecoversThePose) {
  expect_ransac_separates_outliers_and_recovers_the_pose<SevenPointEssentialEstimator>();
}

TEST(EssentialEstimator, RansacSeparatesOutliersAndRecoversThePose) {
  expect_ransac_separates_outliers_and_recovers_the_pose<EssentialEstimator>();
}

}  // namespace
}  // namespace mvfilter
