// Stage 2: the fundamental matrix by RANSAC over the normalised eight-point algorithm, and the
// epipolar inlier set of paper Eq. 1, {(x_a, x_b) : d_sampson(x_a, x_b; F) < epsilon}.
//
// Eight-point: Hartley normalisation (centroid to the origin, mean distance sqrt(2)), the null
// vector of the 8x9 (or N x 9) design matrix, then rank 2 by zeroing the smallest singular value
// (Hartley & Zisserman Alg. 11.1). Refits on many points are Sampson-weighted.
//
// Sampson distance, in pixels (HZ Eq. 11.9):
//   d^2 = (x_b^T F x_a)^2 / ((F x_a)_1^2 + (F x_a)_2^2 + (F^T x_b)_1^2 + (F^T x_b)_2^2).
#ifndef MVFILTER_FUNDAMENTAL_H_
#define MVFILTER_FUNDAMENTAL_H_

#include <Eigen/Core>
#include <cmath>
#include <string>
#include <vector>

#include "mvfilter/ransac.h"
#include "mvfilter/sampson.h"
#include "mvfilter/types.h"

namespace mvfilter {

// Least-squares normalised eight-point F from n >= 8 correspondences (all of them are used),
// then two rounds of Sampson reweighting (HZ Sec. 11.4.3) so that the fit minimises Sampson
// distances rather than algebraic residuals.
// Returns false when the points are degenerate (no spread, or a rank-deficient design matrix).
bool eight_point(const Points2& x_a, const Points2& x_b, Eigen::Matrix3d* F);

// Rank-2 matrices F with b_k^T F a_k = 0 for seven correspondences in homogeneous coordinates
// (HZ Sec. 11.1.2): the two-dimensional null space F1, F2 of the 7x9 design matrix, and the real
// roots of the cubic det(F2 + alpha (F1 - F2)) = 0. Appends one to three solutions of unit
// Frobenius norm to *solutions. Use normalised coordinates (Hartley, or K^-1 x): pixel
// coordinates make the design matrix ill-conditioned.
void seven_point(const Eigen::Vector3d a[7], const Eigen::Vector3d b[7],
                 std::vector<Eigen::Matrix3d>* solutions);

// Sampson distance in pixels (not squared) of one correspondence to F. Inline, for the per-match
// loops that call it.
inline double sampson_distance(const Eigen::Matrix3d& F, const Point2& x_a, const Point2& x_b) {
  return std::sqrt(internal::sampson_squared(F, x_a, x_b));
}

// Similarity T with T [x; 1] centred on the points' centroid at mean distance sqrt(2).
// Returns false when the points have no spread.
bool hartley_normalization(const Points2& points, Eigen::Matrix3d* T);

// Hartley-normalises both images' points: *T_a, *T_b and the normalised copies *n_a, *n_b.
// Returns false when either image's points have no spread.
bool normalize_pairs(const Points2& x_a, const Points2& x_b, Eigen::Matrix3d* T_a,
                     Eigen::Matrix3d* T_b, Points2* n_a, Points2* n_b);

// The RANSAC adapter for the eight-point solver (see ransac.h for the concept). It normalises all
// points once; minimal models are denormalised so that errors are Sampson distances in pixels.
class FundamentalEstimator {
 public:
  using Model = Eigen::Matrix3d;
  static constexpr int kSampleSize = 8;
  static constexpr int kMaxModels = 1;
  static constexpr double kSolveCost =
      300.0;  // SPRT: about 2 us against about 7 ns per Sampson distance

  // The point lists must outlive the estimator.
  FundamentalEstimator(const Points2& x_a, const Points2& x_b);
  bool valid() const { return valid_; }  // false when either image's points have no spread

  int num_data() const { return static_cast<int>(x_a_.size()); }
  void solve_minimal(const int* sample, std::vector<Model>* models) const;
  double squared_error(const Model& F, int i) const {  // inline: the scoring loops' hot path
    return internal::sampson_squared(F, x_a_[i], x_b_[i]);
  }
  EIGEN_ALWAYS_INLINE void squared_errors(const Model& F, int i, int j, double* r2) const {
    internal::sampson_squared(F, internal::MatchLanes(x_a_[i], x_b_[i], x_a_[j], x_b_[j]), r2);
  }
  bool refit(const std::vector<int>& inliers, Model* F) const;

 private:
  const Points2& x_a_;
  const Points2& x_b_;
  Points2 n_a_, n_b_;  // Hartley-normalised copies
  Eigen::Matrix3d T_a_, T_b_;
  bool valid_ = false;
  mutable std::vector<double> weights_;  // refit scratch, reserved for all data once
};

enum class MinimalSolver {
  kEightPoint,  // normalised eight-point F (the paper's); needs no K
  kFivePoint,   // five-point E (five_point.h); uses K, 5 degrees of freedom instead of 7
  // Seven-point F samples with essential-manifold refits (five_point.h,
  // SevenPointEssentialEstimator); uses K. More samples than five-point but each costs a cubic
  // instead of a 10x10 eigenproblem.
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

// Stage 2 on its own, with the solver chosen in options (the five-point solver uses K). Throws
// InvalidInput on a contract violation (sizes differ, non-finite coordinates, invalid K or
// options); too few or degenerate points give a status.
EpipolarResult estimate_fundamental(const Points2& x_a, const Points2& x_b,
                                    const Eigen::Matrix3d& K, const EpipolarOptions& options = {});

// With a quality per match (e.g. the descriptor distance; smaller = more reliable, finite, one
// per match): RANSAC draws PROSAC-style from the best-ranked matches first (ransac.h), so that a
// good sample comes early. Throws InvalidInput when the sizes differ or a distance is not finite.
EpipolarResult estimate_fundamental(const Points2& x_a, const Points2& x_b,
                                    const Eigen::Matrix3d& K, const EpipolarOptions& options,
                                    const std::vector<double>& distances);

// Without K: the eight-point solver whatever options.solver says.
EpipolarResult estimate_fundamental(const Points2& x_a, const Points2& x_b,
                                    const EpipolarOptions& options = {});

}  // namespace mvfilter

#endif  // MVFILTER_FUNDAMENTAL_H_
