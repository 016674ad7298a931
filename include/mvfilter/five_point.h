// Stage 2, calibrated variant: the essential matrix from five correspondences (Nister 2004, in
// the action-matrix form of Stewenius et al. 2006), and its RANSAC adapter.
//
// With n = K^-1 [x; 1], each correspondence gives n_b^T E n_a = 0, so E lies in the 4-dimensional
// null space of the 5x9 design matrix: E = x E1 + y E2 + z E3 + E4. The cubic constraints
// det(E) = 0 and 2 E E^T E - tr(E E^T) E = 0 are ten equations in the 20 monomials of degree <= 3
// in (x, y, z). Eliminating the ten cubic monomials leaves each of them a combination of the ten
// monomials of degree <= 2, which gives the 10x10 matrix of multiplication by x; its real
// eigenvectors are the (up to ten) solutions.
#ifndef MVFILTER_FIVE_POINT_H_
#define MVFILTER_FIVE_POINT_H_

#include <Eigen/Core>
#include <vector>

#include "mvfilter/sampson.h"
#include "mvfilter/types.h"

namespace mvfilter {

// Essential matrices (unit Frobenius norm) consistent with five normalised correspondences
// (n = K^-1 [x; 1]). Appends up to 10 solutions to *solutions.
void five_point(const Eigen::Vector3d n_a[5], const Eigen::Vector3d n_b[5],
                std::vector<Eigen::Matrix3d>* solutions);

// five_point() on two problems at once, their eigenvalue iterations interleaved (each waits on its
// own square roots and divisions, which the other fills): the solutions are exactly
// five_point()'s for each, at less time than two calls.
void five_point_pair(const Eigen::Vector3d n_a_1[5], const Eigen::Vector3d n_b_1[5],
                     const Eigen::Vector3d n_a_2[5], const Eigen::Vector3d n_b_2[5],
                     std::vector<Eigen::Matrix3d>* solutions_1,
                     std::vector<Eigen::Matrix3d>* solutions_2);

// What the calibrated RANSAC adapters share (see ransac.h for the concept): the data, K, the
// sampled rays K^-1 [x; 1], Sampson errors in pixels and the refit. Models are fundamental matrices
// in pixels, F = K^-T E K^-1 with unit norm, so that errors are Sampson distances in pixels as for
// the eight-point estimator; E = K^T F K recovers the essential matrix. Refits are
// Levenberg-Marquardt on the essential manifold (5 parameters) over the inliers' Sampson distances,
// so a refit model is an essential matrix whatever the minimal solver gave.
class CalibratedEstimatorBase {
 public:
  using Model = Eigen::Matrix3d;

  // The point lists must outlive the estimator.
  CalibratedEstimatorBase(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& K);

  int num_data() const { return static_cast<int>(x_a_.size()); }
  double squared_error(const Model& F, int i) const {  // inline: the scoring loops' hot path
    return internal::sampson_squared(F, x_a_[i], x_b_[i]);
  }
  EIGEN_ALWAYS_INLINE void squared_errors(const Model& F, int i, int j, double* r2) const {
    internal::sampson_squared(F, internal::MatchLanes(x_a_[i], x_b_[i], x_a_[j], x_b_[j]), r2);
  }
  bool refit(const std::vector<int>& inliers, Model* F) const;

 protected:
  // The oriented epipolar constraint on `count` sampled matches (internal/geometry.h).
  bool oriented(const int* sample, int count, const Model& F) const;
  // The rays K^-1 [x; 1] of `count` sampled matches into a[0 .. count), b[0 .. count).
  void rays(const int* sample, int count, Eigen::Vector3d* a, Eigen::Vector3d* b) const;
  using RaySolver = void (*)(const Eigen::Vector3d* n_a, const Eigen::Vector3d* n_b,
                             std::vector<Eigen::Matrix3d>* solutions);
  // The minimal models of `count` (<= 7) sampled matches: `solver` on their rays, then in pixels.
  void solve_on_rays(const int* sample, int count, RaySolver solver,
                     std::vector<Model>* models) const;
  using PairRaySolver = void (*)(const Eigen::Vector3d* n_a_1, const Eigen::Vector3d* n_b_1,
                                 const Eigen::Vector3d* n_a_2, const Eigen::Vector3d* n_b_2,
                                 std::vector<Eigen::Matrix3d>* solutions_1,
                                 std::vector<Eigen::Matrix3d>* solutions_2);
  // The same for two samples at once.
  void solve_pair_on_rays(const int* sample_1, const int* sample_2, int count, PairRaySolver solver,
                          std::vector<Model>* models_1, std::vector<Model>* models_2) const;
  Eigen::Matrix3d to_pixels(const Eigen::Matrix3d& E) const;
  const Points2& x_a_;
  const Points2& x_b_;
  Eigen::Matrix3d K_, K_inv_;
  mutable std::vector<Eigen::Matrix3d> scratch_;    // minimal solutions, reused across samples
  mutable std::vector<Eigen::Matrix3d> scratch_2_;  // the second sample's, for pairs
};

// Five-point samples (five_point()): every minimal model is an essential matrix.
class EssentialEstimator : public CalibratedEstimatorBase {
 public:
  static constexpr int kSampleSize = 5;
  static constexpr int kMaxModels = 10;
  static constexpr double kSolveCost =
      2000.0;  // SPRT: about 15 us against about 7 ns per Sampson distance

  EssentialEstimator(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& K);
  void solve_minimal(const int* sample, std::vector<Model>* models) const;
  // Two samples at once (five_point_pair), each sample's models exactly solve_minimal's.
  void solve_minimal_pair(const int* sample_1, const int* sample_2, std::vector<Model>* models_1,
                          std::vector<Model>* models_2) const;
  // False when no camera placement puts the sample in front of both cameras (ransac.h).
  bool plausible(const int* sample, const Model& F) const {
    return oriented(sample, kSampleSize, F);
  }
};

// Seven-point samples (seven_point() on the rays): minimal models are fundamental matrices with
// 7 degrees of freedom; refits (LO) make them essential. A sample needs two more inliers than a
// five-point one (about 2x the samples at 30 % outliers), but a cubic instead of a 10x10
// eigenproblem makes each far cheaper.
class SevenPointEssentialEstimator : public CalibratedEstimatorBase {
 public:
  static constexpr int kSampleSize = 7;
  static constexpr int kMaxModels = 3;
  static constexpr double kSolveCost = 150.0;  // SPRT: in Sampson distances, measured

  SevenPointEssentialEstimator(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& K);
  void solve_minimal(const int* sample, std::vector<Model>* models) const;
  // False when no camera placement puts the sample in front of both cameras (ransac.h).
  bool plausible(const int* sample, const Model& F) const {
    return oriented(sample, kSampleSize, F);
  }
};

}  // namespace mvfilter

#endif  // MVFILTER_FIVE_POINT_H_
