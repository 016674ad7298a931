#include "internal/calibration.h"

#include "internal/stages.h"

namespace mvfilter {
namespace internal {
namespace {

constexpr double kNearMissBand = 4.0;
constexpr double kNearMissShare = 0.05;

}  // namespace

CalibrationCheck check_calibration(const Points2& x_a, const Points2& x_b,
                                   const EpipolarResult& calibrated, const EpipolarOptions& options,
                                   const std::vector<double>& distances, double calibrated_share) {
  CalibrationCheck check;
  const double eps = options.epsilon_px;
  int near_miss = 0;
  for (double d : calibrated.sampson_px) near_miss += d >= eps && d < kNearMissBand * eps;
  if (near_miss < kNearMissShare * calibrated.num_inliers) return check;
  EpipolarOptions f_options = options;
  f_options.solver = MinimalSolver::kEightPoint;
  f_options.ransac.final_refit = true;
  check.uncalibrated = estimate_epipolar_core(x_a, x_b, nullptr, f_options, distances);
  check.k_fits = check.uncalibrated.status != Status::kOk ||
                 !(calibrated.num_inliers < calibrated_share * check.uncalibrated.num_inliers);
  return check;
}

}  // namespace internal
}  // namespace mvfilter
