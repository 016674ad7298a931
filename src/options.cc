// The options of select(): validation, and the paper's settings.
#include <cmath>
#include <string>

#include "mvfilter/select.h"

namespace mvfilter {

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
  if (hopeless_iterations < 0) {
    if (why) *why = "degeneracy.hopeless_iterations must be >= 0 (0 = never give up)";
    return false;
  }
  if (seed_fit_points < 0) {
    if (why) *why = "degeneracy.seed_fit_points must be >= 0 (0 = the refinement's settings)";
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

const char* to_string(FocalMode mode) {
  switch (mode) {
    case FocalMode::kGiven:
      return "given";
    case FocalMode::kEstimate:
      return "estimate";
    case FocalMode::kAuto:
      return "auto";
  }
  return "unknown";
}

bool FocalOptions::validate(std::string* why) const {
  if (mode != FocalMode::kGiven && mode != FocalMode::kEstimate && mode != FocalMode::kAuto) {
    if (why) *why = "focal.mode must be given, estimate or auto";
    return false;
  }
  if (!(prior_sd > 0.0) || !std::isfinite(prior_sd)) {
    if (why) *why = "focal.prior_sd must be a finite number > 0";
    return false;
  }
  if (!(search_factor > 1.0) || !std::isfinite(search_factor)) {
    if (why) *why = "focal.search_factor must be a finite number > 1";
    return false;
  }
  if (!(min_evidence >= 0.0) || !std::isfinite(min_evidence)) {
    if (why) *why = "focal.min_evidence must be a finite number >= 0";
    return false;
  }
  if (!(min_explained_share >= 0.0) || !std::isfinite(min_explained_share)) {
    if (why) *why = "focal.min_explained_share must be a finite number >= 0";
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
  o.epipolar.motion_ranking = false;
  o.use_noise_scales = false;
  o.adaptive_epsilon = false;
  o.check_calibration = false;
  o.focal.mode = FocalMode::kGiven;
  o.label_coherent_motion = false;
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
  if (!(epsilon_sigmas > 0.0) || !std::isfinite(epsilon_sigmas)) {
    if (why) *why = "epsilon_sigmas must be a finite number > 0";
    return false;
  }
  if (!(final_epsilon_px >= 0.0) || !std::isfinite(final_epsilon_px)) {
    if (why) *why = "final_epsilon_px must be a finite number >= 0 (0 = epipolar.epsilon_px)";
    return false;
  }
  if (!(scaled_noise_share >= 0.0 && scaled_noise_share <= 1.0)) {
    if (why) *why = "scaled_noise_share must be in [0, 1]";
    return false;
  }
  if (!(calibrated_share > 0.0 && calibrated_share <= 1.0)) {
    if (why) *why = "calibrated_share must be in (0, 1]";
    return false;
  }
  if (!(depth_outlier_sigmas >= 0.0) || !std::isfinite(depth_outlier_sigmas)) {
    if (why) *why = "depth_outlier_sigmas must be a finite number >= 0 (0 = no depth test)";
    return false;
  }
  if (!(rival_share >= 0.0 && rival_share <= 1.0)) {
    if (why) *why = "rival_share must be in [0, 1] (0 = no rival search)";
    return false;
  }
  return degeneracy.validate(why) && epipolar.validate(why) && essential.validate(why) &&
         motion_vector.validate(why) && refine.validate(why) && focal.validate(why);
}

}  // namespace mvfilter
