#include "internal/sampson_fit.h"

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <cmath>

#include "internal/geometry.h"
#include "mvfilter/sampson.h"

namespace mvfilter {
namespace internal {
namespace {

// Half of Huber's rho for a squared residual s (plain s / 2 when delta <= 0), and the IRLS weight.
double half_rho(double s, double delta) {
  if (delta <= 0.0 || s <= delta * delta) return 0.5 * s;
  return delta * std::sqrt(s) - 0.5 * delta * delta;
}
double irls_weight(double s, double delta) {
  if (delta <= 0.0 || s <= delta * delta) return 1.0;
  return delta / std::sqrt(s);
}

Pose retract(const Pose& p, const Eigen::Matrix<double, 5, 1>& d, const Eigen::Vector3d& u,
             const Eigen::Vector3d& v) {
  Pose q;
  const Eigen::Vector3d w = d.head<3>();
  const double angle = w.norm();
  q.R = angle > 0.0 ? Eigen::Matrix3d(p.R * Eigen::AngleAxisd(angle, w / angle).toRotationMatrix())
                    : p.R;
  q.t = (p.t + d(3) * u + d(4) * v).normalized();
  return q;
}

double total_cost(const Points2& x_a, const Points2& x_b, const int* index, int count,
                  const Eigen::Matrix3d& F, double delta) {
  double cost = 0.0;
  for (int k = 0; k < count; ++k) {
    const int i = index[k];
    double num, den;
    sampson_parts(F, x_a[i], x_b[i], &num, &den);
    if (den > 0.0) cost += half_rho(num * num / den, delta);
  }
  return cost;
}

}  // namespace

Eigen::Matrix3d pixel_fundamental(const Pose& pose, const Eigen::Matrix3d& K_inv) {
  return K_inv.transpose() * skew(pose.t) * pose.R * K_inv;
}

double sampson_cost(const Points2& x_a, const Points2& x_b, const int* index, int count,
                    const Eigen::Matrix3d& K_inv, const Pose& pose, double huber_delta_px) {
  return total_cost(x_a, x_b, index, count, pixel_fundamental(pose, K_inv), huber_delta_px);
}

SampsonFitResult fit_sampson(const Points2& x_a, const Points2& x_b, const int* index, int count,
                             const Eigen::Matrix3d& K_inv, const Pose& start,
                             const SampsonFitOptions& options) {
  SampsonFitResult result;
  result.pose = start;
  result.pose.t.normalize();
  const double delta = options.huber_delta_px;
  Eigen::Matrix3d F = pixel_fundamental(result.pose, K_inv);
  if (count < 5 || options.max_iterations < 1) {
    result.initial_cost = result.final_cost = total_cost(x_a, x_b, index, count, F, delta);
    return result;
  }
  // Otherwise the start's cost comes out of the first Jacobian pass (the same sums in the same
  // order as total_cost), which saves one pass over the matches per fit; later costs come from
  // the steps.
  double cost = 0.0;

  double mu = 1e-4;  // Levenberg-Marquardt damping, relative to the diagonal
  for (int it = 0; it < options.max_iterations; ++it) {
    const bool first = it == 0;
    const Pose& p = result.pose;
    const Eigen::Vector3d u = p.t.unitOrthogonal(), v = p.t.cross(u);
    // dF/dtheta: columns are vec(K^-T dE K^-1) for the five parameters, row-major vec.
    Eigen::Matrix3d dE[5];
    const Eigen::Matrix3d tR = skew(p.t) * p.R;
    for (int j = 0; j < 3; ++j) dE[j] = tR * skew(Eigen::Vector3d::Unit(j));
    dE[3] = skew(u) * p.R;
    dE[4] = skew(v) * p.R;
    // Column m of Dt is d vec(F)_m / dtheta (row-major vec), padded to six rows so that the
    // per-match product below runs on pairs of parameters.
    Eigen::Matrix<double, 6, 9> Dt = Eigen::Matrix<double, 6, 9>::Zero();
    for (int j = 0; j < 5; ++j) {
      const Eigen::Matrix3d dF = K_inv.transpose() * dE[j] * K_inv;
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) Dt(j, 3 * r + c) = dF(r, c);
    }

    // Gauss-Newton normal equations, upper triangle of H (row by row) and g.
    double h[15] = {}, gv[5] = {};
    for (int k = 0; k < count; ++k) {
      const int i = index[k];
      const double a0 = x_a[i].x(), a1 = x_a[i].y();
      const double b0 = x_b[i].x(), b1 = x_b[i].y();
      const double fa0 = F(0, 0) * a0 + F(0, 1) * a1 + F(0, 2);
      const double fa1 = F(1, 0) * a0 + F(1, 1) * a1 + F(1, 2);
      const double fa2 = F(2, 0) * a0 + F(2, 1) * a1 + F(2, 2);
      const double fb0 = F(0, 0) * b0 + F(1, 0) * b1 + F(2, 0);
      const double fb1 = F(0, 1) * b0 + F(1, 1) * b1 + F(2, 1);
      const double e = b0 * fa0 + b1 * fa1 + fa2;
      const double gg = fa0 * fa0 + fa1 * fa1 + fb0 * fb0 + fb1 * fb1;
      if (!(gg > 0.0)) continue;
      if (first) cost += half_rho(e * e / gg, delta);
      const double inv_s = 1.0 / std::sqrt(gg);
      const double r = e * inv_s;
      const double w = irls_weight(r * r, delta);
      // s dr/dF_rc = b_r a_c - (r / s) (dg/dF_rc) / 2, with a_2 = b_2 = 1 and
      // dg/dF_rc / 2 = (F a)_r a_c [r < 2] + (F^T b)_c b_r [c < 2].
      const double c1 = r * inv_s;
      Eigen::Matrix<double, 9, 1> jf;
      jf << b0 * a0 - c1 * (fa0 * a0 + fb0 * b0), b0 * a1 - c1 * (fa0 * a1 + fb1 * b0),
          b0 - c1 * fa0, b1 * a0 - c1 * (fa1 * a0 + fb0 * b1), b1 * a1 - c1 * (fa1 * a1 + fb1 * b1),
          b1 - c1 * fa1, a0 - c1 * fb0, a1 - c1 * fb1, 1.0;
      const Eigen::Matrix<double, 6, 1> J = inv_s * Dt.lazyProduct(jf);
      int slot = 0;
      for (int row = 0; row < 5; ++row) {
        const double wj = w * J[row];
        gv[row] += wj * r;
        for (int col = row; col < 5; ++col) h[slot++] += wj * J[col];
      }
    }
    if (first) {
      result.initial_cost = result.final_cost = cost;
      if (!std::isfinite(cost)) return result;
    }
    Eigen::Matrix<double, 5, 5> H;
    Eigen::Matrix<double, 5, 1> g;
    for (int row = 0, slot = 0; row < 5; ++row) {
      g(row) = gv[row];
      for (int col = row; col < 5; ++col, ++slot) H(row, col) = H(col, row) = h[slot];
    }

    bool stepped = false;
    for (int attempt = 0; attempt < 6 && !stepped; ++attempt) {
      Eigen::Matrix<double, 5, 5> A = H;
      A.diagonal() += mu * H.diagonal().cwiseMax(1e-12 * H.diagonal().maxCoeff());
      const Eigen::Matrix<double, 5, 1> step = -A.ldlt().solve(g);
      if (!step.allFinite()) break;
      const Pose next = retract(p, step, u, v);
      const Eigen::Matrix3d F_next = pixel_fundamental(next, K_inv);
      const double next_cost = total_cost(x_a, x_b, index, count, F_next, delta);
      if (next_cost < cost) {
        const bool converged = cost - next_cost <= options.function_tolerance * cost;
        result.pose = next;
        F = F_next;
        cost = next_cost;
        mu = std::max(mu * 0.1, 1e-10);
        ++result.iterations;
        stepped = true;
        if (converged) it = options.max_iterations;
      } else {
        mu *= 10.0;
      }
    }
    if (!stepped) break;
  }
  result.final_cost = cost;
  result.improved = result.iterations > 0;
  return result;
}

}  // namespace internal
}  // namespace mvfilter
