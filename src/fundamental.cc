#include "mvfilter/fundamental.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <string>

#include "internal/checks.h"
#include "internal/geometry.h"
#include "internal/stages.h"
#include "mvfilter/five_point.h"
#include "mvfilter/sampson.h"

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

// The real roots of c3 a^3 + c2 a^2 + c1 a + c0 (c3 != 0 relative to the others), by the
// trigonometric form for three real roots and Cardano's for one, each polished by Newton steps
// on the original cubic. Returns the number of roots written to roots[].
int real_cubic_roots(double c3, double c2, double c1, double c0, double roots[3]) {
  const double a = c2 / c3, b = c1 / c3, c = c0 / c3;
  const double p = b - a * a / 3.0;
  const double q = 2.0 * a * a * a / 27.0 - a * b / 3.0 + c;
  const double disc = q * q / 4.0 + p * p * p / 27.0;
  int count = 0;
  if (disc > 0.0) {
    // One real root. u^3 takes the sign that avoids cancellation; v = -p / (3 u).
    const double u = std::cbrt(-q / 2.0 - std::copysign(std::sqrt(disc), q));
    roots[count++] = (u != 0.0 ? u - p / (3.0 * u) : 0.0) - a / 3.0;
  } else {
    const double r = std::sqrt(std::max(-p / 3.0, 0.0));
    const double cos_arg = r > 0.0 ? std::clamp(-q / (2.0 * r * r * r), -1.0, 1.0) : 1.0;
    const double phi = std::acos(cos_arg);
    constexpr double kTwoPiThirds = 2.0943951023931957;
    for (int k = 0; k < 3; ++k)
      roots[count++] = 2.0 * r * std::cos(phi / 3.0 - k * kTwoPiThirds) - a / 3.0;
  }
  for (int k = 0; k < count; ++k) {
    double x = roots[k];
    for (int it = 0; it < 2; ++it) {
      const double f = ((x + a) * x + b) * x + c;
      const double df = (3.0 * x + 2.0 * a) * x + b;
      if (!(std::abs(df) > 0.0)) break;
      x -= f / df;
    }
    roots[k] = x;
  }
  return count;
}

// det(A + alpha B) = det A + alpha tr(adj(A) B) + alpha^2 tr(A adj(B)) + alpha^3 det B (3x3).
double trace_adjugate_product(const Eigen::Matrix3d& A, const Eigen::Matrix3d& B) {
  double sum = 0.0;
  for (int i = 0; i < 3; ++i) {
    const int i1 = (i + 1) % 3, i2 = (i + 2) % 3;
    for (int j = 0; j < 3; ++j) {
      const int j1 = (j + 1) % 3, j2 = (j + 2) % 3;
      // Cofactor C_ij of A times B_ij (tr(adj(A) B) = sum_ij C_ij(A) B_ij).
      sum += (A(i1, j1) * A(i2, j2) - A(i1, j2) * A(i2, j1)) * B(i, j);
    }
  }
  return sum;
}

}  // namespace

void seven_point(const Eigen::Vector3d a[7], const Eigen::Vector3d b[7],
                 std::vector<Eigen::Matrix3d>* solutions) {
  // The null space of the 7x9 design matrix: the last two columns of Q in A^T = QR.
  Eigen::Matrix<double, 9, 7> At;
  for (int k = 0; k < 7; ++k)
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) At(3 * r + c, k) = b[k](r) * a[k](c);
  const Eigen::HouseholderQR<Eigen::Matrix<double, 9, 7>> qr(At);
  Eigen::Matrix<double, 9, 2> null_space = Eigen::Matrix<double, 9, 2>::Zero();
  null_space(7, 0) = null_space(8, 1) = 1.0;
  null_space.applyOnTheLeft(qr.householderQ());
  if (!null_space.allFinite()) return;
  Eigen::Matrix3d F1, F2;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) {
      F1(r, c) = null_space(3 * r + c, 0);
      F2(r, c) = null_space(3 * r + c, 1);
    }
  const Eigen::Matrix3d D = F1 - F2;
  const double c0 = F2.determinant(), c3 = D.determinant();
  const double c1 = trace_adjugate_product(F2, D), c2 = trace_adjugate_product(D, F2);
  const double scale = std::max({std::abs(c0), std::abs(c1), std::abs(c2), std::abs(c3)});
  if (!(scale > 0.0)) return;
  double roots[3];
  int count = 0;
  if (std::abs(c3) > 1e-12 * scale) {
    count = real_cubic_roots(c3, c2, c1, c0, roots);
  } else {
    // The cubic degenerates: det D = 0 makes D itself a solution (the root at infinity), and the
    // rest is a quadratic.
    solutions->push_back(D.normalized());
    if (std::abs(c2) > 1e-12 * scale) {
      const double disc = c1 * c1 - 4.0 * c2 * c0;
      if (disc >= 0.0) {
        const double h = -0.5 * (c1 + std::copysign(std::sqrt(disc), c1));
        roots[count++] = h / c2;
        if (h != 0.0) roots[count++] = c0 / h;
      }
    } else if (std::abs(c1) > 0.0) {
      roots[count++] = -c0 / c1;
    }
  }
  for (int k = 0; k < count; ++k) {
    const double alpha = roots[k];
    if (!std::isfinite(alpha)) continue;
    // F2 + alpha D, scaled by 1 / alpha when alpha is large so that F2 does not drown.
    const Eigen::Matrix3d F =
        std::abs(alpha) > 1.0 ? Eigen::Matrix3d(F2 / alpha + D) : Eigen::Matrix3d(F2 + alpha * D);
    const double norm = F.norm();
    if (norm > 0.0) solutions->push_back(F / norm);
  }
}

bool hartley_normalization(const Points2& points, Eigen::Matrix3d* T) {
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

bool normalize_pairs(const Points2& x_a, const Points2& x_b, Eigen::Matrix3d* T_a,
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
  FundamentalEstimator est(x_a, x_b);
  if (!est.valid()) return false;
  std::vector<int> all(x_a.size());
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
  *F = Eigen::Matrix3d::Zero();  // no previous model: the first round is unweighted
  return est.refit(all, F);
}

FundamentalEstimator::FundamentalEstimator(const Points2& x_a, const Points2& x_b)
    : x_a_(x_a), x_b_(x_b) {
  valid_ = normalize_pairs(x_a, x_b, &T_a_, &T_b_, &n_a_, &n_b_);
  weights_.reserve(x_a.size());
}

void FundamentalEstimator::solve_minimal(const int* sample, std::vector<Model>* models) const {
  // Null vector of the 8x9 design matrix: the last column of Q in A^T = QR.
  Eigen::Matrix<double, 9, 8> At;
  for (int k = 0; k < kSampleSize; ++k)
    At.col(k) = design_row(n_a_[sample[k]], n_b_[sample[k]]).transpose();
  Eigen::HouseholderQR<Eigen::Matrix<double, 9, 8>> qr(At);
  const Eigen::Matrix<double, 9, 9> Q = qr.householderQ();
  const Eigen::Matrix<double, 9, 1> f = Q.col(8);
  if (!f.allFinite()) return;
  models->push_back(denormalize(enforce_rank2(from_row_major(f)), T_a_, T_b_));
}

bool FundamentalEstimator::refit(const std::vector<int>& inliers, Model* F) const {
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

bool EpipolarOptions::validate(std::string* why) const {
  if (!(epsilon_px > 0.0) || !std::isfinite(epsilon_px)) {
    if (why) *why = "epipolar.epsilon_px must be a finite number > 0";
    return false;
  }
  if (max_ransac_points != 0 && max_ransac_points < FundamentalEstimator::kSampleSize) {
    if (why) *why = "epipolar.max_ransac_points must be 0 (all) or >= 8";
    return false;
  }
  return ransac.validate(why);
}

namespace {

// Whether the points spread by more than 1e-9 of their magnitude (root mean square distance from
// the centroid; no square root per point).
bool has_spread(const Points2& points) {
  if (points.empty()) return false;
  const Eigen::Vector2d centroid = internal::centroid(points);
  double sum_sq = 0.0;
  for (const Point2& p : points) sum_sq += (p - centroid).squaredNorm();
  const double floor = 1e-9 * (1.0 + centroid.norm());
  return sum_sq / static_cast<double>(points.size()) > floor * floor;
}

template <typename Estimator>
void run_ransac(const Estimator& est, const Points2& x_a, const Points2& x_b,
                const EpipolarOptions& options, const std::vector<int>& order,
                EpipolarResult* result) {
  Eigen::Matrix3d F = Eigen::Matrix3d::Zero();
  // No inlier mask from RANSAC: the model is scored on every match below.
  result->ransac = ransac(est, options.epsilon_px, options.ransac, &F, nullptr, order);
  if (!result->ransac.success) {
    result->status = Status::kEstimationFailed;
    return;
  }
  // The model is scored on every match, whether RANSAC saw all of them or a subsample.
  result->F = F;
  const double eps = options.epsilon_px;
  result->num_inliers = 0;
  internal::sampson_distances(F, x_a, x_b, result->sampson_px.data());
  for (std::size_t i = 0; i < x_a.size(); ++i) {
    result->inlier_mask[i] = result->sampson_px[i] < eps ? 1 : 0;
    result->num_inliers += result->inlier_mask[i];
  }
  result->status = Status::kOk;
}

// A uniform random subsample of max_points of the matches (seeded), for RANSAC on huge inputs.
std::vector<int> subsample(const Points2& x_a, const Points2& x_b, int max_points,
                           std::uint64_t seed, Points2* sub_a, Points2* sub_b) {
  std::vector<int> index(x_a.size());
  for (std::size_t i = 0; i < index.size(); ++i) index[i] = static_cast<int>(i);
  std::mt19937_64 rng(seed ^ 0x9e3779b97f4a7c15ULL);
  for (int k = 0; k < max_points; ++k) {  // partial Fisher-Yates
    std::uniform_int_distribution<std::size_t> pick(static_cast<std::size_t>(k), index.size() - 1);
    std::swap(index[static_cast<std::size_t>(k)], index[pick(rng)]);
  }
  std::sort(index.begin(), index.begin() + max_points);  // keep the input order
  sub_a->resize(static_cast<std::size_t>(max_points));
  sub_b->resize(static_cast<std::size_t>(max_points));
  for (int k = 0; k < max_points; ++k) {
    (*sub_a)[static_cast<std::size_t>(k)] = x_a[static_cast<std::size_t>(index[k])];
    (*sub_b)[static_cast<std::size_t>(k)] = x_b[static_cast<std::size_t>(index[k])];
  }
  index.resize(static_cast<std::size_t>(max_points));
  return index;
}

// Indices 0 .. n - 1 of the matches `chosen` (all when empty), best (smallest distance) first.
std::vector<int> rank_by_distance(const std::vector<double>& distances,
                                  const std::vector<int>& chosen, std::size_t n) {
  std::vector<int> order(n);
  for (std::size_t k = 0; k < n; ++k) order[k] = static_cast<int>(k);
  auto d = [&](int k) {
    return distances[chosen.empty()
                         ? static_cast<std::size_t>(k)
                         : static_cast<std::size_t>(chosen[static_cast<std::size_t>(k)])];
  };
  std::stable_sort(order.begin(), order.end(), [&](int i, int j) { return d(i) < d(j); });
  return order;
}

EpipolarResult estimate(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d* K,
                        const EpipolarOptions& options, const std::vector<double>& distances) {
  internal::check_matches(x_a, x_b);
  internal::check_distances(distances, x_a.size(), "estimate_fundamental");
  if (K) internal::check_intrinsics(*K);
  std::string why;
  internal::check_options(options.validate(&why), why);
  return internal::estimate_fundamental_core(x_a, x_b, K, options, distances);
}

}  // namespace

EpipolarResult internal::estimate_fundamental_core(const Points2& x_a, const Points2& x_b,
                                                   const Eigen::Matrix3d* K,
                                                   const EpipolarOptions& options,
                                                   const std::vector<double>& distances) {
  EpipolarResult result;
  result.inlier_mask.assign(x_a.size(), 0);
  result.sampson_px.assign(x_a.size(), std::numeric_limits<double>::infinity());
  if (x_a.size() < static_cast<std::size_t>(FundamentalEstimator::kSampleSize)) {
    result.status = Status::kTooFewMatches;
    return result;
  }
  // RANSAC draws and scores on at most max_ransac_points matches, so its time does not grow
  // with N; the winner is then scored on all of them.
  Points2 sub_a, sub_b;
  const bool sampled = options.max_ransac_points > 0 &&
                       x_a.size() > static_cast<std::size_t>(options.max_ransac_points);
  std::vector<int> chosen;
  if (sampled)
    chosen = subsample(x_a, x_b, options.max_ransac_points, options.ransac.seed, &sub_a, &sub_b);
  const Points2& r_a = sampled ? sub_a : x_a;
  const Points2& r_b = sampled ? sub_b : x_b;
  result.ransac_points = static_cast<int>(r_a.size());
  // PROSAC when distances rank the matches.
  const std::vector<int> order = distances.empty() || !options.prosac
                                     ? std::vector<int>()
                                     : rank_by_distance(distances, chosen, r_a.size());
  if (!has_spread(r_a) || !has_spread(r_b)) {
    result.status = Status::kDegenerate;  // no spread in one of the images
    return result;
  }
  if (K && options.solver == MinimalSolver::kFivePoint)
    run_ransac(EssentialEstimator(r_a, r_b, *K), x_a, x_b, options, order, &result);
  else if (K && options.solver == MinimalSolver::kSevenPoint)
    run_ransac(SevenPointEssentialEstimator(r_a, r_b, *K), x_a, x_b, options, order, &result);
  else
    run_ransac(FundamentalEstimator(r_a, r_b), x_a, x_b, options, order, &result);
  return result;
}

EpipolarResult estimate_fundamental(const Points2& x_a, const Points2& x_b,
                                    const Eigen::Matrix3d& K, const EpipolarOptions& options) {
  return estimate(x_a, x_b, &K, options, {});
}

EpipolarResult estimate_fundamental(const Points2& x_a, const Points2& x_b,
                                    const Eigen::Matrix3d& K, const EpipolarOptions& options,
                                    const std::vector<double>& distances) {
  return estimate(x_a, x_b, &K, options, distances);
}

EpipolarResult estimate_fundamental(const Points2& x_a, const Points2& x_b,
                                    const EpipolarOptions& options) {
  return estimate(x_a, x_b, nullptr, options, {});
}

}  // namespace mvfilter
