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

void neighbour_statistics(const BlockGrid& grid, const double* values, std::size_t count,
                          int min_neighbours, double* median, double* spread) {
  std::fill(median, median + count, std::numeric_limits<double>::quiet_NaN());
  std::fill(spread, spread + count, std::numeric_limits<double>::quiet_NaN());
  // The points of one cell share their neighbours but for themselves: each one's are the cell's
  // block (its 3 x 3 cells) without it. Removing one value x from the sorted block v[0 .. n)
  // leaves the upper median of n - 1 values at h = (n - 1) / 2, which is v[h] when x > v[h] and
  // v[h + 1] otherwise. So a block gives every point of its cell its median from two order
  // statistics, and its MAD in the same way from the two order statistics of the block's
  // deviations from that median: the values that the per-point medians would give.
  ScratchVector<double> block, deviation;
  for (int c = 0; c < grid.cell_count(); ++c) {
    if (grid.cell_size(c) == 0) continue;
    block.clear();
    grid.for_each_in_block(c, [&](int k) { block.push_back(values[static_cast<std::size_t>(k)]); });
    const std::size_t n = block.size();
    if (n < static_cast<std::size_t>(min_neighbours) + 1) continue;
    const std::size_t h = (n - 1) / 2;
    const double v_h = kth_smallest(block.data(), n, h);
    const double v_h1 =
        *std::min_element(block.begin() + static_cast<std::ptrdiff_t>(h) + 1, block.end());
    // The two medians a point of the cell can have, and for each the order statistics h and
    // h + 1 of the block's deviations from it (computed when a point needs them).
    const double centre[2] = {v_h, v_h1};
    double d_h[2] = {}, d_h1[2] = {};
    bool done[2] = {false, false};
    grid.for_each_in_cell(c, [&](int i) {
      const std::size_t at = static_cast<std::size_t>(i);
      const double x = values[at];
      const int which = x > v_h ? 0 : 1;
      if (!done[which]) {
        deviation.resize(n);
        for (std::size_t j = 0; j < n; ++j) deviation[j] = std::abs(block[j] - centre[which]);
        d_h[which] = kth_smallest(deviation.data(), n, h);
        d_h1[which] = *std::min_element(deviation.begin() + static_cast<std::ptrdiff_t>(h) + 1,
                                        deviation.end());
        done[which] = true;
      }
      const double d = std::abs(x - centre[which]);
      median[at] = centre[which];
      spread[at] = 1.4826 * (d > d_h[which] ? d_h[which] : d_h1[which]);
    });
  }
}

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
  ScratchVector<double> median(at.size()), spread(at.size());
  neighbour_statistics(grid, rho.data(), at.size(), kDepthMinNeighbours, median.data(),
                       spread.data());
  std::vector<double> spreads;
  for (double w : spread)
    if (!std::isnan(w)) spreads.push_back(w);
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
