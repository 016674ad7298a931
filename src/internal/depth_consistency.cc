#include "internal/depth_consistency.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

#include "internal/block_grid.h"
#include "internal/scratch.h"
#include "internal/statistics.h"

namespace mvfilter {
namespace internal {

namespace {

// inverse_depth() with the pose's homographies: x_b(rho) ~ H x_a + rho c, H = K R K^-1 (the
// point at infinity) and c = K t (the epipole).
bool inverse_depth_on_line(const Point2& x_a, const Point2& x_b, const Eigen::Matrix3d& H,
                           const Eigen::Vector3d& c, double* rho, double* px_per_rho) {
  const Eigen::Vector3d a = H * x_a.homogeneous();
  const Eigen::Vector3d y = x_b.homogeneous();
  const Eigen::Vector3d yc = y.cross(c);
  const double yc2 = yc.squaredNorm();
  if (!(yc2 > 0.0)) return false;
  double r = -y.cross(a).dot(yc) / yc2;  // algebraic: y x (a + rho c) = 0 in least squares
  Eigen::Vector2d J = Eigen::Vector2d::Zero();
  for (int it = 0; it < 2; ++it) {
    const double w = a.z() + r * c.z();
    if (!(std::abs(w) > 1e-12)) return false;
    const Eigen::Vector2d x = (a.head<2>() + r * c.head<2>()) / w;
    J = (c.head<2>() * a.z() - a.head<2>() * c.z()) / (w * w);
    const double jj = J.squaredNorm();
    if (!(jj > 0.0) || !std::isfinite(jj)) return false;
    r -= J.dot(x - x_b) / jj;
  }
  if (!std::isfinite(r)) return false;
  *rho = r;
  *px_per_rho = J.norm();
  return true;
}

}  // namespace

bool inverse_depth(const Point2& x_a, const Point2& x_b, const Eigen::Matrix3d& K,
                   const Pose& b_from_a, double* rho, double* px_per_rho) {
  return inverse_depth_on_line(x_a, x_b, K * b_from_a.R * K.inverse(), K * b_from_a.t, rho,
                               px_per_rho);
}

int flag_depth_outliers(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& K,
                        const Pose& b_from_a, double sigma_px, double sigmas,
                        std::vector<Verdict>* verdicts, Mask* keep) {
  if (!(sigma_px > 0.0) || !std::isfinite(sigma_px)) return 0;
  const Eigen::Matrix3d H = K * b_from_a.R * K.inverse();
  const Eigen::Vector3d c = K * b_from_a.t;
  // The kept, tested matches with an observed depth.
  ScratchVector<std::size_t> tested;
  ScratchVector<double> rho, sd;
  Points2 at;
  for (std::size_t i = 0; i < x_a.size(); ++i) {
    if ((*verdicts)[i] != Verdict::kKept) continue;
    double r = 0.0, along = 0.0;
    if (!inverse_depth_on_line(x_a[i], x_b[i], H, c, &r, &along) || !(along > 0.0)) continue;
    tested.push_back(i);
    rho.push_back(r);
    sd.push_back(M_SQRT2 * sigma_px / along);
    at.push_back(x_a[i]);
  }
  if (at.size() <= static_cast<std::size_t>(kDepthMinNeighbours)) return 0;
  const double cell = block_cell_for(at, kDepthNeighbours);
  if (cell == 0.0) return 0;
  const BlockGrid grid(at, cell);
  // Each match's neighbourhood: the median and the MAD-sigma of its neighbours' inverse depths
  // (NaN with too few neighbours).
  ScratchVector<double> median(at.size()), spread(at.size());
  std::vector<double> near, spreads;
  for (std::size_t j = 0; j < at.size(); ++j) {
    near.clear();
    grid.for_each_neighbour(static_cast<int>(j),
                            [&](int k) { near.push_back(rho[static_cast<std::size_t>(k)]); });
    median[j] = spread[j] = std::numeric_limits<double>::quiet_NaN();
    if (near.size() < static_cast<std::size_t>(kDepthMinNeighbours)) continue;
    median[j] = median_in_place(&near, 0.0);  // reorders `near`, which then holds the deviations
    for (double& v : near) v = std::abs(v - median[j]);
    spread[j] = 1.4826 * median_in_place(&near, 0.0);
    spreads.push_back(spread[j]);
  }
  // A spread from a few neighbours can come out near zero by chance; none is taken below the
  // pair's median spread.
  const double least_spread = median_in_place(&spreads, 0.0);
  ScratchVector<std::size_t> inconsistent;
  for (std::size_t j = 0; j < at.size(); ++j) {
    if (std::isnan(median[j])) continue;
    const double w = std::max(spread[j], least_spread);
    if (std::abs(rho[j] - median[j]) > sigmas * std::sqrt(sd[j] * sd[j] + w * w))
      inconsistent.push_back(tested[j]);
  }
  for (std::size_t i : inconsistent) {
    (*verdicts)[i] = Verdict::kDepthOutlier;
    (*keep)[i] = 0;
  }
  return static_cast<int>(inconsistent.size());
}

}  // namespace internal
}  // namespace mvfilter
