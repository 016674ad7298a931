// The RANSAC adapters (the estimator concept of internal/ransac_impl.h) of the library's models:
// the fundamental matrix from eight points, the essential matrix from five or seven points, and
// the homography from four points. Errors are in pixels for every model: Sampson distances for
// the epipolar models, transfer errors |x_b - H x_a| for the homography.
#ifndef MVFILTER_INTERNAL_ESTIMATORS_H_
#define MVFILTER_INTERNAL_ESTIMATORS_H_

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <vector>

#include "internal/sampson.h"
#include "mvfilter/solvers.h"
#include "mvfilter/types.h"

namespace mvfilter {
namespace internal {

// Similarity T with T [x; 1] centred on the points' centroid at mean distance sqrt(2) (Hartley
// normalisation). Returns false when the points have no spread.
bool hartley_normalization(const Points2& points, Eigen::Matrix3d* T);
// Hartley-normalises both images' points: *T_a, *T_b and the normalised copies *n_a, *n_b.
// Returns false when either image's points have no spread.
bool normalize_pairs(const Points2& x_a, const Points2& x_b, Eigen::Matrix3d* T_a,
                     Eigen::Matrix3d* T_b, Points2* n_a, Points2* n_b);

// Eight-point samples in Hartley-normalised coordinates, normalised once for all data; minimal
// models are denormalised, and refits are Sampson-weighted least squares (eight_point()). Defined
// with its solver in src/solvers/eight_point.cc.
class FundamentalEstimator {
 public:
  using Model = Eigen::Matrix3d;
  static constexpr int kSampleSize = 8;
  static constexpr int kMaxModels = 1;
  static constexpr double kSolveCost = 300.0;  // SPRT: about 2 us against 7 ns per Sampson error

  FundamentalEstimator(const Points2& x_a, const Points2& x_b);  // the lists must outlive it
  bool valid() const { return valid_; }  // false when either image's points have no spread
  int num_data() const { return static_cast<int>(x_a_.size()); }
  void solve_minimal(const int* sample, std::vector<Model>* models) const;
  double squared_error(const Model& F, int i) const { return sampson_squared(F, x_a_[i], x_b_[i]); }
  EIGEN_ALWAYS_INLINE void squared_errors(const Model& F, int i, int j, double* r2) const {
    sampson_squared(F, MatchLanes(x_a_[i], x_b_[i], x_a_[j], x_b_[j]), r2);
  }
  bool refit(const std::vector<int>& inliers, Model* F) const;

 private:
  const Points2& x_a_;
  const Points2& x_b_;
  Points2 n_a_, n_b_;  // Hartley-normalised copies
  Eigen::Matrix3d T_a_, T_b_;
  bool valid_ = false;
  mutable std::vector<double> weights_;  // refit weights, reserved for all data once
};

// What the calibrated adapters share: the data and K, the sampled rays K^-1 [x; 1], the
// oriented epipolar constraint, and the refit. Models are fundamental matrices in pixels,
// F = K^-T E K^-1 with unit norm, so that errors are Sampson distances in pixels as for the
// eight-point adapter; E = K^T F K recovers the essential matrix. Refits are Levenberg-Marquardt
// on the essential manifold (5 parameters) over the inliers' Sampson distances, so a refit model
// is an essential matrix whatever the minimal solver gave.
class CalibratedData {
 public:
  CalibratedData(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& K);
  int num_data() const { return static_cast<int>(x_a_.size()); }
  double squared_error(const Eigen::Matrix3d& F, int i) const {
    return sampson_squared(F, x_a_[i], x_b_[i]);
  }
  EIGEN_ALWAYS_INLINE void squared_errors(const Eigen::Matrix3d& F, int i, int j,
                                          double* r2) const {
    sampson_squared(F, MatchLanes(x_a_[i], x_b_[i], x_a_[j], x_b_[j]), r2);
  }
  bool refit(const std::vector<int>& inliers, Eigen::Matrix3d* F) const;
  // The rays K^-1 [x; 1] of `count` sampled matches into a[0 .. count), b[0 .. count).
  void rays(const int* sample, int count, Eigen::Vector3d* a, Eigen::Vector3d* b) const;
  // Converts models[first ..] from essential matrices to fundamental matrices in pixels.
  void to_pixels(std::vector<Eigen::Matrix3d>* models, std::size_t first) const;
  // The oriented epipolar constraint on `count` sampled matches (internal/geometry.h).
  bool oriented(const int* sample, int count, const Eigen::Matrix3d& F) const;

 private:
  const Points2& x_a_;
  const Points2& x_b_;
  Eigen::Matrix3d K_, K_inv_;
};

// A calibrated adapter over a minimal solver on rays. Solver provides kSampleSize, kMaxModels,
// kSolveCost and solve(a, b, solutions), which appends essential (or fundamental) matrices of
// the rays a[0 .. kSampleSize), b[0 .. kSampleSize).
template <typename Solver>
class CalibratedEstimator : public CalibratedData {
 public:
  using Model = Eigen::Matrix3d;
  static constexpr int kSampleSize = Solver::kSampleSize;
  static constexpr int kMaxModels = Solver::kMaxModels;
  static constexpr double kSolveCost = Solver::kSolveCost;

  using CalibratedData::CalibratedData;  // the lists must outlive the estimator
  void solve_minimal(const int* sample, std::vector<Model>* models) const {
    Eigen::Vector3d a[kSampleSize], b[kSampleSize];
    rays(sample, kSampleSize, a, b);
    const std::size_t first = models->size();
    Solver::solve(a, b, models);
    to_pixels(models, first);
  }
  // False when no camera placement puts the sample in front of both cameras.
  bool plausible(const int* sample, const Model& F) const {
    return oriented(sample, kSampleSize, F);
  }
};

// Five-point samples (five_point()): every minimal model is an essential matrix.
struct FivePointSolver {
  static constexpr int kSampleSize = 5;
  static constexpr int kMaxModels = 10;
  static constexpr double kSolveCost = 2000.0;  // SPRT: about 15 us against 7 ns per error
  static void solve(const Eigen::Vector3d* a, const Eigen::Vector3d* b,
                    std::vector<Eigen::Matrix3d>* solutions) {
    five_point(a, b, solutions);
  }
};

// Seven-point samples (seven_point() on the rays): minimal models are fundamental matrices with
// 7 degrees of freedom; refits (LO) make them essential. A sample needs two more inliers than a
// five-point one (about 2x the samples at 30 % outliers), but a cubic instead of a 10x10
// eigenproblem makes each far cheaper.
struct SevenPointSolver {
  static constexpr int kSampleSize = 7;
  static constexpr int kMaxModels = 3;
  static constexpr double kSolveCost = 150.0;  // SPRT: in Sampson distances, measured
  static void solve(const Eigen::Vector3d* a, const Eigen::Vector3d* b,
                    std::vector<Eigen::Matrix3d>* solutions) {
    seven_point(a, b, solutions);
  }
};

using EssentialEstimator = CalibratedEstimator<FivePointSolver>;
using SevenPointEssentialEstimator = CalibratedEstimator<SevenPointSolver>;

// Squared transfer error |x_b - H x_a|^2, pixels^2; +inf when H sends x_a to infinity.
inline double transfer_error_squared(const Eigen::Matrix3d& H, const Point2& x_a,
                                     const Point2& x_b) {
  const Eigen::Vector3d p = H * x_a.homogeneous();
  if (!(std::abs(p.z()) > 0.0)) return std::numeric_limits<double>::infinity();
  return (x_b - p.head<2>() / p.z()).squaredNorm();
}

// Four-point samples by the normalised DLT (HZ Alg. 4.2), refits by least squares on all
// inliers; errors are one-sided transfer errors. Defined in src/homography.cc.
class HomographyEstimator {
 public:
  using Model = Eigen::Matrix3d;
  static constexpr int kSampleSize = 4;
  static constexpr int kMaxModels = 1;
  static constexpr double kSolveCost = 100.0;  // SPRT: about 1 us against 10 ns per error

  HomographyEstimator(const Points2& x_a, const Points2& x_b);  // the lists must outlive it
  bool valid() const { return valid_; }
  int num_data() const { return static_cast<int>(x_a_.size()); }
  void solve_minimal(const int* sample, std::vector<Model>* models) const;
  double squared_error(const Model& H, int i) const {
    return transfer_error_squared(H, x_a_[i], x_b_[i]);
  }
  bool refit(const std::vector<int>& inliers, Model* H) const;

 private:
  const Points2& x_a_;
  const Points2& x_b_;
  Points2 n_a_, n_b_;
  Eigen::Matrix3d T_a_, T_b_;
  bool valid_ = false;
};

}  // namespace internal
}  // namespace mvfilter

#endif  // MVFILTER_INTERNAL_ESTIMATORS_H_
