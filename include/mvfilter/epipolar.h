// Stage 2, the epipolar stage: the fundamental matrix by RANSAC over a minimal solver
// (solvers.h), and the epipolar inlier set of paper Eq. 1,
//   C' = {(x_a, x_b) : d_sampson(x_a, x_b; F) < epsilon}.
//
// Sampson distance, in pixels (HZ Eq. 11.9):
//   d^2 = (x_b^T F x_a)^2 / ((F x_a)_1^2 + (F x_a)_2^2 + (F^T x_b)_1^2 + (F^T x_b)_2^2).
#ifndef MVFILTER_EPIPOLAR_H_
#define MVFILTER_EPIPOLAR_H_

#include <Eigen/Core>
#include <string>
#include <vector>

#include "mvfilter/ransac.h"
#include "mvfilter/types.h"

namespace mvfilter {

enum class MinimalSolver {
  kEightPoint,  // normalised eight-point F (the paper's); needs no K
  kFivePoint,   // five-point E; uses K, 5 degrees of freedom instead of 7
  // Seven-point F samples with essential-manifold refits; uses K. More samples than five-point,
  // but each costs a cubic instead of a 10x10 eigenproblem.
  kSevenPoint,
};

struct EpipolarOptions {
  double epsilon_px = 1.5;  // Sampson-distance threshold epsilon of paper Eq. 1, in pixels
  MinimalSolver solver = MinimalSolver::kFivePoint;  // the minimal solver inside RANSAC
  RansacOptions ransac;                              // iteration control and seed
  // RANSAC samples and scores a seeded uniform subsample of at most this many matches (0 = all);
  // the winning model is scored on all. This bounds RANSAC's time whatever N is; 20000 matches
  // pin a two-view geometry down far below keypoint noise.
  int max_ransac_points = 20000;
  // With distances given, sample PROSAC-style by them; false = uniform sampling regardless.
  bool prosac = true;
  // Without distances, the calibrated solvers (five- and seven-point) sample PROSAC-style by how
  // many of each match's neighbours in image A move with it (src/internal/motion_consistency.h):
  // mismatches move unlike their neighbours. RANSAC may then also stop by PROSAC's rule
  // (RansacOptions::prosac_stop_share); under a ranking by descriptor distance it stops by the
  // global criterion alone, since ORB's distances rank too weakly: on the rendered pairs the rule
  // stopped early enough to miss the best E. The eight-point F keeps uniform samples: its eight
  // points, drawn from the top of such a ranking, often sit in one textured region and fit a
  // poor F there. Needs prosac.
  bool motion_ranking = true;
  // With a give-up set (ransac.give_up_iterations above this) and at least 250 matches, RANSAC
  // gives up after this many samples already when no model beats chance and the matches show no
  // local structure: no more pairs of them lie close together in both images than a random
  // pairing of the same points puts there. Random matches have none; a rigid scene's inliers do,
  // whatever the rotation between the views. The status is then Status::kNoStructure. 0 = the
  // full give-up always.
  int structureless_give_up_iterations = 100;

  bool validate(std::string* why) const;
};

struct EpipolarResult {
  Status status = Status::kEstimationFailed;
  Eigen::Matrix3d F = Eigen::Matrix3d::Zero();  // x_b^T F x_a = 0, |F|_Frobenius = 1
  Mask inlier_mask;                             // 1 = Sampson distance < epsilon
  std::vector<double> sampson_px;               // per match, in pixels
  int num_inliers = 0;                          // over all matches
  int ransac_points = 0;                        // matches RANSAC drew from (all, or the subsample)
  RansacStats ransac;                           // of the RANSAC run (on ransac_points matches)
};

// Stage 2 on its own, with the solver chosen in options (the five- and seven-point solvers use
// K). Throws InvalidInput on a contract violation (sizes differ, non-finite coordinates, invalid
// K or options); too few or degenerate points give a status.
EpipolarResult estimate_epipolar(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& K,
                                 const EpipolarOptions& options = {});

// With a quality per match (e.g. the descriptor distance; smaller = more reliable, finite, one
// per match): RANSAC draws PROSAC-style from the best-ranked matches first, so that a good
// sample comes early. Throws InvalidInput when the sizes differ or a distance is not finite.
EpipolarResult estimate_epipolar(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& K,
                                 const EpipolarOptions& options,
                                 const std::vector<double>& distances);

// Without K: the eight-point solver whatever options.solver says.
EpipolarResult estimate_epipolar(const Points2& x_a, const Points2& x_b,
                                 const EpipolarOptions& options = {});

// Sampson distance in pixels (not squared) of one correspondence to F; +inf where its gradient
// vanishes and the residual does not.
double sampson_distance(const Eigen::Matrix3d& F, const Point2& x_a, const Point2& x_b);

}  // namespace mvfilter

#endif  // MVFILTER_EPIPOLAR_H_
