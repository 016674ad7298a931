#include "internal/sampson_fit.h"

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <cmath>

#include "internal/geometry.h"
#include "internal/sampson.h"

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

// What one match adds to the normal equations: the numerator e = x_b^T F x_a, the squared
// gradient norm gg, the residual r = e / sqrt(gg) and its Jacobian J (5 parameters).
struct MatchTerms {
  double e, gg, r, J[5];
};

// The per-match arithmetic of a Jacobian pass, on two matches at a time, one per SIMD lane
// (Eigen's Array2d: an SSE2 register on x86-64). Each lane runs the same operations in the same
// order as a one-match loop would, so its values are bit for bit the scalar ones (see
// sampson_parts in mvfilter/sampson.h); the caller keeps the sums over matches sequential.
class JacobianPass {
 public:
  using Lanes = Eigen::Array2d;

  // F in pixels, and Dt = d vec(F) / dtheta (row-major vec of F, one row per parameter).
  JacobianPass(const Eigen::Matrix3d& F, const Eigen::Matrix<double, 5, 9>& Dt) {
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) f_[3 * r + c] = Lanes::Constant(F(r, c));
    for (int j = 0; j < 5; ++j)
      for (int m = 0; m < 9; ++m) d_[j][m] = Lanes::Constant(Dt(j, m));
  }

  void run(const MatchLanes& m, MatchTerms t[2]) const {
    const Lanes &a0 = m.ax, &a1 = m.ay, &b0 = m.bx, &b1 = m.by;
    const Lanes fa0 = f_[0] * a0 + f_[1] * a1 + f_[2];
    const Lanes fa1 = f_[3] * a0 + f_[4] * a1 + f_[5];
    const Lanes fa2 = f_[6] * a0 + f_[7] * a1 + f_[8];
    const Lanes fb0 = f_[0] * b0 + f_[3] * b1 + f_[6];
    const Lanes fb1 = f_[1] * b0 + f_[4] * b1 + f_[7];
    const Lanes e = b0 * fa0 + b1 * fa1 + fa2;
    const Lanes gg = fa0 * fa0 + fa1 * fa1 + fb0 * fb0 + fb1 * fb1;
    const Lanes inv_s = Lanes::Ones() / gg.sqrt();
    const Lanes r = e * inv_s;
    // s dr/dF_rc = b_r a_c - (r / s) (dg/dF_rc) / 2, with a_2 = b_2 = 1 and
    // dg/dF_rc / 2 = (F a)_r a_c [r < 2] + (F^T b)_c b_r [c < 2]; the ninth entry is 1.
    const Lanes c1 = r * inv_s;
    const Lanes jf[8] = {b0 * a0 - c1 * (fa0 * a0 + fb0 * b0),
                         b0 * a1 - c1 * (fa0 * a1 + fb1 * b0),
                         b0 - c1 * fa0,
                         b1 * a0 - c1 * (fa1 * a0 + fb0 * b1),
                         b1 * a1 - c1 * (fa1 * a1 + fb1 * b1),
                         b1 - c1 * fa1,
                         a0 - c1 * fb0,
                         a1 - c1 * fb1};
    Lanes J[5];
    for (int j = 0; j < 5; ++j) {
      Lanes sum = d_[j][0] * jf[0];
      for (int m = 1; m < 8; ++m) sum = sum + d_[j][m] * jf[m];
      J[j] = inv_s * (sum + d_[j][8]);
    }
    for (int lane = 0; lane < 2; ++lane) {
      t[lane].e = e[lane];
      t[lane].gg = gg[lane];
      t[lane].r = r[lane];
      for (int j = 0; j < 5; ++j) t[lane].J[j] = J[j][lane];
    }
  }

 private:
  Lanes f_[9];     // F, row-major, one value in both lanes
  Lanes d_[5][9];  // Dt
};

// Runs the pass over index[0 .. count), two matches per call, one per lane (an odd count's last
// call repeats the last match in the second lane and uses only the first), and visits the terms
// of every match with a gradient, in index order.
template <typename Visit>
void for_each_match(const JacobianPass& pass, const Points2& x_a, const Points2& x_b,
                    const int* index, int count, Visit visit) {
  for (int k = 0; k < count; k += 2) {
    const int lanes = count - k >= 2 ? 2 : 1;
    const int i0 = index[k], i1 = index[k + lanes - 1];
    MatchTerms t[2];
    pass.run(MatchLanes(x_a[i0], x_b[i0], x_a[i1], x_b[i1]), t);
    for (int lane = 0; lane < lanes; ++lane)
      if (t[lane].gg > 0.0) visit(t[lane]);
  }
}

// Row j of the result is d vec(F) / dtheta_j (row-major vec of F = K^-T [t]x R K^-1) for the five
// parameters at p, with (u, v) the tangent basis of t.
Eigen::Matrix<double, 5, 9> parameter_derivatives(const Pose& p, const Eigen::Vector3d& u,
                                                  const Eigen::Vector3d& v,
                                                  const Eigen::Matrix3d& K_inv) {
  Eigen::Matrix3d dE[5];
  const Eigen::Matrix3d tR = skew(p.t) * p.R;
  for (int j = 0; j < 3; ++j) dE[j] = tR * skew(Eigen::Vector3d::Unit(j));
  dE[3] = skew(u) * p.R;
  dE[4] = skew(v) * p.R;
  Eigen::Matrix<double, 5, 9> Dt;
  for (int j = 0; j < 5; ++j) {
    const Eigen::Matrix3d dF = K_inv.transpose() * dE[j] * K_inv;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) Dt(j, 3 * r + c) = dF(r, c);
  }
  return Dt;
}

double total_cost(const Points2& x_a, const Points2& x_b, const int* index, int count,
                  const Eigen::Matrix3d& F, double delta) {
  double cost = 0.0;
  for (int k = 0; k < count; k += 2) {  // two matches per step, as in the Jacobian pass
    const int lanes = count - k >= 2 ? 2 : 1;
    const int i0 = index[k], i1 = index[k + lanes - 1];
    const MatchLanes m(x_a[i0], x_b[i0], x_a[i1], x_b[i1]);
    Eigen::Array2d num, den;
    sampson_parts(F, m.ax, m.ay, m.bx, m.by, &num, &den);
    for (int lane = 0; lane < lanes; ++lane)
      if (den[lane] > 0.0) cost += half_rho(num[lane] * num[lane] / den[lane], delta);
  }
  return cost;
}

}  // namespace

Eigen::Matrix<double, 3, 2> tangent_basis(const Eigen::Vector3d& t) {
  Eigen::Matrix<double, 3, 2> B;
  B.col(0) = t.unitOrthogonal();
  B.col(1) = t.cross(B.col(0));
  return B;
}

Eigen::Matrix3d pixel_fundamental(const Pose& pose, const Eigen::Matrix3d& K_inv) {
  return K_inv.transpose() * skew(pose.t) * pose.R * K_inv;
}

double sampson_cost(const Points2& x_a, const Points2& x_b, const int* index, int count,
                    const Eigen::Matrix3d& K_inv, const Pose& pose, double huber_delta_px) {
  return total_cost(x_a, x_b, index, count, pixel_fundamental(pose, K_inv), huber_delta_px);
}

Eigen::Matrix<double, 5, 5> sampson_information(const Points2& x_a, const Points2& x_b,
                                                const int* index, int count,
                                                const Eigen::Matrix3d& K_inv, const Pose& pose,
                                                double huber_delta_px, double* weighted_squares) {
  Pose p = pose;
  p.t.normalize();
  const Eigen::Matrix<double, 3, 2> B = tangent_basis(p.t);
  const JacobianPass pass(pixel_fundamental(p, K_inv),
                          parameter_derivatives(p, B.col(0), B.col(1), K_inv));
  Eigen::Matrix<double, 5, 5> H = Eigen::Matrix<double, 5, 5>::Zero();
  double squares = 0.0;
  for_each_match(pass, x_a, x_b, index, count, [&](const MatchTerms& m) {
    const double w = irls_weight(m.r * m.r, huber_delta_px);
    const Eigen::Map<const Eigen::Matrix<double, 5, 1>> J(m.J);
    H.noalias() += w * J * J.transpose();
    squares += w * m.r * m.r;
  });
  *weighted_squares = squares;
  return H;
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
    const Eigen::Matrix<double, 3, 2> B = tangent_basis(p.t);
    const Eigen::Vector3d u = B.col(0), v = B.col(1);
    const Eigen::Matrix<double, 5, 9> Dt = parameter_derivatives(p, u, v, K_inv);

    // Gauss-Newton normal equations, upper triangle of H (row by row) and g.
    double h[15] = {}, gv[5] = {};
    const JacobianPass pass(F, Dt);
    for_each_match(pass, x_a, x_b, index, count, [&](const MatchTerms& m) {
      if (first) cost += half_rho(m.e * m.e / m.gg, delta);
      const double w = irls_weight(m.r * m.r, delta);
      int slot = 0;
      for (int row = 0; row < 5; ++row) {
        const double wj = w * m.J[row];
        gv[row] += wj * m.r;
        for (int col = row; col < 5; ++col) h[slot++] += wj * m.J[col];
      }
    });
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
