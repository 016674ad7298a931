#include "cli.h"

#include <cmath>
#include <cstdio>
#include <iostream>

#include "annotated_pair.h"

namespace mvfilter {
namespace tools {
namespace {

// --help was given: the help is printed, the tool ends with exit 0.
struct HelpShown {};

}  // namespace

void add_select_flags(CLI::App* app, SelectFlags* f) {
  app->add_option("--mode", f->mode, "default (the library's) or paper (the published method)")
      ->check(CLI::IsMember({"default", "paper"}))
      ->capture_default_str();
  app->add_option("--epsilon", f->epsilon_px,
                  "a fixed Sampson threshold epsilon in pixels (default: the mode's; the default "
                  "mode's widens to 3 sigma of the pair's measured noise)")
      ->check(CLI::PositiveNumber);
  app->add_option("--lambda", f->lambda,
                  "a fixed motion-vector threshold on |cos alpha| (default: the mode's policy)")
      ->check(CLI::Range(0.0, 1.0));
  app->add_option("--seed", f->seed, "RANSAC seed; the same seed gives the same result")
      ->capture_default_str();
  app->add_flag("--no-refine", f->no_refine, "skip the Huber refinement (stage 6)");
  app->add_option("--rival", f->rival_share,
                  "search the matches outside the epipolar gate for a second geometry holding at "
                  "least this share of the kept group (e.g. 0.6; 0 = no search)")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  app->add_option("--calibrated-share", f->calibrated_share,
                  "K fits when the calibrated model holds at least this share of the inliers of "
                  "an F fitted without K (default: the mode's, 0.75; COLMAP's is 0.95)")
      ->check(CLI::Range(0.01, 1.0));
  app->add_option("--noise-k", f->noise_k,
                  "the noise-calibrated motion-vector test rejects a match offset from its "
                  "epipolar line by more than K sigmas of the pair's noise (default: the mode's; "
                  "3 for pairs, 4.5 in mvfilter_track)")
      ->check(CLI::PositiveNumber);
  app->add_option("--depth-outlier", f->depth_sigmas,
                  "drop a kept match whose depth along its epipolar line differs from its "
                  "neighbours' by more than S deviations (default: the mode's; 0 = no such test "
                  "for pairs, 4.5 in mvfilter_track)")
      ->check(CLI::NonNegativeNumber);
  app->add_option("--noise-share", f->noise_share,
                  "of a match's noise variance, the share that grows with its keypoints' pyramid "
                  "scale (default: the mode's; 1 for pairs, 0.25 in mvfilter_track; 0 = every "
                  "level alike)")
      ->check(CLI::Range(0.0, 1.0));
  app->add_option("--final-epsilon", f->final_epsilon_px,
                  "the epsilon in pixels from which the gate after RANSAC starts (default: the "
                  "mode's; epsilon for pairs, 2 in mvfilter_track)")
      ->check(CLI::PositiveNumber);
  app->add_option("--focal", f->focal,
                  "the focal length: given (K's), estimate (from the matches, on every pair), or "
                  "auto (estimated when K leaves near misses, used when the matches reject K's; "
                  "default: the mode's, auto; given in paper mode)")
      ->check(CLI::IsMember({"given", "estimate", "auto"}));
  app->add_option("--rotation-uncertainty", f->rotation_uncertainty,
                  "on: the refined rotation's covariance adds to each match's noise in the "
                  "noise-calibrated motion-vector test (default: the mode's; off for pairs, on in "
                  "mvfilter_track)")
      ->check(CLI::IsMember({"on", "off"}));
}

Options options_from_flags(const SelectFlags& f, const std::string& mode,
                           const Options& default_mode) {
  Options o = mode == "paper" ? Options::paper() : default_mode;
  if (!std::isnan(f.epsilon_px)) {
    o.epipolar.epsilon_px = f.epsilon_px;
    o.adaptive_epsilon = false;  // an explicit gate is fixed, and the same after RANSAC
    o.final_epsilon_px = 0.0;
  }
  if (!std::isnan(f.lambda)) {
    o.motion_vector.lambda_policy = LambdaPolicy::kFixed;
    o.motion_vector.lambda = f.lambda;
  }
  if (!std::isnan(f.noise_k)) {
    if (o.motion_vector.lambda_policy != LambdaPolicy::kNoiseCalibrated)
      throw UsageError(
          "--noise-k sets the noise-calibrated motion-vector test of the default mode; with "
          "--mode paper or --lambda the test has a fixed lambda");
    o.motion_vector.noise_k = f.noise_k;
  }
  if (!f.rotation_uncertainty.empty()) {
    if (o.motion_vector.lambda_policy != LambdaPolicy::kNoiseCalibrated)
      throw UsageError(
          "--rotation-uncertainty sets the noise-calibrated motion-vector test of the default "
          "mode; with --mode paper or --lambda the test has a fixed lambda");
    o.motion_vector.rotation_uncertainty = f.rotation_uncertainty == "on";
  }
  if (!std::isnan(f.depth_sigmas)) o.depth_outlier_sigmas = f.depth_sigmas;
  if (!std::isnan(f.noise_share)) o.scaled_noise_share = f.noise_share;
  if (!std::isnan(f.final_epsilon_px)) o.final_epsilon_px = f.final_epsilon_px;
  o.epipolar.ransac.seed = f.seed;
  if (f.no_refine) o.refine.enabled = false;
  o.rival_share = f.rival_share;
  if (!std::isnan(f.calibrated_share)) o.calibrated_share = f.calibrated_share;
  if (f.focal == "given") o.focal.mode = FocalMode::kGiven;
  if (f.focal == "estimate") o.focal.mode = FocalMode::kEstimate;
  if (f.focal == "auto") o.focal.mode = FocalMode::kAuto;
  std::string why;
  if (!o.validate(&why)) throw UsageError("invalid options: " + why);
  return o;
}

void parse(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    std::cout << app.help();
    throw HelpShown{};
  } catch (const CLI::ParseError& e) {
    throw UsageError(std::string(e.what()) + "\nRun with --help for more information.");
  }
}

int run_tool(const char* name, int (*run)(int, char**), int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const HelpShown&) {
    return kExitOk;
  } catch (const UsageError& e) {
    std::fprintf(stderr, "%s: %s\n", name, e.what());
    return kExitBadInput;
  } catch (const FormatError& e) {
    std::fprintf(stderr, "%s: %s\n", name, e.what());
    return kExitBadInput;
  } catch (const InvalidInput& e) {
    std::fprintf(stderr, "%s: %s\n", name, e.what());
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", name, e.what());
    return kExitFailure;
  }
}

}  // namespace tools
}  // namespace mvfilter
