#include "internal/calibration.h"

#include <algorithm>

#include "internal/estimators.h"
#include "internal/stages.h"
#include "mvfilter/ransac.h"
#include "mvfilter/solvers.h"

namespace mvfilter {
namespace internal {
namespace {

constexpr double kNearMissBand = 4.0;
constexpr double kNearMissShare = 0.05;
// The search on all matches draws at most kSearchMargin times the samples that find, at the
// RANSAC confidence, an F holding 1 / calibrated_share times the calibrated model's inliers if
// one exists. The count assumes that every all-inlier sample gives that F; with noise, the eight
// points of many give a worse one (the kusvod2 pair zoom at RANSAC seed 3: 794 samples by the
// count, 1381 drawn before an F held 45 matches). Beyond kMaxFullSearchSamples (many mismatches:
// at 70 % of them about 30,000), the F is searched among the near set instead.
constexpr int kSearchMargin = 3;
constexpr int kMaxFullSearchSamples = 5000;
// The near set: the matches within this many epsilon of the calibrated model. It holds most of
// the rigid matches that a K a little off moves off their lines (on the four kusvod2 pairs whose
// K fails, 80-97 % of the F's inliers lie within 16 epsilon of the calibrated model) at a far
// higher inlier ratio than all matches. Its RANSAC draws at least kNearSetMinSamples samples:
// the calibrated model's own inliers dominate the set, and an F fitted to them alone stops the
// adaptive count early.
constexpr double kNearSetBand = 16.0;
constexpr int kNearSetMinSamples = 200;
// Least-squares refits of the near set's F over its inliers among all matches; each is kept only
// when it holds more of them.
constexpr int kGrowthRounds = 2;

// The F of the near set: RANSAC draws and scores on it, then the winner is counted on all matches
// and grown by least-squares refits over its inliers.
EpipolarResult near_set_f(const Points2& x_a, const Points2& x_b,
                          const std::vector<double>& calibrated_px, EpipolarOptions f_options,
                          const std::vector<double>& distances) {
  const double eps = f_options.epsilon_px;
  Points2 near_a, near_b;
  std::vector<double> near_distances;
  for (std::size_t i = 0; i < x_a.size(); ++i) {
    if (!(calibrated_px[i] < kNearSetBand * eps)) continue;
    near_a.push_back(x_a[i]);
    near_b.push_back(x_b[i]);
    if (!distances.empty()) near_distances.push_back(distances[i]);
  }
  f_options.ransac.min_iterations = std::max(f_options.ransac.min_iterations, kNearSetMinSamples);
  EpipolarResult f = estimate_epipolar_core(near_a, near_b, nullptr, f_options, near_distances);
  if (f.status != Status::kOk) return f;
  score_epipolar(x_a, x_b, eps, &f);
  for (int round = 0; round < kGrowthRounds; ++round) {
    Points2 in_a, in_b;
    for (std::size_t i = 0; i < x_a.size(); ++i)
      if (f.inlier_mask[i]) in_a.push_back(x_a[i]), in_b.push_back(x_b[i]);
    EpipolarResult grown = f;
    if (!eight_point(in_a, in_b, &grown.F)) break;
    grown.F /= grown.F.norm();
    score_epipolar(x_a, x_b, eps, &grown);
    if (!(grown.num_inliers > f.num_inliers)) break;
    f = std::move(grown);
  }
  return f;
}

}  // namespace

void check_calibration(const Points2& x_a, const Points2& x_b, const EpipolarResult& calibrated,
                       const EpipolarOptions& options, const std::vector<double>& distances,
                       double calibrated_share, bool always_fit, CalibrationCheck* out) {
  out->k_fits = true;
  clear_keeping_storage(&out->uncalibrated);
  CalibrationCheck& check = *out;
  const double eps = options.epsilon_px;
  int near_miss = 0;
  for (double d : calibrated.sampson_px) near_miss += d >= eps && d < kNearMissBand * eps;
  if (near_miss < kNearMissShare * calibrated.num_inliers && !always_fit) return;
  // K fails when an F holds more than num_inliers / calibrated_share matches: the inlier ratio
  // such an F would have, and the samples that find it.
  double ratio = static_cast<double>(calibrated.num_inliers) /
                 (calibrated_share * static_cast<double>(x_a.size()));
  if (!(ratio < 1.0)) {
    if (!always_fit) return;  // no F can hold that many
    ratio = static_cast<double>(calibrated.num_inliers) / static_cast<double>(x_a.size());
  }
  EpipolarOptions f_options = options;
  f_options.solver = MinimalSolver::kEightPoint;
  f_options.ransac.final_refit = true;
  const int samples = ransac_required_iterations(
      ratio, FundamentalEstimator::kSampleSize, options.ransac.confidence,
      options.ransac.min_iterations, options.ransac.max_iterations);
  const int budget = kSearchMargin * samples;
  if (budget <= kMaxFullSearchSamples) {
    f_options.ransac.max_iterations = std::min(budget, options.ransac.max_iterations);
    estimate_epipolar_core(x_a, x_b, nullptr, f_options, distances, nullptr, &check.uncalibrated);
  } else {
    check.uncalibrated = near_set_f(x_a, x_b, calibrated.sampson_px, f_options, distances);
  }
  check.k_fits = k_fits(calibrated.num_inliers, check.uncalibrated, calibrated_share);
}

bool k_fits(int calibrated_inliers, const EpipolarResult& uncalibrated, double calibrated_share) {
  return uncalibrated.status != Status::kOk ||
         !(calibrated_inliers < calibrated_share * uncalibrated.num_inliers);
}

}  // namespace internal
}  // namespace mvfilter
