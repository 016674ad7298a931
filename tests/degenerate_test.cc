// Degenerate and hostile data for select(): each is a data outcome with a status and a mask of
// the input's size, never an exception or a crash.
#include <gtest/gtest.h>

#include <Eigen/LU>
#include <cmath>
#include <string>

#include "mvfilter/homography.h"
#include "mvfilter/select.h"
#include "synthetic.h"

namespace mvfilter {
namespace {

using synthetic::make_scene;
using synthetic::rotation_error_deg;
using synthetic::Scene;
using synthetic::SceneOptions;

// Rotation recovered by the homography of a pure rotation, 0.5 px noise, 400 matches.
constexpr double kRotationOnlyErrDeg = 0.1;
// A planar scene (E two-fold ambiguous; the homography seeds resolve it), 0.5 px noise, 20 %
// mismatches: over 40 scenes the rotation error has a median of 0.07-0.08 deg and a maximum of
// 0.85 deg (1.37 deg with uniform samples instead of the motion ranking).
constexpr double kPlanarRotErrDeg = 1.0;
// The share of rigid matches a method must keep, and of mismatches it may keep.
constexpr double kMinRigidKept = 0.9;
constexpr double kMaxMismatchKept = 0.05;

double share_kept(const Scene& scene, const Selection& s, bool outliers) {
  int total = 0, kept = 0;
  for (std::size_t i = 0; i < scene.x_a.size(); ++i) {
    if ((scene.is_outlier[i] != 0) != outliers) continue;
    ++total;
    kept += s.inlier_mask[i];
  }
  return total ? static_cast<double>(kept) / total : 0.0;
}

TEST(Degenerate, PureRotationIsReportedAndFiltered) {
  SceneOptions o;
  o.num_points = 400;
  o.noise_px = 0.5;
  o.outlier_ratio = 0.2;
  o.translation = Eigen::Vector3d::Zero();
  o.rotation = Eigen::Vector3d(0.03, -0.04, 0.01);
  const Scene scene = make_scene(o);
  const Selection s = select(scene.x_a, scene.x_b, scene.K);
  ASSERT_EQ(s.status, Status::kPureRotation);
  EXPECT_LT(rotation_error_deg(s.R, scene.b_from_a.R), kRotationOnlyErrDeg);
  EXPECT_TRUE(s.t.isZero());
  EXPECT_GT(share_kept(scene, s, false), kMinRigidKept);
  EXPECT_LT(share_kept(scene, s, true), kMaxMismatchKept);
}

// Every point on the plane z = 5 of camera A, 0.5 px noise, 20 % mismatches.
Scene planar_scene(int num_points, std::uint64_t seed) {
  SceneOptions o;
  o.num_points = num_points;
  o.noise_px = 0.5;
  o.outlier_ratio = 0.2;
  o.min_depth = o.max_depth = 5.0;
  o.seed = seed;
  return make_scene(o);
}

TEST(Degenerate, PlanarSceneGivesAGeometry) {
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    const Scene scene = planar_scene(400, seed);
    const Selection s = select(scene.x_a, scene.x_b, scene.K);
    ASSERT_EQ(s.status, Status::kOk) << "seed " << seed;
    EXPECT_LT(rotation_error_deg(s.R, scene.b_from_a.R), kPlanarRotErrDeg) << "seed " << seed;
    EXPECT_GT(share_kept(scene, s, false), kMinRigidKept) << "seed " << seed;
    EXPECT_LT(share_kept(scene, s, true), kMaxMismatchKept) << "seed " << seed;
  }
}

// The plane's two pose candidates differ in their translation by tens of degrees; a fit on 300
// of the 800 inliers (DegeneracyOptions::seed_fit_points, as video pairs use) must choose the
// same one as the fit on all of them.
constexpr int kSubsetSeedFitPoints = 300;
constexpr double kSameCandidateDeg = 2.0;
TEST(Degenerate, APlanarSceneChoosesTheSamePoseCandidateOnASubset) {
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    const Scene scene = planar_scene(1000, seed);
    Options subset;
    subset.degeneracy.seed_fit_points = kSubsetSeedFitPoints;
    const Selection full = select(scene.x_a, scene.x_b, scene.K);
    const Selection s = select(scene.x_a, scene.x_b, scene.K, subset);
    ASSERT_EQ(s.status, Status::kOk) << "seed " << seed;
    EXPECT_LT(rotation_error_deg(s.R, scene.b_from_a.R), kPlanarRotErrDeg) << "seed " << seed;
    EXPECT_LT(synthetic::direction_error_deg(s.t, full.t), kSameCandidateDeg) << "seed " << seed;
    EXPECT_GT(share_kept(scene, s, false), kMinRigidKept) << "seed " << seed;
  }
  Options broken;
  broken.degeneracy.seed_fit_points = -1;
  std::string why;
  EXPECT_FALSE(broken.validate(&why));
  EXPECT_NE(why.find("seed_fit_points"), std::string::npos);
}

TEST(Degenerate, DuplicatedMatchesGetTheSameVerdict) {
  SceneOptions o;
  o.num_points = 300;
  o.noise_px = 0.5;
  o.outlier_ratio = 0.2;
  const Scene scene = make_scene(o);
  Points2 a, b;
  for (int copy = 0; copy < 3; ++copy) {
    a.insert(a.end(), scene.x_a.begin(), scene.x_a.end());
    b.insert(b.end(), scene.x_b.begin(), scene.x_b.end());
  }
  const Selection s = select(a, b, scene.K);
  ASSERT_EQ(s.status, Status::kOk);
  const std::size_t n = scene.x_a.size();
  for (std::size_t i = 0; i < n; ++i) {
    EXPECT_EQ(s.inlier_mask[i], s.inlier_mask[i + n]);
    EXPECT_EQ(s.inlier_mask[i], s.inlier_mask[i + 2 * n]);
  }
}

TEST(Degenerate, HugeCoordinatesGiveAStatus) {
  // Finite but absurd: every point near 1e9 px. The rays are all but parallel, so there is no
  // usable geometry; the result must say so, not throw or claim a pose.
  SceneOptions o;
  o.num_points = 200;
  const Scene scene = make_scene(o);
  Points2 a = scene.x_a, b = scene.x_b;
  for (Point2& p : a) p += Point2(1e9, 1e9);
  for (Point2& p : b) p += Point2(1e9, 1e9);
  Selection s;
  ASSERT_NO_THROW(s = select(a, b, scene.K));
  EXPECT_NE(s.status, Status::kOk);
  EXPECT_EQ(s.counts.kept, 0);
  EXPECT_EQ(s.inlier_mask.size(), a.size());
  // Scaled by 1e9 instead: the spread is huge as well, and still no geometry is claimed.
  for (std::size_t i = 0; i < a.size(); ++i) {
    a[i] = scene.x_a[i] * 1e9;
    b[i] = scene.x_b[i] * 1e9;
  }
  ASSERT_NO_THROW(s = select(a, b, scene.K));
  EXPECT_NE(s.status, Status::kOk);
  EXPECT_EQ(s.inlier_mask.size(), a.size());
}

// A near-singular homography: OpenCV decomposes it into matrices that are no rotation (one
// scaled by 1e-9 in two rows gives |R^T R - I| of about 4600), and a pose seeded from one would
// reach the motion-vector test. decompose_homography keeps rotations only.
TEST(Degenerate, ANearSingularHomographyDecomposesIntoRotationsOnly) {
  const Eigen::Matrix3d K = synthetic::default_K();
  Eigen::Matrix3d rank_two;
  rank_two << 1, 2, 3, 2, 4, 6, 1, 1, 1;
  for (const Eigen::Matrix3d& H :
       {Eigen::Matrix3d(Eigen::Vector3d(1e-9, 1e-9, 1.0).asDiagonal()), rank_two}) {
    for (const Pose& p : decompose_homography(H, K)) {
      EXPECT_LE((p.R.transpose() * p.R - Eigen::Matrix3d::Identity()).norm(), 1e-6);
      EXPECT_GT(p.R.determinant(), 0.0);
      EXPECT_NEAR(p.t.norm(), 1.0, 1e-12);
    }
  }
}

// The shifted coordinates round differently, and the refinement stops at a relative cost change
// of 1e-6, so the two poses agree to the solver's tolerance, not to machine precision: 1e-4 deg
// is 0.5 % of the pose's own noise here (about 0.02 deg).
constexpr double kSameGeometryDeg = 1e-4;

TEST(Degenerate, PointsOutsideTheImageAreOrdinaryGeometry) {
  // select() knows no image size: matches beyond 640 x 480 (a wide lens, or a crop) are rays like
  // any other. Shift both images' points by the same K change and the pose is unchanged.
  SceneOptions o;
  o.num_points = 300;
  o.noise_px = 0.5;
  o.outlier_ratio = 0.2;
  const Scene scene = make_scene(o);
  Eigen::Matrix3d K = scene.K;
  K(0, 2) -= 2000.0;  // the principal point far left: every x coordinate is now beyond 2000 px
  K(1, 2) += 1500.0;
  Points2 a = scene.x_a, b = scene.x_b;
  for (Point2& p : a) p += Point2(-2000.0, 1500.0);
  for (Point2& p : b) p += Point2(-2000.0, 1500.0);
  const Selection shifted = select(a, b, K);
  const Selection plain = select(scene.x_a, scene.x_b, scene.K);
  ASSERT_EQ(shifted.status, Status::kOk);
  EXPECT_EQ(shifted.inlier_mask, plain.inlier_mask);
  EXPECT_LT(rotation_error_deg(shifted.R, plain.R), kSameGeometryDeg);
}

// Huge inputs: RANSAC samples a subsample of max_ransac_points matches; everything after it sees
// all. (Time is measured in BM_SelectMillion, not here.)
TEST(Degenerate, HugeInputsRansacOnASubsample) {
  SceneOptions o;
  o.num_points = 100000;
  o.noise_px = 0.5;
  o.outlier_ratio = 0.3;
  const Scene scene = make_scene(o);
  const EpipolarResult e = estimate_epipolar(scene.x_a, scene.x_b, scene.K);
  ASSERT_EQ(e.status, Status::kOk);
  EXPECT_EQ(e.ransac_points, EpipolarOptions{}.max_ransac_points);
  EXPECT_EQ(e.inlier_mask.size(), scene.x_a.size());
  const Selection s = select(scene.x_a, scene.x_b, scene.K);
  ASSERT_EQ(s.status, Status::kOk);
  EXPECT_GT(share_kept(scene, s, false), kMinRigidKept);
  EXPECT_LT(share_kept(scene, s, true), kMaxMismatchKept);
}

}  // namespace
}  // namespace mvfilter
