#include "gms.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace mvfilter {
namespace tools {
namespace {

// One pair of grids, A's shifted by (sx, sy) cells (0 or 0.5), B's fixed: a match's cell in A
// and in B, or -1 outside.
struct Grid {
  int g;
  double cell_ax, cell_ay, cell_bx, cell_by;  // cell sizes, pixels
  double sx, sy;
  int cell(double x, double y, double cw, double ch, double shift_x, double shift_y) const {
    const int cx = static_cast<int>(std::floor(x / cw + shift_x));
    const int cy = static_cast<int>(std::floor(y / ch + shift_y));
    if (cx < 0 || cy < 0 || cx >= g + 1 || cy >= g + 1) return -1;
    return cy * (g + 1) + cx;  // g + 1 per side: a shifted grid has a partial extra cell
  }
};

void run_grid(const Points2& x_a, const Points2& x_b, const Grid& grid, double alpha, Mask* kept) {
  const int side = grid.g + 1, cells = side * side;
  const std::size_t n = x_a.size();
  std::vector<int> ca(n), cb(n);
  // counts[i * cells + j]: matches from cell i of A to cell j of B.
  std::vector<int> counts(static_cast<std::size_t>(cells) * cells, 0), per_cell(cells, 0);
  for (std::size_t m = 0; m < n; ++m) {
    ca[m] = grid.cell(x_a[m].x(), x_a[m].y(), grid.cell_ax, grid.cell_ay, grid.sx, grid.sy);
    cb[m] = grid.cell(x_b[m].x(), x_b[m].y(), grid.cell_bx, grid.cell_by, 0.0, 0.0);
    if (ca[m] < 0 || cb[m] < 0) continue;
    ++counts[static_cast<std::size_t>(ca[m]) * cells + cb[m]];
    ++per_cell[ca[m]];
  }
  // Each A cell's motion (its best B cell) and whether that motion has enough support.
  std::vector<int> best(cells, -1);
  std::vector<char> supported(cells, 0);
  for (int i = 0; i < cells; ++i) {
    if (per_cell[i] == 0) continue;
    const int* row = &counts[static_cast<std::size_t>(i) * cells];
    best[i] = static_cast<int>(std::max_element(row, row + cells) - row);
    const int ix = i % side, iy = i / side, jx = best[i] % side, jy = best[i] / side;
    int support = 0, neighbourhood = 0;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const int ax = ix + dx, ay = iy + dy, bx = jx + dx, by = jy + dy;
        if (ax < 0 || ay < 0 || ax >= side || ay >= side) continue;
        neighbourhood += per_cell[ay * side + ax];
        if (bx < 0 || by < 0 || bx >= side || by >= side) continue;
        support += counts[static_cast<std::size_t>(ay * side + ax) * cells + by * side + bx];
      }
    supported[i] = support > alpha * std::sqrt(neighbourhood / 9.0);
  }
  for (std::size_t m = 0; m < n; ++m)
    if (ca[m] >= 0 && cb[m] == best[ca[m]] && supported[ca[m]]) (*kept)[m] = 1;
}

}  // namespace

Mask gms_inliers(const Points2& x_a, const Points2& x_b, const cv::Size& size_a,
                 const cv::Size& size_b, const GmsOptions& options) {
  Mask kept(x_a.size(), 0);
  if (x_a.empty() || size_a.area() <= 0 || size_b.area() <= 0) return kept;
  const int g = std::max(1, options.grid);
  for (double sx : {0.0, 0.5})
    for (double sy : {0.0, 0.5}) {
      const Grid grid{g,
                      static_cast<double>(size_a.width) / g,
                      static_cast<double>(size_a.height) / g,
                      static_cast<double>(size_b.width) / g,
                      static_cast<double>(size_b.height) / g,
                      sx,
                      sy};
      run_grid(x_a, x_b, grid, options.alpha, &kept);
    }
  return kept;
}

}  // namespace tools
}  // namespace mvfilter
