#include "mvfilter/select.h"

#include <Eigen/Dense>
#include <chrono>
#include <cmath>
#include <limits>

#include "internal/calibration.h"
#include "internal/checks.h"
#include "internal/coherence.h"
#include "internal/depth_consistency.h"
#include "internal/focal.h"
#include "internal/gates.h"
#include "internal/model_selection.h"
#include "internal/rival.h"
#include "internal/sampson.h"
#include "internal/scratch.h"
#include "internal/stages.h"

namespace mvfilter {
namespace {

// The pair's epsilon gate and keypoint noise sigma from its Sampson distances, from the given
// epsilon (Options::final_epsilon_px, or epipolar.epsilon_px without one). sigma is measured
// on the distances below kNoiseWindow epsilons: wide enough that the gate does not truncate the
// noise, narrow enough to leave outliers out. With `adapt` the gate widens to
// epsilon_sigmas sigmas when the pair is noisier than epsilon assumes (real keypoints at full
// resolution have 1-2 px of noise), and sigma is measured again in the wider window, up to
// kEpsilonRounds times and kMaxEpsilonGrowth times the given epsilon, until the gate grows by
// less than kSettledGrowth.
constexpr double kNoiseWindow = 3.0;
constexpr int kEpsilonRounds = 3;
constexpr double kMaxEpsilonGrowth = 4.0;
constexpr double kSettledGrowth = 1.1;
struct PairNoise {
  double epsilon_px = 0;
  double sigma_px = 0;
};
PairNoise pair_noise(const std::vector<double>& sampson_px, const Options& options,
                     const std::vector<double>& scales, bool adapt) {
  const double given =
      options.final_epsilon_px > 0.0 ? options.final_epsilon_px : options.epipolar.epsilon_px;
  const double floor = options.motion_vector.noise_floor_px;
  PairNoise noise{given, estimate_noise_sigma(sampson_px, kNoiseWindow * given, floor, scales)};
  for (int round = 0; adapt && round < kEpsilonRounds; ++round) {
    const double wider =
        std::min(kMaxEpsilonGrowth * given, options.epsilon_sigmas * noise.sigma_px);
    if (!(wider > noise.epsilon_px)) break;
    // A window that grows by less than kSettledGrowth measures the same sigma again.
    const bool settled = wider < kSettledGrowth * noise.epsilon_px;
    noise.epsilon_px = wider;
    if (settled) break;
    noise.sigma_px = estimate_noise_sigma(sampson_px, kNoiseWindow * wider, floor, scales);
  }
  return noise;
}

// A refine / re-score round after the first is undone when its verdicts keep less than this share
// of the matches its refinement was fitted to (select() says why).
constexpr double kUndoneRoundShare = 0.5;

// The matches set in `a` (and, when given, in `b` too).
std::size_t count_kept(const Mask& a, const Mask& b = {}) {
  std::size_t n = 0;
  for (std::size_t i = 0; i < a.size(); ++i) n += a[i] && (b.empty() || b[i]);
  return n;
}

// The epsilon test (Eq. 1): Sampson distance below epsilon times the match's noise scale.
void epsilon_gate(const std::vector<double>& sampson_px, double epsilon_px,
                  const std::vector<double>& scales, Mask* gate) {
  gate->resize(sampson_px.size());
  for (std::size_t i = 0; i < gate->size(); ++i)
    (*gate)[i] = sampson_px[i] < epsilon_px * internal::noise_scale(scales, i);
}

// select()'s per-match working results. Each thread keeps its own from call to call, and the
// stages write into them, so that a call reuses the storage of the one before instead of faulting
// fresh pages in (internal/scratch.h says why that matters). For a call on far fewer matches than
// the last, release_surplus() hands the rest back first.
struct Workspace {
  EpipolarResult epipolar;                 // stage 2 under K
  internal::CalibrationCheck calibration;  // stage 2 without K, when K may not fit
  CompensationResult compensated;          // stage 4
  MotionVectorResult motion_vector;        // stage 5
  std::vector<double> sampson_px;          // under the refined pose
  Mask gate, keep;                         // the epsilon gate; the matches the refinement uses
  std::vector<double> noise_scales;        // under Options::scaled_noise_share < 1

  void release_surplus(std::size_t n) {
    release(&epipolar.inlier_mask, n);
    release(&epipolar.sampson_px, n);
    release(&calibration.uncalibrated.inlier_mask, n);
    release(&calibration.uncalibrated.sampson_px, n);
    release(&compensated.x_a_rotated, n);
    release(&compensated.valid, n);
    release(&motion_vector.abs_cos_alpha, n);
    release(&motion_vector.verdicts, n);
    release(&motion_vector.keep, n);
    release(&motion_vector.lambda_i, n);
    release(&sampson_px, n);
    release(&gate, n);
    release(&keep, n);
    release(&noise_scales, n);
  }
  // Storage for more than twice n elements, and more than a small buffer's worth, is released.
  template <typename Vector>
  static void release(Vector* v, std::size_t n) {
    const std::size_t bytes = v->capacity() * sizeof(typename Vector::value_type);
    if (v->capacity() > 2 * n && bytes >= internal::kMinScratchBytes) Vector().swap(*v);
  }
};

// The matches' noise scales as the stages use them (Options::use_noise_scales and
// scaled_noise_share): the priors' own, none, or sqrt((1 - share) + share s_i^2) into *storage.
const std::vector<double>& noise_scales(const MatchPriors& priors, const Options& options,
                                        std::vector<double>* storage) {
  static const std::vector<double> kNoScales;
  if (!options.use_noise_scales) return kNoScales;
  const double share = options.scaled_noise_share;
  if (share == 1.0 || priors.noise_scales.empty()) return priors.noise_scales;
  storage->resize(priors.noise_scales.size());
  for (std::size_t i = 0; i < storage->size(); ++i) {
    const double s = priors.noise_scales[i];
    (*storage)[i] = std::sqrt((1.0 - share) + share * s * s);
  }
  return *storage;
}

Workspace& thread_workspace(std::size_t n) {
  thread_local Workspace workspace;
  workspace.release_surplus(n);
  return workspace;
}

// Stages 2 and 3 with the RANSAC F, behind the gates and with model selection. The input is
// checked (select() and calibrate_lambda() do it once).
struct FirstPass {
  Status status = Status::kEstimationFailed;
  double sigma_px = 0;  // the pair's noise under the RANSAC F
  // What RANSAC ran with: options.epipolar with the pair's give-up (a calibration check's F
  // RANSAC uses the same).
  EpipolarOptions epipolar_options;
  EssentialResult essential;  // the RANSAC F's result is in the workspace's `epipolar`
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();  // kPureRotation: the rotation
};

FirstPass first_pass(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& K,
                     const Options& options, const std::vector<double>& distances,
                     const std::vector<double>& scales, const Pose* prior, Workspace* ws) {
  FirstPass pass;
  EpipolarResult& fitted = ws->epipolar;
  internal::clear_keeping_storage(&fitted);  // nothing of an earlier call survives a status
  pass.status = internal::check_pair(x_a, x_b, K, options.degeneracy);
  if (pass.status != Status::kOk) return pass;

  // Without stage 6, RANSAC's own final refit is the only polish the geometry gets.
  EpipolarOptions epipolar = options.epipolar;
  if (!options.refine.enabled) epipolar.ransac.final_refit = true;
  // The most support that random matches give: RANSAC gives up when no model beats it after
  // hopeless_iterations samples, and a model that does not beat it is no geometry.
  const bool significance = options.degeneracy.significance_sigmas > 0.0;
  const double chance = significance ? internal::chance_support(x_b, options) : 0.0;
  if (significance && options.degeneracy.hopeless_iterations > 0) {
    epipolar.ransac.give_up_iterations = options.degeneracy.hopeless_iterations;
    epipolar.ransac.give_up_inlier_ratio = std::min(1.0, chance / static_cast<double>(x_b.size()));
  }
  Eigen::Matrix3d prior_F;
  if (prior) {
    prior_F = fundamental_from_essential(essential_from_pose(*prior), K);
    prior_F /= prior_F.norm();
  }
  pass.epipolar_options = epipolar;
  internal::estimate_epipolar_core(x_a, x_b, &K, epipolar, distances, prior ? &prior_F : nullptr,
                                   &fitted);  // Eq. 1
  pass.status = fitted.status;
  if (pass.status != Status::kOk) return pass;
  // The first pass keeps the given epsilon: under the unrefined RANSAC F the residuals hold
  // model error besides the noise, and a gate widened on them admits matches that pull the pose.
  // The final passes measure the gate under the refined pose (score_pose).
  pass.sigma_px = pair_noise(fitted.sampson_px, options, scales, false).sigma_px;
  if (significance && !(fitted.num_inliers > chance)) {
    pass.status = Status::kEstimationFailed;  // random matches: no geometry to speak of
    return pass;
  }

  pass.essential =
      internal::recover_pose_core(fitted.F, K, x_a, x_b, fitted.inlier_mask, options.essential);
  pass.status = pass.essential.status;
  if (pass.status != Status::kOk || !options.degeneracy.model_selection) return pass;

  const internal::ModelSelection model =
      internal::select_model(x_a, x_b, K, fitted, pass.essential.b_from_a, options);
  if (model.scene == internal::Scene::kPureRotation) {
    pass.status = Status::kPureRotation;
    pass.rotation = model.rotation;
  } else if (model.scene == internal::Scene::kNearPlanar) {
    pass.essential.b_from_a = model.seed;
    pass.essential.E = essential_from_pose(model.seed);  // E agrees with R, t
  }
  return pass;
}

// Stages 4 and 5 under a pose: rotation compensation (Eq. 2) and the motion-vector test (Eq. 3)
// on the matches in `candidates`, into ws->motion_vector.
// With `refined` (the refinement that gave `pose`), its rotation's covariance enters the test
// (MotionVectorOptions::rotation_uncertainty).
void test_motion_vectors(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& K,
                         const Pose& pose, const Mask& candidates, double sigma_px,
                         const Options& options, const std::vector<double>& scales,
                         bool verdicts_only, Workspace* ws, const RefineResult* refined = nullptr) {
  internal::compensate_rotation_core(x_a, K, pose.R, &ws->compensated);
  internal::RotationUncertainty rotation;
  const bool uncertain = refined && refined->has_covariance &&
                         options.motion_vector.rotation_uncertainty &&
                         options.motion_vector.lambda_policy == LambdaPolicy::kNoiseCalibrated;
  if (uncertain) {
    rotation.K = K;
    rotation.covariance_b = pose.R * refined->rotation_covariance * pose.R.transpose();
  }
  internal::motion_vector_core(ws->compensated, x_b, K * pose.t, candidates, options.motion_vector,
                               sigma_px, scales, verdicts_only, &ws->motion_vector,
                               uncertain ? &rotation : nullptr);
}

// The final pass under a refined pose: Sampson distances to F(R, t) (into ws->sampson_px), the
// epsilon gate (Eq. 1), sigma re-estimated, then stages 4 and 5 (into ws->motion_vector).
struct PosePass {
  Eigen::Matrix3d E, F;
  double epsilon_px = 0;
  double sigma_px = 0;
};

PosePass score_pose(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& K,
                    const RefineResult& refined, const Options& options,
                    const std::vector<double>& scales, Workspace* ws) {
  const Pose& pose = refined.b_from_a;
  PosePass p;
  p.E = essential_from_pose(pose);
  p.F = fundamental_from_essential(p.E, K);
  ws->sampson_px.resize(x_a.size());
  internal::sampson_distances(p.F, x_a, x_b, ws->sampson_px.data());
  // The pair's epsilon and sigma, measured again under the refined pose.
  const PairNoise noise = pair_noise(ws->sampson_px, options, scales, options.adaptive_epsilon);
  p.epsilon_px = noise.epsilon_px;
  p.sigma_px = noise.sigma_px;
  epsilon_gate(ws->sampson_px, p.epsilon_px, scales, &ws->gate);
  test_motion_vectors(x_a, x_b, K, pose, ws->gate, p.sigma_px, options, scales, false, ws,
                      &refined);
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

// Relabels the rejections that belong to a coherent group (Options::label_coherent_motion) and
// moves them from the counts of the test that rejected them.
void label_coherent(const Points2& x_a, const Points2& x_b, const Options& options,
                    const std::vector<double>& scales, Selection* s) {
  if (!options.label_coherent_motion) return;  // group_offset_px stays all NaN
  const internal::Relabelled moved = internal::label_coherent_motion(
      x_a, x_b, s->F, s->sampson_px, s->sigma_px, scales, &s->verdicts, &s->group_offset_px);
  s->counts.rejected_epipolar -= moved.epipolar;
  s->counts.rejected_motion_vector -= moved.motion_vector;
  s->counts.rejected_coherent = moved.epipolar + moved.motion_vector;
}

// A pure rotation has no epipole: the matches are judged by homography transfer (Eq. 1's epsilon
// times internal::kTransferPerSampson); R = I for a still camera.
void judge_pure_rotation(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& K,
                         const Eigen::Matrix3d& R, const Options& options, Selection* s) {
  s->R = R;
  s->t = Eigen::Vector3d::Zero();
  s->inlier_mask = internal::rotation_inliers(x_a, x_b, K, R, options.epipolar.epsilon_px);
  for (std::size_t i = 0; i < x_a.size(); ++i) {
    s->verdicts[i] = s->inlier_mask[i] ? Verdict::kKept : Verdict::kEpipolarOutlier;
    s->counts.kept += s->inlier_mask[i];
  }
  s->counts.rejected_epipolar = s->counts.matches - s->counts.kept;
}

// K does not fit: the uncalibrated F judges the matches by the epipolar test (Eq. 1) alone, with
// the pair's epsilon; R, t decompose K^T F K with the given K, an approximation.
void judge_uncalibrated(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& K,
                        const internal::CalibrationCheck& check, const Options& options,
                        const std::vector<double>& scales, Selection* s) {
  s->calibration = Calibration::kUncalibrated;
  s->F = check.uncalibrated.F;
  const PairNoise noise =
      pair_noise(check.uncalibrated.sampson_px, options, scales, options.adaptive_epsilon);
  s->epsilon_px = noise.epsilon_px;
  s->sigma_px = noise.sigma_px;
  s->sampson_px = check.uncalibrated.sampson_px;
  Mask gate;
  epsilon_gate(s->sampson_px, noise.epsilon_px, scales, &gate);
  for (std::size_t i = 0; i < x_a.size(); ++i) {
    s->inlier_mask[i] = gate[i];
    s->verdicts[i] = gate[i] ? Verdict::kKept : Verdict::kEpipolarOutlier;
    s->counts.kept += gate[i];
  }
  s->counts.final_epipolar = s->counts.kept;
  s->counts.rejected_epipolar = s->counts.matches - s->counts.kept;
  s->counts.undetermined = 0;
  const EssentialResult pose =
      internal::recover_pose_core(s->F, K, x_a, x_b, gate, options.essential);
  s->E = K.transpose() * s->F * K;
  s->E /= s->E.norm();
  s->R = pose.b_from_a.R;
  s->t = pose.b_from_a.t;
  // The epipole in B: the left null vector of F (F^T e = 0).
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(s->F, Eigen::ComputeFullU);
  s->epipole = svd.matrixU().col(2);
}

// Options::focal: the focal length's profile likelihood on the F fitted without K
// (internal/focal.h). When the estimate is used, stages 2 and 3 run again under the K that carries
// it, started from the pose at the estimate, and the check compares that K's model with the same
// F. A pass that then finds no geometry gives the estimate up, and stages 2 and 3 run once more
// under the given K.
void estimate_focal(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& K,
                    const Options& options, const MatchPriors& priors,
                    const std::vector<double>& scales, FirstPass* pass, Workspace* ws,
                    Selection* s) {
  internal::CalibrationCheck& check = ws->calibration;
  const PairNoise noise =
      pair_noise(check.uncalibrated.sampson_px, options, scales, options.adaptive_epsilon);
  Pose at_estimate;
  s->focal = internal::estimate_focal(x_a, x_b, K, check.uncalibrated, noise.sigma_px,
                                      noise.epsilon_px, options.focal, options.essential,
                                      &pass->essential.b_from_a, &at_estimate);
  const FocalEstimate& f = s->focal;
  const bool use = f.observable && f.evidence >= options.focal.min_evidence &&
                   f.least_quadrant_evidence > 0.0 &&
                   f.explained_share >= options.focal.min_explained_share;
  if (!use) return;
  const Eigen::Matrix3d K_f = internal::scale_focal(K, f.focal_px / K(0, 0));
  FirstPass estimated =
      first_pass(x_a, x_b, K_f, options, priors.distances, scales, &at_estimate, ws);
  if (estimated.status != Status::kOk) {
    *pass = first_pass(x_a, x_b, K, options, priors.distances, scales,
                       priors.pose ? &*priors.pose : nullptr, ws);
    return;
  }
  *pass = estimated;
  s->K = K_f;
  s->focal.used = true;
  s->calibration = Calibration::kEstimated;
  check.k_fits =
      internal::k_fits(ws->epipolar.num_inliers, check.uncalibrated, options.calibrated_share);
}

}  // namespace

Selection select(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& K,
                 const Options& options) {
  return select(x_a, x_b, K, options, MatchPriors{});
}

Selection select(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& K,
                 const Options& options, const MatchPriors& priors) {
  Selection s;
  select(x_a, x_b, K, options, priors, &s);
  return s;
}

void select(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& K,
            const Options& options, const MatchPriors& priors, Selection* selection) {
  const auto start = std::chrono::steady_clock::now();
  internal::new_scratch_call();
  internal::check_matches(x_a, x_b);
  internal::check_distances(priors.distances, x_a.size(), "select");
  internal::check_noise_scales(priors.noise_scales, x_a.size(), "select");
  internal::check_intrinsics(K);
  if (priors.pose) internal::check_pose(*priors.pose, "select");
  std::string why;
  internal::check_options(options.validate(&why), why);
  const std::size_t n = x_a.size();
  if (!selection) throw InvalidInput("select: the selection to write into is null");
  internal::reset_keeping_storage(selection, &Selection::inlier_mask, &Selection::verdicts,
                                  &Selection::sampson_px, &Selection::abs_cos_alpha,
                                  &Selection::group_offset_px, &Selection::lambda_i);
  Selection& s = *selection;
  s.counts.matches = static_cast<int>(n);
  s.inlier_mask.assign(n, 0);
  s.verdicts.assign(n, Verdict::kUndetermined);
  s.sampson_px.assign(n, std::numeric_limits<double>::quiet_NaN());
  s.abs_cos_alpha.assign(n, std::numeric_limits<double>::quiet_NaN());
  s.group_offset_px.assign(n, std::numeric_limits<double>::quiet_NaN());
  const auto finish = [&s, start] {
    s.time_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  };

  Workspace& ws = thread_workspace(n);
  const std::vector<double>& scales = noise_scales(priors, options, &ws.noise_scales);
  // Stages 2 and 3: RANSAC F (Eq. 1), E = K^T F K and its pose.
  FirstPass pass = first_pass(x_a, x_b, K, options, priors.distances, scales,
                              priors.pose ? &*priors.pose : nullptr, &ws);
  const EpipolarResult& ransac_fit = ws.epipolar;
  // The focal length from the matches, and an F without K to check K against.
  s.K = K;
  const bool fit_f = options.check_calibration || options.focal.mode != FocalMode::kGiven;
  if (pass.status == Status::kOk && fit_f) {
    internal::check_calibration(x_a, x_b, ransac_fit, pass.epipolar_options, priors.distances,
                                options.calibrated_share,
                                options.focal.mode == FocalMode::kEstimate, &ws.calibration);
    if (options.focal.mode != FocalMode::kGiven &&
        ws.calibration.uncalibrated.status == Status::kOk)
      estimate_focal(x_a, x_b, K, options, priors, scales, &pass, &ws, &s);
  }
  const Eigen::Matrix3d& K_used = s.K;
  s.epsilon_px = options.epipolar.epsilon_px;
  s.status = pass.status;
  s.ransac = ransac_fit.ransac;
  s.counts.epipolar_inliers = ransac_fit.num_inliers;
  s.counts.in_front = pass.essential.num_in_front;
  if (s.status == Status::kPureRotation)
    judge_pure_rotation(x_a, x_b, K_used, pass.rotation, options, &s);
  else if (s.status == Status::kNoMotion && options.degeneracy.model_selection)
    // A still camera: the model is the identity, and a match that moves does not fit it.
    judge_pure_rotation(x_a, x_b, K_used, Eigen::Matrix3d::Identity(), options, &s);
  else if (s.status != Status::kOk)
    s.counts.undetermined = s.counts.matches;  // no geometry: every verdict is undetermined
  if (s.status != Status::kOk) return finish();

  // A K that does not fit the matches gives the uncalibrated F and no motion-vector test.
  if (options.check_calibration && !ws.calibration.k_fits) {
    judge_uncalibrated(x_a, x_b, K_used, ws.calibration, options, scales, &s);
    label_coherent(x_a, x_b, options, scales, &s);
    return finish();
  }

  // Stages 4 and 5 under the RANSAC pose (Eqs. 2 and 3).
  Pose pose = pass.essential.b_from_a;
  s.sigma_px = pass.sigma_px;
  if (!options.refine.enabled) {
    test_motion_vectors(x_a, x_b, K_used, pose, ransac_fit.inlier_mask, s.sigma_px, options, scales,
                        false, &ws);
    s.counts.motion_vector_kept = ws.motion_vector.num_kept;
    s.F = ransac_fit.F;
    s.E = pass.essential.E;
    s.sampson_px = ransac_fit.sampson_px;
    take_verdicts(ws.motion_vector, &s);
  } else {
    test_motion_vectors(x_a, x_b, K_used, pose, ransac_fit.inlier_mask, s.sigma_px, options, scales,
                        true, &ws);
    Mask& keep = ws.keep;
    keep = ws.motion_vector.keep;
    s.counts.motion_vector_kept = ws.motion_vector.num_kept;

    // Stage 6 (Eq. 5) and the final pass (Eq. 4): refine on the survivors, re-score under the
    // refined pose with an updated sigma, and repeat while the verdicts change.
    for (int round = 0; round < options.refine_rounds; ++round) {
      const RefineResult refined =
          internal::refine_pose_core(x_a, x_b, keep, K_used, pose, options.refine);
      const PosePass scored = score_pose(x_a, x_b, K_used, refined, options, scales, &ws);
      // A later round is undone when its verdicts keep fewer than half of the matches its pose
      // was fitted to: the matches then do not determine the pose (a translation the baseline
      // leaves open, a K far off), and each round would fit a smaller remnant.
      if (round > 0 && kUndoneRoundShare * static_cast<double>(count_kept(keep)) >
                           static_cast<double>(count_kept(keep, ws.motion_vector.keep)))
        break;
      if (round == 0 || refined.success) s.refine = refined;
      pose = refined.b_from_a;
      s.epsilon_px = scored.epsilon_px;
      s.F = scored.F;
      s.E = scored.E;
      s.sampson_px = ws.sampson_px;
      s.sigma_px = scored.sigma_px;
      take_verdicts(ws.motion_vector, &s);
      s.refine_rounds = round + 1;
      // Settled when at most 1 % of the verdicts changed: matches right at the 3 sigma bound
      // can flip back and forth under a pose that no longer moves, and another fit over a set
      // that differs by 1 % moves the pose by far less than its noise.
      std::size_t changed = 0;
      for (std::size_t i = 0; i < n; ++i) changed += ws.motion_vector.keep[i] != keep[i];
      if (changed <= n / 100) break;
      keep = ws.motion_vector.keep;
    }
    s.counts.refined_points = s.refine.num_points;
  }
  s.R = pose.R;
  s.t = pose.t;
  s.epipole = K_used * pose.t;
  // The rival search looks at the epipolar rejections before any is relabelled.
  s.rival = internal::find_rival(x_a, x_b, K_used, s, options, priors.distances);
  label_coherent(x_a, x_b, options, scales, &s);
  if (options.depth_outlier_sigmas > 0.0) {
    const int moved =
        internal::flag_depth_outliers(x_a, x_b, K_used, pose, s.sigma_px,
                                      options.depth_outlier_sigmas, &s.verdicts, &s.inlier_mask);
    s.counts.rejected_depth = moved;
    s.counts.kept -= moved;
  }
  return finish();
}

Selection select(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& K_a,
                 const Eigen::Matrix3d& K_b, const Options& options, const MatchPriors& priors) {
  Selection s;
  select(x_a, x_b, K_a, K_b, options, priors, &s);
  return s;
}

void select(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& K_a,
            const Eigen::Matrix3d& K_b, const Options& options, const MatchPriors& priors,
            Selection* selection) {
  internal::check_intrinsics(K_a, "K_a");
  internal::check_intrinsics(K_b, "K_b");
  if (K_b == K_a) {
    select(x_a, x_b, K_a, options, priors, selection);
    return;
  }
  if (options.focal.mode == FocalMode::kEstimate)
    throw InvalidInput(
        "select: focal.mode estimate needs one camera (K_a == K_b); with two cameras use given "
        "or auto, which keeps K_a and K_b");
  Options one_camera = options;
  one_camera.focal.mode = FocalMode::kGiven;
  // B's pixels into a camera with K_a: x' = M x with M = K_a K_b^-1, an affine map (both are
  // upper triangular with the last row (0, 0, 1)). Then x_b'^T F' x_a = x_b^T (M^T F') x_a, and
  // an epipole e' = K_a t of B' is e = M^-1 e' = K_b t in B.
  const Eigen::Matrix3d M = K_a * K_b.inverse();
  Points2 x_b_in_a;
  x_b_in_a.reserve(x_b.size());
  for (const Point2& x : x_b)
    x_b_in_a.push_back(M.topLeftCorner<2, 2>() * x + M.topRightCorner<2, 1>());
  select(x_a, x_b_in_a, K_a, one_camera, priors, selection);
  Selection& s = *selection;
  const auto to_b = [&M](Eigen::Matrix3d* F) {
    if (F->isZero(0.0)) return;
    *F = M.transpose() * *F;
    *F /= F->norm();
  };
  to_b(&s.F);
  s.epipole = M.inverse() * s.epipole;
  if (s.rival) to_b(&s.rival->F);
}

double calibrate_lambda(const std::vector<RigidPair>& rigid_pairs, const Options& options) {
  std::string why;
  internal::check_options(options.validate(&why), why);
  double sum = 0.0;
  long count = 0;
  for (const RigidPair& pair : rigid_pairs) {
    internal::check_matches(pair.x_a, pair.x_b);
    internal::check_intrinsics(pair.K);
    Workspace ws;
    const FirstPass pass = first_pass(pair.x_a, pair.x_b, pair.K, options, {}, {}, nullptr, &ws);
    if (pass.status != Status::kOk) continue;
    test_motion_vectors(pair.x_a, pair.x_b, pair.K, pass.essential.b_from_a,
                        ws.epipolar.inlier_mask, pass.sigma_px, options, {}, false, &ws);
    for (double c : ws.motion_vector.abs_cos_alpha) {
      if (std::isnan(c)) continue;
      sum += c;
      ++count;
    }
  }
  return count > 0 ? sum / static_cast<double>(count) : std::numeric_limits<double>::quiet_NaN();
}

}  // namespace mvfilter
