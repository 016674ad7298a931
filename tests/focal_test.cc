// The focal length from the matches (Options::focal, internal/focal.h), on synthetic scenes with
// known truth: 500 matches, 0.5 px noise, a rotation of about 5.6 degrees.
#include "internal/focal.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "mvfilter/epipolar.h"
#include "mvfilter/essential.h"
#include "mvfilter/select.h"
#include "synthetic.h"

namespace mvfilter {
namespace {

using synthetic::focal_scaled;
using synthetic::make_scene;
using synthetic::rotation_error_deg;
using synthetic::Scene;
using synthetic::SceneOptions;

Scene turned_scene(std::uint64_t seed, double outlier_ratio) {
  SceneOptions o;
  o.noise_px = 0.5;
  o.outlier_ratio = outlier_ratio;
  o.rotation = Eigen::Vector3d(0.05, -0.08, 0.03);
  o.seed = seed;
  return make_scene(o);
}

double rigid_kept_share(const Scene& scene, const Selection& s) {
  int rigid = 0, kept = 0;
  for (std::size_t i = 0; i < scene.x_a.size(); ++i) {
    if (scene.is_outlier[i]) continue;
    ++rigid;
    kept += s.inlier_mask[i];
  }
  return static_cast<double>(kept) / rigid;
}

// A focal length half or twice the true one, or 30 % short: the estimate lands within 3 % of the
// truth (measured: 0.6-2.6 %, with sd_log 0.014-0.016), and the calibrated pipeline runs with it:
// it keeps the rigid matches (99.7 %) and the rotation (0.03-0.11 degrees against 0.02-0.09 with
// the true K).
constexpr double kMaxFocalError = 0.03;  // |ln(f / f_true)|
constexpr double kMaxFocalSds = 3.0;     // the same in the estimate's own sd
constexpr double kMinRigidKept = 0.97;
constexpr double kMaxRotErrDeg = 0.3;
TEST(Focal, AFocalLengthOffByAFactorIsEstimatedFromTheMatches) {
  for (double factor : {0.5, 0.7, 2.0}) {
    for (std::uint64_t seed = 1; seed <= 3; ++seed) {
      SCOPED_TRACE(::testing::Message() << "factor " << factor << ", seed " << seed);
      const Scene scene = turned_scene(seed, 0.3);
      const Eigen::Matrix3d K = focal_scaled(scene.K, factor);
      const Selection s = select(scene.x_a, scene.x_b, K);
      ASSERT_EQ(s.status, Status::kOk);
      ASSERT_EQ(s.calibration, Calibration::kEstimated);
      EXPECT_TRUE(s.focal.estimated && s.focal.observable && s.focal.used);
      const double error = std::abs(std::log(s.focal.focal_px / scene.K(0, 0)));
      EXPECT_LT(error, kMaxFocalError);
      EXPECT_LT(error, kMaxFocalSds * s.focal.sd_log);
      EXPECT_GE(s.focal.evidence, Options().focal.min_evidence);
      EXPECT_GT(s.focal.least_quadrant_evidence, 0.0);
      EXPECT_GE(s.focal.explained_share, Options().focal.min_explained_share);
      // Selection::K is the given K with the estimated focal length, aspect and principal point
      // kept.
      EXPECT_DOUBLE_EQ(s.K(0, 0), s.focal.focal_px);
      EXPECT_DOUBLE_EQ(s.K(1, 1) / s.K(0, 0), K(1, 1) / K(0, 0));
      EXPECT_EQ(s.K.col(2), K.col(2));
      EXPECT_GE(rigid_kept_share(scene, s), kMinRigidKept);
      EXPECT_LT(rotation_error_deg(s.R, scene.b_from_a.R), kMaxRotErrDeg);
    }
  }
}

// With the true K, auto leaves K alone (the calibrated model leaves no near misses), and an
// estimate forced on every pair lands within 3 % of it.
TEST(Focal, TheTrueFocalLengthStays) {
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    SCOPED_TRACE(::testing::Message() << "seed " << seed);
    const Scene scene = turned_scene(seed, 0.3);
    const Selection s = select(scene.x_a, scene.x_b, scene.K);
    EXPECT_EQ(s.calibration, Calibration::kGiven);
    EXPECT_FALSE(s.focal.used);
    EXPECT_EQ(s.K, scene.K);
    Options estimate;
    estimate.focal.mode = FocalMode::kEstimate;
    const Selection e = select(scene.x_a, scene.x_b, scene.K, estimate);
    ASSERT_TRUE(e.focal.estimated);
    EXPECT_LT(std::abs(std::log(e.focal.focal_px / scene.K(0, 0))), kMaxFocalError);
  }
}

// A shallow scene seen through a narrow field of view, with the true K: a camera 23 degrees round
// a scene whose depth range is a seventh of its distance (like the Middlebury temple ring), 150
// matches, a quarter of them mismatches. The views are close to affine, so the focal length
// trades against the rotation and the matches hardly tell it; auto keeps K.
Scene shallow_scene(std::uint64_t seed) {
  SceneOptions o;
  o.num_points = 150;
  o.noise_px = 0.5;
  o.outlier_ratio = 0.25;
  o.focal_scale = 3.0;  // about 1550 px on 640x480: a 23-degree field of view
  o.min_depth = 10.0;
  o.max_depth = 11.5;
  const double angle = 0.4;
  const Eigen::Vector3d centre(0.0, 0.0, 10.75);  // B turns round it: X_b = R (X_a - c) + c
  o.rotation = Eigen::Vector3d(0.0, angle, 0.0);
  o.translation = centre - Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitY()) * centre;
  o.seed = seed;
  return make_scene(o);
}

TEST(Focal, AShallowSceneKeepsTheTrueFocalLength) {
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    SCOPED_TRACE(::testing::Message() << "seed " << seed);
    const Scene scene = shallow_scene(seed);
    const Selection s = select(scene.x_a, scene.x_b, scene.K);
    ASSERT_EQ(s.status, Status::kOk);
    EXPECT_EQ(s.calibration, Calibration::kGiven);
    EXPECT_FALSE(s.focal.used);
    EXPECT_EQ(s.K, scene.K);
  }
}

// The profile's value at the given focal length is a minimum over poses, so it is at most the
// cost of K's own model. On the shallow scene the F fitted without K is loosely determined in
// the directions that the calibrated model fixes; here it is the F of a pose kOffDeg off in its
// translation. Fitted from its decomposition alone (six steps), the profile put the true focal
// length 255-325 above its minimum (a 99 % test rejects it at 3.3). Started from K's own model
// too, the point at the given focal length has 0.00-0.03.
constexpr double kOffDeg = 60.0;
TEST(Focal, TheGivenFocalLengthStartsFromKsOwnModel) {
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    SCOPED_TRACE(::testing::Message() << "seed " << seed);
    const Scene scene = shallow_scene(seed);
    Pose off = scene.b_from_a;
    off.t = Eigen::AngleAxisd(kOffDeg * M_PI / 180.0, off.t.unitOrthogonal()) * off.t;
    EpipolarResult uncalibrated;
    uncalibrated.status = Status::kOk;
    uncalibrated.F = fundamental_from_essential(essential_from_pose(off), scene.K);
    uncalibrated.F /= uncalibrated.F.norm();
    for (std::size_t i = 0; i < scene.x_a.size(); ++i) {
      uncalibrated.inlier_mask.push_back(!scene.is_outlier[i]);
      uncalibrated.sampson_px.push_back(
          sampson_distance(uncalibrated.F, scene.x_a[i], scene.x_b[i]));
    }
    uncalibrated.num_inliers = static_cast<int>(
        std::count(uncalibrated.inlier_mask.begin(), uncalibrated.inlier_mask.end(), 1));
    const FocalOptions options;
    Pose at_estimate;
    const FocalEstimate e =
        internal::estimate_focal(scene.x_a, scene.x_b, scene.K, uncalibrated, 0.5, 1.5, options,
                                 EssentialOptions(), &scene.b_from_a, &at_estimate);
    ASSERT_TRUE(e.estimated);
    EXPECT_LT(e.evidence, options.min_evidence);
  }
}

// A translation without rotation: F = [K t]x up to scale, which every focal length explains, so
// the matches cannot tell it (the evidence against the given one stays below the 99 % test;
// measured 0.1-1.3). K's focal length stays, even when an estimate is asked for on every pair.
TEST(Focal, ATranslationWithoutRotationKeepsTheGivenFocalLength) {
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    SCOPED_TRACE(::testing::Message() << "seed " << seed);
    SceneOptions o;
    o.noise_px = 0.5;
    o.outlier_ratio = 0.3;
    o.rotation = Eigen::Vector3d::Zero();
    o.seed = seed;
    const Scene scene = make_scene(o);
    const Eigen::Matrix3d K = focal_scaled(scene.K, 0.7);
    Options estimate;
    estimate.focal.mode = FocalMode::kEstimate;
    const Selection s = select(scene.x_a, scene.x_b, K, estimate);
    ASSERT_EQ(s.status, Status::kOk);
    ASSERT_TRUE(s.focal.estimated);
    EXPECT_LT(s.focal.evidence, estimate.focal.min_evidence);
    EXPECT_FALSE(s.focal.used);
    EXPECT_EQ(s.calibration, Calibration::kGiven);
    EXPECT_EQ(s.K, K);
  }
}

// Image B's matches in one quadrant pushed 2 % away from the principal point (up to 4 px), with
// the true K: a change of the focal length explains part of the push, and at seeds 1 and 3 the
// likelihood-ratio test alone would take it (evidence 11.3 and 7.0, f 8 % short). The quadrant
// test does not: the other quadrants lose by it.
constexpr double kPush = 0.02;
TEST(Focal, ALocalDeformationDoesNotPassForAFocalLength) {
  for (std::uint64_t seed : {1, 3}) {
    SCOPED_TRACE(::testing::Message() << "seed " << seed);
    Scene scene = turned_scene(seed, 0.2);
    const Eigen::Vector2d c(scene.K(0, 2), scene.K(1, 2));
    for (std::size_t i = 0; i < scene.x_a.size(); ++i)
      if (scene.x_a[i].x() < c.x() && scene.x_a[i].y() < c.y())
        scene.x_b[i] = c + (1.0 + kPush) * (scene.x_b[i] - c);
    Options estimate;
    estimate.focal.mode = FocalMode::kEstimate;
    const Selection s = select(scene.x_a, scene.x_b, scene.K, estimate);
    ASSERT_EQ(s.status, Status::kOk);
    ASSERT_TRUE(s.focal.estimated && s.focal.observable);
    EXPECT_GE(s.focal.evidence, estimate.focal.min_evidence);
    EXPECT_LE(s.focal.least_quadrant_evidence, 0.0);
    EXPECT_FALSE(s.focal.used);
    EXPECT_EQ(s.calibration, Calibration::kGiven);
  }
}

// The scenes of mvfilter_refine_methods (1000 matches, 1 px noise, 30 % mismatches, 10 % of the
// matches moved 1-4 px in random directions), with the true K. At seeds 23, 32 and 38 a shorter
// focal length passes both the likelihood-ratio and the quadrant test (evidence 5.5, 7.4 and
// 22.5), but explains only 0.40, 0.76 and 0.70 of what F without K gains: the scattered motion is
// not the focal length's doing, and K stays.
TEST(Focal, ScatteredNonRigidMotionDoesNotPassForAFocalLength) {
  for (std::uint64_t seed : {23, 32, 38}) {
    SCOPED_TRACE(::testing::Message() << "seed " << seed);
    SceneOptions o;
    o.num_points = 1000;
    o.noise_px = 1.0;
    o.outlier_ratio = 0.3;
    o.nonrigid_ratio = 0.1;
    o.seed = seed;
    const Scene scene = make_scene(o);
    const Selection s = select(scene.x_a, scene.x_b, scene.K);
    const FocalOptions& bounds = Options().focal;
    ASSERT_TRUE(s.focal.estimated && s.focal.observable);
    EXPECT_GE(s.focal.evidence, bounds.min_evidence);
    EXPECT_GT(s.focal.least_quadrant_evidence, 0.0);
    EXPECT_LT(s.focal.explained_share, bounds.min_explained_share);
    EXPECT_FALSE(s.focal.used);
    EXPECT_EQ(s.calibration, Calibration::kGiven);
  }
}

// Two cameras: auto keeps both intrinsics, and an estimate of one focal length for both is refused
// with a message that names the option.
TEST(Focal, TwoCamerasKeepTheirIntrinsics) {
  const Scene scene = turned_scene(1, 0.3);
  const Eigen::Matrix3d K_b = scene.K;
  Eigen::Matrix3d K_a = scene.K;
  K_a(0, 2) += 1.0;  // another camera
  const Selection s = select(scene.x_a, scene.x_b, K_a, K_b);
  EXPECT_NE(s.calibration, Calibration::kEstimated);
  EXPECT_EQ(s.K, K_a);
  Options estimate;
  estimate.focal.mode = FocalMode::kEstimate;
  try {
    select(scene.x_a, scene.x_b, K_a, K_b, estimate);
    ADD_FAILURE() << "no exception";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("focal.mode"), std::string::npos) << e.what();
  }
}

TEST(Focal, OptionsOutOfRangeAreNamed) {
  EXPECT_EQ(Options().focal.mode, FocalMode::kAuto);
  EXPECT_EQ(Options::paper().focal.mode, FocalMode::kGiven);
  std::string why;
  const auto rejects = [&why](void (*spoil)(FocalOptions*), const char* field) {
    Options o;
    spoil(&o.focal);
    EXPECT_FALSE(o.validate(&why)) << field;
    EXPECT_NE(why.find(field), std::string::npos) << why;
  };
  rejects([](FocalOptions* f) { f->prior_sd = 0.0; }, "focal.prior_sd");
  rejects([](FocalOptions* f) { f->search_factor = 1.0; }, "focal.search_factor");
  rejects([](FocalOptions* f) { f->min_evidence = -1.0; }, "focal.min_evidence");
  rejects([](FocalOptions* f) { f->min_explained_share = -0.1; }, "focal.min_explained_share");
  rejects([](FocalOptions* f) { f->mode = static_cast<FocalMode>(7); }, "focal.mode");
  EXPECT_STREQ(to_string(FocalMode::kAuto), "auto");
  EXPECT_STREQ(to_string(Calibration::kEstimated), "estimated");
}

}  // namespace
}  // namespace mvfilter
