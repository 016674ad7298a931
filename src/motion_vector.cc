#include "mvfilter/motion_vector.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

#include "internal/checks.h"
#include "internal/geometry.h"
#include "internal/scratch.h"
#include "internal/stages.h"
#include "internal/statistics.h"

namespace mvfilter {

const char* to_string(LambdaPolicy policy) {
  switch (policy) {
    case LambdaPolicy::kFixed:
      return "fixed";
    case LambdaPolicy::kPairMean:
      return "pair-mean";
    case LambdaPolicy::kCalibrated:
      return "calibrated";
    case LambdaPolicy::kNoiseCalibrated:
      return "noise-calibrated";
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
  if (!(noise_k > 0.0) || !std::isfinite(noise_k))
    return fail("motion_vector.noise_k must be a finite number > 0");
  if (!(noise_floor_px > 0.0) || !std::isfinite(noise_floor_px))
    return fail("motion_vector.noise_floor_px must be a finite number > 0");
  return true;
}

namespace {

// abs_cos_alpha with internal linkage, so that the test's loop inlines it.
bool angle_to_epipolar_line(const Point2& x_a_rotated, const Point2& x_b, const Eigen::Vector3d& e,
                            double min_motion_px, double min_epipole_distance_px, double* abs_cos) {
  // In squared lengths, so that one square root serves both norms (this runs per match, twice
  // per call of select()).
  const Eigen::Vector2d mv = x_b - x_a_rotated;
  const double mv_sq = mv.squaredNorm();
  if (!(mv_sq > min_motion_px * min_motion_px) || mv_sq == 0.0) return false;
  // l = x_b x e; (l_1, l_2) is the line's normal, |(l_1, l_2)| = |e_z| * |x_b - e| for finite e.
  const Eigen::Vector3d l = x_b.homogeneous().cross(e);
  const double n_sq = l.x() * l.x() + l.y() * l.y();  // no overflow below 1e150
  const double n_min = std::abs(e.z()) * min_epipole_distance_px;
  if (!(n_sq > n_min * n_min) || n_sq == 0.0) return false;
  // |MV . d| / (|MV| |d|) with d = (l_2, -l_1).
  const double c = std::abs(mv.x() * l.y() - mv.y() * l.x()) / std::sqrt(mv_sq * n_sq);
  *abs_cos = std::min(c, 1.0);
  return true;
}

}  // namespace

bool abs_cos_alpha(const Point2& x_a_rotated, const Point2& x_b, const Eigen::Vector3d& e,
                   double min_motion_px, double min_epipole_distance_px, double* abs_cos) {
  return angle_to_epipolar_line(x_a_rotated, x_b, e, min_motion_px, min_epipole_distance_px,
                                abs_cos);
}

double estimate_noise_sigma(const std::vector<double>& sampson_px, double window_px,
                            double floor_px, const std::vector<double>& noise_scales) {
  internal::check_noise_scales(noise_scales, sampson_px.size(), "estimate_noise_sigma");
  internal::ScratchVector<double> d;
  d.reserve(sampson_px.size());
  for (std::size_t i = 0; i < sampson_px.size(); ++i) {
    const double v = sampson_px[i] / internal::noise_scale(noise_scales, i);
    if (v < window_px) d.push_back(v);
  }
  if (d.empty()) return floor_px;
  // 1.4826 = 1 / Phi^-1(3/4): the MAD of a zero-mean Gaussian is 0.6745 sigma.
  return std::max(floor_px, 1.4826 * internal::median_in_place(&d, 0.0));
}

namespace {

// The noise-calibrated verdict of one match (see the header). Returns false when it has no
// rigid direction (x_a' on the epipole). *perp_ok / *along_ok say which test it passed;
// *lambda_i is written when lambda_i is not null.
// V (null: none) is the compensated point's covariance from the rotation's uncertainty
// (internal::RotationUncertainty), pixels^2.
bool calibrated_test(const Point2& x_a_rot, const Point2& x_b, const Eigen::Vector3d& e,
                     double sigma, double k, double min_epipole_distance_px,
                     const Eigen::Matrix2d* V, bool* perp_ok, bool* along_ok, double* lambda_i) {
  // With g = e_xy - e_z x_a' (the rigid direction, unnormalised): perp = |mv x g| / |g|,
  // along = mv.g / |g|, s = |e_z x_b - e_xy| / |g|. The comparisons below are these, squared and
  // multiplied through by |g|^2, so that a match costs one square root and one division.
  const Eigen::Vector2d g = e.head<2>() - e.z() * x_a_rot;
  const double g_sq = g.squaredNorm();
  // |x_a' - e| = |g| / |e_z| for finite e.
  const double g_min = std::abs(e.z()) * min_epipole_distance_px;
  if (!(g_sq > g_min * g_min) || g_sq == 0.0) return false;
  const Eigen::Vector2d mv = x_b - x_a_rot;
  const double cross = mv.x() * g.y() - mv.y() * g.x();
  const double dot = mv.dot(g);
  // sigma_perp^2 |g|^2 = sigma^2 (|g|^2 + |e_z x_b - e_xy|^2): x_b's noise, and x_a''s, which
  // turns the line about the epipole and so moves it at x_b by s times as much.
  const double h_sq = (e.z() * x_b - e.head<2>()).squaredNorm();  // s^2 |g|^2
  double sigma_perp_sq_g_sq = sigma * sigma * (g_sq + h_sq);
  // The variance along the line, times |g|^2: 2 sigma^2 (both keypoints).
  double along_var_g_sq = 2.0 * sigma * sigma * g_sq;
  if (V) {  // x_a' moved by the rotation's error: s^2 n^T V n across the line, g^T V g along it
    const Eigen::Vector2d normal(-g.y(), g.x());  // |normal| = |g|
    sigma_perp_sq_g_sq += h_sq * normal.dot(*V * normal) / g_sq;
    along_var_g_sq += g.dot(*V * g);
  }
  const double bound_sq_g_sq = k * k * sigma_perp_sq_g_sq;  // (k sigma_perp)^2 |g|^2
  *perp_ok = cross * cross <= bound_sq_g_sq;
  // along >= -k sqrt(2 sigma^2 + g^T V g).
  *along_ok = dot >= 0.0 || dot * dot <= k * k * along_var_g_sq;
  if (!lambda_i) return true;
  const double mv_sq = mv.squaredNorm();
  // ratio = k sigma_perp / |mv|; lambda_i = sqrt(1 - ratio^2), 0 once ratio >= 1.
  const double ratio_sq = mv_sq > 0.0 ? bound_sq_g_sq / (g_sq * mv_sq) : 1.0;
  *lambda_i = ratio_sq >= 1.0 ? 0.0 : std::sqrt(1.0 - ratio_sq);
  return true;
}

}  // namespace

// V = A C_B A^T at x_a' (internal/stages.h, RotationUncertainty, has its derivation).
Eigen::Matrix2d internal::rotation_move_covariance(const RotationUncertainty& rotation,
                                                   const Point2& x_a_rot) {
  const Eigen::Matrix3d& K = rotation.K;
  const Eigen::Vector3d X = K.triangularView<Eigen::Upper>().solve(x_a_rot.homogeneous());
  Eigen::Matrix<double, 2, 3> J_pi;  // at X with X_z = 1
  J_pi << K(0, 0), K(0, 1), K(0, 2) - x_a_rot.x(), 0.0, K(1, 1), K(1, 2) - x_a_rot.y();
  const Eigen::Matrix<double, 2, 3> A = J_pi * internal::skew(X);
  return A * rotation.covariance_b * A.transpose();
}

MotionVectorResult motion_vector_test(const CompensationResult& compensated, const Points2& x_b,
                                      const Eigen::Vector3d& epipole, const Mask& candidates,
                                      const MotionVectorOptions& options, double sigma_px,
                                      const std::vector<double>& noise_scales) {
  internal::check_matches(compensated.x_a_rotated, x_b);
  internal::check_noise_scales(noise_scales, x_b.size(), "motion_vector_test");
  const std::size_t n = x_b.size();
  if (compensated.valid.size() != n || (!candidates.empty() && candidates.size() != n))
    throw InvalidInput("motion_vector_test: mask sizes differ from the number of matches");
  if (!epipole.allFinite() || epipole.isZero(0.0))
    throw InvalidInput("motion_vector_test: the epipole must be finite and non-zero");
  std::string why;
  internal::check_options(options.validate(&why), why);
  if (options.lambda_policy == LambdaPolicy::kNoiseCalibrated &&
      (!(sigma_px > 0.0) || !std::isfinite(sigma_px)))
    throw InvalidInput("motion_vector_test: kNoiseCalibrated needs a finite sigma_px > 0");
  MotionVectorResult result;
  internal::motion_vector_core(compensated, x_b, epipole, candidates, options, sigma_px,
                               noise_scales, false, &result);
  return result;
}

void internal::motion_vector_core(const CompensationResult& compensated, const Points2& x_b,
                                  const Eigen::Vector3d& epipole, const Mask& candidates,
                                  const MotionVectorOptions& options, double sigma_px,
                                  const std::vector<double>& noise_scales, bool verdicts_only,
                                  MotionVectorResult* result, const RotationUncertainty* rotation) {
  const std::size_t n = x_b.size();
  const bool calibrated = options.lambda_policy == LambdaPolicy::kNoiseCalibrated;
  // Only the calibrated verdicts can do without |cos alpha| (the other policies' lambda is made
  // of them).
  const bool lean = verdicts_only && calibrated;

  internal::reset_keeping_storage(result, &MotionVectorResult::abs_cos_alpha,
                                  &MotionVectorResult::verdicts, &MotionVectorResult::keep,
                                  &MotionVectorResult::lambda_i);
  MotionVectorResult& r = *result;
  if (!lean) {
    r.abs_cos_alpha.assign(n, std::numeric_limits<double>::quiet_NaN());
    r.lambda_i.assign(n, std::numeric_limits<double>::quiet_NaN());
  }
  r.verdicts.assign(n, Verdict::kEpipolarOutlier);
  r.keep.assign(n, 0);
  r.sigma_px = calibrated ? sigma_px : 0.0;
  double sum = 0.0;
  int determined = 0;
  internal::ScratchVector<double> lambdas;
  lambdas.reserve(calibrated && !lean ? n : 0);
  for (std::size_t i = 0; i < n; ++i) {
    if (!candidates.empty() && !candidates[i]) continue;
    ++r.num_tested;
    if (!compensated.valid[i]) {
      r.verdicts[i] = Verdict::kUndetermined;
      continue;
    }
    double c = 0.0;
    // |cos alpha| as the paper measures it, reported in every mode.
    const bool has_angle =
        !lean && angle_to_epipolar_line(compensated.x_a_rotated[i], x_b[i], epipole,
                                        calibrated ? 0.0 : options.min_motion_px,
                                        options.min_epipole_distance_px, &c);
    if (has_angle) r.abs_cos_alpha[i] = c;
    if (calibrated) {
      bool perp_ok, along_ok;
      double lambda_i;
      const double sigma_i = sigma_px * internal::noise_scale(noise_scales, i);
      Eigen::Matrix2d V;
      if (rotation) V = internal::rotation_move_covariance(*rotation, compensated.x_a_rotated[i]);
      if (!calibrated_test(compensated.x_a_rotated[i], x_b[i], epipole, sigma_i, options.noise_k,
                           options.min_epipole_distance_px, rotation ? &V : nullptr, &perp_ok,
                           &along_ok, lean ? nullptr : &lambda_i)) {
        r.verdicts[i] = Verdict::kUndetermined;
        continue;
      }
      if (!lean) {
        r.lambda_i[i] = lambda_i;
        lambdas.push_back(lambda_i);
      }
      const bool backward = options.signed_direction && !along_ok;
      r.verdicts[i] = perp_ok && !backward ? Verdict::kKept : Verdict::kMotionVectorOutlier;
      r.num_backward += perp_ok && backward;
    } else if (has_angle) {
      sum += c;
      ++determined;
    } else {
      r.verdicts[i] = Verdict::kUndetermined;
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
    case LambdaPolicy::kNoiseCalibrated:
      r.lambda = internal::median_in_place(&lambdas, 0.0);
      break;
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (!candidates.empty() && !candidates[i]) continue;
    if (!calibrated && r.verdicts[i] != Verdict::kUndetermined) {
      r.lambda_i[i] = r.lambda;
      r.verdicts[i] =
          r.abs_cos_alpha[i] < r.lambda ? Verdict::kMotionVectorOutlier : Verdict::kKept;
    }
    switch (r.verdicts[i]) {
      case Verdict::kUndetermined:
        r.keep[i] = options.keep_undetermined ? 1 : 0;
        ++r.num_undetermined;
        break;
      case Verdict::kMotionVectorOutlier:
        ++r.num_rejected;
        break;
      case Verdict::kKept:
        r.keep[i] = 1;
        break;
      case Verdict::kEpipolarOutlier:
      case Verdict::kCoherentMotion:  // set after this stage (select.h), never here
      case Verdict::kDepthOutlier:
        break;
    }
  }
  for (std::uint8_t k : r.keep) r.num_kept += k;
}

}  // namespace mvfilter
