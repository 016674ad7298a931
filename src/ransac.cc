#include "mvfilter/ransac.h"

#include <algorithm>
#include <cmath>

namespace mvfilter {

int ransac_required_iterations(double inlier_ratio, int sample_size, double confidence,
                               int min_iterations, int max_iterations) {
  if (inlier_ratio >= 1.0) return min_iterations;
  if (inlier_ratio <= 0.0) return max_iterations;
  const double p_good = std::pow(inlier_ratio, sample_size);
  const double denom = std::log1p(-p_good);
  if (!(denom < 0.0)) return max_iterations;  // p_good too small to register
  const double n = std::ceil(std::log(1.0 - confidence) / denom);
  if (!(n < static_cast<double>(max_iterations))) return max_iterations;
  return std::max(min_iterations, static_cast<int>(n));
}

bool RansacOptions::validate(std::string* why) const {
  auto fail = [why](const char* msg) {
    if (why) *why = msg;
    return false;
  };
  if (!(confidence > 0.0 && confidence < 1.0)) return fail("ransac.confidence must be in (0, 1)");
  if (min_iterations < 1) return fail("ransac.min_iterations must be >= 1");
  if (refit_rounds < 1) return fail("ransac.refit_rounds must be >= 1");
  if (!(final_refit_min_inlier_ratio >= 0.0 && final_refit_min_inlier_ratio <= 1.0))
    return fail("ransac.final_refit_min_inlier_ratio must be in [0, 1]");
  if (local_optimization_rounds < 1) return fail("ransac.local_optimization_rounds must be >= 1");
  if (local_optimization_points < 0)
    return fail("ransac.local_optimization_points must be >= 0 (0 = all)");
  if (give_up_iterations < 0) return fail("ransac.give_up_iterations must be >= 0 (0 = never)");
  if (!(give_up_inlier_ratio >= 0.0 && give_up_inlier_ratio <= 1.0))
    return fail("ransac.give_up_inlier_ratio must be in [0, 1]");
  if (!(prosac_stop_share >= 0.0 && prosac_stop_share <= 1.0))
    return fail("ransac.prosac_stop_share must be in [0, 1]");
  if (max_iterations < min_iterations)
    return fail("ransac.max_iterations must be >= ransac.min_iterations");
  return true;
}

}  // namespace mvfilter
