// The RANSAC template on a toy estimator (a 2D line), which also shows that the loop is generic
// over the minimal solver.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <random>

#include "internal/ransac_impl.h"

namespace mvfilter {
namespace {

using namespace internal;  // the RANSAC loop, estimators and kernels under test

// Line a x + b y + c = 0 with a^2 + b^2 = 1, from two points.
struct LineEstimator {
  using Model = Eigen::Vector3d;
  static constexpr int kSampleSize = 2;
  static constexpr int kMaxModels = 1;
  const std::vector<Eigen::Vector2d>& pts;
  int num_data() const { return static_cast<int>(pts.size()); }
  void solve_minimal(const int* s, std::vector<Model>* models) const {
    const Eigen::Vector2d d = pts[s[1]] - pts[s[0]];
    if (d.norm() == 0) return;
    const Eigen::Vector2d n(-d.y() / d.norm(), d.x() / d.norm());
    models->emplace_back(n.x(), n.y(), -n.dot(pts[s[0]]));
  }
  double squared_error(const Model& l, int i) const {
    const double r = l.x() * pts[i].x() + l.y() * pts[i].y() + l.z();
    return r * r;
  }
  bool refit(const std::vector<int>& in, Model* l) const {
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (int i : in) mean += pts[i];
    mean /= in.size();
    Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
    for (int i : in) cov += (pts[i] - mean) * (pts[i] - mean).transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);
    const Eigen::Vector2d n = eig.eigenvectors().col(0);
    *l = Eigen::Vector3d(n.x(), n.y(), -n.dot(mean));
    return true;
  }
};

std::vector<Eigen::Vector2d> line_with_outliers(int n, double outlier_ratio, std::uint64_t seed,
                                                std::vector<int>* truth) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-100, 100);
  std::normal_distribution<double> noise(0, 0.1);
  std::vector<Eigen::Vector2d> pts;
  truth->clear();
  for (int i = 0; i < n; ++i) {
    const bool outlier = i < outlier_ratio * n;
    const double x = u(rng);
    // y = 0.5 x + 3; outliers are at least 5 units off the line.
    double y = 0.5 * x + 3 + noise(rng);
    if (outlier) y += (u(rng) > 0 ? 1 : -1) * (5 + std::abs(u(rng)));
    pts.emplace_back(x, y);
    truth->push_back(outlier ? 0 : 1);
  }
  return pts;
}

TEST(RansacRequiredIterations, MatchesTheClosedForm) {
  // log(1 - 0.99) / log(1 - 0.5^8) = 1176.6 -> 1177
  EXPECT_EQ(ransac_required_iterations(0.5, 8, 0.99, 1, 100000), 1177);
  EXPECT_EQ(ransac_required_iterations(0.5, 8, 0.99, 1, 500), 500);  // capped
  EXPECT_EQ(ransac_required_iterations(1.0, 8, 0.99, 7, 500), 7);    // floor
  EXPECT_EQ(ransac_required_iterations(0.0, 8, 0.99, 7, 500), 500);
  EXPECT_EQ(ransac_required_iterations(0.9, 2, 0.999, 1, 1000), 5);  // log(.001)/log(.19)=4.16
}

TEST(Ransac, FindsTheLineAndItsInliers) {
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    for (RansacScoring scoring : {RansacScoring::kMsac, RansacScoring::kCount}) {
      std::vector<int> truth;
      const auto pts = line_with_outliers(400, 0.4, seed, &truth);
      LineEstimator est{pts};
      RansacOptions opt;
      opt.seed = seed;
      opt.scoring = scoring;
      Eigen::Vector3d line;
      Mask mask;
      const RansacStats stats = ransac(est, 0.5, opt, &line, &mask);
      ASSERT_TRUE(stats.success) << "seed " << seed;
      int agree = 0;
      for (std::size_t i = 0; i < pts.size(); ++i) agree += mask[i] == truth[i];
      EXPECT_EQ(agree, 400) << "seed " << seed;  // outliers are 5 units off, noise is 0.1
      EXPECT_EQ(stats.num_inliers, 240) << "seed " << seed;
      // Slope -a/b = 0.5.
      EXPECT_NEAR(-line.x() / line.y(), 0.5, 1e-3) << "seed " << seed;
      EXPECT_LT(stats.iterations, opt.max_iterations);
    }
  }
}

// A line estimator that records the refits it is asked for.
struct CountingLineEstimator : LineEstimator {
  mutable int refits = 0;
  mutable std::size_t largest_refit = 0;
  bool refit(const std::vector<int>& in, Model* l) const {
    ++refits;
    largest_refit = std::max(largest_refit, in.size());
    return LineEstimator::refit(in, l);
  }
};

// With more data than LO's working set (4 x local_optimization_points), LO selects and compares
// on the working set, but the result's score and inlier count are those of all data.
constexpr double kScoreRelTol = 1e-9;

TEST(Ransac, LocalOptimizationOnAWorkingSetScoresTheResultOnAllData) {
  for (std::uint64_t seed : {4u, 5u, 6u}) {
    std::vector<int> truth;
    const auto pts = line_with_outliers(5000, 0.4, seed, &truth);
    CountingLineEstimator est{{pts}};
    RansacOptions opt;
    opt.seed = seed;
    opt.final_refit = false;
    opt.local_optimization_points = 64;  // working set: 256 of the 5000
    Eigen::Vector3d line = Eigen::Vector3d::Zero();
    Mask mask;
    const double tau = 0.5;
    const RansacStats stats = ransac(est, tau, opt, &line, &mask);
    ASSERT_TRUE(stats.success) << "seed " << seed;
    EXPECT_GT(est.refits, 0) << "seed " << seed;
    EXPECT_LE(est.largest_refit, 64u) << "seed " << seed;
    double cost = 0.0;
    int inliers = 0;
    for (int i = 0; i < est.num_data(); ++i) {
      const double r2 = est.squared_error(line, i);
      cost += std::min(r2, tau * tau);
      inliers += r2 < tau * tau;
    }
    EXPECT_NEAR(stats.score, cost, kScoreRelTol * cost) << "seed " << seed;
    EXPECT_EQ(stats.num_inliers, inliers) << "seed " << seed;
    EXPECT_EQ(stats.num_inliers, 3000) << "seed " << seed;
  }
}

// Residuals fixed per datum: datum i is an inlier of "model" m (a share in [0, 1]) when
// i / n < m, in a shuffled index order; counts the squared_error calls.
struct ShareEstimator {
  using Model = double;
  static constexpr int kSampleSize = 1;
  static constexpr int kMaxModels = 1;
  std::vector<double> rank;  // per datum, uniform in [0, 1)
  mutable long evaluations = 0;
  int num_data() const { return static_cast<int>(rank.size()); }
  double squared_error(const Model& share, int i) const {
    ++evaluations;
    return rank[static_cast<std::size_t>(i)] < share ? 0.0 : 1.0;
  }
};

// The SPRT tells good models from bad ones; a mediocre one (half the data, against a best holding
// 80 %) passes it, and it is the partial-count bail-out that drops it within a few hundred points.
// A model with as many inliers as the best is scored in full.
constexpr int kShareData = 5000;
constexpr long kMediocreMaxEvaluations = 400;

TEST(Ransac, PartialCountBailOutDropsAMediocreModelEarly) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  ShareEstimator est;
  for (int i = 0; i < kShareData; ++i) est.rank.push_back(u(rng));
  std::vector<int> order(kShareData);
  for (int i = 0; i < kShareData; ++i) order[i] = i;
  std::shuffle(order.begin(), order.end(), rng);
  internal::Sprt sprt(100.0);
  sprt.set_epsilon(0.8);
  ASSERT_TRUE(sprt.active());
  const double tau_sq = 0.5, inf = std::numeric_limits<double>::infinity();
  int inliers = 0;
  EXPECT_EQ(internal::score_model_sprt(est, 0.5, tau_sq, RansacScoring::kMsac, inf, 0.8, order,
                                       &sprt, &inliers),
            inf);
  EXPECT_LT(est.evaluations, kMediocreMaxEvaluations);
  EXPECT_EQ(sprt.delta(), 0.05);  // a bail-out is no SPRT rejection: delta is unchanged
  // A model with exactly the best's inlier count.
  int best_count = 0;
  for (const double r : est.rank) best_count += r < 0.8;
  est.evaluations = 0;
  const double cost = internal::score_model_sprt(est, 0.8, tau_sq, RansacScoring::kMsac, inf,
                                                 static_cast<double>(best_count) / kShareData,
                                                 order, &sprt, &inliers);
  EXPECT_LT(cost, inf);
  EXPECT_EQ(est.evaluations, kShareData);
  // Without a best (ratio 0) nothing is dropped.
  est.evaluations = 0;
  EXPECT_LT(internal::score_model_sprt(est, 0.5, tau_sq, RansacScoring::kMsac, inf, 0.0, order,
                                       &sprt, &inliers),
            inf);
  EXPECT_EQ(est.evaluations, kShareData);
}

TEST(Ransac, SameSeedSameResultOtherSeedOtherSamples) {
  std::vector<int> truth;
  const auto pts = line_with_outliers(300, 0.5, 9, &truth);
  LineEstimator est{pts};
  RansacOptions opt;
  opt.final_refit = false;  // compare the raw minimal models: refits converge to one optimum
  opt.local_optimization = false;
  opt.seed = 42;
  Eigen::Vector3d l1, l2, l3;
  Mask m1, m2, m3;
  const RansacStats s1 = ransac(est, 0.5, opt, &l1, &m1);
  const RansacStats s2 = ransac(est, 0.5, opt, &l2, &m2);
  EXPECT_EQ(m1, m2);
  EXPECT_EQ(l1, l2);
  EXPECT_EQ(s1.iterations, s2.iterations);
  opt.seed = 43;
  ransac(est, 0.5, opt, &l3, &m3);
  EXPECT_NE(l1, l3);  // a different minimal sample won, though its inliers may be the same
}

// PROSAC: with 95 % outliers and a cap of 30 samples, uniform sampling rarely draws two inliers
// (P = 1 - (1 - 0.05^2)^30 = 7 %); a ranking that puts the inliers in the top half (a noisy but
// informative quality, like descriptor distances) makes it likely.
constexpr int kProsacSeeds = 20;

TEST(Ransac, ProsacFindsTheLineWhenTheRankingIsInformative) {
  int prosac_found = 0, uniform_found = 0;
  for (std::uint64_t seed = 1; seed <= kProsacSeeds; ++seed) {
    std::vector<int> truth;
    const auto pts = line_with_outliers(400, 0.95, seed, &truth);
    LineEstimator est{pts};
    RansacOptions opt;
    opt.seed = seed;
    opt.min_iterations = 30;
    opt.max_iterations = 30;
    // Quality: inliers score in [0, 1), outliers in [0.5, 1.5): overlapping but informative.
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    std::vector<double> quality(pts.size());
    for (std::size_t i = 0; i < pts.size(); ++i) quality[i] = u(rng) + (truth[i] ? 0.0 : 0.5);
    std::vector<int> order(pts.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
    std::sort(order.begin(), order.end(), [&](int a, int b) { return quality[a] < quality[b]; });
    Eigen::Vector3d line = Eigen::Vector3d::Zero();
    Mask mask;
    auto found = [&](const RansacStats& st) {
      return st.success && st.num_inliers == 20 && std::abs(-line.x() / line.y() - 0.5) < 1e-2;
    };
    prosac_found += found(ransac(est, 0.5, opt, &line, &mask, order));
    uniform_found += found(ransac(est, 0.5, opt, &line, &mask));
  }
  EXPECT_GE(prosac_found, kProsacSeeds - 2);
  EXPECT_LT(uniform_found, prosac_found);
}

// The SPRT must not reject a true structure that holds few of the data: 5 % inliers, found with
// and without it.
TEST(Ransac, SprtKeepsALowInlierStructure) {
  for (const bool sprt : {true, false}) {
    std::vector<int> truth;
    const auto pts = line_with_outliers(400, 0.95, 3, &truth);
    LineEstimator est{pts};
    RansacOptions opt;
    opt.sprt = sprt;
    Eigen::Vector3d line = Eigen::Vector3d::Zero();
    Mask mask;
    const RansacStats st = ransac(est, 0.5, opt, &line, &mask);
    ASSERT_TRUE(st.success) << "sprt " << sprt;
    EXPECT_EQ(st.num_inliers, 20) << "sprt " << sprt;
    EXPECT_NEAR(-line.x() / line.y(), 0.5, 1e-2) << "sprt " << sprt;
  }
}

// Without an inlier mask (the caller scores the model itself) RANSAC returns the same model.
TEST(Ransac, ANullInlierMaskGivesTheSameModel) {
  std::vector<int> truth;
  const auto pts = line_with_outliers(500, 0.3, 7, &truth);
  LineEstimator est{pts};
  RansacOptions opt;
  opt.seed = 7;
  Eigen::Vector3d with_mask = Eigen::Vector3d::Zero(), without = Eigen::Vector3d::Zero();
  Mask mask;
  const RansacStats a = ransac(est, 0.5, opt, &with_mask, &mask);
  const RansacStats b = ransac(est, 0.5, opt, &without, nullptr);
  ASSERT_TRUE(a.success);
  ASSERT_TRUE(b.success);
  EXPECT_EQ(a.num_inliers, b.num_inliers);
  EXPECT_EQ(a.iterations, b.iterations);
  EXPECT_EQ(with_mask, without);
}

// A line estimator whose plausible() says yes to its first `plausible_calls` questions only, and
// that counts them.
struct PickyLineEstimator : LineEstimator {
  int plausible_calls = 0;
  mutable int calls = 0;
  mutable int scored = 0;
  bool plausible(const int*, const Model&) const { return calls++ < plausible_calls; }
  double squared_error(const Model& l, int i) const {
    ++scored;
    return LineEstimator::squared_error(l, i);
  }
};

// With the SPRT on, a model the estimator calls implausible is not scored while the SPRT is not
// active; once it is, every model is scored without asking. With the SPRT off (paper mode) the
// hook is not used at all.
TEST(Ransac, ImplausibleModelsAreSkippedOnlyUntilTheSprtIsActive) {
  std::vector<int> truth;
  const auto pts = line_with_outliers(500, 0.3, 8, &truth);
  RansacOptions opt;
  opt.seed = 8;
  Eigen::Vector3d line = Eigen::Vector3d::Zero();
  Mask mask;
  // Nothing plausible: no model is ever scored, so there is no result.
  PickyLineEstimator never{{pts}};
  EXPECT_FALSE(ransac(never, 0.5, opt, &line, &mask).success);
  EXPECT_EQ(never.scored, 0);
  EXPECT_EQ(never.calls, opt.max_iterations);
  // The same without the SPRT: the hook is ignored and the line is found.
  RansacOptions no_sprt = opt;
  no_sprt.sprt = false;
  PickyLineEstimator ignored{{pts}};
  ASSERT_TRUE(ransac(ignored, 0.5, no_sprt, &line, &mask).success);
  EXPECT_EQ(ignored.calls, 0);
  EXPECT_NEAR(-line.x() / line.y(), 0.5, 1e-3);
  // The first model plausible: once it is scored the SPRT is active and no model is asked again,
  // so the later ones, which the estimator would have called implausible, find the line.
  PickyLineEstimator once{{pts}};
  once.plausible_calls = 1;
  const RansacStats stats = ransac(once, 0.5, opt, &line, &mask);
  ASSERT_TRUE(stats.success);
  EXPECT_EQ(stats.num_inliers, 350);
  EXPECT_EQ(once.calls, 1);
  EXPECT_GT(stats.iterations, 1);
  EXPECT_NEAR(-line.x() / line.y(), 0.5, 1e-3);
}

// The final refit runs only for a best model holding at least final_refit_min_inlier_ratio of
// the data: the 70 % line is refitted under a bound of 0.6 and left as sampled under 0.8.
TEST(Ransac, FinalRefitOnlyAboveTheMinimumInlierRatio) {
  std::vector<int> truth;
  const auto pts = line_with_outliers(500, 0.3, 9, &truth);
  RansacOptions opt;
  opt.seed = 9;
  opt.local_optimization = false;  // only the final refit calls refit()
  Eigen::Vector3d line = Eigen::Vector3d::Zero();
  Mask mask;
  for (const double bound : {0.0, 0.6, 0.8}) {
    opt.final_refit_min_inlier_ratio = bound;
    CountingLineEstimator est{{pts}};
    const RansacStats stats = ransac(est, 0.5, opt, &line, &mask);
    ASSERT_TRUE(stats.success) << bound;
    EXPECT_EQ(stats.num_inliers, 350) << bound;
    if (bound < 0.7) {
      EXPECT_GT(est.refits, 0) << bound;
      EXPECT_EQ(est.largest_refit, 350u) << bound;
    } else {
      EXPECT_EQ(est.refits, 0) << bound;
      EXPECT_FALSE(stats.refit_accepted) << bound;
    }
  }
}

// Giving up: after give_up_iterations samples, a best model holding no more than the give-up
// share ends the search; a line that holds more carries on to the usual stopping rule.
TEST(Ransac, GivesUpOnAHopelessProblemOnly) {
  std::vector<int> truth;
  // Only outliers: points 5 units off a line in random directions, no line holds many.
  const auto noise = line_with_outliers(400, 1.0, 4, &truth);
  LineEstimator hopeless{noise};
  RansacOptions opt;
  opt.seed = 4;
  opt.min_iterations = 1;
  opt.max_iterations = 5000;
  opt.confidence = 0.999999;  // so that the usual rule alone would draw many samples
  Eigen::Vector3d line;
  Mask mask;
  const int full = ransac(hopeless, 0.5, opt, &line, &mask).iterations;
  opt.give_up_iterations = 100;
  opt.give_up_inlier_ratio = 0.5;  // far above what a chance line holds here
  EXPECT_EQ(ransac(hopeless, 0.5, opt, &line, &mask).iterations, 100);
  EXPECT_GT(full, 100);
  // A real line with 60 % of the data is not given up on.
  const auto pts = line_with_outliers(400, 0.4, 4, &truth);
  LineEstimator solvable{pts};
  const RansacStats stats = ransac(solvable, 0.5, opt, &line, &mask);
  EXPECT_TRUE(stats.success);
  EXPECT_EQ(stats.num_inliers, 240);
  opt.give_up_iterations = -1;
  std::string why;
  EXPECT_FALSE(opt.validate(&why));
  EXPECT_NE(why.find("give_up_iterations"), std::string::npos) << why;
}

TEST(Ransac, TooFewDataIsNoSuccess) {
  const std::vector<Eigen::Vector2d> pts = {Eigen::Vector2d(0, 0)};
  LineEstimator est{pts};
  Eigen::Vector3d line;
  Mask mask;
  const RansacStats stats = ransac(est, 1.0, RansacOptions{}, &line, &mask);
  EXPECT_FALSE(stats.success);
  EXPECT_EQ(mask.size(), 1u);
  EXPECT_EQ(mask[0], 0);
}

TEST(RansacOptions, ValidateNamesTheField) {
  std::string why;
  RansacOptions o;
  EXPECT_TRUE(o.validate(&why));
  o.confidence = 1.0;
  EXPECT_FALSE(o.validate(&why));
  EXPECT_NE(why.find("confidence"), std::string::npos);
  o = RansacOptions{};
  o.max_iterations = 5;
  EXPECT_FALSE(o.validate(&why));
  EXPECT_NE(why.find("max_iterations"), std::string::npos);
  o = RansacOptions{};
  o.final_refit_min_inlier_ratio = 1.5;
  EXPECT_FALSE(o.validate(&why));
  EXPECT_NE(why.find("final_refit_min_inlier_ratio"), std::string::npos);
}

}  // namespace
}  // namespace mvfilter
