#include "mvfilter/epipolar.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <string>

#include "internal/checks.h"
#include "internal/estimators.h"
#include "internal/geometry.h"
#include "internal/motion_consistency.h"
#include "internal/ransac_impl.h"
#include "internal/sampson.h"
#include "internal/scratch.h"
#include "internal/stages.h"

namespace mvfilter {

double sampson_distance(const Eigen::Matrix3d& F, const Point2& x_a, const Point2& x_b) {
  return std::sqrt(internal::sampson_squared(F, x_a, x_b));
}

bool EpipolarOptions::validate(std::string* why) const {
  if (!(epsilon_px > 0.0) || !std::isfinite(epsilon_px)) {
    if (why) *why = "epipolar.epsilon_px must be a finite number > 0";
    return false;
  }
  if (max_ransac_points != 0 && max_ransac_points < internal::FundamentalEstimator::kSampleSize) {
    if (why) *why = "epipolar.max_ransac_points must be 0 (all) or >= 8";
    return false;
  }
  if (structureless_give_up_iterations < 0) {
    if (why) *why = "epipolar.structureless_give_up_iterations must be >= 0 (0 = never)";
    return false;
  }
  return ransac.validate(why);
}

namespace {

// The local-structure test's bar: its count must beat the chance mean by this many standard
// deviations. A false "structure" only costs the full give-up; at 3 (about 4.2 Poisson
// deviations, with kStructureDispersion) a throwaway simulation of 400 random pairings per size
// (100 to 2000 matches, uniform and clustered points) never reached it.
constexpr double kStructureSigmas = 3.0;
// The early give-up needs this many matches. The test's excess grows as N w^2 for a rigid group
// of inlier ratio w; below about 250 matches it cannot tell a quarter of inliers, which the full
// give-up still finds, from none (rendered scenes of 64 matches at 70 % outliers, 60 seeds:
// 58 found with the full give-up, 40 with the early one at any size).
constexpr std::size_t kStructureMinMatches = 250;

// Whether the points spread by more than 1e-9 of their magnitude (root mean square distance from
// the centroid; no square root per point).
bool has_spread(const Points2& points) {
  if (points.empty()) return false;
  const Eigen::Vector2d centroid = internal::centroid(points);
  double sum_sq = 0.0;
  for (const Point2& p : points) sum_sq += (p - centroid).squaredNorm();
  const double floor = 1e-9 * (1.0 + centroid.norm());
  return sum_sq / static_cast<double>(points.size()) > floor * floor;
}

// The iteration stage of stage 2: RANSAC, with the give-up in two steps. Random matches (smoke, a
// camera cut, a wrong pair) have no model that beats chance, and the full give-up costs
// give_up_iterations minimal solves. So RANSAC first gives up after
// structureless_give_up_iterations samples; only when the matches have local structure (more
// pairs of them close together in both images than a random pairing gives) does it go on, with a
// fresh seed, for the rest of the give-up and iteration budgets. *structureless is set when it
// stops at the first step.
template <typename Estimator>
RansacStats ransac_or_give_up(const Estimator& est, const Points2& r_a, const Points2& r_b,
                              const EpipolarOptions& options, const std::vector<int>& order,
                              const Eigen::Matrix3d* initial, Eigen::Matrix3d* F,
                              bool* structureless) {
  *structureless = false;
  const RansacOptions& ransac = options.ransac;
  const int early = options.structureless_give_up_iterations;
  if (early <= 0 || ransac.give_up_iterations <= early || r_a.size() < kStructureMinMatches)
    return internal::ransac(est, options.epsilon_px, ransac, F, nullptr, order, initial);
  RansacOptions first = ransac;
  first.give_up_iterations = early;
  const RansacStats brief =
      internal::ransac(est, options.epsilon_px, first, F, nullptr, order, initial);
  if (!brief.gave_up) return brief;
  if (!internal::has_local_structure(r_a, r_b, kStructureSigmas)) {
    *structureless = true;
    return brief;
  }
  RansacOptions rest = ransac;
  rest.give_up_iterations -= brief.iterations;
  rest.max_iterations -= brief.iterations;
  rest.seed = ransac.seed ^ 0xd1b54a32d192ed03ULL;
  RansacStats stats = internal::ransac(est, options.epsilon_px, rest, F, nullptr, order, initial);
  stats.iterations += brief.iterations;
  return stats;
}

template <typename Estimator>
void run_ransac(const Estimator& est, const Points2& r_a, const Points2& r_b, const Points2& x_a,
                const Points2& x_b, const EpipolarOptions& options, const std::vector<int>& order,
                const Eigen::Matrix3d* initial, EpipolarResult* result) {
  Eigen::Matrix3d F = Eigen::Matrix3d::Zero();
  // No inlier mask from RANSAC: the model is scored on every match below.
  bool structureless;
  result->ransac = ransac_or_give_up(est, r_a, r_b, options, order, initial, &F, &structureless);
  if (structureless) {
    result->status = Status::kNoStructure;
    return;
  }
  if (!result->ransac.success) {
    result->status = Status::kEstimationFailed;
    return;
  }
  // The model is scored on every match, whether RANSAC saw all of them or a subsample.
  result->F = F;
  internal::score_epipolar(x_a, x_b, options.epsilon_px, result);
  result->status = Status::kOk;
}

// A uniform random subsample of max_points of the matches (seeded), for RANSAC on huge inputs.
std::vector<int> subsample(const Points2& x_a, const Points2& x_b, int max_points,
                           std::uint64_t seed, Points2* sub_a, Points2* sub_b) {
  internal::ScratchVector<int> index(x_a.size());
  for (std::size_t i = 0; i < index.size(); ++i) index[i] = static_cast<int>(i);
  std::mt19937_64 rng(seed ^ 0x9e3779b97f4a7c15ULL);
  for (int k = 0; k < max_points; ++k) {  // partial Fisher-Yates
    std::uniform_int_distribution<std::size_t> pick(static_cast<std::size_t>(k), index.size() - 1);
    std::swap(index[static_cast<std::size_t>(k)], index[pick(rng)]);
  }
  std::sort(index.begin(), index.begin() + max_points);  // keep the input order
  sub_a->resize(static_cast<std::size_t>(max_points));
  sub_b->resize(static_cast<std::size_t>(max_points));
  for (int k = 0; k < max_points; ++k) {
    (*sub_a)[static_cast<std::size_t>(k)] = x_a[static_cast<std::size_t>(index[k])];
    (*sub_b)[static_cast<std::size_t>(k)] = x_b[static_cast<std::size_t>(index[k])];
  }
  return std::vector<int>(index.begin(), index.begin() + max_points);
}

// The motion ranking, and PROSAC's rule with it, only where the global criterion draws many
// samples: when at least this share of kRankingProbes random matches has no neighbour moving
// with it (about the outlier ratio; at 45 % the global criterion asks for about 140 five-point
// samples). Below it, a ranking costs more than it saves (BM_Select/5000/10, fastest of three
// alternated runs: 1.1 ms uniform, 1.9 ms ranked).
constexpr double kRankingMinInconsistent = 0.45;
constexpr int kRankingProbes = 256;
// Under the ranking RANSAC draws at least this many samples: PROSAC's rule can otherwise end on
// a model of the ranking's dense top. On BM_Select/1000/50's scene it stopped after 20 samples
// with 410 epipolar inliers where the global criterion finds 498; with the floor, 498.
constexpr int kRankedMinSamples = 100;

// Indices 0 .. n - 1 of the matches `chosen` (all when empty), best (smallest distance) first.
std::vector<int> rank_by_distance(const std::vector<double>& distances,
                                  const std::vector<int>& chosen, std::size_t n) {
  std::vector<int> order(n);
  for (std::size_t k = 0; k < n; ++k) order[k] = static_cast<int>(k);
  auto d = [&](int k) {
    return distances[chosen.empty()
                         ? static_cast<std::size_t>(k)
                         : static_cast<std::size_t>(chosen[static_cast<std::size_t>(k)])];
  };
  std::stable_sort(order.begin(), order.end(), [&](int i, int j) { return d(i) < d(j); });
  return order;
}

EpipolarResult estimate(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d* K,
                        const EpipolarOptions& options, const std::vector<double>& distances) {
  internal::check_matches(x_a, x_b);
  internal::check_distances(distances, x_a.size(), "estimate_epipolar");
  if (K) internal::check_intrinsics(*K);
  std::string why;
  internal::check_options(options.validate(&why), why);
  return internal::estimate_epipolar_core(x_a, x_b, K, options, distances);
}

}  // namespace

void internal::score_epipolar(const Points2& x_a, const Points2& x_b, double epsilon_px,
                              EpipolarResult* result) {
  result->sampson_px.resize(x_a.size());
  result->inlier_mask.resize(x_a.size());
  internal::sampson_distances(result->F, x_a, x_b, result->sampson_px.data());
  result->num_inliers = 0;
  for (std::size_t i = 0; i < x_a.size(); ++i) {
    result->inlier_mask[i] = result->sampson_px[i] < epsilon_px ? 1 : 0;
    result->num_inliers += result->inlier_mask[i];
  }
}

EpipolarResult internal::estimate_epipolar_core(const Points2& x_a, const Points2& x_b,
                                                const Eigen::Matrix3d* K,
                                                const EpipolarOptions& options,
                                                const std::vector<double>& distances,
                                                const Eigen::Matrix3d* initial_F) {
  EpipolarResult result;
  estimate_epipolar_core(x_a, x_b, K, options, distances, initial_F, &result);
  return result;
}

void internal::clear_keeping_storage(EpipolarResult* result) {
  reset_keeping_storage(result, &EpipolarResult::inlier_mask, &EpipolarResult::sampson_px);
}

void internal::estimate_epipolar_core(const Points2& x_a, const Points2& x_b,
                                      const Eigen::Matrix3d* K, const EpipolarOptions& options,
                                      const std::vector<double>& distances,
                                      const Eigen::Matrix3d* initial_F, EpipolarResult* out) {
  clear_keeping_storage(out);
  EpipolarResult& result = *out;
  result.inlier_mask.assign(x_a.size(), 0);
  result.sampson_px.assign(x_a.size(), std::numeric_limits<double>::infinity());
  if (x_a.size() < static_cast<std::size_t>(internal::FundamentalEstimator::kSampleSize)) {
    result.status = Status::kTooFewMatches;
    return;
  }
  // RANSAC draws and scores on at most max_ransac_points matches, so its time does not grow
  // with N; the winner is then scored on all of them.
  Points2 sub_a, sub_b;
  const bool sampled = options.max_ransac_points > 0 &&
                       x_a.size() > static_cast<std::size_t>(options.max_ransac_points);
  std::vector<int> chosen;
  if (sampled)
    chosen = subsample(x_a, x_b, options.max_ransac_points, options.ransac.seed, &sub_a, &sub_b);
  const Points2& r_a = sampled ? sub_a : x_a;
  const Points2& r_b = sampled ? sub_b : x_b;
  result.ransac_points = static_cast<int>(r_a.size());
  // PROSAC when distances rank the matches, or (calibrated solvers) their motion consistency;
  // PROSAC's stopping rule with the latter only (EpipolarOptions::motion_ranking).
  std::vector<int> order;
  EpipolarOptions used = options;
  if (options.prosac && !distances.empty()) {
    order = rank_by_distance(distances, chosen, r_a.size());
    used.ransac.prosac_stop_share = 0.0;
  } else if (options.prosac && options.motion_ranking && K &&
             options.solver != MinimalSolver::kEightPoint) {
    order = internal::rank_when_inconsistent(r_a, r_b, options.ransac.seed, kRankingProbes,
                                             kRankingMinInconsistent);
    if (!order.empty())
      used.ransac.min_iterations = std::max(used.ransac.min_iterations, kRankedMinSamples);
  }
  if (!has_spread(r_a) || !has_spread(r_b)) {
    result.status = Status::kDegenerate;  // no spread in one of the images
    return;
  }
  if (K && options.solver == MinimalSolver::kFivePoint)
    run_ransac(internal::EssentialEstimator(r_a, r_b, *K), r_a, r_b, x_a, x_b, used, order,
               initial_F, &result);
  else if (K && options.solver == MinimalSolver::kSevenPoint)
    run_ransac(internal::SevenPointEssentialEstimator(r_a, r_b, *K), r_a, r_b, x_a, x_b, used,
               order, initial_F, &result);
  else
    run_ransac(internal::FundamentalEstimator(r_a, r_b), r_a, r_b, x_a, x_b, used, order, initial_F,
               &result);
}

EpipolarResult estimate_epipolar(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& K,
                                 const EpipolarOptions& options) {
  return estimate(x_a, x_b, &K, options, {});
}

EpipolarResult estimate_epipolar(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& K,
                                 const EpipolarOptions& options,
                                 const std::vector<double>& distances) {
  return estimate(x_a, x_b, &K, options, distances);
}

EpipolarResult estimate_epipolar(const Points2& x_a, const Points2& x_b,
                                 const EpipolarOptions& options) {
  return estimate(x_a, x_b, nullptr, options, {});
}

}  // namespace mvfilter
