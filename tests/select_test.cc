#include "mvfilter/select.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <random>
#include <thread>

#include "mvfilter/matching.h"
#include "mvfilter/sequence.h"
#include "synthetic.h"

namespace mvfilter {
namespace {

using synthetic::focal_scaled;
using synthetic::make_scene;
using synthetic::rotation_error_deg;
using synthetic::Scene;
using synthetic::SceneOptions;

// Outliers are >= 5 px from their true epipolar line and epsilon is 1.5-2 px; the estimated F is
// off by a pixel or so far from the data, so up to 2 % of them may survive.
constexpr double kMinOutlierRecall = 0.98;
constexpr double kMaxRotErrDeg = 0.3;  // 0.5 px noise, 600 points, then the refinement

// What each mode must reach on the scenes below (600 matches, 0.5 px noise, 10-60 % outliers),
// per scene and seed.
struct ModeBounds {
  const char* name;
  Options options;
  double min_outlier_recall;
  double min_kept_precision;  // at 60 % outliers, 2 % of them is 3 % of a half-inlier kept set
  double min_inlier_kept;     // the share of the inliers kept
  double max_rot_err_deg;
};

std::vector<ModeBounds> mode_bounds() {
  Options seven;
  seven.epipolar.solver = MinimalSolver::kSevenPoint;
  // The default mode's noise-calibrated bound (3 sigma) rejects about 0.3 % of the rigid matches,
  // and RANSAC with LO and the refinement leave the pose within a few tenths of a degree. Measured
  // on 40 scenes per ratio (these options, seeds 1-40), five- and seven-point, with the motion
  // ranking and with uniform samples: precision >= 0.983 and rotation error <= 0.33 deg (both at
  // 50-60 % outliers), mean rotation error <= 0.072 deg.
  constexpr double kDefaultMinPrecision = 0.98, kDefaultMinKept = 0.98, kDefaultMaxRotDeg = 0.35;
  // The paper's lambda = the pair's mean |cos alpha| rejects the rigid matches below the mean (its
  // FP rates reach 47 %); measured: inliers kept >= 0.32, precision >= 0.97, rotation error
  // <= 0.28 deg.
  constexpr double kPaperMinPrecision = 0.96, kPaperMinKept = 0.3;
  return {{"default", Options{}, kMinOutlierRecall, kDefaultMinPrecision, kDefaultMinKept,
           kDefaultMaxRotDeg},
          {"paper", Options::paper(), kMinOutlierRecall, kPaperMinPrecision, kPaperMinKept,
           kMaxRotErrDeg},
          {"default, seven-point", seven, kMinOutlierRecall, kDefaultMinPrecision, kDefaultMinKept,
           kDefaultMaxRotDeg}};
}

struct Scores {
  double outlier_recall, kept_precision, inlier_kept;
};

Scores score(const Scene& scene, const Selection& s) {
  int outliers = 0, flagged = 0, kept = 0, kept_good = 0, inliers = 0, inliers_kept = 0;
  for (std::size_t i = 0; i < scene.x_a.size(); ++i) {
    outliers += scene.is_outlier[i];
    flagged += scene.is_outlier[i] && !s.inlier_mask[i];
    kept += s.inlier_mask[i];
    kept_good += s.inlier_mask[i] && !scene.is_outlier[i];
    inliers += !scene.is_outlier[i];
    inliers_kept += !scene.is_outlier[i] && s.inlier_mask[i];
  }
  return {outliers ? static_cast<double>(flagged) / outliers : 1.0,
          kept ? static_cast<double>(kept_good) / kept : 0.0,
          static_cast<double>(inliers_kept) / inliers};
}

class SelectAtOutlierRatio : public ::testing::TestWithParam<double> {};

TEST_P(SelectAtOutlierRatio, RemovesTheOutliersAndRecoversThePose) {
  for (const ModeBounds& mode : mode_bounds()) {
    for (std::uint64_t seed = 1; seed <= 3; ++seed) {
      SceneOptions o;
      o.num_points = 600;
      o.noise_px = 0.5;
      o.outlier_ratio = GetParam();
      o.seed = seed;
      const Scene scene = make_scene(o);
      Options opt = mode.options;
      opt.epipolar.ransac.seed = seed;
      const Selection s = select(scene.x_a, scene.x_b, scene.K, opt);
      const std::string where = std::string(mode.name) + ", seed " + std::to_string(seed);
      ASSERT_EQ(s.status, Status::kOk) << where;
      const Scores sc = score(scene, s);
      EXPECT_GE(sc.outlier_recall, mode.min_outlier_recall) << where;
      EXPECT_GE(sc.kept_precision, mode.min_kept_precision) << where;
      EXPECT_GE(sc.inlier_kept, mode.min_inlier_kept) << where;
      EXPECT_LT(rotation_error_deg(s.R, scene.b_from_a.R), mode.max_rot_err_deg) << where;
      EXPECT_NEAR(s.t.norm(), 1.0, 1e-12);
      EXPECT_EQ(s.inlier_mask.size(), scene.x_a.size());
      EXPECT_EQ(s.counts.kept + s.counts.rejected_epipolar + s.counts.rejected_motion_vector +
                    s.counts.rejected_coherent + s.counts.rejected_depth +
                    (opt.motion_vector.keep_undetermined ? 0 : s.counts.undetermined),
                static_cast<int>(scene.x_a.size()));
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Ratios, SelectAtOutlierRatio,
                         ::testing::Values(0.1, 0.2, 0.3, 0.4, 0.5, 0.6));

TEST(Select, OutputsAreConsistent) {
  SceneOptions o;
  o.noise_px = 0.5;
  o.outlier_ratio = 0.2;
  const Scene scene = make_scene(o);
  const Selection s = select(scene.x_a, scene.x_b, scene.K, Options::paper());
  ASSERT_EQ(s.status, Status::kOk);
  const Options defaults = Options::paper();
  for (std::size_t i = 0; i < scene.x_a.size(); ++i) {
    const bool kept = s.inlier_mask[i];
    switch (s.verdicts[i]) {
      case Verdict::kKept:
        EXPECT_TRUE(kept);
        EXPECT_LT(s.sampson_px[i], defaults.epipolar.epsilon_px);
        EXPECT_GE(s.abs_cos_alpha[i], s.lambda);
        break;
      case Verdict::kEpipolarOutlier:
        EXPECT_FALSE(kept);
        EXPECT_GE(s.sampson_px[i], defaults.epipolar.epsilon_px);
        break;
      case Verdict::kMotionVectorOutlier:
        EXPECT_FALSE(kept);
        EXPECT_LT(s.abs_cos_alpha[i], s.lambda);
        break;
      case Verdict::kUndetermined:
        EXPECT_TRUE(std::isnan(s.abs_cos_alpha[i]));
        break;
      case Verdict::kCoherentMotion:
        ADD_FAILURE() << "paper mode labels no coherent motion (match " << i << ")";
        break;
      case Verdict::kDepthOutlier:
        ADD_FAILURE() << "paper mode has no depth test (match " << i << ")";
        break;
    }
  }
  // E = [t]x R and F = K^-T E K^-1 of the reported pose.
  EXPECT_LT((s.E - essential_from_pose({s.R, s.t})).norm(), 1e-12);
  EXPECT_LT(std::min((s.F - fundamental_from_essential(s.E, scene.K)).norm(),
                     (s.F + fundamental_from_essential(s.E, scene.K)).norm()),
            1e-12);
  EXPECT_LT((s.epipole - scene.K * s.t).norm(), 1e-12);
  EXPECT_GT(s.lambda, 0.0);
  EXPECT_GT(s.counts.epipolar_inliers, 0);
  EXPECT_GT(s.time_ms, 0.0);
  EXPECT_TRUE(s.refine.success);
}

// The counts against the verdicts. `kept` counts the kept matches, and undetermined matches are
// kept under keep_undetermined (the default), so then kept + the three rejection counts = N; with
// keep_undetermined off, kept + the three rejections + undetermined = N.
void expect_counts_match_verdicts(const Selection& s, bool keep_undetermined,
                                  const std::string& where) {
  int verdict_kept = 0, epipolar = 0, motion_vector = 0, coherent = 0, depth = 0, undetermined = 0;
  int kept_undetermined = 0, masked = 0;
  for (std::size_t i = 0; i < s.verdicts.size(); ++i) {
    masked += s.inlier_mask[i];
    switch (s.verdicts[i]) {
      case Verdict::kKept:
        ++verdict_kept;
        break;
      case Verdict::kEpipolarOutlier:
        ++epipolar;
        break;
      case Verdict::kMotionVectorOutlier:
        ++motion_vector;
        break;
      case Verdict::kCoherentMotion:
        ++coherent;
        break;
      case Verdict::kDepthOutlier:
        ++depth;
        break;
      case Verdict::kUndetermined:
        ++undetermined;
        kept_undetermined += s.inlier_mask[i];
        break;
    }
  }
  const StageCounts& c = s.counts;
  EXPECT_EQ(c.kept, masked) << where;
  EXPECT_EQ(c.kept, verdict_kept + kept_undetermined) << where;
  EXPECT_EQ(kept_undetermined, keep_undetermined ? undetermined : 0) << where;
  EXPECT_EQ(c.rejected_epipolar, epipolar) << where;
  EXPECT_EQ(c.rejected_motion_vector, motion_vector) << where;
  EXPECT_EQ(c.rejected_coherent, coherent) << where;
  EXPECT_EQ(c.rejected_depth, depth) << where;
  EXPECT_EQ(c.undetermined, undetermined) << where;
  const int rejected =
      c.rejected_epipolar + c.rejected_motion_vector + c.rejected_coherent + c.rejected_depth;
  EXPECT_EQ(c.kept + rejected + (keep_undetermined ? 0 : c.undetermined), c.matches) << where;
}

// Forward motion, and the matches within 60 px of the epipole held undetermined (their motion
// vectors point nowhere in particular there): the counts add up under both settings of
// keep_undetermined.
constexpr int kMinUndetermined = 10;
constexpr double kNearEpipolePx = 60.0;
TEST(Select, CountsAddUpWhenSomeMatchesAreUndetermined) {
  SceneOptions o;
  o.num_points = 800;
  o.noise_px = 0.3;
  o.outlier_ratio = 0.2;
  o.translation = Eigen::Vector3d(0.05, 0.0, 0.3);  // the epipole inside the image
  const Scene scene = make_scene(o);
  for (bool keep : {true, false}) {
    Options options;
    options.motion_vector.keep_undetermined = keep;
    options.motion_vector.min_epipole_distance_px = kNearEpipolePx;
    const Selection s = select(scene.x_a, scene.x_b, scene.K, options);
    const std::string where = keep ? "keep_undetermined" : "drop undetermined";
    ASSERT_EQ(s.status, Status::kOk) << where;
    EXPECT_GE(s.counts.undetermined, kMinUndetermined) << where;
    expect_counts_match_verdicts(s, keep, where);
  }
}

// Few matches, most of them wrong: without distances the calibrated RANSAC samples by motion
// consistency and stops by PROSAC's rule, after a few percent of the samples that uniform
// sampling asks for (measured at 70 % mismatches, seeds 1-10: 99-194 samples against 2494-3493),
// with the same pose quality. Random matches have no non-random top subset: the search runs to
// the early give-up either way. At 50 % mismatches the ranking is built too; the rule may stop
// at the floor of 100 samples (measured seeds 1-5: 100 against 218-257 uniform).
constexpr double kMaxProsacShareOfSamples = 0.15;
constexpr double kMaxProsacShareAtHalf = 0.6;
constexpr int kRankedFloor = 100;

TEST(Select, ProsacRuleEndsAHardPairEarlyAndNeverARandomOne) {
  // The fast (default) and the uniform-sampling run on one scene; returns the fast run's samples.
  const auto run = [](double outlier_ratio, std::uint64_t seed, double max_share) {
    SceneOptions o;
    o.num_points = 250;
    o.noise_px = 0.5;
    o.outlier_ratio = outlier_ratio;
    o.seed = seed;
    const Scene scene = make_scene(o);
    Options standard;
    standard.epipolar.ransac.prosac_stop_share = 0.0;
    const Selection fast = select(scene.x_a, scene.x_b, scene.K);
    const Selection slow = select(scene.x_a, scene.x_b, scene.K, standard);
    EXPECT_EQ(fast.status, Status::kOk) << "seed " << seed;
    EXPECT_EQ(slow.status, Status::kOk) << "seed " << seed;
    if (fast.status != Status::kOk || slow.status != Status::kOk) return 0;
    EXPECT_LT(fast.ransac.iterations, max_share * slow.ransac.iterations) << "seed " << seed;
    const ModeBounds bounds = mode_bounds().front();  // the default mode's
    EXPECT_LT(rotation_error_deg(fast.R, scene.b_from_a.R), bounds.max_rot_err_deg) << seed;
    EXPECT_GE(score(scene, fast).kept_precision, bounds.min_kept_precision) << "seed " << seed;
    return fast.ransac.iterations;
  };
  for (std::uint64_t seed = 1; seed <= 5; ++seed) run(0.7, seed, kMaxProsacShareOfSamples);
  for (std::uint64_t seed = 1; seed <= 5; ++seed)
    EXPECT_GE(run(0.5, seed, kMaxProsacShareAtHalf), kRankedFloor) << "seed " << seed;
  SceneOptions o;
  o.num_points = 250;
  o.outlier_ratio = 1.0;
  const Scene random = make_scene(o);
  const Options options;
  const Selection s = select(random.x_a, random.x_b, random.K, options);
  EXPECT_EQ(s.status, Status::kNoStructure);
  EXPECT_EQ(s.ransac.iterations, options.epipolar.structureless_give_up_iterations);
  Options bad;
  bad.epipolar.ransac.prosac_stop_share = 1.5;
  EXPECT_THROW(select(random.x_a, random.x_b, random.K, bad), InvalidInput);
}

TEST(Select, SameSeedSameMask) {
  SceneOptions o;
  o.noise_px = 0.8;
  o.outlier_ratio = 0.4;
  const Scene scene = make_scene(o);
  Options opt;
  opt.epipolar.ransac.seed = 7;
  const Selection s1 = select(scene.x_a, scene.x_b, scene.K, opt);
  const Selection s2 = select(scene.x_a, scene.x_b, scene.K, opt);
  EXPECT_EQ(s1.inlier_mask, s2.inlier_mask);
  EXPECT_EQ(s1.R, s2.R);
  EXPECT_EQ(s1.ransac.iterations, s2.ransac.iterations);
}

constexpr double kMaxScaledSigmaShare = 0.9;
constexpr double kMinScaledSigmaShare = 1.0 / 1.4;  // no keypoint's scale is above 1.4

TEST(Select, OpenCvOverloadMatchesEigenOverload) {
  SceneOptions o;
  o.noise_px = 0.5;
  o.outlier_ratio = 0.3;
  const Scene scene = make_scene(o);
  std::vector<cv::Point2f> a, b;
  Points2 a_rounded, b_rounded;
  for (std::size_t i = 0; i < scene.x_a.size(); ++i) {
    a.emplace_back(static_cast<float>(scene.x_a[i].x()), static_cast<float>(scene.x_a[i].y()));
    b.emplace_back(static_cast<float>(scene.x_b[i].x()), static_cast<float>(scene.x_b[i].y()));
    a_rounded.emplace_back(a.back().x, a.back().y);
    b_rounded.emplace_back(b.back().x, b.back().y);
  }
  const Eigen::Matrix3d& K = scene.K;
  const cv::Matx33d K_cv(K(0, 0), K(0, 1), K(0, 2), K(1, 0), K(1, 1), K(1, 2), K(2, 0), K(2, 1),
                         K(2, 2));
  EXPECT_EQ(select(a, b, K_cv).inlier_mask, select(a_rounded, b_rounded, K).inlier_mask);
  // With priors: the same result as the Eigen overload given the same priors.
  MatchPriors priors;
  for (std::size_t i = 0; i < scene.x_a.size(); ++i) {
    priors.distances.push_back(scene.is_outlier[i] ? 60.0 : 20.0 + i % 7);
    priors.noise_scales.push_back(1.0 + 0.2 * (i % 3));
  }
  const Selection with_cv = select(a, b, K_cv, Options{}, priors);
  const Selection with_eigen = select(a_rounded, b_rounded, K, Options{}, priors);
  EXPECT_EQ(with_cv.inlier_mask, with_eigen.inlier_mask);
  EXPECT_EQ(with_cv.ransac.iterations, with_eigen.ransac.iterations);
  // The noise scales are used: sigma is the noise of a scale-1 keypoint, and this scene's noise
  // does not grow with the scales given (1, 1.2, 1.4), so it comes out below the sigma measured
  // with the same distances and no scales (0.82 of it, measured; below 0.9 is required).
  MatchPriors distances_only = priors;
  distances_only.noise_scales.clear();
  const double unscaled = select(a, b, K_cv, Options{}, distances_only).sigma_px;
  EXPECT_LT(with_cv.sigma_px, kMaxScaledSigmaShare * unscaled) << unscaled;
  EXPECT_GT(with_cv.sigma_px, kMinScaledSigmaShare * unscaled) << unscaled;
}

TEST(Select, ContractViolationsThrowWithAMessage) {
  const Scene scene = make_scene(SceneOptions{});
  auto expect_message = [](auto&& call, const std::string& needle) {
    try {
      call();
      ADD_FAILURE() << "no exception; expected one mentioning '" << needle << "'";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  Points2 shorter = scene.x_b;
  shorter.pop_back();
  expect_message([&] { select(scene.x_a, shorter, scene.K); }, "differ in size");
  Points2 nan_pts = scene.x_a;
  nan_pts[3].y() = std::numeric_limits<double>::quiet_NaN();
  expect_message([&] { select(nan_pts, scene.x_b, scene.K); }, "match 3");
  std::vector<double> distances(scene.x_a.size() - 1, 10.0);
  expect_message(
      [&] {
        select(scene.x_a, scene.x_b, scene.K, Options{}, MatchPriors{distances, {}, {}});
      },
      "distances for");
  distances.assign(scene.x_a.size(), 10.0);
  distances[7] = std::numeric_limits<double>::quiet_NaN();
  expect_message(
      [&] {
        select(scene.x_a, scene.x_b, scene.K, Options{}, MatchPriors{distances, {}, {}});
      },
      "distance 7 is not finite");
  MatchPriors priors;
  priors.noise_scales.assign(scene.x_a.size() - 2, 1.0);
  expect_message([&] { select(scene.x_a, scene.x_b, scene.K, Options{}, priors); },
                 "noise scales for");
  priors.noise_scales.assign(scene.x_a.size(), 1.0);
  priors.noise_scales[4] = 0.0;
  expect_message([&] { select(scene.x_a, scene.x_b, scene.K, Options{}, priors); },
                 "noise scale 4 is 0");
  priors.noise_scales[4] = std::numeric_limits<double>::quiet_NaN();
  expect_message([&] { select(scene.x_a, scene.x_b, scene.K, Options{}, priors); },
                 "noise scale 4");
  Points2 inf_pts = scene.x_b;
  inf_pts[5].x() = std::numeric_limits<double>::infinity();
  expect_message([&] { select(scene.x_a, inf_pts, scene.K); }, "non-finite");

  Eigen::Matrix3d K = scene.K;
  K(0, 2) = std::numeric_limits<double>::quiet_NaN();
  expect_message([&] { select(scene.x_a, scene.x_b, K); }, "non-finite entry");
  K = scene.K;
  K(0, 0) = -1;
  expect_message([&] { select(scene.x_a, scene.x_b, K); }, "fx");
  K = scene.K;
  K(1, 1) = 0;
  expect_message([&] { select(scene.x_a, scene.x_b, K); }, "fy");
  K = scene.K;
  K(2, 0) = 0.1;
  expect_message([&] { select(scene.x_a, scene.x_b, K); }, "last row");

  Options bad;
  bad.epipolar.epsilon_px = 0;
  expect_message([&] { select(scene.x_a, scene.x_b, scene.K, bad); }, "epsilon_px");
  bad = Options{};
  bad.epipolar.ransac.confidence = 2;
  expect_message([&] { select(scene.x_a, scene.x_b, scene.K, bad); }, "confidence");
  bad = Options{};
  bad.motion_vector.lambda_policy = LambdaPolicy::kCalibrated;
  expect_message([&] { select(scene.x_a, scene.x_b, scene.K, bad); }, "calibrated_lambda");
  bad = Options{};
  bad.refine.max_iterations = 0;
  expect_message([&] { select(scene.x_a, scene.x_b, scene.K, bad); }, "refine.max_iterations");
}

TEST(Select, UnluckyDataGivesAStatus) {
  const Scene scene = make_scene(SceneOptions{});
  const Points2 five_a(scene.x_a.begin(), scene.x_a.begin() + 5);
  const Points2 five_b(scene.x_b.begin(), scene.x_b.begin() + 5);
  Selection s = select(five_a, five_b, scene.K);
  EXPECT_EQ(s.status, Status::kTooFewMatches);
  EXPECT_EQ(s.inlier_mask, Mask(5, 0));

  const Points2 identical(200, Point2(320, 240));
  s = select(identical, identical, scene.K);
  EXPECT_EQ(s.status, Status::kDegenerate);
  EXPECT_EQ(s.inlier_mask.size(), 200u);

  // No motion: judged against the identity, which every match fits.
  s = select(scene.x_a, scene.x_a, scene.K);
  EXPECT_EQ(s.status, Status::kNoMotion);
  EXPECT_EQ(s.verdicts, std::vector<Verdict>(scene.x_a.size(), Verdict::kKept));
  EXPECT_EQ(s.counts.kept, static_cast<int>(scene.x_a.size()));
  // Without model selection (paper mode) such a pair has no geometry: every verdict is
  // undetermined, and the counts say so.
  s = select(scene.x_a, scene.x_a, scene.K, Options::paper());
  EXPECT_EQ(s.status, Status::kNoMotion);
  EXPECT_EQ(s.verdicts, std::vector<Verdict>(scene.x_a.size(), Verdict::kUndetermined));
  EXPECT_EQ(s.counts.undetermined, static_cast<int>(scene.x_a.size()));
  EXPECT_EQ(s.counts.kept + s.counts.rejected_epipolar + s.counts.rejected_motion_vector, 0);

  Points2 line_a, line_b;
  for (int i = 0; i < 100; ++i) {
    line_a.emplace_back(3.0 * i, 2.0 * i);
    line_b.emplace_back(3.0 * i + 5, 2.0 * i + 1);
  }
  EXPECT_EQ(select(line_a, line_b, scene.K).status, Status::kDegenerate);
  EXPECT_EQ(select(Points2{}, Points2{}, scene.K).status, Status::kTooFewMatches);
}

TEST(Select, RandomMatchesGiveNoGeometry) {
  // 100 % random matches: whatever model RANSAC settles on, its support is what chance gives.
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    SceneOptions o;
    o.num_points = 300;
    o.outlier_ratio = 1.0;
    o.seed = seed;
    const Scene scene = make_scene(o);
    const Selection s = select(scene.x_a, scene.x_b, scene.K);
    EXPECT_EQ(s.status, Status::kNoStructure) << "seed " << seed << ", kept " << s.counts.kept;
    EXPECT_EQ(s.counts.kept, 0);
    EXPECT_EQ(s.counts.undetermined, static_cast<int>(scene.x_a.size())) << "seed " << seed;
    // No model is significant and the matches have no local structure, so RANSAC gives up
    // after the early give-up's samples; without the early give-up, after the hopeless bound's;
    // without either, it draws all its samples.
    EXPECT_EQ(s.ransac.iterations, Options{}.epipolar.structureless_give_up_iterations)
        << "seed " << seed;
    Options late;
    late.epipolar.structureless_give_up_iterations = 0;
    const Selection full = select(scene.x_a, scene.x_b, scene.K, late);
    EXPECT_EQ(full.ransac.iterations, late.degeneracy.hopeless_iterations);
    EXPECT_EQ(full.status, Status::kEstimationFailed) << "seed " << seed;
    Options patient;
    patient.degeneracy.hopeless_iterations = 0;
    EXPECT_EQ(select(scene.x_a, scene.x_b, scene.K, patient).ransac.iterations,
              patient.epipolar.ransac.max_iterations);
  }
  // 80 % mismatches among 250 matches: hard, but a geometry, which the early give-up must not
  // abandon.
  constexpr double kHardMinRigidKept = 0.9;
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    SceneOptions o;
    o.num_points = 250;
    o.noise_px = 0.5;
    o.outlier_ratio = 0.8;
    o.seed = seed;
    const Scene scene = make_scene(o);
    const Selection s = select(scene.x_a, scene.x_b, scene.K);
    ASSERT_EQ(s.status, Status::kOk) << "seed " << seed;
    int rigid = 0, kept = 0;
    for (std::size_t i = 0; i < scene.x_a.size(); ++i)
      if (!scene.is_outlier[i]) ++rigid, kept += s.inlier_mask[i];
    EXPECT_GE(kept, kHardMinRigidKept * rigid) << "seed " << seed;
  }
  // A structured pair that the first step of the give-up abandons goes on: with an early
  // give-up after a single sample, which finds no significant model at 70 % mismatches, RANSAC
  // sees the local structure, draws on and finds the geometry; random matches stop after that
  // one sample.
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    SceneOptions hard;
    hard.num_points = 300;
    hard.noise_px = 0.5;
    hard.outlier_ratio = 0.7;
    hard.seed = seed;
    const Scene scene = make_scene(hard);
    Options impatient;
    impatient.epipolar.structureless_give_up_iterations = 1;
    const Selection s = select(scene.x_a, scene.x_b, scene.K, impatient);
    ASSERT_EQ(s.status, Status::kOk) << "seed " << seed;
    EXPECT_GT(s.ransac.iterations, 1) << "seed " << seed;
    const ModeBounds bounds = mode_bounds().front();  // the default mode's
    EXPECT_LT(rotation_error_deg(s.R, scene.b_from_a.R), bounds.max_rot_err_deg) << seed;
    SceneOptions noise = hard;
    noise.outlier_ratio = 1.0;
    const Scene random = make_scene(noise);
    EXPECT_EQ(select(random.x_a, random.x_b, random.K, impatient).ransac.iterations, 1);
  }
  // Below 250 matches the local-structure test cannot see a rigid quarter of them: random
  // matches get the full give-up there.
  SceneOptions few;
  few.num_points = 200;
  few.outlier_ratio = 1.0;
  const Scene random = make_scene(few);
  const Selection few_random = select(random.x_a, random.x_b, random.K);
  EXPECT_EQ(few_random.ransac.iterations, Options{}.degeneracy.hopeless_iterations);
  EXPECT_EQ(few_random.status, Status::kEstimationFailed);
  // A small but real rigid set still passes: 20 noise-free matches.
  SceneOptions o;
  o.num_points = 20;
  const Scene scene = make_scene(o);
  EXPECT_EQ(select(scene.x_a, scene.x_b, scene.K).status, Status::kOk);
}

// A prior pose (MatchPriors::pose) is scored before RANSAC draws: with the true pose as the prior,
// a pair with 70 % mismatches comes out right from a single sample (without it, a single sample
// is all inliers with probability 0.3^5 = 0.24 %); a far prior is never adopted, so the result is
// the one without it, bit for bit.
constexpr double kPriorMinInlierKept = 0.97;
constexpr double kPriorMaxRotErrDeg = 0.15;

TEST(Select, APriorPoseNearTheTruthNeedsNoLuckySample) {
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    SceneOptions o;
    o.num_points = 400;
    o.outlier_ratio = 0.7;
    o.seed = seed;
    const Scene scene = make_scene(o);
    Options one_sample;
    one_sample.epipolar.ransac.min_iterations = 1;
    one_sample.epipolar.ransac.max_iterations = 1;
    MatchPriors priors;
    priors.pose = scene.b_from_a;
    const Selection s = select(scene.x_a, scene.x_b, scene.K, one_sample, priors);
    ASSERT_EQ(s.status, Status::kOk) << "seed " << seed;
    EXPECT_EQ(s.ransac.iterations, 1);
    EXPECT_GE(score(scene, s).inlier_kept, kPriorMinInlierKept) << "seed " << seed;
    EXPECT_GE(score(scene, s).outlier_recall, kMinOutlierRecall) << "seed " << seed;
    EXPECT_LT(rotation_error_deg(s.R, scene.b_from_a.R), kPriorMaxRotErrDeg) << "seed " << seed;
  }
}

// Two rigid motions in one pair (an instrument moving against the tissue): 330 matches move
// with one pose, 220 with another (0.5 px noise). With the rival search on, the selection keeps
// the larger group and reports the other as its rival; with random mismatches instead of the
// second group, or with the search off (the default), there is no rival.
constexpr double kRivalShare = 0.6;
constexpr double kMinRivalGroupFound = 0.95;  // of the second group's matches, in the rival
constexpr double kMaxRivalRotErrDeg = 0.5;
constexpr double kMaxRivalDirErrDeg = 3.0;

Scene second_motion(std::uint64_t seed, int points) {
  SceneOptions o;
  o.num_points = points;
  o.noise_px = 0.5;
  o.rotation = Eigen::Vector3d(-0.04, 0.02, 0.03);
  o.translation = Eigen::Vector3d(-0.1, 0.3, -0.05);
  o.seed = seed;
  return make_scene(o);
}

TEST(Select, ASecondRigidMotionOfSimilarSizeIsReportedAsARival) {
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    SceneOptions o;
    o.num_points = 330;
    o.noise_px = 0.5;
    o.seed = seed;
    const Scene first = make_scene(o);
    const Scene second = second_motion(seed + 50, 220);
    Points2 a = first.x_a, b = first.x_b;
    a.insert(a.end(), second.x_a.begin(), second.x_a.end());
    b.insert(b.end(), second.x_b.begin(), second.x_b.end());
    Options on;
    on.rival_share = kRivalShare;
    const Selection s = select(a, b, first.K, on);
    ASSERT_EQ(s.status, Status::kOk) << "seed " << seed;
    EXPECT_LT(rotation_error_deg(s.R, first.b_from_a.R), kMaxRotErrDeg) << "seed " << seed;
    ASSERT_TRUE(s.rival.has_value()) << "seed " << seed;
    int found = 0, wrong = 0;
    for (std::size_t i = 0; i < a.size(); ++i) {
      const bool in_second = i >= first.x_a.size();
      found += in_second && s.rival->inlier_mask[i];
      wrong += !in_second && s.rival->inlier_mask[i];
      EXPECT_FALSE(s.inlier_mask[i] && s.rival->inlier_mask[i]) << "match " << i;
    }
    EXPECT_GE(found, kMinRivalGroupFound * second.x_a.size()) << "seed " << seed;
    EXPECT_EQ(s.rival->support, found + wrong);
    EXPECT_LT(rotation_error_deg(s.rival->R, second.b_from_a.R), kMaxRivalRotErrDeg);
    EXPECT_LT(synthetic::direction_error_deg(s.rival->t, second.b_from_a.t), kMaxRivalDirErrDeg);

    EXPECT_FALSE(select(a, b, first.K).rival.has_value());
    EXPECT_FALSE(select(a, b, first.K, Options::paper()).rival.has_value());
  }
}

TEST(Select, RandomMismatchesAreNoRival) {
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    SceneOptions o;
    o.num_points = 600;
    o.noise_px = 0.5;
    o.outlier_ratio = 0.45;  // as many rejected as the share asks, so the search runs
    o.seed = seed;
    const Scene scene = make_scene(o);
    Options on;
    on.rival_share = kRivalShare;
    const Selection s = select(scene.x_a, scene.x_b, scene.K, on);
    ASSERT_EQ(s.status, Status::kOk);
    EXPECT_GE(s.counts.rejected_epipolar, kRivalShare * s.counts.final_epipolar);
    EXPECT_FALSE(s.rival.has_value()) << "seed " << seed << ": support " << s.rival->support;
  }
  Options bad;
  bad.rival_share = 1.5;
  const Scene scene = make_scene(SceneOptions{});
  EXPECT_THROW(select(scene.x_a, scene.x_b, scene.K, bad), InvalidInput);
}

// A coherent group: the rigid matches within kGroupRadiusPx of a point of image A, moved by
// kGroupShiftPx across their true epipolar lines, among 15 % random mismatches. Measured over
// seeds 1-3: 64-74 % of the group's rejections (the rest at its rim, where fewer than half of the
// neighbours belong to it) and none of the mismatches' are labelled coherent; the median of the
// group's offsets (signed Sampson distances) is within 0.15 px of the median Sampson distance of
// its rejected matches to the true F.
constexpr double kGroupRadiusPx = 90.0;
constexpr double kGroupShiftPx = 4.0;
constexpr double kMinGroupLabelled = 0.5;        // of the group's rejected matches
constexpr double kMaxMismatchLabelled = 0.05;    // of the rejected mismatches
constexpr double kGroupOffsetTolerancePx = 0.5;  // medians: the offsets against the true F's

TEST(Select, ACoherentGroupOffItsEpipolarLinesIsLabelledCoherentMotion) {
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    SceneOptions o;
    o.num_points = 800;
    o.noise_px = 0.5;
    o.outlier_ratio = 0.15;
    o.seed = seed;
    Scene scene = make_scene(o);
    const Point2 centre(0.3 * o.width, 0.4 * o.height);
    std::vector<bool> group(scene.x_a.size(), false);
    for (std::size_t i = 0; i < scene.x_a.size(); ++i) {
      if (scene.is_outlier[i] || (scene.x_a[i] - centre).norm() > kGroupRadiusPx) continue;
      const Eigen::Vector3d line = scene.F * scene.x_a[i].homogeneous();
      scene.x_b[i] += kGroupShiftPx * line.head<2>().normalized();
      group[i] = true;
    }
    const Selection s = select(scene.x_a, scene.x_b, scene.K);
    ASSERT_EQ(s.status, Status::kOk);
    int group_rejected = 0, group_labelled = 0, mismatch_rejected = 0, mismatch_labelled = 0,
        labelled = 0;
    std::vector<double> group_offsets,
        true_offsets;  // |offset|, and the Sampson distance to the true F
    for (std::size_t i = 0; i < scene.x_a.size(); ++i) {
      const bool coherent = s.verdicts[i] == Verdict::kCoherentMotion;
      labelled += coherent;
      EXPECT_EQ(coherent, !std::isnan(s.group_offset_px[i])) << i;
      if (coherent) {
        EXPECT_FALSE(s.inlier_mask[i]) << i;
      }
      const bool rejected = !s.inlier_mask[i] && s.verdicts[i] != Verdict::kUndetermined;
      if (group[i] && rejected) {
        ++group_rejected;
        group_labelled += coherent;
        if (coherent) group_offsets.push_back(std::abs(s.group_offset_px[i]));
        true_offsets.push_back(sampson_distance(scene.F, scene.x_a[i], scene.x_b[i]));
      }
      if (scene.kind[i] == synthetic::kMismatch && rejected) {
        ++mismatch_rejected;
        mismatch_labelled += coherent;
      }
    }
    const std::string where = "seed " + std::to_string(seed);
    ASSERT_GT(group_rejected, 20) << where;
    std::nth_element(group_offsets.begin(), group_offsets.begin() + group_offsets.size() / 2,
                     group_offsets.end());
    std::nth_element(true_offsets.begin(), true_offsets.begin() + true_offsets.size() / 2,
                     true_offsets.end());
    EXPECT_NEAR(group_offsets[group_offsets.size() / 2], true_offsets[true_offsets.size() / 2],
                kGroupOffsetTolerancePx)
        << where;
    EXPECT_GE(group_labelled, kMinGroupLabelled * group_rejected) << where;
    EXPECT_LE(mismatch_labelled, kMaxMismatchLabelled * mismatch_rejected) << where;
    EXPECT_EQ(s.counts.rejected_coherent, labelled) << where;
    expect_counts_match_verdicts(s, Options().motion_vector.keep_undetermined, where);
    // The label changes no decision.
    Options off;
    off.label_coherent_motion = false;
    const Selection plain = select(scene.x_a, scene.x_b, scene.K, off);
    EXPECT_EQ(plain.inlier_mask, s.inlier_mask) << where;
    EXPECT_EQ(plain.counts.rejected_coherent, 0) << where;
    for (Verdict v : plain.verdicts) EXPECT_NE(v, Verdict::kCoherentMotion) << where;
  }
}

// A scene of two planes with a step between them (depths 3 and 8 units, the left and the right
// half of image A), seen under a sideways motion with Gaussian keypoint noise, and kSlid of its
// matches slid by kSlidPx along their epipolar lines: they pass the epipolar test and, sliding
// away from the epipole, the motion-vector test, with the depth of another point. The depth test
// (Options::depth_outlier_sigmas) finds them against their neighbours' depths. The step between
// the planes is a depth edge: a rigid match within a grid cell of it may have most of its
// neighbours on the other side (seeds 21-27: 5-13 such matches, all within 40 px of the step),
// and none further away is dropped.
constexpr int kSlid = 30;
constexpr double kSlidPx = 12.0;
constexpr double kMinSlidFound = 0.8;      // of the slid matches (seeds 21-27: 24-29 of 30)
constexpr double kMaxRigidDropped = 0.02;  // of the others, by the depth test
constexpr double kStepAtPx = 320.0;        // x in image A
constexpr double kEdgeZonePx = 40.0;       // about a grid cell
TEST(Select, TheDepthTestFindsMatchesSlidAlongTheirEpipolarLines) {
  const Eigen::Matrix3d K = synthetic::default_K();
  Pose truth;
  truth.R = synthetic::rotation_from_axis_angle(Eigen::Vector3d(0.0, 0.01, 0.0));
  truth.t = Eigen::Vector3d(-1.0, 0.1, 0.05).normalized();
  constexpr double kBaseline = 0.4;  // depth units
  std::mt19937_64 rng(21);
  std::uniform_real_distribution<double> px(20.0, 620.0), py(20.0, 460.0);
  std::normal_distribution<double> noise(0.0, 0.3);
  Points2 x_a, x_b;
  while (x_a.size() < 800) {
    const Point2 a(px(rng), py(rng));
    const double depth = a.x() < kStepAtPx ? 3.0 : 8.0;
    const Eigen::Vector3d X = depth * (K.inverse() * a.homogeneous());
    const Point2 b = (K * (truth.R * X + kBaseline * truth.t)).hnormalized();
    if (b.x() < 0 || b.x() > 640 || b.y() < 0 || b.y() > 480) continue;
    x_a.push_back(a + Point2(noise(rng), noise(rng)));
    x_b.push_back(b + Point2(noise(rng), noise(rng)));
  }
  // Away from the epipole along the line through it: further along the motion.
  const Eigen::Vector3d e = K * truth.t;
  for (int i = 0; i < kSlid; ++i) {
    Point2& b = x_b[static_cast<std::size_t>(i)];
    const Point2 away = (e.z() * b - e.head<2>()).normalized() * (e.z() < 0 ? -1.0 : 1.0);
    b += kSlidPx * away;
  }
  Options plain;
  Options with_depth = plain;
  with_depth.depth_outlier_sigmas = 5.0;
  const Selection off = select(x_a, x_b, K, plain), on = select(x_a, x_b, K, with_depth);
  ASSERT_EQ(off.status, Status::kOk);
  ASSERT_EQ(on.status, Status::kOk);
  int slid_kept_off = 0, slid_dropped = 0, slid_depth = 0, rigid_depth = 0, away_from_edge = 0;
  for (std::size_t i = 0; i < x_a.size(); ++i) {
    EXPECT_NE(off.verdicts[i], Verdict::kDepthOutlier);
    const bool depth = on.verdicts[i] == Verdict::kDepthOutlier;
    if (depth) {
      EXPECT_FALSE(on.inlier_mask[i]);
    }
    if (static_cast<int>(i) < kSlid) {
      slid_kept_off += off.inlier_mask[i];
      slid_dropped += !on.inlier_mask[i];
      slid_depth += depth;
    } else {
      rigid_depth += depth;
      if (std::abs(x_a[i].x() - kStepAtPx) > kEdgeZonePx) away_from_edge += depth;
    }
  }
  EXPECT_GT(slid_kept_off, kSlid / 2);  // what the other tests let through
  EXPECT_GE(slid_dropped, kMinSlidFound * kSlid);
  EXPECT_EQ(away_from_edge, 0);
  EXPECT_LE(rigid_depth, kMaxRigidDropped * static_cast<double>(x_a.size() - kSlid));
  EXPECT_EQ(on.counts.rejected_depth, slid_depth + rigid_depth);
  expect_counts_match_verdicts(on, true, "depth test");
}

TEST(Select, AFarPriorPoseChangesNothing) {
  SceneOptions o;
  o.num_points = 400;
  o.outlier_ratio = 0.3;
  const Scene scene = make_scene(o);
  MatchPriors far;  // a quarter turn away, moving the other way
  far.pose =
      Pose{Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d(1, 1, 0).normalized()) * scene.b_from_a.R,
           -scene.b_from_a.t};
  const Selection without = select(scene.x_a, scene.x_b, scene.K);
  const Selection with = select(scene.x_a, scene.x_b, scene.K, Options{}, far);
  ASSERT_EQ(with.status, Status::kOk);
  EXPECT_EQ(with.inlier_mask, without.inlier_mask);
  EXPECT_EQ(with.R, without.R);
  EXPECT_EQ(with.t, without.t);
  EXPECT_EQ(with.ransac.iterations, without.ransac.iterations);
}

TEST(Select, RefusesABrokenPriorPose) {
  SceneOptions o;
  o.num_points = 50;
  const Scene scene = make_scene(o);
  auto refused = [&](const Pose& pose, const char* what) {
    MatchPriors priors;
    priors.pose = pose;
    try {
      select(scene.x_a, scene.x_b, scene.K, Options{}, priors);
      ADD_FAILURE() << "accepted a prior pose that " << what;
    } catch (const InvalidInput& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("prior pose"), std::string::npos) << e.what();
    }
  };
  refused(Pose{2.0 * Eigen::Matrix3d::Identity(), Eigen::Vector3d::UnitX()}, "not a rotation");
  refused(Pose{-Eigen::Matrix3d::Identity(), Eigen::Vector3d::UnitX()}, "not a rotation");
  refused(Pose{Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero()}, "t = 0");
  Pose nan{Eigen::Matrix3d::Identity(), Eigen::Vector3d::UnitX()};
  nan.t.y() = std::numeric_limits<double>::quiet_NaN();
  refused(nan, "non-finite");
}

TEST(CalibrateLambda, RigidPairsGiveTheirMeanAbsCos) {
  std::vector<RigidPair> noise_free, noisy;
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    SceneOptions o;
    o.seed = seed;
    Scene s = make_scene(o);
    noise_free.push_back({s.x_a, s.x_b, s.K});
    o.noise_px = 0.5;
    s = make_scene(o);
    noisy.push_back({s.x_a, s.x_b, s.K});
  }
  const double exact = calibrate_lambda(noise_free);
  EXPECT_NEAR(exact, 1.0, 1e-6);
  const double with_noise = calibrate_lambda(noisy);
  // Motion vectors are 20-50 px long here and the noise 0.5 px: angles of a degree or so.
  EXPECT_LT(with_noise, exact - 1e-5);
  EXPECT_GT(with_noise, 0.99);
  EXPECT_TRUE(std::isnan(calibrate_lambda({})));

  Options opt;
  opt.motion_vector.lambda_policy = LambdaPolicy::kCalibrated;
  opt.motion_vector.calibrated_lambda = with_noise;
  const Selection s = select(noisy[0].x_a, noisy[0].x_b, noisy[0].K, opt);
  ASSERT_EQ(s.status, Status::kOk);
  EXPECT_DOUBLE_EQ(s.lambda, with_noise);
}

// A scene whose keypoints come from two pyramid levels: a third of the matches has 3 times the
// noise of the rest (0.5 px), as ORB keypoints of level 6 (1.2^6 = 3.0) have against level 0.
struct TwoLevelScene {
  Scene scene;
  std::vector<double> scales;
};

TwoLevelScene two_level_scene(std::uint64_t seed) {
  SceneOptions o;
  o.num_points = 900;
  o.noise_px = 0.0;
  o.outlier_ratio = 0.2;
  o.seed = seed;
  TwoLevelScene t{make_scene(o), {}};
  std::mt19937_64 rng(seed + 100);
  std::normal_distribution<double> noise(0.0, 0.5);
  for (std::size_t i = 0; i < t.scene.x_a.size(); ++i) {
    const double s = i % 3 == 0 ? 3.0 : 1.0;
    t.scales.push_back(s);
    t.scene.x_a[i] += s * Point2(noise(rng), noise(rng));
    t.scene.x_b[i] += s * Point2(noise(rng), noise(rng));
  }
  return t;
}

// With one sigma, the coarse third's rigid matches (1.5 px noise) fall beyond 3 sigma of a noise
// estimate dominated by the fine ones, or beyond the 1.5 px epsilon gate: measured 28-34 % of them
// rejected over these seeds. With their scales, the test is the 3-sigma test it claims to be for
// both groups: measured 0.4-0.8 %.
constexpr double kMaxCoarseRigidRejectedWithScales = 0.03;
constexpr double kMinCoarseRigidRejectedOneSigma = 0.15;

TEST(Select, NoiseScalesKeepTheCoarseKeypointsOfARigidScene) {
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    const TwoLevelScene t = two_level_scene(seed);
    const Scene& scene = t.scene;
    MatchPriors priors;
    priors.noise_scales = t.scales;
    Options opt;
    opt.epipolar.ransac.seed = seed;
    const Selection with = select(scene.x_a, scene.x_b, scene.K, opt, priors);
    const Selection without = select(scene.x_a, scene.x_b, scene.K, opt);
    ASSERT_EQ(with.status, Status::kOk);
    ASSERT_EQ(without.status, Status::kOk);
    int coarse_rigid = 0, lost_with = 0, lost_without = 0, outliers = 0, caught_with = 0;
    for (std::size_t i = 0; i < scene.x_a.size(); ++i) {
      if (scene.is_outlier[i]) {
        ++outliers;
        caught_with += !with.inlier_mask[i];
        continue;
      }
      if (t.scales[i] == 1.0) continue;
      ++coarse_rigid;
      lost_with += !with.inlier_mask[i];
      lost_without += !without.inlier_mask[i];
    }
    EXPECT_LE(lost_with, kMaxCoarseRigidRejectedWithScales * coarse_rigid) << "seed " << seed;
    EXPECT_GE(lost_without, kMinCoarseRigidRejectedOneSigma * coarse_rigid) << "seed " << seed;
    // The mismatches are >= 5 px off their lines, beyond 3 sigma at either level.
    EXPECT_GE(caught_with, kMinOutlierRecall * outliers) << "seed " << seed;
    // sigma is reported for a scale-1 keypoint.
    EXPECT_NEAR(with.sigma_px, 0.5, 0.1) << "seed " << seed;
    EXPECT_LT(rotation_error_deg(with.R, scene.b_from_a.R), kMaxRotErrDeg) << "seed " << seed;
  }
}

// A scene whose keypoints' noise does not grow with their level: every match has 0.4 px, a third
// of them come from level 6 (scale 3.0), and 60 of those have B moved 4 px across its true
// epipolar line (a Sampson distance of about 2-3 px). Under the detector's model (share 1) the
// coarse gate is 4.5 px, and only the motion-vector test catches some of them; with a share of
// 0.25 the scale is sqrt(0.75 + 0.25 * 9) = 1.73 and the gate 2.6 px. Measured over these seeds:
// 33-49 of the 60 kept under share 1, 0-1 under 0.25; none of the 180 rigid coarse matches
// rejected under either.
struct LevelFreeScene {
  Scene scene;
  std::vector<double> scales;
  Mask slid;  // moved across its epipolar line
};

LevelFreeScene level_free_scene(std::uint64_t seed) {
  SceneOptions o;
  o.num_points = 900;
  o.outlier_ratio = 0.2;
  o.seed = seed;
  LevelFreeScene t{make_scene(o), {}, {}};
  std::mt19937_64 rng(seed + 200);
  std::normal_distribution<double> noise(0.0, 0.4);
  int slid = 0;
  for (std::size_t i = 0; i < t.scene.x_a.size(); ++i) {
    const bool coarse = i % 3 == 0;
    t.scales.push_back(coarse ? 3.0 : 1.0);
    t.scene.x_a[i] += Point2(noise(rng), noise(rng));
    t.scene.x_b[i] += Point2(noise(rng), noise(rng));
    const bool slide = coarse && !t.scene.is_outlier[i] && slid < 60;
    t.slid.push_back(slide);
    if (slide) {
      const Eigen::Vector3d line = t.scene.F * t.scene.x_a[i].homogeneous();
      t.scene.x_b[i] += 4.0 * line.head<2>().normalized();
      ++slid;
    }
  }
  return t;
}

constexpr int kSlidMatches = 60;
constexpr double kMinSlidKeptUnderTheDetectorModel = 0.4;
constexpr double kMaxSlidKeptWithAQuarterShare = 0.1;
constexpr double kMaxCoarseRigidRejected = 0.03;

TEST(Select, AQuarterOfTheNoiseScaledNarrowsTheCoarseGates) {
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    const LevelFreeScene t = level_free_scene(seed);
    const Scene& scene = t.scene;
    MatchPriors priors;
    priors.noise_scales = t.scales;
    Options detector;
    detector.epipolar.ransac.seed = seed;
    Options quarter = detector;
    quarter.scaled_noise_share = 0.25;
    const Selection d = select(scene.x_a, scene.x_b, scene.K, detector, priors);
    const Selection q = select(scene.x_a, scene.x_b, scene.K, quarter, priors);
    ASSERT_EQ(d.status, Status::kOk);
    ASSERT_EQ(q.status, Status::kOk);
    int slid = 0, slid_kept_d = 0, slid_kept_q = 0, coarse_rigid = 0, lost_d = 0, lost_q = 0;
    for (std::size_t i = 0; i < scene.x_a.size(); ++i) {
      if (t.slid[i]) {
        ++slid;
        slid_kept_d += d.inlier_mask[i];
        slid_kept_q += q.inlier_mask[i];
      } else if (!scene.is_outlier[i] && t.scales[i] > 1.0) {
        ++coarse_rigid;
        lost_d += !d.inlier_mask[i];
        lost_q += !q.inlier_mask[i];
      }
    }
    ASSERT_EQ(slid, kSlidMatches);
    EXPECT_GE(slid_kept_d, kMinSlidKeptUnderTheDetectorModel * slid) << "seed " << seed;
    EXPECT_LE(slid_kept_q, kMaxSlidKeptWithAQuarterShare * slid) << "seed " << seed;
    EXPECT_LE(lost_d, kMaxCoarseRigidRejected * coarse_rigid) << "seed " << seed;
    EXPECT_LE(lost_q, kMaxCoarseRigidRejected * coarse_rigid) << "seed " << seed;
  }
}

// A share of 0 makes every scale 1: the result of a call without noise scales.
TEST(Select, NoScaledNoiseShareIsACallWithoutNoiseScales) {
  const LevelFreeScene t = level_free_scene(4);
  MatchPriors priors;
  priors.noise_scales = t.scales;
  Options none;
  none.scaled_noise_share = 0.0;
  const Selection zero = select(t.scene.x_a, t.scene.x_b, t.scene.K, none, priors);
  const Selection without = select(t.scene.x_a, t.scene.x_b, t.scene.K, Options{});
  ASSERT_EQ(zero.status, Status::kOk);
  EXPECT_EQ(zero.verdicts, without.verdicts);
  EXPECT_EQ(zero.R, without.R);
  EXPECT_EQ(zero.sigma_px, without.sigma_px);
}

// The final passes' gate starts from final_epsilon_px; RANSAC keeps epipolar.epsilon_px. With
// 0.3 px of noise, 3 sigma stays below either epsilon, so the gates are the epsilons themselves.
TEST(Select, TheFinalGateStartsFromFinalEpsilon) {
  SceneOptions o;
  o.num_points = 600;
  o.noise_px = 0.3;
  o.outlier_ratio = 0.2;
  o.seed = 5;
  const Scene scene = make_scene(o);
  Options given;
  Options wider = given;
  wider.final_epsilon_px = 2.0;
  const Selection g = select(scene.x_a, scene.x_b, scene.K, given);
  const Selection w = select(scene.x_a, scene.x_b, scene.K, wider);
  ASSERT_EQ(g.status, Status::kOk);
  ASSERT_EQ(w.status, Status::kOk);
  EXPECT_EQ(g.epsilon_px, given.epipolar.epsilon_px);
  EXPECT_EQ(w.epsilon_px, 2.0);
  EXPECT_EQ(w.counts.epipolar_inliers, g.counts.epipolar_inliers);  // RANSAC's threshold
  EXPECT_GE(w.counts.final_epipolar, g.counts.final_epipolar);
}

TEST(Select, PaperModeIgnoresNoiseScales) {
  const TwoLevelScene t = two_level_scene(4);
  MatchPriors priors;
  priors.noise_scales = t.scales;
  const Selection with = select(t.scene.x_a, t.scene.x_b, t.scene.K, Options::paper(), priors);
  const Selection without = select(t.scene.x_a, t.scene.x_b, t.scene.K, Options::paper());
  EXPECT_EQ(with.inlier_mask, without.inlier_mask);
  EXPECT_EQ(with.R, without.R);
}

TEST(Options, PaperModeIsValidAndFaithful) {
  const Options p = Options::paper();
  std::string why;
  EXPECT_TRUE(p.validate(&why)) << why;
  EXPECT_EQ(p.motion_vector.lambda_policy, LambdaPolicy::kPairMean);
  EXPECT_EQ(p.refine.method, RefineMethod::kPoseOnly);
  EXPECT_EQ(p.epipolar.ransac.scoring, RansacScoring::kCount);
  EXPECT_FALSE(p.epipolar.ransac.sprt);
  EXPECT_FALSE(p.epipolar.prosac);
  EXPECT_FALSE(p.use_noise_scales);
  EXPECT_FALSE(p.adaptive_epsilon);
  EXPECT_TRUE(Options{}.validate(&why)) << why;
  Options bad;
  bad.epsilon_sigmas = 0.0;
  EXPECT_FALSE(bad.validate(&why));
  EXPECT_NE(why.find("epsilon_sigmas"), std::string::npos) << why;
  for (double share : {-0.1, 1.5, std::numeric_limits<double>::quiet_NaN()}) {
    Options b;
    b.scaled_noise_share = share;
    EXPECT_FALSE(b.validate(&why)) << share;
    EXPECT_NE(why.find("scaled_noise_share"), std::string::npos) << why;
  }
  for (double eps : {-1.0, std::numeric_limits<double>::infinity()}) {
    Options b;
    b.final_epsilon_px = eps;
    EXPECT_FALSE(b.validate(&why)) << eps;
    EXPECT_NE(why.find("final_epsilon_px"), std::string::npos) << why;
  }
  EXPECT_EQ(p.scaled_noise_share, 1.0);
  EXPECT_EQ(p.final_epsilon_px, 0.0);
}

// A K whose focal length is half the true one: no F = K^-T [t]x R K^-1 fits the rigid matches,
// so the calibrated pipeline loses a large share of them. With K's focal length kept
// (FocalMode::kGiven), the check falls back to the F fitted without K and judges by the epipolar
// test alone.
constexpr double kWrongKMinRigidKept = 0.97;
constexpr double kWrongKMaxRigidKeptWithoutCheck = 0.9;
constexpr double kWrongKFAgreement = 0.05;  // Frobenius distance of the unit-norm Fs
TEST(Select, AWrongKFallsBackToTheUncalibratedF) {
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    SceneOptions o;
    o.noise_px = 0.5;
    o.outlier_ratio = 0.3;
    o.rotation = Eigen::Vector3d(0.05, -0.08, 0.03);
    o.seed = seed;
    const Scene scene = make_scene(o);
    const Eigen::Matrix3d K = focal_scaled(scene.K, 0.5);
    Options checked;
    checked.focal.mode = FocalMode::kGiven;
    Options unchecked = checked;
    unchecked.check_calibration = false;
    const Selection s = select(scene.x_a, scene.x_b, K, checked);
    const Selection u = select(scene.x_a, scene.x_b, K, unchecked);
    ASSERT_EQ(s.status, Status::kOk) << "seed " << seed;
    EXPECT_EQ(s.calibration, Calibration::kUncalibrated) << "seed " << seed;
    EXPECT_EQ(u.calibration, Calibration::kGiven);
    EXPECT_EQ(s.counts.rejected_motion_vector, 0);  // a wrong K never rejects by motion
    int rigid = 0, kept = 0, kept_unchecked = 0, outliers = 0, caught = 0;
    for (std::size_t i = 0; i < scene.x_a.size(); ++i) {
      if (scene.is_outlier[i]) {
        ++outliers;
        caught += !s.inlier_mask[i];
      } else {
        ++rigid;
        kept += s.inlier_mask[i];
        kept_unchecked += u.inlier_mask[i];
      }
    }
    EXPECT_GE(kept, kWrongKMinRigidKept * rigid) << "seed " << seed;
    EXPECT_LE(kept_unchecked, kWrongKMaxRigidKeptWithoutCheck * rigid) << "seed " << seed;
    EXPECT_GE(caught, kMinOutlierRecall * outliers) << "seed " << seed;
    // The uncalibrated F is the true one, up to scale and sign.
    const double agree = std::min((s.F - scene.F).norm(), (s.F + scene.F).norm());
    EXPECT_LT(agree, kWrongKFAgreement) << "seed " << seed;
    // With the true K the check keeps the calibrated pipeline.
    EXPECT_EQ(select(scene.x_a, scene.x_b, scene.K, checked).calibration, Calibration::kGiven);
  }
  EXPECT_FALSE(Options::paper().check_calibration);
}

// The share that decides whether K fits (Options::calibrated_share). Under a small rotation a
// focal length half the true one costs the calibrated model only part of F's inliers (E holds
// 0.77-0.88 of them at seeds 1-6): the default share keeps K, COLMAP's 0.95 falls back to F, whose
// distance to the true F (unit norm) is 0.0007-0.0028 against 0.0075-0.0157 for the calibrated
// one. With the true K both keep it. K's focal length is kept (FocalMode::kGiven): the test is of
// the share alone.
constexpr double kColmapShare = 0.95;
constexpr double kStrictFCloser = 3.0;  // measured: 5.6-13 times closer
TEST(Select, TheCalibratedShareDecidesAMildlyWrongK) {
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    SceneOptions o;
    o.num_points = 300;
    o.noise_px = 0.5;
    o.outlier_ratio = 0.2;
    o.seed = seed;
    const Scene scene = make_scene(o);
    const Eigen::Matrix3d K = focal_scaled(scene.K, 0.5);
    Options share;
    share.focal.mode = FocalMode::kGiven;
    Options colmap = share;
    colmap.calibrated_share = kColmapShare;
    const Selection given = select(scene.x_a, scene.x_b, K, share);
    const Selection strict = select(scene.x_a, scene.x_b, K, colmap);
    ASSERT_EQ(given.status, Status::kOk) << "seed " << seed;
    ASSERT_EQ(strict.status, Status::kOk) << "seed " << seed;
    EXPECT_EQ(given.calibration, Calibration::kGiven) << "seed " << seed;
    EXPECT_EQ(strict.calibration, Calibration::kUncalibrated) << "seed " << seed;
    // The uncalibrated F is near the true one; the calibrated one cannot be.
    const auto distance = [&](const Eigen::Matrix3d& F) {
      return std::min((F - scene.F).norm(), (F + scene.F).norm());
    };
    EXPECT_LT(distance(strict.F), kWrongKFAgreement) << "seed " << seed;
    EXPECT_LT(kStrictFCloser * distance(strict.F), distance(given.F)) << "seed " << seed;
    EXPECT_EQ(select(scene.x_a, scene.x_b, scene.K, colmap).calibration, Calibration::kGiven)
        << "seed " << seed;
  }
  std::string why;
  for (double bad : {0.0, 1.5}) {
    Options o;
    o.calibrated_share = bad;
    EXPECT_FALSE(o.validate(&why));
    EXPECT_NE(why.find("calibrated_share"), std::string::npos) << why;
  }
}

// Real keypoints at full resolution carry 1-2 px of noise, three times the renderer's. The
// default mode's gate follows the noise measured on the pair; a fixed 1.5 px gate rejects a
// large share of the rigid matches there.
constexpr double kNoisyMinRigidKept = 0.97;          // adaptive gate
constexpr double kNoisyMaxRigidKeptFixedGate = 0.9;  // the fixed gate loses more than a tenth
TEST(Select, TheGateFollowsThePairsNoise) {
  for (const double noise_px : {1.0, 1.5}) {
    for (std::uint64_t seed = 1; seed <= 3; ++seed) {
      SceneOptions o;
      o.num_points = 600;
      o.noise_px = noise_px;
      o.outlier_ratio = 0.3;
      o.min_outlier_px = 10.0;  // beyond any gate the noise asks for
      o.seed = seed;
      const Scene scene = make_scene(o);
      Options fixed;
      fixed.adaptive_epsilon = false;
      const Selection adaptive = select(scene.x_a, scene.x_b, scene.K);
      const Selection gated = select(scene.x_a, scene.x_b, scene.K, fixed);
      ASSERT_EQ(adaptive.status, Status::kOk);
      int rigid = 0, kept = 0, kept_fixed = 0, outliers = 0, caught = 0;
      for (std::size_t i = 0; i < scene.x_a.size(); ++i) {
        if (scene.is_outlier[i]) {
          ++outliers;
          caught += !adaptive.inlier_mask[i];
        } else {
          ++rigid;
          kept += adaptive.inlier_mask[i];
          kept_fixed += gated.inlier_mask[i];
        }
      }
      EXPECT_GE(kept, kNoisyMinRigidKept * rigid) << noise_px << " px, seed " << seed;
      EXPECT_LE(kept_fixed, kNoisyMaxRigidKeptFixedGate * rigid) << noise_px << " px";
      EXPECT_GE(caught, kMinOutlierRecall * outliers) << noise_px << " px, seed " << seed;
      EXPECT_GT(adaptive.epsilon_px, fixed.epipolar.epsilon_px);
      EXPECT_EQ(gated.epsilon_px, fixed.epipolar.epsilon_px);
    }
  }
  // On a clean pair the gate stays the given one.
  SceneOptions clean;
  clean.noise_px = 0.2;
  clean.outlier_ratio = 0.3;
  const Scene scene = make_scene(clean);
  EXPECT_EQ(select(scene.x_a, scene.x_b, scene.K).epsilon_px, Options{}.epipolar.epsilon_px);
  EXPECT_EQ(select(scene.x_a, scene.x_b, scene.K, Options::paper()).epsilon_px,
            Options::paper().epipolar.epsilon_px);
}

// A wavy surface about 11 depth units away, seen by a camera that moves sideways by 0.04 of the
// depth and turns by 0.74 degrees about a random axis; 0.4 px of noise, the first 60 of 600
// matches random. rigid[i] = 1 for the others.
struct LateralPair {
  Points2 x_a, x_b;
  Mask rigid;
};
LateralPair lateral_pair(std::uint64_t seed, const Eigen::Matrix3d& K) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::normal_distribution<double> gauss(0.0, 1.0);
  const Eigen::Vector3d axis(gauss(rng), gauss(rng), gauss(rng));
  const Eigen::Matrix3d R = synthetic::rotation_from_axis_angle(axis.normalized() * 0.0129);
  const Eigen::Vector3d t = Eigen::Vector3d(0.91, 0.42, 0.0) * 0.448 +
                            0.02 * Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng));
  LateralPair p;
  constexpr int kMatches = 600, kMismatches = 60;
  for (int i = 0; i < kMatches; ++i) {
    const Eigen::Vector2d x(640.0 * u01(rng), 480.0 * u01(rng));
    const double depth = 11.4 + 4.0 * (u01(rng) - 0.5) + 1.5 * std::sin(x.x() / 100.0);
    const Eigen::Vector3d X = depth * (K.inverse() * x.homogeneous());
    Eigen::Vector2d x_b = (K * (R * X + t)).hnormalized();
    const Eigen::Vector2d x_a = x + 0.4 * Eigen::Vector2d(gauss(rng), gauss(rng));
    x_b += 0.4 * Eigen::Vector2d(gauss(rng), gauss(rng));
    if (i < kMismatches) x_b = Eigen::Vector2d(640.0 * u01(rng), 480.0 * u01(rng));
    p.x_a.push_back(x_a);
    p.x_b.push_back(x_b);
    p.rigid.push_back(i >= kMismatches ? 1 : 0);
  }
  return p;
}

// Under a focal length 2.5 times the true one, the first refine / re-score round of these pairs
// keeps 206-465 of the 540 rigid matches, and a second round refined on them keeps none: its
// pose fits the tests to no match (seeds 69, 105 and 111, found among 200 with the rounds
// unguarded). Such a round is undone (Options::refine_rounds), so the selection keeps what the
// first round kept. With the true K the rounds settle on their own and keep nearly every rigid
// match.
constexpr double kUndoneRoundFocalFactor = 2.5;
constexpr double kTrueKMinRigidKept = 0.95;
TEST(Select, ARoundThatLosesThePoseIsUndone) {
  Eigen::Matrix3d K;
  K << 520.0, 0.0, 320.0, 0.0, 520.0, 240.0, 0.0, 0.0, 1.0;
  for (const std::uint64_t seed : {69, 105, 111}) {
    const LateralPair p = lateral_pair(seed, K);
    const Eigen::Matrix3d wrong = focal_scaled(K, kUndoneRoundFocalFactor);
    Options once;
    once.refine_rounds = 1;
    const Selection first = select(p.x_a, p.x_b, wrong, once);
    const Selection s = select(p.x_a, p.x_b, wrong);
    ASSERT_EQ(s.status, Status::kOk) << "seed " << seed;
    int rigid = 0, kept_first = 0, kept = 0, kept_true_k = 0;
    const Selection truth = select(p.x_a, p.x_b, K);
    for (std::size_t i = 0; i < p.x_a.size(); ++i) {
      if (!p.rigid[i]) continue;
      ++rigid;
      kept_first += first.inlier_mask[i];
      kept += s.inlier_mask[i];
      kept_true_k += truth.inlier_mask[i];
    }
    EXPECT_GT(kept_first, rigid / 3) << "seed " << seed;
    EXPECT_EQ(kept, kept_first) << "seed " << seed;
    EXPECT_EQ(s.refine_rounds, 1) << "seed " << seed;
    EXPECT_GE(kept_true_k, kTrueKMinRigidKept * rigid) << "seed " << seed;
  }
}

// A still camera (a scope held still while an instrument works): the background stays put up
// to its keypoint noise, an instrument moves, and some matches are wrong. The median match moves
// less than DegeneracyOptions::no_motion_px, so the pair has no epipolar geometry, and the
// identity judges it: what moves is rejected, the rest kept.
constexpr double kStillNoisePx = 0.2;        // the background's keypoint noise, per coordinate
constexpr double kMinStillRigidKept = 0.99;  // of the background matches
constexpr double kMinMoverRecall = 0.99;     // of the instrument's matches, 6.7 px off
constexpr double kMinStillMismatchRecall = 0.95;
TEST(Select, AStillCameraRejectsWhatMovesAndKeepsTheRest) {
  std::mt19937_64 rng(31);
  std::uniform_real_distribution<double> x(0.0, 640.0), y(0.0, 480.0);
  std::normal_distribution<double> noise(0.0, kStillNoisePx);
  const Eigen::Matrix3d K = make_scene(SceneOptions{}).K;
  enum Kind { kBackground, kMover, kMismatch };
  Points2 x_a, x_b;
  std::vector<Kind> kind;
  for (int i = 0; i < 1000; ++i) {
    const Point2 a(x(rng), y(rng));
    const Kind k = i % 20 == 0 ? kMismatch : i % 10 < 3 ? kMover : kBackground;
    const Point2 jitter(noise(rng), noise(rng));
    const Point2 b = k == kMismatch ? Point2(x(rng), y(rng))
                     : k == kMover  ? Point2(a + Point2(6.0, -3.0) + jitter)
                                    : Point2(a + jitter);
    x_a.push_back(a);
    x_b.push_back(b);
    kind.push_back(k);
  }
  const Selection s = select(x_a, x_b, K);
  ASSERT_EQ(s.status, Status::kNoMotion);
  EXPECT_TRUE(s.R.isIdentity(0.0));
  EXPECT_TRUE(s.t.isZero(0.0));
  int counts[3] = {0, 0, 0}, kept[3] = {0, 0, 0};
  for (std::size_t i = 0; i < x_a.size(); ++i) {
    ++counts[kind[i]];
    kept[kind[i]] += s.inlier_mask[i];
    EXPECT_NE(s.verdicts[i], Verdict::kUndetermined);
  }
  EXPECT_GE(kept[kBackground], kMinStillRigidKept * counts[kBackground]);
  EXPECT_LE(kept[kMover], (1.0 - kMinMoverRecall) * counts[kMover]);
  EXPECT_LE(kept[kMismatch], (1.0 - kMinStillMismatchRecall) * counts[kMismatch]);
  expect_counts_match_verdicts(s, true, "still camera");
}

// Per-match doubles equal bit for bit, NaN where the other has NaN.
bool same_values(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (!(a[i] == b[i] || (std::isnan(a[i]) && std::isnan(b[i])))) return false;
  return true;
}

void expect_same_selection(const Selection& a, const Selection& b, const std::string& what) {
  SCOPED_TRACE(what);
  EXPECT_EQ(a.status, b.status);
  EXPECT_EQ(a.calibration, b.calibration);
  EXPECT_EQ(a.K, b.K);
  EXPECT_EQ(a.focal.used, b.focal.used);
  EXPECT_TRUE(
      same_values({a.focal.focal_px, a.focal.evidence}, {b.focal.focal_px, b.focal.evidence}));
  EXPECT_EQ(a.inlier_mask, b.inlier_mask);
  EXPECT_EQ(a.verdicts, b.verdicts);
  EXPECT_TRUE(same_values(a.sampson_px, b.sampson_px));
  EXPECT_TRUE(same_values(a.abs_cos_alpha, b.abs_cos_alpha));
  EXPECT_TRUE(same_values(a.group_offset_px, b.group_offset_px));
  EXPECT_TRUE(same_values(a.lambda_i, b.lambda_i));
  EXPECT_EQ(a.F, b.F);
  EXPECT_EQ(a.R, b.R);
  EXPECT_EQ(a.t, b.t);
  EXPECT_EQ(a.lambda, b.lambda);
  EXPECT_EQ(a.epsilon_px, b.epsilon_px);
  EXPECT_EQ(a.sigma_px, b.sigma_px);
  EXPECT_EQ(a.refine_rounds, b.refine_rounds);
  EXPECT_EQ(a.rival.has_value(), b.rival.has_value());
  EXPECT_EQ(a.ransac.iterations, b.ransac.iterations);
  const StageCounts &p = a.counts, &q = b.counts;
  EXPECT_EQ(std::vector<int>({p.matches, p.epipolar_inliers, p.in_front, p.motion_vector_kept,
                              p.refined_points, p.final_epipolar, p.kept, p.rejected_epipolar,
                              p.rejected_motion_vector, p.undetermined, p.rejected_coherent,
                              p.rejected_backward}),
            std::vector<int>({q.matches, q.epipolar_inliers, q.in_front, q.motion_vector_kept,
                              q.refined_points, q.final_epipolar, q.kept, q.rejected_epipolar,
                              q.rejected_motion_vector, q.undetermined, q.rejected_coherent,
                              q.rejected_backward}));
}

// A Selection written again by select() holds exactly what a call on a new thread returns,
// whatever the call before left in it or in the thread's working storage: a larger pair, a
// smaller one, a pair with no geometry, a K that does not fit.
TEST(Select, ASelectionWrittenAgainEqualsAFreshOne) {
  SceneOptions large;
  large.num_points = 20000;  // per-match buffers above the scratch cache's 64 KiB
  large.noise_px = 0.8;
  large.outlier_ratio = 0.3;
  large.seed = 5;
  SceneOptions small = large;
  small.num_points = 700;
  small.nonrigid_ratio = 0.2;
  small.seed = 6;
  SceneOptions tiny = small;
  tiny.num_points = 5;          // too few matches
  SceneOptions turned = large;  // the scene of AWrongKFallsBackToTheUncalibratedF, larger
  turned.noise_px = 0.5;
  turned.rotation = Eigen::Vector3d(0.05, -0.08, 0.03);
  turned.seed = 1;
  const Scene scenes[] = {make_scene(large), make_scene(small), make_scene(tiny),
                          make_scene(turned)};
  const Eigen::Matrix3d wrong_K = focal_scaled(scenes[3].K, 0.5);
  struct Case {
    int scene;
    const Eigen::Matrix3d* K;
    const char* what;
  };
  const Case cases[] = {{0, &scenes[0].K, "large"}, {1, &scenes[1].K, "small after large"},
                        {2, &scenes[2].K, "tiny"},  {0, &scenes[0].K, "large after tiny"},
                        {3, &wrong_K, "wrong K"},   {1, &scenes[1].K, "small after wrong K"}};
  Selection reused;
  for (const Case& c : cases) {
    const Scene& scene = scenes[c.scene];
    select(scene.x_a, scene.x_b, *c.K, Options{}, MatchPriors{}, &reused);
    // The reference: a call on a new thread, whose working storage holds nothing yet.
    Selection fresh;
    std::thread([&] { fresh = select(scene.x_a, scene.x_b, *c.K); }).join();
    expect_same_selection(reused, fresh, c.what);
    if (c.K == &wrong_K) {
      EXPECT_EQ(fresh.calibration, Calibration::kEstimated);  // the focal estimate's path
    }
  }
  EXPECT_EQ(reused.counts.matches, 700);
  EXPECT_EQ(reused.status, Status::kOk);
  const Selection tiny_selection = select(scenes[2].x_a, scenes[2].x_b, scenes[2].K);
  EXPECT_EQ(tiny_selection.status, Status::kTooFewMatches);
  EXPECT_THROW(select(scenes[0].x_a, scenes[0].x_b, scenes[0].K, Options{}, MatchPriors{}, nullptr),
               InvalidInput);
  // Bad input throws before the selection is touched.
  const Selection before = reused;
  Points2 short_b = scenes[1].x_b;
  short_b.pop_back();
  EXPECT_THROW(select(scenes[1].x_a, short_b, scenes[1].K, Options{}, MatchPriors{}, &reused),
               InvalidInput);
  expect_same_selection(reused, before, "after bad input");
}

// Two cameras: B's pixels are the scene's B pixels seen through another K (a longer focal length
// and a shifted principal point), x_B = K_b K_a^-1 x. The two-camera call must then find what the
// one-camera call finds on the scene itself, and give F and the epipole in B's pixels.
constexpr double kTwoCameraFocalRatio = 1.6;
constexpr double kMinRigidKept = 0.95;  // rigid matches kept, of all rigid ones
// |F - K_b^-T [t]x R K_a^-1| of the returned F, R and t (unit norms, up to sign): round-off.
constexpr double kTwoCameraFAgreement = 1e-9;
TEST(Select, TwoCamerasAreJudgedAsTheirOwnRays) {
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    SceneOptions o;
    o.num_points = 600;
    o.noise_px = 0.5;
    o.outlier_ratio = 0.3;
    o.seed = seed;
    const Scene scene = make_scene(o);
    const Eigen::Matrix3d K_a = scene.K;
    Eigen::Matrix3d K_b = focal_scaled(K_a, kTwoCameraFocalRatio);
    K_b(0, 2) += 25.0;
    K_b(1, 2) -= 15.0;
    const Eigen::Matrix3d M = K_b * K_a.inverse();
    Points2 x_b;
    for (const Point2& x : scene.x_b) x_b.push_back((M * x.homogeneous()).hnormalized());

    const Selection two = select(scene.x_a, x_b, K_a, K_b);
    ASSERT_EQ(two.status, Status::kOk) << "seed " << seed;
    EXPECT_EQ(two.calibration, Calibration::kGiven) << "seed " << seed;
    EXPECT_LT(rotation_error_deg(two.R, scene.b_from_a.R), kMaxRotErrDeg) << "seed " << seed;
    int rigid = 0, kept = 0, outliers = 0, caught = 0;
    for (std::size_t i = 0; i < x_b.size(); ++i) {
      if (scene.is_outlier[i]) {
        ++outliers;
        caught += !two.inlier_mask[i];
      } else {
        ++rigid;
        kept += two.inlier_mask[i];
      }
    }
    EXPECT_GE(kept, kMinRigidKept * rigid) << "seed " << seed;
    EXPECT_GE(caught, kMinOutlierRecall * outliers) << "seed " << seed;
    // F and the epipole in B's own pixels: F = K_b^-T [t]x R K_a^-1, e = K_b t.
    Eigen::Matrix3d F_b =
        K_b.inverse().transpose() * essential_from_pose(Pose{two.R, two.t}) * K_a.inverse();
    F_b /= F_b.norm();
    EXPECT_LT(std::min((two.F - F_b).norm(), (two.F + F_b).norm()), kTwoCameraFAgreement)
        << "seed " << seed;
    EXPECT_LT((two.epipole - K_b * two.t).norm(), 1e-9 * (K_b * two.t).norm()) << "seed " << seed;

    // One K for both images does not fit: the calibration check falls back to F.
    EXPECT_EQ(select(scene.x_a, x_b, K_a).calibration, Calibration::kUncalibrated)
        << "seed " << seed;
    // The same K twice is the one-camera call, to the bit.
    const Selection one = select(scene.x_a, scene.x_b, K_a);
    const Selection same = select(scene.x_a, scene.x_b, K_a, K_a);
    EXPECT_EQ(same.inlier_mask, one.inlier_mask);
    EXPECT_EQ(same.R, one.R);
    EXPECT_EQ(same.F, one.F);
  }
}

TEST(Select, TwoCamerasNameTheKThatIsNoIntrinsicMatrix) {
  const Scene scene = make_scene(SceneOptions{});
  Eigen::Matrix3d bad = scene.K;
  bad(1, 1) = -1.0;
  for (bool second : {false, true}) {
    try {
      select(scene.x_a, scene.x_b, second ? scene.K : bad, second ? bad : scene.K);
      ADD_FAILURE() << "no exception";
    } catch (const InvalidInput& e) {
      EXPECT_NE(std::string(e.what()).find(second ? "K_b is not" : "K_a is not"), std::string::npos)
          << e.what();
    }
  }
}

// A camera that pans by a degree and moves a little sideways, seen through a K whose focal length
// is 30 % too long (a nominal K): the matches leave the rotation less determined than the
// keypoint noise, and under the wrong focal length the compensated points of far and near
// matches move by different amounts along their lines. Without the refined rotation's
// uncertainty the motion-vector test drops rigid matches for it; with it
// (MotionVectorOptions::rotation_uncertainty, video_select_options()) it drops fewer, and on no
// scene more. Over seeds 1-20, 53 rigid matches dropped without it and 7 with it.
constexpr int kPanSeeds = 20;
constexpr int kMinRigidDroppedWithout = 30;    // the scenes show the effect
constexpr double kMaxShareDroppedWith = 0.25;  // of those dropped without it

TEST(Select, TheRotationsUncertaintyKeepsTheRigidMatchesOfAPan) {
  EXPECT_FALSE(Options().motion_vector.rotation_uncertainty);  // a pair's default: off
  EXPECT_TRUE(video_select_options().motion_vector.rotation_uncertainty);
  int dropped[2] = {0, 0};  // rigid matches rejected by the motion-vector test: without, with
  for (std::uint64_t seed = 1; seed <= kPanSeeds; ++seed) {
    SceneOptions o;
    o.num_points = 600;
    o.noise_px = 0.5;
    o.seed = seed;
    o.rotation = Eigen::Vector3d(0.0017, 0.0175, 0.0009);
    o.translation = Eigen::Vector3d(0.12, 0.0, 0.02);
    o.min_depth = 6.0;
    o.max_depth = 20.0;
    const Scene scene = make_scene(o);
    const Eigen::Matrix3d K = focal_scaled(scene.K, 1.3);
    int per_scene[2] = {0, 0};
    for (int with = 0; with < 2; ++with) {
      Options options = video_select_options();
      options.focal.mode = FocalMode::kGiven;
      options.motion_vector.rotation_uncertainty = with == 1;
      options.epipolar.ransac.seed = seed;
      const Selection s = select(scene.x_a, scene.x_b, K, options);
      ASSERT_EQ(s.status, Status::kOk) << "seed " << seed;
      for (std::size_t i = 0; i < scene.x_a.size(); ++i)
        per_scene[with] += s.verdicts[i] == Verdict::kMotionVectorOutlier;
    }
    EXPECT_LE(per_scene[1], per_scene[0]) << "seed " << seed;
    dropped[0] += per_scene[0];
    dropped[1] += per_scene[1];
  }
  EXPECT_GE(dropped[0], kMinRigidDroppedWithout);
  EXPECT_LE(dropped[1], kMaxShareDroppedWith * dropped[0]);
}

}  // namespace
}  // namespace mvfilter
