#include "mvfilter/select.h"

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "internal/checks.h"
#include "internal/geometry.h"
#include "internal/stages.h"
#include "internal/statistics.h"
#include "mvfilter/five_point.h"
#include "mvfilter/homography.h"
#include "mvfilter/rotation_compensation.h"
#include "mvfilter/sampson.h"

namespace mvfilter {
namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

// The pre-RANSAC gates below are statistics of the point clouds (a spread, a median), so they
// run on an even subsample of at most this many matches: the spread of 256 points is within about
// 5 % of the spread of all (the spread gate, 1e-3 px, sits orders of magnitude below any usable
// spread), and their median motion within a similar share of its spread (the gate is 0.5 px).
constexpr std::size_t kGatePoints = 256;

std::size_t gate_stride(std::size_t n) { return (n + kGatePoints - 1) / kGatePoints; }

// Smaller principal standard deviation of every stride-th point, pixels.
double min_spread(const Points2& x, std::size_t stride) {
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  std::size_t count = 0;
  for (std::size_t i = 0; i < x.size(); i += stride, ++count) mean += x[i];
  mean /= static_cast<double>(count);
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  for (std::size_t i = 0; i < x.size(); i += stride)
    cov.noalias() += (x[i] - mean) * (x[i] - mean).transpose();
  cov /= static_cast<double>(count);
  const double smallest = Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(cov).eigenvalues()(0);
  return std::sqrt(std::max(smallest, 0.0));
}

// Smaller principal spread of the viewing rays K^-1 [x; 1] (every stride-th), in pixels at the
// focal length: the directions projected onto the plane orthogonal to their mean, times f. Far
// from the principal point (1e9 px, say) a wide pixel spread is a bundle of all but parallel
// rays, which carries no two-view geometry. One pass over the unit rays r: with the mean m and a
// basis (u, v) of the plane orthogonal to it, the tangent coordinates (r.u, r.v) have zero mean,
// so their covariance is [u v]^T (sum r r^T / n) [u v]. (Unit rays: no cancellation in the
// second moments.)
double min_ray_spread(const Points2& x, const Eigen::Matrix3d& K, std::size_t stride) {
  const Eigen::Matrix3d K_inv = K.inverse();
  // Plain scalars in the loop: Eigen's 3-vector temporaries went through the stack here, two
  // 8-byte stores read back as one 16-byte load, which stalls store forwarding on every point.
  double sum[3] = {0.0, 0.0, 0.0}, second[3][3] = {};
  std::size_t count = 0;
  for (std::size_t i = 0; i < x.size(); i += stride, ++count) {
    double r[3];  // K^-1 [x; 1], z = 1: never zero; then normalised
    for (int k = 0; k < 3; ++k)
      r[k] = K_inv(k, 0) * x[i].x() + K_inv(k, 1) * x[i].y() + K_inv(k, 2);
    const double inv_norm = 1.0 / std::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
    for (int k = 0; k < 3; ++k) {
      r[k] *= inv_norm;
      sum[k] += r[k];
    }
    for (int k = 0; k < 3; ++k)
      for (int l = 0; l < 3; ++l) second[k][l] += r[k] * r[l];
  }
  Eigen::Vector3d mean(sum[0], sum[1], sum[2]);
  Eigen::Matrix3d moments;
  for (int k = 0; k < 3; ++k)
    for (int l = 0; l < 3; ++l) moments(k, l) = second[k][l];
  if (!(mean.norm() > 0.0)) return 0.0;
  mean.normalize();
  Eigen::Matrix<double, 3, 2> basis;
  basis.col(0) = mean.unitOrthogonal();
  basis.col(1) = mean.cross(basis.col(0));
  const Eigen::Matrix2d cov = basis.transpose() * (moments / static_cast<double>(count)) * basis;
  const double smallest = Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(cov).eigenvalues()(0);
  return std::sqrt(std::max(smallest, 0.0)) * K(0, 0);
}

double median_motion(const Points2& x_a, const Points2& x_b, std::size_t stride) {
  std::vector<double> d;
  d.reserve(x_a.size() / stride + 1);
  for (std::size_t i = 0; i < x_a.size(); i += stride) d.push_back((x_b[i] - x_a[i]).norm());
  return internal::median_in_place(&d, 0.0);
}

// The data outcomes that make estimation pointless, checked before RANSAC.
Status check_pair(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& K,
                  const DegeneracyOptions& options) {
  if (x_a.size() < static_cast<std::size_t>(FundamentalEstimator::kSampleSize))
    return Status::kTooFewMatches;
  const std::size_t stride = gate_stride(x_a.size());
  if (!(min_spread(x_a, stride) >= options.min_spread_px) ||
      !(min_spread(x_b, stride) >= options.min_spread_px))
    return Status::kDegenerate;
  if (!(min_ray_spread(x_a, K, stride) >= options.min_spread_px) ||
      !(min_ray_spread(x_b, K, stride) >= options.min_spread_px))
    return Status::kDegenerate;
  if (median_motion(x_a, x_b, stride) < options.no_motion_px) return Status::kNoMotion;
  return Status::kOk;
}

// Whether an epipolar model's support could come from random matches. A random x_b falls within
// epsilon of a given epipolar line with probability p ~ 2 epsilon L / A, with A the area of the
// B points' bounding box and L its diagonal (the longest line through it). Beyond the minimal
// sample (which a model always fits), the support must exceed the binomial mean of the other
// n - s matches by significance_sigmas standard deviations, plus the sample size again for the
// maximum that RANSAC takes over many random models.
bool significant_support(const Points2& x_b, int support, const Options& options) {
  Eigen::Vector2d lo = x_b[0], hi = x_b[0];
  for (const Point2& p : x_b) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const Eigen::Vector2d extent = (hi - lo).cwiseMax(Eigen::Vector2d::Constant(1.0));
  const double p =
      std::min(1.0, 2.0 * options.epipolar.epsilon_px * extent.norm() / (extent.x() * extent.y()));
  const int s = options.epipolar.solver == MinimalSolver::kFivePoint
                    ? EssentialEstimator::kSampleSize
                : options.epipolar.solver == MinimalSolver::kSevenPoint
                    ? SevenPointEssentialEstimator::kSampleSize
                    : FundamentalEstimator::kSampleSize;
  const double others = static_cast<double>(x_b.size()) - s;
  const double bound =
      others * p + options.degeneracy.significance_sigmas * std::sqrt(others * p * (1 - p)) + s;
  return support - s > bound;
}

// Near-planar scenes make E two-fold ambiguous: refine from the E pose and from each of the
// homography's decompositions, and keep the one whose refined pose has the most epipolar
// inliers in front of both cameras (ties: the lower cost). The depth test matters: a Sampson
// distance cannot tell t from -t.
Pose best_seed(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& K,
               const Mask& inliers, const Pose& from_e, const Eigen::Matrix3d& H,
               const Options& options) {
  std::vector<Pose> seeds = {from_e};
  for (const Pose& p : decompose_homography(H, K)) seeds.push_back(p);
  Pose best = from_e;
  int best_support = -1;
  double best_cost = std::numeric_limits<double>::infinity();
  RefineOptions quick = options.refine;
  quick.enabled = true;
  const Eigen::Matrix3d K_inv = K.inverse();
  for (const Pose& seed : seeds) {
    const RefineResult r = internal::refine_pose_core(x_a, x_b, inliers, K, seed, quick);
    const Eigen::Matrix3d F = fundamental_from_essential(essential_from_pose(r.b_from_a), K);
    const internal::MidpointTriangulator triangulate(r.b_from_a);
    int support = 0;
    for (std::size_t i = 0; i < x_a.size(); ++i) {
      if (!(sampson_distance(F, x_a[i], x_b[i]) < options.epipolar.epsilon_px)) continue;
      Eigen::Vector3d X;
      double za, zb;
      support +=
          triangulate(K_inv * x_a[i].homogeneous(), K_inv * x_b[i].homogeneous(), &X, &za, &zb) &&
          za > 0.0 && zb > 0.0;
    }
    const double cost = r.num_points > 0 ? r.final_cost / r.num_points : best_cost;
    if (support > best_support || (support == best_support && cost < best_cost)) {
      best = r.b_from_a;
      best_support = support;
      best_cost = cost;
    }
  }
  return best;
}

// Model selection asks whether one homography holds most of the epipolar support. Those matches
// are epipolar inliers, so the search runs on an even subsample of at most this many of them,
// drawing the samples that finding planar_share of them needs; the winner is then counted on all
// matches. (The share is a proportion: 256 points estimate it to within about 3 % (one standard
// deviation at a share of 0.7); 512 took 2.4 % more instructions per select() for the same
// held-out figures over 24 seeds.)
constexpr int kModelSelectionPoints = 256;

// A transfer error |x_b - H x_a| is a 2D residual with noise from both images (variance 2 sigma^2
// per coordinate); the Sampson distance is a 1D one with variance sigma^2. The same 95 % acceptance
// under Gaussian noise needs a transfer threshold sqrt(2 chi2_2(0.95) / chi2_1(0.95)) =
// sqrt(2 * 5.991 / 3.841) = 1.766 times epsilon; with epsilon itself, a pure rotation at 0.5 px
// noise would pass only 89 % of its matches.
constexpr double kTransferPerSampson = 1.766;

// Only a homography holding at least this fraction of the share that a decision needs (the
// smaller of planar_share and pure_rotation_share) on the subsample is refitted and counted on all
// matches; a smaller one means a general scene. A refit moves a minimal-sample homography's
// support by some percent, not by a factor of two. (In the benchmark's 3D scene the best holds
// about 27 % of the subsample against the 70 % a planar verdict needs; the rendered tissue pairs
// are near-planar, 68-97 %, and take the full path.)
constexpr double kCandidateFraction = 0.5;

HomographyResult homography_on_support(const Points2& x_a, const Points2& x_b,
                                       const Eigen::Matrix3d& K, const Mask& support,
                                       const Options& options) {
  std::vector<int> chosen;
  for (std::size_t i = 0; i < support.size(); ++i)
    if (support[i]) chosen.push_back(static_cast<int>(i));
  const std::size_t stride = (chosen.size() + kModelSelectionPoints - 1) / kModelSelectionPoints;
  Points2 sub_a, sub_b;
  for (std::size_t k = 0; k < chosen.size(); k += std::max<std::size_t>(stride, 1)) {
    sub_a.push_back(x_a[chosen[k]]);
    sub_b.push_back(x_b[chosen[k]]);
  }
  RansacOptions h_ransac = options.epipolar.ransac;
  h_ransac.local_optimization = false;  // a decision, not an estimate: the final refit suffices
  h_ransac.final_refit = true;
  h_ransac.refit_rounds = 3;  // the support settles within a few rounds; a share is all we need
  h_ransac.final_refit_min_inlier_ratio =
      kCandidateFraction *
      std::min(options.degeneracy.planar_share, options.degeneracy.pure_rotation_share);
  h_ransac.max_iterations = ransac_required_iterations(
      options.degeneracy.planar_share, HomographyEstimator::kSampleSize, h_ransac.confidence,
      h_ransac.min_iterations, h_ransac.max_iterations);
  const double tau = kTransferPerSampson * options.epipolar.epsilon_px;
  HomographyResult h = internal::estimate_homography_core(sub_a, sub_b, K, tau, h_ransac);
  if (h.status != Status::kOk) return h;
  if (!(h.ransac.inlier_ratio >= h_ransac.final_refit_min_inlier_ratio)) {
    h.status = Status::kEstimationFailed;  // no candidate: neither verdict can be reached
    return h;
  }
  // Counts over all matches, as the caller compares them with the full epipolar support.
  const Eigen::Matrix3d H_rot = K * h.rotation * K.inverse();
  const double tau_sq = tau * tau;
  h.inlier_mask.assign(x_a.size(), 0);
  h.num_inliers = h.rotation_inliers = 0;
  for (std::size_t i = 0; i < x_a.size(); ++i) {
    if (!(transfer_error_squared(h.H, x_a[i], x_b[i]) < tau_sq)) continue;
    h.inlier_mask[i] = 1;
    ++h.num_inliers;
    h.rotation_inliers += transfer_error_squared(H_rot, x_a[i], x_b[i]) < tau_sq;
  }
  return h;
}

// Sigma is estimated from the Sampson distances below this many epsilons: wide enough that the
// epsilon gate does not truncate the noise distribution, narrow enough to leave gross outliers out.
constexpr double kNoiseWindow = 3.0;

// Stages 2 to 5 with the RANSAC F (the first pass of the paper's pipeline).
struct FirstPass {
  Status status = Status::kEstimationFailed;
  double sigma_px = 0;
  HomographyResult homography;
  EpipolarResult epipolar;
  EssentialResult essential;
  MotionVectorResult motion_vector;
  double essential_ms = 0, compensation_ms = 0, motion_vector_ms = 0;
};

// The input is checked (select() and calibrate_lambda() do it once). With verdicts_only, the
// motion-vector result holds the verdicts alone (internal/stages.h): the refinement rounds only
// need the survivors and replace the rest.
FirstPass first_pass(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& K,
                     const Options& options, const std::vector<double>& distances,
                     const std::vector<double>& scales, bool verdicts_only) {
  FirstPass pass;
  pass.status = check_pair(x_a, x_b, K, options.degeneracy);
  if (pass.status != Status::kOk) return pass;

  // Without stage 6, RANSAC's own final refit is the only polish the geometry gets.
  EpipolarOptions epipolar = options.epipolar;
  if (!options.refine.enabled) epipolar.ransac.final_refit = true;
  pass.epipolar = internal::estimate_fundamental_core(x_a, x_b, &K, epipolar, distances);  // Eq. 1
  pass.status = pass.epipolar.status;
  if (pass.status != Status::kOk) return pass;
  if (options.degeneracy.significance_sigmas > 0.0 &&
      !significant_support(x_b, pass.epipolar.num_inliers, options)) {
    pass.status = Status::kEstimationFailed;  // random matches: no geometry to speak of
    return pass;
  }

  Clock::time_point start = Clock::now();
  pass.essential = internal::recover_pose_core(pass.epipolar.F, K, x_a, x_b,
                                               pass.epipolar.inlier_mask, options.essential, true);
  pass.essential_ms = ms_since(start);
  pass.status = pass.essential.status;
  if (pass.status != Status::kOk) return pass;

  if (options.degeneracy.model_selection) {
    start = Clock::now();
    const double support = pass.epipolar.num_inliers;
    pass.homography = homography_on_support(x_a, x_b, K, pass.epipolar.inlier_mask, options);
    if (pass.homography.status == Status::kOk &&
        pass.homography.rotation_inliers >= options.degeneracy.pure_rotation_share * support) {
      pass.status = Status::kPureRotation;
      pass.essential_ms += ms_since(start);
      return pass;
    }
    if (pass.homography.status == Status::kOk &&
        pass.homography.num_inliers >= options.degeneracy.planar_share * support) {
      pass.essential.b_from_a = best_seed(x_a, x_b, K, pass.epipolar.inlier_mask,
                                          pass.essential.b_from_a, pass.homography.H, options);
      pass.essential.E = essential_from_pose(pass.essential.b_from_a);  // E agrees with R, t
    }
    pass.essential_ms += ms_since(start);
  }

  start = Clock::now();
  const CompensationResult compensated =
      internal::compensate_rotation_core(x_a, K, pass.essential.b_from_a.R);
  pass.compensation_ms = ms_since(start);  // Eq. 2

  start = Clock::now();
  pass.sigma_px =
      estimate_noise_sigma(pass.epipolar.sampson_px, kNoiseWindow * options.epipolar.epsilon_px,
                           options.motion_vector.noise_floor_px, scales);
  pass.motion_vector = internal::motion_vector_core(
      compensated, x_b, K * pass.essential.b_from_a.t, pass.epipolar.inlier_mask,
      options.motion_vector, pass.sigma_px, scales, verdicts_only);
  pass.motion_vector_ms = ms_since(start);  // Eq. 3
  return pass;
}

// The final pass under a refined pose: Sampson distances to F(R, t), the epsilon gate (Eq. 1),
// rotation compensation (Eq. 2) and the motion-vector test (Eq. 3), with sigma re-estimated.
struct PosePass {
  Eigen::Matrix3d E, F;
  std::vector<double> sampson_px;
  double sigma_px = 0;
  MotionVectorResult motion_vector;
};

PosePass score_pose(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& K,
                    const Pose& pose, const Options& options, const std::vector<double>& scales,
                    StageTimes* times) {
  PosePass p;
  const std::size_t n = x_a.size();
  Clock::time_point start = Clock::now();
  p.E = essential_from_pose(pose);
  p.F = fundamental_from_essential(p.E, K);
  p.sampson_px.resize(n);
  internal::sampson_distances(p.F, x_a, x_b, p.sampson_px.data());
  Mask gate(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    const double epsilon = options.epipolar.epsilon_px * internal::noise_scale(scales, i);
    gate[i] = p.sampson_px[i] < epsilon ? 1 : 0;
  }
  p.sigma_px = estimate_noise_sigma(p.sampson_px, kNoiseWindow * options.epipolar.epsilon_px,
                                    options.motion_vector.noise_floor_px, scales);
  times->epipolar_ms += ms_since(start);
  start = Clock::now();
  const CompensationResult compensated = internal::compensate_rotation_core(x_a, K, pose.R);
  times->compensation_ms += ms_since(start);
  start = Clock::now();
  p.motion_vector = internal::motion_vector_core(compensated, x_b, K * pose.t, gate,
                                                 options.motion_vector, p.sigma_px, scales, false);
  times->motion_vector_ms += ms_since(start);
  return p;
}

// Copies a stage-5 result into the selection's per-match outputs and final counts.
void take_verdicts(const MotionVectorResult& mv, Selection* s) {
  s->verdicts = mv.verdicts;
  s->abs_cos_alpha = mv.abs_cos_alpha;
  s->inlier_mask = mv.keep;
  s->lambda = mv.lambda;
  s->lambda_i = mv.lambda_i;
  s->counts.kept = mv.num_kept;
  s->counts.rejected_epipolar = s->counts.matches - mv.num_tested;
  s->counts.rejected_motion_vector = mv.num_rejected;
  s->counts.undetermined = mv.num_undetermined;
  s->counts.rejected_backward = mv.num_backward;
  s->counts.final_epipolar = mv.num_tested;
}

}  // namespace

bool DegeneracyOptions::validate(std::string* why) const {
  if (!(significance_sigmas >= 0.0) || !std::isfinite(significance_sigmas)) {
    if (why) *why = "degeneracy.significance_sigmas must be a finite number >= 0";
    return false;
  }
  if (!(pure_rotation_share > 0.0 && pure_rotation_share <= 1.0) ||
      !(planar_share > 0.0 && planar_share <= 1.0)) {
    if (why) *why = "degeneracy.pure_rotation_share and planar_share must be in (0, 1]";
    return false;
  }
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
  // The library's RANSAC speed-ups stay out of the paper's method: every model scored in full
  // (no SPRT), LO on all inliers of a new best, a final least-squares refit.
  o.epipolar.ransac.sprt = false;
  o.epipolar.prosac = false;  // uniform samples even when distances are given
  o.use_noise_scales = false;
  o.epipolar.ransac.final_refit = true;
  o.epipolar.ransac.local_optimization_points = 0;
  o.epipolar.ransac.local_optimization_rounds = o.epipolar.ransac.refit_rounds;
  o.epipolar.solver = MinimalSolver::kEightPoint;
  o.motion_vector.lambda_policy = LambdaPolicy::kPairMean;
  o.motion_vector.min_motion_px = 0.0;
  o.motion_vector.min_epipole_distance_px = 0.0;
  o.motion_vector.keep_undetermined = true;
  o.refine.method = RefineMethod::kPoseOnly;
  o.refine.huber_delta_px = std::sqrt(5.991);
  o.refine.max_points = 0;
  o.refine_rounds = 1;
  o.degeneracy.model_selection = false;
  o.degeneracy.significance_sigmas = 0.0;
  return o;
}

bool Options::validate(std::string* why) const {
  if (refine_rounds < 1) {
    if (why) *why = "refine_rounds must be >= 1";
    return false;
  }
  return degeneracy.validate(why) && epipolar.validate(why) && essential.validate(why) &&
         motion_vector.validate(why) && refine.validate(why);
}

Selection select(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& K,
                 const Options& options) {
  return select(x_a, x_b, K, options, MatchPriors{});
}

Selection select(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& K,
                 const Options& options, const std::vector<double>& distances) {
  MatchPriors priors;
  priors.distances = distances;
  return select(x_a, x_b, K, options, priors);
}

Selection select(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& K,
                 const Options& options, const MatchPriors& priors) {
  const Clock::time_point start_total = Clock::now();
  internal::check_matches(x_a, x_b);
  const std::vector<double>& distances = priors.distances;
  internal::check_distances(distances, x_a.size(), "select");
  internal::check_noise_scales(priors.noise_scales, x_a.size(), "select");
  static const std::vector<double> kNoScales;
  const std::vector<double>& scales = options.use_noise_scales ? priors.noise_scales : kNoScales;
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
  FirstPass pass = first_pass(x_a, x_b, K, options, distances, scales, options.refine.enabled);
  s.times.epipolar_ms =
      ms_since(start) - pass.essential_ms - pass.compensation_ms - pass.motion_vector_ms;
  s.times.essential_ms = pass.essential_ms;
  s.times.compensation_ms = pass.compensation_ms;
  s.times.motion_vector_ms = pass.motion_vector_ms;
  s.ransac = pass.epipolar.ransac;
  s.counts.epipolar_inliers = pass.epipolar.num_inliers;
  s.counts.in_front = pass.essential.num_in_front;
  s.status = pass.status;
  if (s.status == Status::kPureRotation) {
    // No epipole: the homography-consistency test, x_b within the transfer threshold of
    // K R K^-1 x_a.
    s.R = pass.homography.rotation;
    s.t = Eigen::Vector3d::Zero();
    const Eigen::Matrix3d H = K * s.R * K.inverse();
    const double tau = kTransferPerSampson * options.epipolar.epsilon_px;
    for (std::size_t i = 0; i < n; ++i) {
      const bool keep = transfer_error_squared(H, x_a[i], x_b[i]) < tau * tau;
      s.inlier_mask[i] = keep ? 1 : 0;
      s.verdicts[i] = keep ? Verdict::kKept : Verdict::kEpipolarOutlier;
      s.counts.kept += keep;
    }
    s.counts.rejected_epipolar = s.counts.matches - s.counts.kept;
  }
  if (s.status != Status::kOk) {
    s.times.total_ms = ms_since(start_total);
    return s;
  }
  s.counts.motion_vector_kept = pass.motion_vector.num_kept;

  // Stage 6 and the final pass: refine on the survivors, re-score under the refined pose with an
  // updated sigma, and repeat while the verdicts change (at most refine_rounds times).
  Pose pose = pass.essential.b_from_a;
  s.sigma_px = pass.sigma_px;
  if (!options.refine.enabled) {
    s.F = pass.epipolar.F;
    s.E = pass.essential.E;
    s.sampson_px = pass.epipolar.sampson_px;
    take_verdicts(pass.motion_vector, &s);
  } else {
    Mask keep = std::move(pass.motion_vector.keep);
    // The rounds below replace every per-match result of the first pass: free them rather than
    // hold both sets (which also keeps the heap from growing and shrinking by as much per call).
    pass = FirstPass();
    for (int round = 0; round < options.refine_rounds; ++round) {
      start = Clock::now();
      const RefineResult refined =
          internal::refine_pose_core(x_a, x_b, keep, K, pose, options.refine);
      s.times.refine_ms += ms_since(start);
      if (round == 0 || refined.success) s.refine = refined;
      pose = refined.b_from_a;
      PosePass scored = score_pose(x_a, x_b, K, pose, options, scales, &s.times);
      s.F = scored.F;
      s.E = scored.E;
      s.sampson_px = std::move(scored.sampson_px);
      s.sigma_px = scored.sigma_px;
      take_verdicts(scored.motion_vector, &s);
      s.refine_rounds = round + 1;
      // Settled when at most 1 % of the verdicts changed: matches right at the 3 sigma bound
      // can flip back and forth under a pose that no longer moves, and another fit over a set
      // that differs by 1 % moves the pose by far less than its noise. (0.1 % ran a second
      // round on most pairs for the same verdicts: tuning seed 777, 24 pairs, figures equal.)
      std::size_t changed = 0;
      for (std::size_t i = 0; i < n; ++i) changed += scored.motion_vector.keep[i] != keep[i];
      if (changed <= n / 100) break;
      keep = scored.motion_vector.keep;
    }
    s.counts.refined_points = s.refine.num_points;
  }
  s.R = pose.R;
  s.t = pose.t;
  s.epipole = K * pose.t;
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
    const FirstPass pass = first_pass(pair.x_a, pair.x_b, pair.K, options, {}, {}, false);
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
