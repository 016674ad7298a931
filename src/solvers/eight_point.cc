// The normalised eight-point algorithm (HZ Alg. 11.1) with Sampson reweighting (HZ Sec. 11.4.3),
// and its RANSAC adapter, which shares the normalised design matrix with it.
#include <Eigen/Dense>
#include <cmath>
#include <vector>

#include "internal/checks.h"
#include "internal/estimators.h"
#include "internal/geometry.h"
#include "internal/null_space.h"
#include "internal/sampson.h"
#include "mvfilter/solvers.h"

namespace mvfilter {
namespace {

// Row of the eight-point design matrix for one normalised correspondence:
// x_b^T F x_a = 0 is a . vec(F) = 0 with vec row-major.
inline Eigen::Matrix<double, 1, 9> design_row(const Point2& a, const Point2& b) {
  Eigen::Matrix<double, 1, 9> row;
  row << b.x() * a.x(), b.x() * a.y(), b.x(), b.y() * a.x(), b.y() * a.y(), b.y(), a.x(), a.y(),
      1.0;
  return row;
}

inline Eigen::Matrix3d from_row_major(const Eigen::Matrix<double, 9, 1>& f) {
  Eigen::Matrix3d F;
  F << f(0), f(1), f(2), f(3), f(4), f(5), f(6), f(7), f(8);
  return F;
}

// Zeroes the smallest singular value (HZ Sec. 11.1.1).
inline Eigen::Matrix3d enforce_rank2(const Eigen::Matrix3d& F) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(F, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Vector3d s = svd.singularValues();
  s(2) = 0.0;
  return svd.matrixU() * s.asDiagonal() * svd.matrixV().transpose();
}

// Denormalise and scale to unit Frobenius norm with a deterministic sign.
inline Eigen::Matrix3d denormalize(const Eigen::Matrix3d& F_n, const Eigen::Matrix3d& T_a,
                                   const Eigen::Matrix3d& T_b) {
  Eigen::Matrix3d F = T_b.transpose() * F_n * T_a;
  const double norm = F.norm();
  if (norm > 0.0) F /= norm;
  return F;
}

// Weighted least squares over the normalised correspondences selected by `index`: minimises
// sum_k w_k (n_b^T F_n n_a)^2 subject to |F_n| = 1, then enforces rank 2.
bool solve_normal_equations(const Points2& n_a, const Points2& n_b, const std::vector<int>& index,
                            const std::vector<double>* weights, Eigen::Matrix3d* F_n) {
  Eigen::Matrix<double, 9, 9> AtA = Eigen::Matrix<double, 9, 9>::Zero();
  for (std::size_t k = 0; k < index.size(); ++k) {
    const std::size_t i = static_cast<std::size_t>(index[k]);
    const Eigen::Matrix<double, 1, 9> row = design_row(n_a[i], n_b[i]);
    const double w = weights ? (*weights)[k] : 1.0;
    AtA.noalias() += w * row.transpose() * row;
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 9, 9>> eig(AtA);
  if (eig.info() != Eigen::Success) return false;
  // A one-dimensional null space is needed; a second near-zero eigenvalue means degenerate data.
  const auto& ev = eig.eigenvalues();
  if (!(ev(1) > 1e-12 * ev(8))) return false;
  *F_n = enforce_rank2(from_row_major(eig.eigenvectors().col(0)));
  return true;
}

// The null vector of the 8x9 design matrix of the sampled normalised correspondences: the last
// column of Q in A^T = QR (internal/null_space.h). False when it is not finite.
bool null_vector_8x9(const Points2& n_a, const Points2& n_b, const int* sample, double f[9]) {
  double A[8][9];  // A[k] = column k of A^T: the design row of sample k
  for (int k = 0; k < 8; ++k) {
    Eigen::Map<Eigen::Matrix<double, 1, 9>> row(A[k]);
    row = design_row(n_a[sample[k]], n_b[sample[k]]);
  }
  double Q[1][9];
  internal::design_null_space<8>(A, Q);
  for (int i = 0; i < 9; ++i) {
    f[i] = Q[0][i];
    if (!std::isfinite(f[i])) return false;
  }
  return true;
}

}  // namespace

bool internal::hartley_normalization(const Points2& points, Eigen::Matrix3d* T) {
  if (points.empty()) return false;
  const Eigen::Vector2d centroid = internal::centroid(points);
  double mean_dist = 0.0;
  for (const Point2& p : points) mean_dist += (p - centroid).norm();
  mean_dist /= static_cast<double>(points.size());
  // Spread below 1e-9 of the coordinates' magnitude is numerically no spread.
  if (!(mean_dist > 1e-9 * (1.0 + centroid.norm()))) return false;
  const double s = std::sqrt(2.0) / mean_dist;
  *T << s, 0, -s * centroid.x(), 0, s, -s * centroid.y(), 0, 0, 1;
  return true;
}

bool internal::normalize_pairs(const Points2& x_a, const Points2& x_b, Eigen::Matrix3d* T_a,
                               Eigen::Matrix3d* T_b, Points2* n_a, Points2* n_b) {
  if (!hartley_normalization(x_a, T_a) || !hartley_normalization(x_b, T_b)) return false;
  n_a->resize(x_a.size());
  n_b->resize(x_b.size());
  for (std::size_t i = 0; i < x_a.size(); ++i) {
    (*n_a)[i] = (*T_a * x_a[i].homogeneous()).head<2>();
    (*n_b)[i] = (*T_b * x_b[i].homogeneous()).head<2>();
  }
  return true;
}

bool eight_point(const Points2& x_a, const Points2& x_b, Eigen::Matrix3d* F) {
  internal::check_matches(x_a, x_b);
  if (x_a.size() < 8) return false;
  internal::FundamentalEstimator est(x_a, x_b);
  if (!est.valid()) return false;
  std::vector<int> all(x_a.size());
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
  *F = Eigen::Matrix3d::Zero();  // no previous model: the first round is unweighted
  return est.refit(all, F);
}

internal::FundamentalEstimator::FundamentalEstimator(const Points2& x_a, const Points2& x_b)
    : x_a_(x_a), x_b_(x_b) {
  valid_ = normalize_pairs(x_a, x_b, &T_a_, &T_b_, &n_a_, &n_b_);
  weights_.reserve(x_a.size());
}

void internal::FundamentalEstimator::solve_minimal(const int* sample,
                                                   std::vector<Model>* models) const {
  double f[9];
  if (!null_vector_8x9(n_a_, n_b_, sample, f)) return;
  Eigen::Matrix3d F_n;
  F_n << f[0], f[1], f[2], f[3], f[4], f[5], f[6], f[7], f[8];
  // The nearest rank-2 matrix (HZ Sec. 11.1.1) is F_n (I - v v^T), v the right singular vector
  // of the smallest singular value: the eigenvector of F_n^T F_n of its smallest eigenvalue, in
  // closed form for a 3x3 (on normalised points F_n's singular values are of one magnitude).
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
  eig.computeDirect(F_n.transpose() * F_n);
  const Eigen::Vector3d v = eig.eigenvectors().col(0);
  if (!v.allFinite()) return;
  models->push_back(denormalize(F_n - (F_n * v) * v.transpose(), T_a_, T_b_));
}

bool internal::FundamentalEstimator::refit(const std::vector<int>& inliers, Model* F) const {
  if (!valid_ || inliers.size() < static_cast<std::size_t>(kSampleSize)) return false;
  // Sampson-weighted least squares: weighting each algebraic residual by the inverse squared
  // gradient under the previous F turns the algebraic cost into the Sampson cost (iteratively
  // reweighted, as in HZ Sec. 11.4.3). The first round starts from *F when it is usable.
  constexpr int kReweightRounds = 3;
  std::vector<double>& weights = weights_;  // capacity num_data(): no allocation per refit
  weights.assign(inliers.size(), 1.0);
  Eigen::Matrix3d current = *F;
  bool have_current = current.allFinite() && current.norm() > 0.0;
  bool solved = false;
  for (int round = 0; round < kReweightRounds; ++round) {
    if (have_current) {
      for (std::size_t k = 0; k < inliers.size(); ++k) {
        const double g =
            internal::sampson_gradient_squared(current, x_a_[inliers[k]], x_b_[inliers[k]]);
        weights[k] = g > 0.0 ? 1.0 / g : 0.0;
      }
    }
    Eigen::Matrix3d F_n;
    if (!solve_normal_equations(n_a_, n_b_, inliers, have_current ? &weights : nullptr, &F_n))
      break;
    current = denormalize(F_n, T_a_, T_b_);
    have_current = solved = current.allFinite();
    if (!solved) break;
  }
  if (!solved) return false;
  *F = current;
  return true;
}

}  // namespace mvfilter
