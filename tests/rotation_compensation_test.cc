#include "mvfilter/rotation_compensation.h"

#include <gtest/gtest.h>

#include "mvfilter/motion_vector.h"
#include "synthetic.h"

namespace mvfilter {
namespace {

using synthetic::make_scene;
using synthetic::SceneOptions;

constexpr double kZeroMotionPx = 1e-9;  // noise-free, double round-off on 640 px coordinates
constexpr double kUnitCos = 1e-9;

TEST(RotationCompensation, PureRotationLeavesNoMotion) {
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    SceneOptions o;
    o.seed = seed;
    o.translation = Eigen::Vector3d::Zero();
    o.rotation = Eigen::Vector3d(0.03, -0.05, 0.02 * seed);
    const auto scene = make_scene(o);
    const CompensationResult c = compensate_rotation(scene.x_a, scene.K, scene.b_from_a.R);
    for (std::size_t i = 0; i < scene.x_a.size(); ++i) {
      ASSERT_TRUE(c.valid[i]);
      EXPECT_LT((scene.x_b[i] - c.x_a_rotated[i]).norm(), kZeroMotionPx) << "seed " << seed;
    }
  }
}

// After compensation, pure translation moves every point along the line to e = K t.
void expect_unit_cos(const Eigen::Vector3d& translation, const Eigen::Vector3d& rotation) {
  SceneOptions o;
  o.translation = translation;
  o.rotation = rotation;
  const auto scene = make_scene(o);
  const CompensationResult c = compensate_rotation(scene.x_a, scene.K, scene.b_from_a.R);
  const Eigen::Vector3d e = scene.K * scene.b_from_a.t;
  MotionVectorOptions mo;
  mo.lambda_policy = LambdaPolicy::kPairMean;  // the paper's angle
  mo.min_motion_px = 0.0;
  mo.min_epipole_distance_px = 0.0;
  const MotionVectorResult r = motion_vector_test(c, scene.x_b, e, {}, mo);
  int tested = 0;
  for (std::size_t i = 0; i < scene.x_a.size(); ++i) {
    if (std::isnan(r.abs_cos_alpha[i])) continue;
    ++tested;
    EXPECT_NEAR(r.abs_cos_alpha[i], 1.0, kUnitCos);
  }
  EXPECT_EQ(tested, o.num_points);
}

TEST(RotationCompensation, PureTranslationGivesUnitCosine) {
  expect_unit_cos(Eigen::Vector3d(0.3, 0.05, 0.1), Eigen::Vector3d::Zero());
  expect_unit_cos(Eigen::Vector3d(0.0, 0.0, 0.5), Eigen::Vector3d::Zero());  // forward
}

TEST(RotationCompensation, EpipoleAtInfinityGivesUnitCosine) {
  // t_z = 0: the sideways laparoscope motion, e = K t has e_z = 0.
  expect_unit_cos(Eigen::Vector3d(0.3, -0.1, 0.0), Eigen::Vector3d::Zero());
}

TEST(RotationCompensation, RotationPlusTranslationGivesUnitCosineAfterCompensation) {
  expect_unit_cos(Eigen::Vector3d(0.3, 0.05, 0.1), Eigen::Vector3d(0.02, -0.04, 0.03));
  expect_unit_cos(Eigen::Vector3d(0.3, -0.1, 0.0), Eigen::Vector3d(0.02, -0.04, 0.03));
}

TEST(RotationCompensation, Contract) {
  const Points2 pts = {Point2(1, 2)};
  Eigen::Matrix3d K = synthetic::default_K();
  EXPECT_THROW(compensate_rotation(pts, K, 2.0 * Eigen::Matrix3d::Identity()), InvalidInput);
  K(2, 2) = 2;
  EXPECT_THROW(compensate_rotation(pts, K, Eigen::Matrix3d::Identity()), InvalidInput);
  const Points2 bad = {Point2(1, std::nan(""))};
  EXPECT_THROW(compensate_rotation(bad, synthetic::default_K(), Eigen::Matrix3d::Identity()),
               InvalidInput);
}

}  // namespace
}  // namespace mvfilter
