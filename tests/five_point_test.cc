#include "mvfilter/five_point.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>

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
