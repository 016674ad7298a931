#include <Eigen/Dense>
#include <cmath>
#include <vector>

#include "mvfilter/solvers.h"

namespace mvfilter {
namespace {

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

}  // namespace mvfilter
