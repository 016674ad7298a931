#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>

#include "internal/null_space.h"
#include "internal/real_eigenvalues.h"
#include "mvfilter/solvers.h"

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
// The entries of E are linear (the last four monomials), their products quadratic (the last
// ten), and the constraints cubic (all twenty). Each kind keeps only its own coefficients.
constexpr int kQuadOffset = 10, kLinOffset = 16;
using Linear = std::array<double, 4>;      // x y z 1
using Quadratic = std::array<double, 10>;  // x^2 xy xz y^2 yz z^2 x y z 1
using Cubic = std::array<double, kMonomials>;

constexpr int monomial_index(int a, int b, int c) {
  for (int m = 0; m < kMonomials; ++m)
    if (kExponents[m][0] == a && kExponents[m][1] == b && kExponents[m][2] == c) return m;
  return -1;
}
constexpr int product_index(int m1, int m2) {
  return monomial_index(kExponents[m1][0] + kExponents[m2][0],
                        kExponents[m1][1] + kExponents[m2][1],
                        kExponents[m1][2] + kExponents[m2][2]);
}
// Where the product of two coefficients lands, fixed at compile time so that the products below
// unroll into straight-line multiply-adds.
struct ProductTables {
  int linear_linear[4][4];      // -> Quadratic slot
  int quadratic_linear[10][4];  // -> Cubic slot
};
constexpr ProductTables make_product_tables() {
  ProductTables t{};
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j)
      t.linear_linear[i][j] = product_index(kLinOffset + i, kLinOffset + j) - kQuadOffset;
  for (int i = 0; i < 10; ++i)
    for (int j = 0; j < 4; ++j)
      t.quadratic_linear[i][j] = product_index(kQuadOffset + i, kLinOffset + j);
  return t;
}
constexpr ProductTables kProducts = make_product_tables();

// *q += s a b.
inline void add_product(double s, const Linear& a, const Linear& b, Quadratic* q) {
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) (*q)[kProducts.linear_linear[i][j]] += s * a[i] * b[j];
}
// *c += q l.
inline void add_product(const Quadratic& q, const Linear& l, Cubic* c) {
  for (int i = 0; i < 10; ++i)
    for (int j = 0; j < 4; ++j) (*c)[kProducts.quadratic_linear[i][j]] += q[i] * l[j];
}

// The null space of the 5x9 design matrix of five correspondences (rows b^T (x) a^T, row-major
// vec of E) as the rows of Q: the last four columns of Q in A^T = QR (internal/null_space.h).
void null_space_5x9(const Eigen::Vector3d n_a[5], const Eigen::Vector3d n_b[5], double (&Q)[4][9]) {
  double A[5][9];  // A[k] = column k of A^T
  for (int k = 0; k < 5; ++k)
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) A[k][3 * r + c] = n_b[k](r) * n_a[k](c);
  internal::design_null_space<5>(A, Q);
}

// Least-squares solution of the 6x5 system A u = rhs by Householder QR, written out for the fixed
// size (Eigen's QR goes through dynamic blocks, several times the flops at this size). False when A
// is rank deficient.
bool least_squares_6x5(Eigen::Matrix<double, 6, 5> A, Eigen::Matrix<double, 6, 1> rhs,
                       Eigen::Matrix<double, 5, 1>* u) {
  double scale = 0.0;
  for (int j = 0; j < 5; ++j) scale = std::max(scale, A.col(j).cwiseAbs().maxCoeff());
  if (!(scale > 0.0)) return false;
  for (int j = 0; j < 5; ++j) {
    // Householder reflection v mapping column j (rows j..5) onto -sign * |x| e_j.
    double norm_sq = 0.0;
    for (int i = j; i < 6; ++i) norm_sq += A(i, j) * A(i, j);
    const double norm = std::sqrt(norm_sq);
    if (!(norm > 1e-12 * scale)) return false;
    const double alpha = A(j, j) > 0.0 ? -norm : norm;
    double v[6];
    for (int i = j; i < 6; ++i) v[i] = A(i, j);
    v[j] -= alpha;
    double v_sq = 0.0;
    for (int i = j; i < 6; ++i) v_sq += v[i] * v[i];
    A(j, j) = alpha;
    for (int i = j + 1; i < 6; ++i) A(i, j) = 0.0;
    if (!(v_sq > 0.0)) continue;
    for (int c = j + 1; c < 5; ++c) {
      double d = 0.0;
      for (int i = j; i < 6; ++i) d += v[i] * A(i, c);
      d *= 2.0 / v_sq;
      for (int i = j; i < 6; ++i) A(i, c) -= d * v[i];
    }
    double d = 0.0;
    for (int i = j; i < 6; ++i) d += v[i] * rhs(i);
    d *= 2.0 / v_sq;
    for (int i = j; i < 6; ++i) rhs(i) -= d * v[i];
  }
  for (int j = 4; j >= 0; --j) {  // back substitution in R u = (Q^T rhs)_0..4
    double sum = rhs(j);
    for (int c = j + 1; c < 5; ++c) sum -= A(j, c) * (*u)(c);
    (*u)(j) = sum / A(j, j);
  }
  return u->allFinite();
}

// Gauss-Jordan elimination with partial pivoting of the 10x20 matrix [A_cubic | A_basis] (the
// rows) to [I | C]; C = A_cubic^-1 A_basis. False when A_cubic is singular. Written out for the
// fixed size, on contiguous rows: an LU solve with ten right-hand sides goes through Eigen's
// dynamic triangular kernels.
bool gauss_jordan(Cubic rows[10], Eigen::Matrix<double, 10, 10>* C) {
  double scale = 0.0;
  for (int r = 0; r < 10; ++r)
    for (int c = 0; c < 10; ++c) scale = std::max(scale, std::abs(rows[r][c]));
  if (!(scale > 0.0) || !std::isfinite(scale)) return false;
  for (int col = 0; col < 10; ++col) {
    int pivot = col;
    for (int r = col + 1; r < 10; ++r)
      if (std::abs(rows[r][col]) > std::abs(rows[pivot][col])) pivot = r;
    if (!(std::abs(rows[pivot][col]) > 1e-14 * scale)) return false;
    if (pivot != col) std::swap(rows[pivot], rows[col]);
    // Whole rows, a fixed trip count that the compiler vectorises: the entries left of col + 1
    // are never read again.
    Cubic& p = rows[col];
    const double inv = 1.0 / p[col];
    for (int c = 0; c < kMonomials; ++c) p[c] *= inv;
    for (int r = 0; r < 10; ++r) {
      if (r == col) continue;
      const double f = rows[r][col];
      if (f == 0.0) continue;
      for (int c = 0; c < kMonomials; ++c) rows[r][c] -= f * p[c];
    }
  }
  for (int r = 0; r < 10; ++r)
    for (int c = 0; c < 10; ++c) (*C)(r, c) = rows[r][10 + c];
  return C->allFinite();
}

// The polynomial system fixes the coefficient of the fourth basis vector at 1, so it cannot
// represent an E orthogonal to that vector. Householder's basis is aligned with the coordinate
// axes of vec(E), and sparse essential matrices fall exactly in such a gap: with noise-free
// points and a translation along a camera axis, E = [t]x has two non-zero entries and no sample
// has a solution. An orthogonal mix of the four vectors, a Householder reflection along a
// generic direction, keeps the basis orthonormal and moves the gap off every coordinate-aligned
// E; five_point() uses it for the samples that the unmixed basis cannot solve.
void mix_null_space(double Q[4][9]) {
  constexpr double v[4] = {0.3, 0.5, 0.7, 1.1};
  constexpr double v_sq = v[0] * v[0] + v[1] * v[1] + v[2] * v[2] + v[3] * v[3];
  for (int i = 0; i < 9; ++i) {
    double d = 0.0;
    for (int k = 0; k < 4; ++k) d += v[k] * Q[k][i];
    d *= 2.0 / v_sq;
    for (int k = 0; k < 4; ++k) Q[k][i] -= d * v[k];
  }
}

// One five-point problem up to its eigenvalues: the rows of Q hold the null space of the design
// matrix (E = x Q0 + y Q1 + z Q2 + Q3, row-major), M is the action matrix of x.
struct ActionMatrix {
  double Q[4][9];
  Eigen::Matrix<double, 10, 10> M;
};

// The null-space basis and the action matrix of one five-point problem; false when the sample
// admits no solution (a singular elimination).
bool action_matrix(const Eigen::Vector3d n_a[5], const Eigen::Vector3d n_b[5], bool mixed,
                   ActionMatrix* p) {
  // Null space of the 5x9 design matrix: the last four columns of Q in A^T = QR, orthonormal,
  // which keeps the action matrix well conditioned on noisy samples.
  double(&Q)[4][9] = p->Q;
  null_space_5x9(n_a, n_b, Q);
  if (mixed) mix_null_space(Q);
  // E(r, c) as a polynomial x E1 + y E2 + z E3 + E4.
  Linear E[3][3];
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c)
      for (int k = 0; k < 4; ++k) E[r][c][k] = Q[k][3 * r + c];
  // The ten constraints: det E = 0, and 2 E E^T E - tr(E E^T) E = 0, written as
  // sum_k W_rk E_kc = 0 with W = 2 E E^T - tr(E E^T) I (quadratic entries).
  Cubic rows[10] = {};
  Quadratic cofactor[3] = {};  // of E_00, E_01, E_02 (signs included)
  add_product(1.0, E[1][1], E[2][2], &cofactor[0]);
  add_product(-1.0, E[1][2], E[2][1], &cofactor[0]);
  add_product(1.0, E[1][2], E[2][0], &cofactor[1]);
  add_product(-1.0, E[1][0], E[2][2], &cofactor[1]);
  add_product(1.0, E[1][0], E[2][1], &cofactor[2]);
  add_product(-1.0, E[1][1], E[2][0], &cofactor[2]);
  for (int c = 0; c < 3; ++c) add_product(cofactor[c], E[0][c], &rows[0]);
  Quadratic W[3][3] = {};
  for (int r = 0; r < 3; ++r)
    for (int c = r; c < 3; ++c)
      for (int k = 0; k < 3; ++k) add_product(2.0, E[r][k], E[c][k], &W[r][c]);
  Quadratic trace{};
  for (int r = 0; r < 3; ++r)
    for (int m = 0; m < 10; ++m) trace[m] += 0.5 * W[r][r][m];
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < r; ++c) W[r][c] = W[c][r];
    for (int m = 0; m < 10; ++m) W[r][r][m] -= trace[m];
  }
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c)
      for (int k = 0; k < 3; ++k) add_product(W[r][k], E[k][c], &rows[1 + 3 * r + c]);
  // Each cubic monomial as a combination of the basis: cubic = -C * basis, C = A_cubic^-1 A_basis.
  Eigen::Matrix<double, 10, 10> C;
  if (!gauss_jordan(rows, &C)) return false;
  // Multiplication by x on basis b = (x^2, xy, xz, y^2, yz, z^2, x, y, z, 1):
  // x * b_0..b_5 are the cubics x^3, x^2y, x^2z, xy^2, xyz, xz^2 (rows 0..5 of C);
  // x * x = x^2, x * y = xy, x * z = xz, x * 1 = x.
  Eigen::Matrix<double, 10, 10>& M = p->M;
  M.setZero();
  for (int i = 0; i < 6; ++i) M.row(i) = -C.row(i);
  M(6, 0) = 1.0;
  M(7, 1) = 1.0;
  M(8, 2) = 1.0;
  M(9, 6) = 1.0;
  return true;
}

// The essential matrices of the real eigenvalues (x) of a problem's action matrix.
void solutions_from_roots(const ActionMatrix& p, const double* real_roots, int num_real,
                          std::vector<Eigen::Matrix3d>* solutions) {
  const Eigen::Matrix<double, 10, 10>& M = p.M;
  const double(&Q)[4][9] = p.Q;
  // Real eigenvalues only; each is x of a solution, and (y, z) follow linearly: with
  // b = (x^2, xy, xz, y^2, yz, z^2, x, y, z, 1) and u = (y, z, y^2, yz, z^2), rows 0..5 of
  // (M - x I) b = 0 are six linear equations in the five unknowns u (least squares).
  for (int k = 0; k < num_real; ++k) {
    const double x = real_roots[k];
    Eigen::Matrix<double, 6, 10> D = M.topRows<6>();
    for (int i = 0; i < 6; ++i) D(i, i) -= x;
    // b = c0 + B u: c0 holds x^2 (slot 0), x (slot 6) and 1 (slot 9).
    const Eigen::Matrix<double, 6, 1> rhs = -(D.col(0) * x * x + D.col(6) * x + D.col(9));
    Eigen::Matrix<double, 6, 5> A;
    A.col(0) = D.col(1) * x + D.col(7);  // y: slots xy and y
    A.col(1) = D.col(2) * x + D.col(8);  // z: slots xz and z
    A.col(2) = D.col(3);                 // y^2
    A.col(3) = D.col(4);                 // yz
    A.col(4) = D.col(5);                 // z^2
    Eigen::Matrix<double, 5, 1> u;
    if (!least_squares_6x5(A, rhs, &u)) continue;
    const double y = u(0), z = u(1);
    Eigen::Matrix3d Ek;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c)
        Ek(r, c) =
            x * Q[0][3 * r + c] + y * Q[1][3 * r + c] + z * Q[2][3 * r + c] + Q[3][3 * r + c];
    const double norm = Ek.norm();
    if (!(norm > 0.0) || !Ek.allFinite()) continue;
    solutions->push_back(Ek / norm);
  }
}

}  // namespace

void five_point(const Eigen::Vector3d n_a[5], const Eigen::Vector3d n_b[5],
                std::vector<Eigen::Matrix3d>* solutions) {
  const std::size_t before = solutions->size();
  // Householder's basis first: on general samples it gives the best-conditioned system. A sample
  // that yields nothing with it is solved again with the mixed basis (mix_null_space).
  for (bool mixed : {false, true}) {
    ActionMatrix p;
    if (action_matrix(n_a, n_b, mixed, &p)) {
      double roots[10];
      const int num_real = internal::real_eigenvalues(p.M, roots);
      solutions_from_roots(p, roots, num_real, solutions);
    }
    if (solutions->size() > before) return;
  }
}

}  // namespace mvfilter
