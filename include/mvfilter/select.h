// select(): the paper's pipeline on one image pair (Sec. 2.1), stages 2 to 6.
//
//   F, C'      = RANSAC eight-point on all matches, Sampson < epsilon          (Eq. 1)
//   R, t       = decompose E = K^T F K, cheirality                             (Sec. 2.1)
//   x_a'       = K R K^-1 x_a                                                  (Eq. 2)
//   C''        = { c in C' : |cos alpha(x_b - x_a', line(x_b, e = K t))| >= lambda }  (Eq. 3)
//   R*, t*     = Huber reprojection refinement over C''                        (Eq. 5)
//   final      = the epipolar and motion-vector tests again, with F(R*, t*)    (Eq. 4)
//                (default mode: repeated with an updated noise sigma until the verdicts settle)
//
// The default mode also checks K against the matches: a focal length estimated from them
// replaces K's when K's alone is wrong (Options::focal), and an F fitted without K replaces the
// calibrated model when K does not fit at all (Options::check_calibration).
//
// Stage 1 (ORB matching) is in matching.h; select() takes the matched points, from any matcher.
#ifndef MVFILTER_SELECT_H_
#define MVFILTER_SELECT_H_

#include <Eigen/Core>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "mvfilter/epipolar.h"
#include "mvfilter/essential.h"
#include "mvfilter/motion_vector.h"
#include "mvfilter/ransac.h"
#include "mvfilter/refine.h"
#include "mvfilter/types.h"

namespace mvfilter {

struct DegeneracyOptions {
  // A pair whose median displacement |x_b - x_a| is below this has no usable motion, pixels.
  double no_motion_px = 0.5;
  // Points whose smaller principal spread is below this are collinear or identical, pixels; the
  // same bound applies to the spread of their viewing rays, in pixels at the focal length (points
  // far off the principal point see along one direction).
  // (Above 256 matches, the median and the spreads are taken over every ceil(n / 256)-th match.)
  double min_spread_px = 1e-3;
  // Homography versus epipolar model selection: detect pure rotation, and seed the pose from
  // the homography's decompositions when the scene is near-planar (the paper has neither). With
  // it, a pair without motion (Status::kNoMotion) is judged against the identity, a still
  // camera: a match that moves more than the transfer gate is an epipolar outlier; without it,
  // every verdict of such a pair is undetermined.
  bool model_selection = true;
  // Pure rotation when K R K^-1 transfers at least this share of the epipolar inliers.
  double pure_rotation_share = 0.9;
  // Near-planar when the homography holds at least this share of the epipolar inliers.
  double planar_share = 0.7;
  // A near-planar pair refines each candidate pose (E's and the homography's decompositions) to
  // pick the one with the most support in front of both cameras. With seed_fit_points > 0 each
  // candidate is refined on at most that many of the epipolar inliers, evenly strided, in one
  // round; 0 = the refinement's own settings (RefineOptions::max_points, two rounds). Only the
  // choice uses this fit: stage 6 refines the chosen pose on its full set.
  int seed_fit_points = 0;
  // Reject a model whose support random matches could give: it must beat their binomial mean by
  // this many standard deviations (see select.cc); 0 = no test (the paper has none).
  double significance_sigmas = 5.0;
  // With the significance test: RANSAC gives up after this many samples when no model has
  // significant support (random matches, a camera cut, a wrong pair), instead of drawing all
  // max_iterations (after EpipolarOptions::structureless_give_up_iterations already when the
  // matches show no local structure); 0 = never. With 250 or more matches, models of a pair
  // with 20 % inliers reach significance within a few hundred samples; with 100, at 20-25 %
  // inliers, some pairs do not reach it within 1000.
  int hopeless_iterations = 1000;

  bool validate(std::string* why) const;
};

// Where the calibrated model's focal length comes from (Options::focal). An estimate replaces K's
// focal length when the matches determine it and reject K's (FocalOptions::min_evidence).
enum class FocalMode {
  kGiven = 0,  // K's, as given
  kEstimate,   // estimated on every pair, with an F fitted without K for it
  // Estimated only when the calibrated model under K leaves a band of near misses (rigid matches
  // that a K a little off moves off their epipolar lines; internal/calibration.h), from the F
  // that the calibration check fits then.
  kAuto,
};

const char* to_string(FocalMode mode);

// A focal length estimated from the matches (internal/focal.h has the mathematics): the
// maximum of its profile likelihood, with a Gaussian prior on ln(f / f_given). One focal length
// for both images; the principal point, skew and aspect stay K's.
struct FocalOptions {
  FocalMode mode = FocalMode::kAuto;
  // The prior's sd of ln(f / f_given): 0.7 puts a factor of two at one sd. A nominal focal length
  // (1.2 max(w, h), a 60 degree field of view) is often off by that much.
  double prior_sd = 0.7;
  double search_factor = 4.0;  // f is searched in [f_given / factor, f_given factor]
  // An observable estimate replaces K's focal length when it lowers the negative log-likelihood
  // by at least this much, a likelihood-ratio test of the given focal length at the 99 % level
  // (chi-square with one degree of freedom, 6.63 / 2), when it lowers it in each quadrant of the
  // image (FocalEstimate::least_quadrant_evidence > 0) ...
  double min_evidence = 3.3;
  // ... and when it explains at least this share of what the F fitted without K gains over K's
  // model (FocalEstimate::explained_share): a K wrong in its focal length alone is wrong in
  // nothing else, while a deforming region or an instrument leaves most of the gap open.
  double min_explained_share = 0.9;

  bool validate(std::string* why) const;
};

// What the focal-length estimate found (Selection::focal).
struct FocalEstimate {
  bool estimated = false;  // the profile was computed (an F without K was fitted to profile)
  // The matches constrain it: their part of the negative log-likelihood rises by more than 1.92
  // (a 95 % likelihood-ratio bound) somewhere in the search range, and the posterior's one-sd
  // interval ends inside the range. Where they do not (a translation without rotation, optical
  // axes that meet, a shallow scene, few matches), K's focal length stays.
  bool observable = false;
  bool used = false;                                           // Selection::K holds the estimate
  double focal_px = std::numeric_limits<double>::quiet_NaN();  // the estimate of K(0, 0)
  // Its sd in ln f: half the one-sd interval of the profile (prior included); +inf when unbounded.
  double sd_log = std::numeric_limits<double>::quiet_NaN();
  // L(f_given) - L(f_estimate), the negative log-likelihoods of internal/focal.h.
  double evidence = std::numeric_limits<double>::quiet_NaN();
  // The least of its data part over the four quadrants of image A (split at the medians of the
  // inliers). A wrong focal length moves every epipolar line, so the right one lowers the cost
  // everywhere; a deforming region or an instrument that pulls the focal length lowers it in its
  // own part of the image and raises it elsewhere.
  double least_quadrant_evidence = std::numeric_limits<double>::quiet_NaN();
  // evidence / (L_data(f_given) - L_data(F)), with L_data of the F fitted without K in the same
  // units: the share of F's gain over K's model that the focal length accounts for (1 when the
  // focal length is all that was wrong); NaN when F does not fit better than K's model.
  double explained_share = std::numeric_limits<double>::quiet_NaN();
};

struct Options {
  DegeneracyOptions degeneracy;  // checks before any estimation
  // Stage 2: RANSAC F and epsilon. Without RANSAC's final least-squares refit: stage 6 refits the
  // pose on all survivors with a robust cost, so it would be done twice (paper() keeps it, and
  // select() runs it when refine.enabled is false).
  EpipolarOptions epipolar = [] {
    EpipolarOptions e;
    e.ransac.final_refit = false;
    return e;
  }();
  EssentialOptions essential;         // stage 3: cheirality
  MotionVectorOptions motion_vector;  // stage 5: lambda policy and undetermined matches
  RefineOptions refine;               // stage 6: Huber refinement
  // Refine, re-score with an updated noise sigma, and repeat while more than 1 % of the
  // verdicts change, at most this many times (>= 1; the paper refines once). A round after the
  // first whose verdicts keep fewer than half of the matches it refined on does not count: the
  // selection is the previous round's, and the loop stops there.
  int refine_rounds = 3;
  // The final passes' epsilon gate follows the pair's noise: max(epipolar.epsilon_px,
  // epsilon_sigmas sigma), sigma measured on the Sampson distances under the refined pose, at
  // most 4 epipolar.epsilon_px (Selection::epsilon_px is the one applied). RANSAC and the first
  // pass keep epipolar.epsilon_px. false: a fixed gate (paper(), and select() without refine).
  bool adaptive_epsilon = true;
  double epsilon_sigmas = 3.0;
  // The epsilon from which the gate of the passes after RANSAC starts (the adaptive widening
  // above, and the window of 3 epsilons in which sigma is measured), instead of
  // epipolar.epsilon_px. RANSAC's threshold and the transfer gates of a still camera or a pure
  // rotation keep epipolar.epsilon_px. 0 = epipolar.epsilon_px (select()'s default and
  // paper()); video_select_options() sets 2.
  double final_epsilon_px = 0.0;
  // Check that K fits the matches (COLMAP's rule: the calibrated model must hold at least
  // calibrated_share of the inliers of an F fitted without K); when it does not, return the
  // uncalibrated F and judge the matches by the epipolar test alone, since rotation compensation
  // and the motion-vector test need the right K (Selection::calibration; paper(): false).
  bool check_calibration = true;
  // COLMAP uses 0.95. On deforming tissue F's two extra degrees of freedom absorb part of the
  // deformation (E holds 0.80-1.02 of F's inliers on rendered pairs with the true K), and the
  // uncalibrated F has no motion-vector test, hence 0.75. For rigid scenes under a nominal K,
  // 0.95 fits better (docs/real-data.md).
  double calibrated_share = 0.75;
  // The focal length: given, or estimated from the matches (FocalOptions; paper(): given). A K
  // with the estimate is checked against an F without K like the given one.
  FocalOptions focal;
  // Use MatchPriors::noise_scales when given: match i's keypoint noise is sigma * s_i, so its
  // epsilon gate is epsilon * s_i and its motion-vector bound k sigma s_i (paper(): false, the
  // paper treats every keypoint alike).
  bool use_noise_scales = true;
  // Of a match's noise variance, the share that grows with its keypoints' pyramid scale s_i
  // (MatchPriors::noise_scales): match i's noise is sigma sqrt((1 - share) + share s_i^2), sigma
  // being a level-0 match's. 1 is the detector's model, noise proportional to s_i (select()'s
  // default); 0 treats every match alike. In video a match's residual also holds what does not
  // depend on the level (blur, compression, tissue moving within the noise, the geometry's own
  // error), and it grows more slowly than s_i (docs/video.md); video_select_options() sets 0.25.
  // In [0, 1].
  double scaled_noise_share = 1.0;
  // Two views sometimes cannot decide: a moving instrument can hold nearly as many matches as
  // the tissue, and consensus keeps the larger group. With rival_share > 0 (e.g. 0.6), RANSAC
  // then searches the matches outside the epipolar gate for a second calibrated geometry that
  // holds at least rival_share times as many matches as the gate keeps, and more than random
  // matches can (Selection::rival). It runs only when that many matches are outside the gate,
  // and draws at most 200 samples: a rival holding half of them is found with probability
  // 0.998, one holding 40 % with 0.87. Off by default: on a pair with 50 % mismatches and no
  // rival it draws all 200 (BM_Select/250/50 in docs/default-mode.md). In [0, 1]; 0 = no search.
  double rival_share = 0.0;
  // Say why: a match rejected by the epipolar or the motion-vector test is part of a coherent
  // group when at least half of its neighbours in image A (and at least 4) sit more than one
  // sigma off their epipolar lines on its side, by about as much as it does: its verdict becomes
  // Verdict::kCoherentMotion and Selection::group_offset_px holds their mean signed Sampson
  // distance (internal/coherence.h). It changes no kept / rejected decision. paper(): false.
  bool label_coherent_motion = true;
  // A kept match whose inverse depth along its epipolar line differs from the median of its
  // neighbours' (in image A) by more than this many deviations (its own and their spread)
  // becomes Verdict::kDepthOutlier (internal/depth_consistency.h): a wrong match that landed near
  // its epipolar line passes the epipolar and motion-vector tests with a depth of its own. With a
  // calibrated geometry only. 0 = no such test (the default for pairs and paper();
  // video_select_options() sets 4.5).
  double depth_outlier_sigmas = 0.0;

  // The paper's pipeline as published: classic inlier-counting RANSAC, lambda = the mean |cos
  // alpha| of the pair's epipolar inliers, no minimum motion-vector length, and the pose-only
  // refinement of Eq. 5. Unstated constants follow ORB-SLAM, on which the paper builds:
  // epsilon = 2 px (its initialiser's sqrt(3.84) at sigma = 1) and Huber delta = sqrt(5.991) px.
  static Options paper();

  // True when every field is in range; otherwise false with the offending field in *why.
  bool validate(std::string* why) const;
};

struct StageCounts {
  int matches = 0;             // input size N
  int epipolar_inliers = 0;    // stage 2, Sampson < epsilon under the RANSAC F
  int in_front = 0;            // stage 3, epipolar inliers in front of both cameras
  int motion_vector_kept = 0;  // stage 5, first pass
  int refined_points = 0;      // stage 6, matches in the refinement problem
  int final_epipolar = 0;      // final pass, Sampson < epsilon under the refined F
  int kept = 0;                // final pass, kept (the undetermined ones that are kept included)
  int rejected_epipolar = 0;   // final verdict counts (no geometry: all N undetermined)
  int rejected_motion_vector = 0;
  int undetermined = 0;
  int rejected_coherent = 0;  // Verdict::kCoherentMotion (not in the two counts above)
  int rejected_depth = 0;     // Verdict::kDepthOutlier (not in the counts above)
  int rejected_backward = 0;  // motion vectors pointing backwards, among the motion-vector test's
                              // rejections (before any of them is relabelled kCoherentMotion)
};

// A second geometry among the matches a selection rejected (Options::rival_share).
struct RivalGeometry {
  int support = 0;                                  // matches within epsilon of F
  Eigen::Matrix3d F = Eigen::Matrix3d::Zero();      // K^-T [t]x R K^-1, unit Frobenius norm
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();  // b_from_a
  Eigen::Vector3d t = Eigen::Vector3d::Zero();      // unit
  Mask inlier_mask;  // size N: the rival's group, all outside the returned geometry's gate
};

struct Selection {
  Status status = Status::kEstimationFailed;
  Mask inlier_mask;                   // size N, 1 = keep
  std::vector<Verdict> verdicts;      // size N
  std::vector<double> sampson_px;     // size N, Sampson distance to the final F, pixels
  std::vector<double> abs_cos_alpha;  // size N, NaN where not tested or undetermined
  // size N: for Verdict::kCoherentMotion, the group's offset: the mean Sampson distance of the
  // agreeing neighbours, pixels, signed by their side of the epipolar line (x_b^T F x_a, so the
  // sign follows F's); NaN elsewhere.
  std::vector<double> group_offset_px;

  Eigen::Matrix3d F = Eigen::Matrix3d::Zero();        // final, x_b^T F x_a = 0, unit Frobenius norm
  Eigen::Matrix3d E = Eigen::Matrix3d::Zero();        // final, [t]x R
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();    // b_from_a rotation, after refinement
  Eigen::Vector3d t = Eigen::Vector3d::Zero();        // b_from_a unit translation
  Eigen::Vector3d epipole = Eigen::Vector3d::Zero();  // K t (kUncalibrated: F^T e = 0), in B
  std::vector<double> lambda_i;  // size N, per-match |cos| threshold; NaN where untested
  double lambda = 0.0;  // the motion-vector threshold applied (noise-calibrated: median lambda_i)
  double epsilon_px = 0.0;  // the epsilon gate applied (Options::adaptive_epsilon may widen it)
  // kEstimated: the focal length came from the matches; kUncalibrated: K did not fit them.
  Calibration calibration = Calibration::kGiven;
  // The K of the geometry: the given one, or with the estimated focal length (kEstimated).
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  FocalEstimate focal;  // Options::focal's estimate, when one was made
  // Keypoint noise sigma estimated from the final Sampson distances; with noise scales, the
  // sigma of a keypoint of scale 1 (match i's is sigma_px * s_i).
  double sigma_px = 0.0;
  int refine_rounds = 0;  // refine / re-score rounds whose result counts (see Options)

  // With Options::rival_share > 0, set when another geometry explains at least rival_share times
  // as many of the matches outside the epipolar gate as the gate keeps: the pair is ambiguous,
  // and the returned geometry is the group with more support.
  std::optional<RivalGeometry> rival;

  RansacStats ransac;
  RefineResult refine;
  StageCounts counts;
  double time_ms = 0;  // wall time of the call
};

// The full pipeline on matched pixel coordinates. Throws InvalidInput when the lists differ in
// size, a coordinate is not finite, K is not an intrinsic matrix, or the options are invalid.
// Too few matches, degenerate points and no motion are returned as a status. Calls on different
// threads share nothing; each thread keeps the working storage of a call for its next one
// (benchmarks/README.md, "Memory from call to call").
Selection select(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& K,
                 const Options& options = {});

// Optional side information: per match (each vector is empty or holds one value per match), and
// about the pair.
struct MatchPriors {
  // Descriptor distances, e.g. MatchResult::distances (smaller = more reliable): RANSAC samples
  // the best-ranked matches first (PROSAC). Finite values.
  std::vector<double> distances;
  // Keypoint noise relative to a keypoint of the finest pyramid level, e.g. orb_noise_scales()
  // (matching.h): a keypoint detected at a level downscaled by f^o is localised f^o times less
  // precisely. Used when Options::use_noise_scales is set. Finite values > 0.
  std::vector<double> noise_scales;
  // A pose expected to be near the pair's b_from_a, e.g. the previous video pair's (a warm
  // start): the calibrated RANSAC scores it before drawing any sample, adopts it only when it
  // explains more than chance, and keeps it only while no sampled model explains the matches
  // better, so a wrong prior costs one scoring pass. R a rotation, t finite and non-zero. The
  // uncalibrated F of a K that does not fit the matches does not start from it.
  std::optional<Pose> pose;
};

// The same with side information per match. Throws InvalidInput when a vector of `priors` is
// neither empty nor valid for every match.
Selection select(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& K,
                 const Options& options, const MatchPriors& priors);

// The same, written into *selection, whose per-match storage is reused: in a loop over large
// pairs, one Selection passed to every call saves the pages that a fresh one has to fault in
// (9 % of the call at 1,000,000 matches; benchmarks/README.md). Every field of *selection is
// overwritten. Input that breaks the contract, or a null selection, throws InvalidInput before
// *selection is touched.
void select(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& K,
            const Options& options, const MatchPriors& priors, Selection* selection);

// Two cameras: image A seen through K_a and image B through K_b (a zoomed frame, two scopes, a
// stereo pair with unequal calibration). B's points are first mapped into a camera with K_a's
// intrinsics, x -> K_a K_b^-1 x, which keeps every ray, so that the pair is one of a single
// camera. R, t and E are those of the two cameras, and F (x_b^T F x_a = 0), the epipole and a
// rival's F are returned in B's own pixels. Distances, thresholds and the noise (sampson_px,
// epsilon_px, sigma_px, group_offset_px, the options' pixels) are in A's pixels on both sides.
// With K_b == K_a the result is the one-camera call's. With two different cameras no focal
// length is estimated: FocalMode::kAuto keeps K_a and K_b (Selection::K is K_a), and
// FocalMode::kEstimate throws InvalidInput, since one focal length cannot stand for two cameras.
// Throws as the one-camera call, and names K_a or K_b when it is not an intrinsic matrix.
Selection select(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& K_a,
                 const Eigen::Matrix3d& K_b, const Options& options = {},
                 const MatchPriors& priors = {});
void select(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& K_a,
            const Eigen::Matrix3d& K_b, const Options& options, const MatchPriors& priors,
            Selection* selection);

// (An overload for OpenCV point types is in matching.h.)

// Matches of one pair known to be rigid, for calibrate_lambda().
struct RigidPair {
  Points2 x_a, x_b;
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
};

// The paper's lambda rule (Sec. 3), calibrated once: the mean |cos alpha| over the determined
// epipolar inliers of rigid pairs, after stages 2 to 5 with `options`. Use the result with
// LambdaPolicy::kCalibrated. Returns NaN when no pair gave a geometry. Throws InvalidInput on a
// contract violation in any pair.
double calibrate_lambda(const std::vector<RigidPair>& rigid_pairs, const Options& options = {});

}  // namespace mvfilter

#endif  // MVFILTER_SELECT_H_
