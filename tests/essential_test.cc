#include "mvfilter/essential.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>

#include "mvfilter/epipolar.h"
#include "mvfilter/solvers.h"
#include "synthetic.h"

namespace mvfilter {
namespace {

using synthetic::direction_error_deg;
using synthetic::make_scene;
using synthetic::rotation_error_deg;
using synthetic::SceneOptions;

constexpr double kExactDeg = 1e-6;    // noise-free pose recovery, degrees
constexpr double kNoisyRotDeg = 0.3;  // 0.5 px noise, 500 points, degrees
constexpr double kNoisyDirDeg = 3.0;

TEST(ProjectToEssential, GivesSingularValuesOneOneZero) {
  Eigen::Matrix3d M;
  M << 1, 2, 3, 4, 5, 6, 7, 8, 10;
  const Eigen::Matrix3d E = project_to_essential(M);
  const Eigen::Vector3d s = Eigen::JacobiSVD<Eigen::Matrix3d>(E).singularValues();
  EXPECT_NEAR(s(0), 1.0, 1e-12);
  EXPECT_NEAR(s(1), 1.0, 1e-12);
  EXPECT_NEAR(s(2), 0.0, 1e-12);
}

TEST(DecomposeEssential, OneCandidateIsTheTruth) {
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    SceneOptions o;
    o.seed = seed;
    o.rotation = Eigen::Vector3d(0.01 * seed, -0.02, 0.03);
    o.translation = Eigen::Vector3d(0.2, -0.1 * seed, 0.3);
    const auto scene = make_scene(o);
    const auto candidates = decompose_essential(essential_from_pose(scene.b_from_a));
    int matching = 0;
    for (const Pose& p : candidates) {
      EXPECT_NEAR(p.R.determinant(), 1.0, 1e-12);
      EXPECT_NEAR(p.t.norm(), 1.0, 1e-12);
      matching += rotation_error_deg(p.R, scene.b_from_a.R) < kExactDeg &&
                  direction_error_deg(p.t, scene.b_from_a.t) < kExactDeg;
    }
    EXPECT_EQ(matching, 1) << "seed " << seed;
  }
}

TEST(RecoverPose, NoiseFreeRecoversRAndT) {
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    SceneOptions o;
    o.seed = seed;
    const auto scene = make_scene(o);
    const EssentialResult r = recover_pose(scene.F, scene.K, scene.x_a, scene.x_b, {});
    ASSERT_EQ(r.status, Status::kOk);
    EXPECT_LT(rotation_error_deg(r.b_from_a.R, scene.b_from_a.R), kExactDeg) << "seed " << seed;
    EXPECT_LT(direction_error_deg(r.b_from_a.t, scene.b_from_a.t), kExactDeg) << "seed " << seed;
    EXPECT_EQ(r.num_in_front, o.num_points);
  }
}

TEST(RecoverPose, FromNoisyEightPoint) {
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    SceneOptions o;
    o.seed = seed;
    o.noise_px = 0.5;
    const auto scene = make_scene(o);
    Eigen::Matrix3d F;
    ASSERT_TRUE(eight_point(scene.x_a, scene.x_b, &F));
    const EssentialResult r = recover_pose(F, scene.K, scene.x_a, scene.x_b, {});
    ASSERT_EQ(r.status, Status::kOk);
    EXPECT_LT(rotation_error_deg(r.b_from_a.R, scene.b_from_a.R), kNoisyRotDeg) << "seed " << seed;
    EXPECT_LT(direction_error_deg(r.b_from_a.t, scene.b_from_a.t), kNoisyDirDeg) << "seed " << seed;
  }
}

TEST(TriangulateMidpoint, RecoversTheTruePoint) {
  const auto scene = make_scene(SceneOptions{});
  const Eigen::Matrix3d K_inv = scene.K.inverse();
  for (std::size_t i = 0; i < 20; ++i) {
    Eigen::Vector3d X;
    double za, zb;
    ASSERT_TRUE(triangulate_midpoint(scene.b_from_a, K_inv * scene.x_a[i].homogeneous(),
                                     K_inv * scene.x_b[i].homogeneous(), &X, &za, &zb));
    EXPECT_LT((X - scene.X_a[i]).norm(), 1e-9 * scene.X_a[i].norm());
    EXPECT_GT(za, 0);
    EXPECT_GT(zb, 0);
  }
}

TEST(RecoverPose, Contract) {
  const auto scene = make_scene(SceneOptions{});
  Eigen::Matrix3d K = scene.K;
  K(0, 0) = 0;
  EXPECT_THROW(recover_pose(scene.F, K, scene.x_a, scene.x_b, {}), InvalidInput);
  EXPECT_THROW(recover_pose(scene.F, scene.K, scene.x_a, scene.x_b, Mask(3, 1)), InvalidInput);
  EXPECT_EQ(recover_pose(Eigen::Matrix3d::Zero(), scene.K, scene.x_a, scene.x_b, {}).status,
            Status::kEstimationFailed);
}

}  // namespace
}  // namespace mvfilter
