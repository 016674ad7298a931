#include "mvfilter/motion_vector.h"

#include <Eigen/Geometry>
#include <cmath>
#include <limits>

#include "internal/checks.h"

namespace mvfilter {

const char* to_string(LambdaPolicy policy) {
  switch (policy) {
    case LambdaPolicy::kFixed:
      return "fixed";
    case LambdaPolicy::kPairMean:
      return "pair-mean";
    case LambdaPolicy::kCalibrated:
      return "calibrated";
  }
  return "unknown";
}

bool MotionVectorOptions::validate(std::string* why) const {
  auto fail = [why](const char* msg) {
    if (why) *why = msg;
    return false;
  };
  if (!(lambda >= 0.0 && lambda <= 1.0)) return fail("motion_vector.lambda must be in [0, 1]");
  if (lambda_policy == LambdaPolicy::kCalibrated &&
      !(calibrated_lambda >= 0.0 && calibrated_lambda <= 1.0))
    return fail(
        "motion_vector.calibrated_lambda must be in [0, 1] with LambdaPolicy::kCalibrated "
        "(set it from calibrate_lambda())");
  if (!(min_motion_px >= 0.0) || !std::isfinite(min_motion_px))
    return fail("motion_vector.min_motion_px must be a finite number >= 0");
  if (!(min_epipole_distance_px >= 0.0) || !std::isfinite(min_epipole_distance_px))
    return fail("motion_vector.min_epipole_distance_px must be a finite number >= 0");
  return true;
}

bool abs_cos_alpha(const Point2& x_a_rotated, const Point2& x_b, const Eigen::Vector3d& e,
                   double min_motion_px, double min_epipole_distance_px, double* abs_cos) {
  const Eigen::Vector2d mv = x_b - x_a_rotated;
  const double mv_norm = mv.norm();
  if (!(mv_norm > min_motion_px) || mv_norm == 0.0) return false;
  // l = x_b x e; (l_1, l_2) is the line's normal, |(l_1, l_2)| = |e_z| * |x_b - e| for finite e.
  const Eigen::Vector3d l = x_b.homogeneous().cross(e);
  const double n_norm = std::hypot(l.x(), l.y());
  if (!(n_norm > std::abs(e.z()) * min_epipole_distance_px) || n_norm == 0.0) return false;
  // |MV . d| with d = (l_2, -l_1).
  const double c = std::abs(mv.x() * l.y() - mv.y() * l.x()) / (mv_norm * n_norm);
  *abs_cos = std::min(c, 1.0);
  return true;
}

MotionVectorResult motion_vector_test(const CompensationResult& compensated, const Points2& x_b,
                                      const Eigen::Vector3d& epipole, const Mask& candidates,
                                      const MotionVectorOptions& options) {
  internal::check_matches(compensated.x_a_rotated, x_b);
  const std::size_t n = x_b.size();
  if (compensated.valid.size() != n || (!candidates.empty() && candidates.size() != n))
    throw InvalidInput("motion_vector_test: mask sizes differ from the number of matches");
  if (!epipole.allFinite() || epipole.isZero(0.0))
    throw InvalidInput("motion_vector_test: the epipole must be finite and non-zero");
  std::string why;
  internal::check_options(options.validate(&why), why);

  MotionVectorResult r;
  r.abs_cos_alpha.assign(n, std::numeric_limits<double>::quiet_NaN());
  r.verdicts.assign(n, Verdict::kEpipolarOutlier);
  r.keep.assign(n, 0);
  double sum = 0.0;
  int determined = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!candidates.empty() && !candidates[i]) continue;
    ++r.num_tested;
    double c;
    if (compensated.valid[i] &&
        abs_cos_alpha(compensated.x_a_rotated[i], x_b[i], epipole, options.min_motion_px,
                      options.min_epipole_distance_px, &c)) {
      r.abs_cos_alpha[i] = c;
      sum += c;
      ++determined;
    }
  }
  switch (options.lambda_policy) {
    case LambdaPolicy::kFixed:
      r.lambda = options.lambda;
      break;
    case LambdaPolicy::kCalibrated:
      r.lambda = options.calibrated_lambda;
      break;
    case LambdaPolicy::kPairMean:
      // Paper Sec. 3: lambda is the mean |cos alpha| of a rigid scene; here this pair's inliers.
      r.lambda = determined > 0 ? sum / determined : 0.0;
      break;
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (!candidates.empty() && !candidates[i]) continue;
    const double c = r.abs_cos_alpha[i];
    if (std::isnan(c)) {
      r.verdicts[i] = Verdict::kUndetermined;
      r.keep[i] = options.keep_undetermined ? 1 : 0;
      ++r.num_undetermined;
    } else if (c < r.lambda) {
      r.verdicts[i] = Verdict::kMotionVectorOutlier;
      ++r.num_rejected;
    } else {
      r.verdicts[i] = Verdict::kKept;
      r.keep[i] = 1;
    }
  }
  for (std::uint8_t k : r.keep) r.num_kept += k;
  return r;
}

}  // namespace mvfilter
