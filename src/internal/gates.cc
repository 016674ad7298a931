#include "internal/gates.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <vector>

#include "internal/estimators.h"
#include "internal/scratch.h"
#include "internal/statistics.h"

namespace mvfilter {
namespace internal {
namespace {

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
  // Plain scalars: the loop runs on every gate point, and 3-vector temporaries go through memory.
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
  ScratchVector<double> d;
  d.reserve(x_a.size() / stride + 1);
  for (std::size_t i = 0; i < x_a.size(); i += stride) d.push_back((x_b[i] - x_a[i]).norm());
  return median_in_place(&d, 0.0);
}

}  // namespace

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

double chance_support(const Points2& x_b, const Options& options) {
  if (x_b.empty()) return 0.0;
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
  // The minimal sample, the binomial bound on the others, and the sample size again.
  return s + others * p + options.degeneracy.significance_sigmas * std::sqrt(others * p * (1 - p)) +
         s;
}

}  // namespace internal
}  // namespace mvfilter
