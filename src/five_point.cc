#include "mvfilter/five_point.h"

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <array>
#include <cmath>

#include "internal/sampson.h"
#include "mvfilter/essential.h"

namespace mvfilter {
namespace {

// Polynomials in (x, y, z) of degree <= 3, as 20 coefficients over a fixed monomial order:
// the ten cubics first (eliminated), then the ten monomials of degree <= 2 (the basis).
constexpr int kMonomials = 20;
constexpr std::array<std::array<int, 3>, kMonomials> kExponents = {{
    {3, 0, 0}, {2, 1, 0}, {2, 0, 1}, {1, 2, 0}, {1, 1, 1},  // x^3 x^2y x^2z xy^2 xyz
    {1, 0, 2}, {0, 3, 0}, {0, 2, 1}, {0, 1, 2}, {0, 0, 3},  // xz^2 y^3 y^2z yz^2 z^3
    {2, 0, 0}, {1, 1, 0}, {1, 0, 1}, {0, 2, 0}, {0, 1, 1},  // x^2 xy xz y^2 yz
    {0, 0, 2}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {0, 0, 0},  // z^2 x y z 1
}};
constexpr int kX = 16, kY = 17, kZ = 18, kOne = 19;

int monomial_index(int a, int b, int c) {
  for (int m = 0; m < kMonomials; ++m)
    if (kExponents[m][0] == a && kExponents[m][1] == b && kExponents[m][2] == c) return m;
  return -1;
}

// product[m1][m2] = index of monomial m1 * m2, or -1 above degree 3.
struct ProductTable {
  std::array<std::array<int, kMonomials>, kMonomials> index;
  ProductTable() {
    for (int i = 0; i < kMonomials; ++i)
      for (int j = 0; j < kMonomials; ++j)
        index[i][j] =
            monomial_index(kExponents[i][0] + kExponents[j][0], kExponents[i][1] + kExponents[j][1],
                           kExponents[i][2] + kExponents[j][2]);
  }
};
const ProductTable& products() {
  static const ProductTable table;
  return table;
}

struct Poly {
  std::array<double, kMonomials> c{};
};

Poly operator*(const Poly& p, const Poly& q) {
  const ProductTable& t = products();
  Poly r;
  for (int i = 0; i < kMonomials; ++i) {
    if (p.c[i] == 0.0) continue;
    for (int j = 0; j < kMonomials; ++j) {
      if (q.c[j] == 0.0) continue;
      const int k = t.index[i][j];
      if (k >= 0) r.c[k] += p.c[i] * q.c[j];
    }
  }
  return r;
}
Poly operator+(const Poly& p, const Poly& q) {
  Poly r;
  for (int i = 0; i < kMonomials; ++i) r.c[i] = p.c[i] + q.c[i];
  return r;
}
Poly operator-(const Poly& p, const Poly& q) {
  Poly r;
  for (int i = 0; i < kMonomials; ++i) r.c[i] = p.c[i] - q.c[i];
  return r;
}
Poly operator*(double s, const Poly& p) {
  Poly r;
  for (int i = 0; i < kMonomials; ++i) r.c[i] = s * p.c[i];
  return r;
}

}  // namespace

void five_point(const Eigen::Vector3d n_a[5], const Eigen::Vector3d n_b[5],
                std::vector<Eigen::Matrix3d>* solutions) {
  // Null space of the 5x9 design matrix: the last four columns of Q in A^T = QR.
  Eigen::Matrix<double, 9, 5> At;
  for (int k = 0; k < 5; ++k) {
    const Eigen::Vector3d& a = n_a[k];
    const Eigen::Vector3d& b = n_b[k];
    At.col(k) << b.x() * a.x(), b.x() * a.y(), b.x() * a.z(), b.y() * a.x(), b.y() * a.y(),
        b.y() * a.z(), b.z() * a.x(), b.z() * a.y(), b.z() * a.z();
  }
  const Eigen::Matrix<double, 9, 9> Q =
      Eigen::HouseholderQR<Eigen::Matrix<double, 9, 5>>(At).householderQ();
  // E(r, c) as a polynomial x E1 + y E2 + z E3 + E4.
  Poly E[3][3];
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) {
      E[r][c].c[kX] = Q(3 * r + c, 5);
      E[r][c].c[kY] = Q(3 * r + c, 6);
      E[r][c].c[kZ] = Q(3 * r + c, 7);
      E[r][c].c[kOne] = Q(3 * r + c, 8);
    }
  // The ten constraints.
  Eigen::Matrix<double, 10, kMonomials> A;
  const Poly det = E[0][0] * (E[1][1] * E[2][2] - E[1][2] * E[2][1]) -
                   E[0][1] * (E[1][0] * E[2][2] - E[1][2] * E[2][0]) +
                   E[0][2] * (E[1][0] * E[2][1] - E[1][1] * E[2][0]);
  for (int m = 0; m < kMonomials; ++m) A(0, m) = det.c[m];
  Poly EEt[3][3];
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c)
      EEt[r][c] = E[r][0] * E[c][0] + E[r][1] * E[c][1] + E[r][2] * E[c][2];
  const Poly trace = EEt[0][0] + EEt[1][1] + EEt[2][2];
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) {
      const Poly eq =
          2.0 * (EEt[r][0] * E[0][c] + EEt[r][1] * E[1][c] + EEt[r][2] * E[2][c]) - trace * E[r][c];
      for (int m = 0; m < kMonomials; ++m) A(1 + 3 * r + c, m) = eq.c[m];
    }
  // Each cubic monomial as a combination of the basis: cubic = -C * basis.
  const Eigen::Matrix<double, 10, 10> A_cubic = A.leftCols<10>();
  const Eigen::Matrix<double, 10, 10> A_basis = A.rightCols<10>();
  const Eigen::PartialPivLU<Eigen::Matrix<double, 10, 10>> lu(A_cubic);
  const Eigen::Matrix<double, 10, 10> C = lu.solve(A_basis);
  if (!C.allFinite()) return;
  // Multiplication by x on basis b = (x^2, xy, xz, y^2, yz, z^2, x, y, z, 1):
  // x * b_0..b_5 are the cubics x^3, x^2y, x^2z, xy^2, xyz, xz^2 (rows 0..5 of C);
  // x * x = x^2, x * y = xy, x * z = xz, x * 1 = x.
  Eigen::Matrix<double, 10, 10> M = Eigen::Matrix<double, 10, 10>::Zero();
  for (int i = 0; i < 6; ++i) M.row(i) = -C.row(i);
  M(6, 0) = 1.0;
  M(7, 1) = 1.0;
  M(8, 2) = 1.0;
  M(9, 6) = 1.0;
  const Eigen::EigenSolver<Eigen::Matrix<double, 10, 10>> eig(M);
  if (eig.info() != Eigen::Success) return;
  // eigenvectors() returns a new matrix: keep it, do not take a block of the temporary.
  const Eigen::Matrix<std::complex<double>, 10, 10> V = eig.eigenvectors();
  for (int k = 0; k < 10; ++k) {
    // A complex root has no real essential matrix; 1e-8 of the magnitude is round-off.
    const std::complex<double> lambda = eig.eigenvalues()(k);
    if (std::abs(lambda.imag()) > 1e-8 * (1.0 + std::abs(lambda.real()))) continue;
    const auto v = V.col(k);
    if (std::abs(v(9)) < 1e-12) continue;
    const double x = (v(6) / v(9)).real(), y = (v(7) / v(9)).real(), z = (v(8) / v(9)).real();
    Eigen::Matrix3d Ek;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c)
        Ek(r, c) =
            x * Q(3 * r + c, 5) + y * Q(3 * r + c, 6) + z * Q(3 * r + c, 7) + Q(3 * r + c, 8);
    const double norm = Ek.norm();
    if (!(norm > 0.0) || !Ek.allFinite()) continue;
    solutions->push_back(Ek / norm);
  }
}

EssentialEstimator::EssentialEstimator(const Points2& x_a, const Points2& x_b,
                                       const Eigen::Matrix3d& K)
    : x_a_(x_a), x_b_(x_b), K_(K), K_inv_(K.inverse()) {
  n_a_.resize(x_a.size());
  n_b_.resize(x_b.size());
  for (std::size_t i = 0; i < x_a.size(); ++i) {
    n_a_[i] = K_inv_ * x_a[i].homogeneous();
    n_b_[i] = K_inv_ * x_b[i].homogeneous();
  }
  scratch_.reserve(kMaxModels);
}

Eigen::Matrix3d EssentialEstimator::to_pixels(const Eigen::Matrix3d& E) const {
  Eigen::Matrix3d F = K_inv_.transpose() * E * K_inv_;
  return F / F.norm();
}

void EssentialEstimator::solve_minimal(const int* sample, std::vector<Model>* models) const {
  Eigen::Vector3d a[5], b[5];
  for (int k = 0; k < 5; ++k) {
    a[k] = n_a_[sample[k]];
    b[k] = n_b_[sample[k]];
  }
  scratch_.clear();
  five_point(a, b, &scratch_);
  for (const Eigen::Matrix3d& E : scratch_) models->push_back(to_pixels(E));
}

double EssentialEstimator::squared_error(const Model& F, int i) const {
  return internal::sampson_squared(F, x_a_[i], x_b_[i]);
}

bool EssentialEstimator::refit(const std::vector<int>& inliers, Model* F) const {
  if (inliers.size() < 6) return false;
  // Gauss-Newton on the essential manifold, E = [t]x R with R <- R exp([w]x) and t moved in the
  // tangent plane of the unit sphere (5 parameters), minimising the sum of squared Sampson
  // distances in pixels of the inliers. Starts from *F; a linear eight-point E when *F is unset.
  Eigen::Matrix3d E0 = K_.transpose() * *F * K_;
  if (!E0.allFinite() || E0.norm() == 0.0) return false;
  const std::array<Pose, 4> candidates = decompose_essential(project_to_essential(E0));
  Pose pose = candidates[0];
  auto residuals = [&](const Pose& p, Eigen::VectorXd* r) {
    const Eigen::Matrix3d Fp = to_pixels(essential_from_pose(p));
    r->resize(static_cast<Eigen::Index>(inliers.size()));
    for (std::size_t k = 0; k < inliers.size(); ++k) {
      const int i = inliers[k];
      const Eigen::Vector3d a = x_a_[i].homogeneous(), b = x_b_[i].homogeneous();
      const double g = internal::sampson_gradient_squared(Fp, x_a_[i], x_b_[i]);
      (*r)(static_cast<Eigen::Index>(k)) = g > 0.0 ? b.dot(Fp * a) / std::sqrt(g) : 0.0;
    }
  };
  auto retract = [](const Pose& p, const Eigen::Matrix<double, 5, 1>& d) {
    Pose q;
    const Eigen::Vector3d w = d.head<3>();
    const double angle = w.norm();
    q.R = angle > 0.0 ? p.R * Eigen::AngleAxisd(angle, w / angle).toRotationMatrix() : p.R;
    // Tangent basis of the sphere at t.
    Eigen::Vector3d u = p.t.unitOrthogonal(), v = p.t.cross(u);
    q.t = (p.t + d(3) * u + d(4) * v).normalized();
    return q;
  };
  Eigen::VectorXd r0, r1;
  residuals(pose, &r0);
  double cost = r0.squaredNorm();
  const double start_cost = cost;
  constexpr int kIterations = 5;
  constexpr double kStep = 1e-6;  // central-difference step, radians / unit-sphere length
  for (int it = 0; it < kIterations; ++it) {
    Eigen::MatrixXd J(r0.size(), 5);
    for (int j = 0; j < 5; ++j) {
      Eigen::Matrix<double, 5, 1> d = Eigen::Matrix<double, 5, 1>::Zero();
      d(j) = kStep;
      Eigen::VectorXd rp, rm;
      residuals(retract(pose, d), &rp);
      residuals(retract(pose, -d), &rm);
      J.col(j) = (rp - rm) / (2 * kStep);
    }
    const Eigen::Matrix<double, 5, 5> H = J.transpose() * J;
    const Eigen::Matrix<double, 5, 1> delta = -H.ldlt().solve(J.transpose() * r0);
    if (!delta.allFinite()) break;
    const Pose next = retract(pose, delta);
    residuals(next, &r1);
    const double next_cost = r1.squaredNorm();
    if (!(next_cost < cost)) break;
    const bool converged = cost - next_cost < 1e-10 * cost;
    pose = next;
    r0.swap(r1);
    cost = next_cost;
    if (converged) break;
  }
  if (!(cost <= start_cost)) return false;
  *F = to_pixels(essential_from_pose(pose));
  return F->allFinite();
}

}  // namespace mvfilter
