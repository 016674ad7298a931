#include "mvfilter/five_point.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <limits>
#include <random>

#include "mvfilter/essential.h"
#include "mvfilter/fundamental.h"
#include "mvfilter/ransac.h"
#include "synthetic.h"

namespace mvfilter {
namespace {

using synthetic::make_scene;
using synthetic::SceneOptions;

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

// On a general scene (depth 3-8, 0.5 px noise, 350 inliers) the five-point pose is within this
// of the truth; measured mean 0.12 deg over 10 seeds.
constexpr double kFivePointRotDeg = 0.4;

// Numerical robustness over many random noise-free problems of four kinds (generic, sideways
// with t_z ~ 0, forward, tiny baseline): the true E must be among the solutions. The solver
// measured 98.9 % within 1e-6 and 99.98 % within 1e-3 (100000 problems); the bounds leave room.
constexpr double kRobustTight = 1e-6, kRobustLoose = 1e-3;
constexpr double kShareTight = 0.98, kShareLoose = 0.998;

TEST(FivePoint, FindsTheTrueSolutionOnRandomProblems) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  constexpr int kProblems = 20000;
  int tight = 0, loose = 0;
  for (int it = 0; it < kProblems; ++it) {
    Eigen::Vector3d w(uniform(rng), uniform(rng), uniform(rng));
    w *= 0.3 * std::abs(uniform(rng));
    Eigen::Vector3d t(gauss(rng), gauss(rng), gauss(rng));
    if (it % 4 == 1) t.z() = 0.01 * gauss(rng);
    if (it % 4 == 2) t = Eigen::Vector3d(0.05 * gauss(rng), 0.05 * gauss(rng), 1.0);
    t.normalize();
    const double baseline = it % 4 == 3 ? 0.01 : 0.3;
    const Eigen::Matrix3d R = synthetic::rotation_from_axis_angle(w);
    Eigen::Vector3d a[5], b[5];
    for (int k = 0; k < 5; ++k) {
      const Eigen::Vector3d X(uniform(rng), uniform(rng), 3.0 + 2.0 * std::abs(uniform(rng)));
      const Eigen::Vector3d Y = R * X + baseline * t;
      a[k] = X / X.z();
      b[k] = Y / Y.z();
    }
    const Eigen::Matrix3d E = essential_from_pose(Pose{R, t}).normalized();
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
  std::mt19937_64 rng(11);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  constexpr int kProblems = 20000;
  int tight = 0;
  for (int it = 0; it < kProblems; ++it) {
    Eigen::Vector3d w(uniform(rng), uniform(rng), uniform(rng));
    w *= 0.3 * std::abs(uniform(rng));
    Eigen::Vector3d t(gauss(rng), gauss(rng), gauss(rng));
    if (it % 4 == 1) t.z() = 0.01 * gauss(rng);
    if (it % 4 == 2) t = Eigen::Vector3d(0.05 * gauss(rng), 0.05 * gauss(rng), 1.0);
    t.normalize();
    const double baseline = it % 4 == 3 ? 0.01 : 0.3;
    const Eigen::Matrix3d R = synthetic::rotation_from_axis_angle(w);
    Eigen::Vector3d a[7], b[7];
    for (int k = 0; k < 7; ++k) {
      const Eigen::Vector3d X(uniform(rng), uniform(rng), 3.0 + 2.0 * std::abs(uniform(rng)));
      const Eigen::Vector3d Y = R * X + baseline * t;
      a[k] = X / X.z();
      b[k] = Y / Y.z();
    }
    const Eigen::Matrix3d E = essential_from_pose(Pose{R, t}).normalized();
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

TEST(SevenPointEssentialEstimator, RansacSeparatesOutliersAndRecoversThePose) {
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    SceneOptions o;
    o.noise_px = 0.5;
    o.outlier_ratio = 0.3;
    o.seed = seed;
    const auto scene = make_scene(o);
    SevenPointEssentialEstimator est(scene.x_a, scene.x_b, scene.K);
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

TEST(EssentialEstimator, RansacSeparatesOutliersAndRecoversThePose) {
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    SceneOptions o;
    o.noise_px = 0.5;
    o.outlier_ratio = 0.3;
    o.seed = seed;
    const auto scene = make_scene(o);
    EssentialEstimator est(scene.x_a, scene.x_b, scene.K);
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

}  // namespace
}  // namespace mvfilter
