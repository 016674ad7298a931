#include "mvfilter/select.h"

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "internal/checks.h"
#include "mvfilter/rotation_compensation.h"

namespace mvfilter {
namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

// Smaller principal standard deviation of a point set, pixels.
double min_spread(const Points2& x) {
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const Point2& p : x) mean += p;
  mean /= static_cast<double>(x.size());
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  for (const Point2& p : x) cov.noalias() += (p - mean) * (p - mean).transpose();
  cov /= static_cast<double>(x.size());
  const double smallest = Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(cov).eigenvalues()(0);
  return std::sqrt(std::max(smallest, 0.0));
}

double median_motion(const Points2& x_a, const Points2& x_b) {
  std::vector<double> d(x_a.size());
  for (std::size_t i = 0; i < x_a.size(); ++i) d[i] = (x_b[i] - x_a[i]).norm();
  const auto mid = d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2);
  std::nth_element(d.begin(), mid, d.end());
  return *mid;
}

// The data outcomes that make estimation pointless, checked before RANSAC.
Status check_pair(const Points2& x_a, const Points2& x_b, const DegeneracyOptions& options) {
  if (x_a.size() < static_cast<std::size_t>(FundamentalEstimator::kSampleSize))
    return Status::kTooFewMatches;
  if (!(min_spread(x_a) >= options.min_spread_px) || !(min_spread(x_b) >= options.min_spread_px))
    return Status::kDegenerate;
  if (median_motion(x_a, x_b) < options.no_motion_px) return Status::kNoMotion;
  return Status::kOk;
}

// Stages 2 to 5 with the RANSAC F (the first pass of the paper's pipeline).
struct FirstPass {
  Status status = Status::kEstimationFailed;
  EpipolarResult epipolar;
  EssentialResult essential;
  MotionVectorResult motion_vector;
  double essential_ms = 0, compensation_ms = 0, motion_vector_ms = 0;
};

FirstPass first_pass(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& K,
                     const Options& options) {
  FirstPass pass;
  pass.status = check_pair(x_a, x_b, options.degeneracy);
  if (pass.status != Status::kOk) return pass;

  pass.epipolar = estimate_fundamental(x_a, x_b, options.epipolar);  // Eq. 1
  pass.status = pass.epipolar.status;
  if (pass.status != Status::kOk) return pass;

  Clock::time_point start = Clock::now();
  pass.essential =
      recover_pose(pass.epipolar.F, K, x_a, x_b, pass.epipolar.inlier_mask, options.essential);
  pass.essential_ms = ms_since(start);
  pass.status = pass.essential.status;
  if (pass.status != Status::kOk) return pass;

  start = Clock::now();
  const CompensationResult compensated = compensate_rotation(x_a, K, pass.essential.b_from_a.R);
  pass.compensation_ms = ms_since(start);  // Eq. 2

  start = Clock::now();
  pass.motion_vector = motion_vector_test(compensated, x_b, K * pass.essential.b_from_a.t,
                                          pass.epipolar.inlier_mask, options.motion_vector);
  pass.motion_vector_ms = ms_since(start);  // Eq. 3
  return pass;
}

// Copies a stage-5 result into the selection's per-match outputs and final counts.
void take_verdicts(const MotionVectorResult& mv, Selection* s) {
  s->verdicts = mv.verdicts;
  s->abs_cos_alpha = mv.abs_cos_alpha;
  s->inlier_mask = mv.keep;
  s->lambda = mv.lambda;
  s->counts.kept = mv.num_kept;
  s->counts.rejected_epipolar = s->counts.matches - mv.num_tested;
  s->counts.rejected_motion_vector = mv.num_rejected;
  s->counts.undetermined = mv.num_undetermined;
  s->counts.final_epipolar = mv.num_tested;
}

}  // namespace

bool DegeneracyOptions::validate(std::string* why) const {
  if (!(no_motion_px >= 0.0) || !std::isfinite(no_motion_px)) {
    if (why) *why = "degeneracy.no_motion_px must be a finite number >= 0";
    return false;
  }
  if (!(min_spread_px >= 0.0) || !std::isfinite(min_spread_px)) {
    if (why) *why = "degeneracy.min_spread_px must be a finite number >= 0";
    return false;
  }
  return true;
}

Options Options::paper() {
  Options o;
  o.epipolar.epsilon_px = 2.0;
  o.epipolar.ransac.scoring = RansacScoring::kCount;
  o.motion_vector.lambda_policy = LambdaPolicy::kPairMean;
  o.motion_vector.min_motion_px = 0.0;
  o.motion_vector.min_epipole_distance_px = 0.0;
  o.motion_vector.keep_undetermined = true;
  o.refine.method = RefineMethod::kPoseOnly;
  o.refine.huber_delta_px = std::sqrt(5.991);
  o.refine.max_points = 0;
  return o;
}

bool Options::validate(std::string* why) const {
  return degeneracy.validate(why) && epipolar.validate(why) && essential.validate(why) &&
         motion_vector.validate(why) && refine.validate(why);
}

Selection select(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& K,
                 const Options& options) {
  const Clock::time_point start_total = Clock::now();
  internal::check_matches(x_a, x_b);
  internal::check_intrinsics(K);
  std::string why;
  internal::check_options(options.validate(&why), why);

  Selection s;
  const std::size_t n = x_a.size();
  s.counts.matches = static_cast<int>(n);
  s.inlier_mask.assign(n, 0);
  s.verdicts.assign(n, Verdict::kUndetermined);
  s.sampson_px.assign(n, std::numeric_limits<double>::quiet_NaN());
  s.abs_cos_alpha.assign(n, std::numeric_limits<double>::quiet_NaN());

  // Stages 2 to 5.
  Clock::time_point start = Clock::now();
  const FirstPass pass = first_pass(x_a, x_b, K, options);
  s.times.epipolar_ms =
      ms_since(start) - pass.essential_ms - pass.compensation_ms - pass.motion_vector_ms;
  s.times.essential_ms = pass.essential_ms;
  s.times.compensation_ms = pass.compensation_ms;
  s.times.motion_vector_ms = pass.motion_vector_ms;
  s.ransac = pass.epipolar.ransac;
  s.counts.epipolar_inliers = pass.epipolar.num_inliers;
  s.counts.in_front = pass.essential.num_in_front;
  s.status = pass.status;
  if (s.status != Status::kOk) {
    s.times.total_ms = ms_since(start_total);
    return s;
  }
  s.counts.motion_vector_kept = pass.motion_vector.num_kept;

  // Stage 6: refine on the survivors, then the final pass under the refined geometry.
  Pose pose = pass.essential.b_from_a;
  if (options.refine.enabled) {
    start = Clock::now();
    s.refine = refine_pose(x_a, x_b, pass.motion_vector.keep, K, pose, options.refine);
    s.times.refine_ms = ms_since(start);
    s.counts.refined_points = s.refine.num_points;
    pose = s.refine.b_from_a;
  }
  s.R = pose.R;
  s.t = pose.t;
  s.epipole = K * pose.t;
  if (options.refine.enabled) {
    s.E = essential_from_pose(pose);
    s.F = fundamental_from_essential(s.E, K);
    start = Clock::now();
    Mask epipolar(n, 0);
    for (std::size_t i = 0; i < n; ++i) {
      s.sampson_px[i] = sampson_distance(s.F, x_a[i], x_b[i]);
      epipolar[i] = s.sampson_px[i] < options.epipolar.epsilon_px ? 1 : 0;
    }
    s.times.epipolar_ms += ms_since(start);
    start = Clock::now();
    const CompensationResult compensated = compensate_rotation(x_a, K, pose.R);
    s.times.compensation_ms += ms_since(start);
    start = Clock::now();
    take_verdicts(motion_vector_test(compensated, x_b, s.epipole, epipolar, options.motion_vector),
                  &s);
    s.times.motion_vector_ms += ms_since(start);
  } else {
    s.F = pass.epipolar.F;
    s.E = pass.essential.E;
    s.sampson_px = pass.epipolar.sampson_px;
    take_verdicts(pass.motion_vector, &s);
  }
  s.times.total_ms = ms_since(start_total);
  return s;
}

Selection select(const std::vector<cv::Point2f>& x_a, const std::vector<cv::Point2f>& x_b,
                 const cv::Matx33d& K, const Options& options) {
  Points2 a, b;
  a.reserve(x_a.size());
  b.reserve(x_b.size());
  for (const cv::Point2f& p : x_a) a.emplace_back(p.x, p.y);
  for (const cv::Point2f& p : x_b) b.emplace_back(p.x, p.y);
  Eigen::Matrix3d K_e;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) K_e(r, c) = K(r, c);
  return select(a, b, K_e, options);
}

double calibrate_lambda(const std::vector<RigidPair>& rigid_pairs, const Options& options) {
  std::string why;
  internal::check_options(options.validate(&why), why);
  double sum = 0.0;
  long count = 0;
  for (const RigidPair& pair : rigid_pairs) {
    internal::check_matches(pair.x_a, pair.x_b);
    internal::check_intrinsics(pair.K);
    const FirstPass pass = first_pass(pair.x_a, pair.x_b, pair.K, options);
    if (pass.status != Status::kOk) continue;
    for (double c : pass.motion_vector.abs_cos_alpha) {
      if (std::isnan(c)) continue;
      sum += c;
      ++count;
    }
  }
  return count > 0 ? sum / static_cast<double>(count) : std::numeric_limits<double>::quiet_NaN();
}

}  // namespace mvfilter
