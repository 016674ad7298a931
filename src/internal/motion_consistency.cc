#include "internal/motion_consistency.h"

#include <algorithm>
#include <cmath>

namespace mvfilter {
namespace internal {
namespace {

// At most this many grid cells per side (a larger grid only for a radius far below the spread).
constexpr int kMaxCellsPerSide = 1024;

int cell_count(double span) {  // 1 .. kMaxCellsPerSide; the comparisons keep a NaN out
  return span >= 0.0 && span < kMaxCellsPerSide - 1 ? static_cast<int>(span) + 1
         : span >= 0.0                              ? kMaxCellsPerSide
                                                    : 1;
}
int cell_index(double v, int count) {
  return v >= 0.0 && v < count ? static_cast<int>(v) : v >= count ? count - 1 : 0;
}

}  // namespace

std::vector<int> motion_support(const Points2& x_a, const Points2& x_b) {
  const std::size_t n = x_a.size();
  std::vector<int> support(n, 0);
  if (n < 2) return support;
  Point2 lo = x_a[0], hi = x_a[0];
  for (const Point2& p : x_a) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  // The radius holding kMotionNeighbours matches at the mean density over A's bounding box.
  const Eigen::Vector2d extent = (hi - lo).cwiseMax(Eigen::Vector2d::Constant(1.0));
  const double r = std::sqrt(extent.x() * extent.y() * kMotionNeighbours /
                             (3.14159265358979323846 * static_cast<double>(n)));
  if (!(r > 0.0) || !std::isfinite(r)) return support;  // coordinates too far apart to grid

  // Cells of side r, so that every match within r of one lies in the 3 x 3 cells around its
  // own. The matches are sorted into the cells (counting sort, row-major) and copied there as
  // position in A and displacement, so that a row of three cells is one contiguous span.
  const int cols = cell_count((hi.x() - lo.x()) / r), rows = cell_count((hi.y() - lo.y()) / r);
  std::vector<int> start(static_cast<std::size_t>(cols) * rows + 1, 0), cell(n);
  for (std::size_t i = 0; i < n; ++i) {
    cell[i] = cell_index((x_a[i].y() - lo.y()) / r, rows) * cols +
              cell_index((x_a[i].x() - lo.x()) / r, cols);
    ++start[static_cast<std::size_t>(cell[i]) + 1];
  }
  for (std::size_t c = 1; c < start.size(); ++c) start[c] += start[c - 1];
  struct Entry {  // float: differences of pixel coordinates, compared with r^2
    float x, y, dx, dy;
  };
  std::vector<Entry> sorted(n);
  std::vector<int> slot(n);
  {
    std::vector<int> fill(start.begin(), start.end() - 1);
    for (std::size_t i = 0; i < n; ++i) {
      slot[i] = fill[static_cast<std::size_t>(cell[i])]++;
      const Point2 d = x_b[i] - x_a[i];
      sorted[static_cast<std::size_t>(slot[i])] =
          Entry{static_cast<float>(x_a[i].x()), static_cast<float>(x_a[i].y()),
                static_cast<float>(d.x()), static_cast<float>(d.y())};
    }
  }
  const float r_sq = static_cast<float>(r * r);
  for (std::size_t i = 0; i < n; ++i) {
    const Entry& e = sorted[static_cast<std::size_t>(slot[i])];
    const int c = cell[i] % cols, row = cell[i] / cols;
    const int c0 = std::max(c - 1, 0), c1 = std::min(c + 1, cols - 1);
    int count = 0;
    for (int y = std::max(row - 1, 0); y <= std::min(row + 1, rows - 1); ++y) {
      const int end = start[static_cast<std::size_t>(y * cols + c1) + 1];
      for (int k = start[static_cast<std::size_t>(y * cols + c0)]; k < end; ++k) {
        const Entry& o = sorted[static_cast<std::size_t>(k)];
        const float ax = o.x - e.x, ay = o.y - e.y, mx = o.dx - e.dx, my = o.dy - e.dy;
        // Without a branch: about half of the candidates fail one of the two tests, in no
        // predictable order.
        count += static_cast<int>(ax * ax + ay * ay <= r_sq) &
                 static_cast<int>(mx * mx + my * my <= r_sq);
      }
    }
    support[i] = count - 1;  // not itself
  }
  return support;
}

std::vector<int> rank_by_motion_consistency(const Points2& x_a, const Points2& x_b) {
  const std::vector<int> support = motion_support(x_a, x_b);
  // A counting sort by support, highest first; within a support the input order.
  const int top = support.empty() ? 0 : *std::max_element(support.begin(), support.end());
  std::vector<int> first(static_cast<std::size_t>(top) + 2, 0);  // by top - support
  for (int s : support) ++first[static_cast<std::size_t>(top - s) + 1];
  for (std::size_t k = 1; k < first.size(); ++k) first[k] += first[k - 1];
  std::vector<int> order(support.size());
  for (std::size_t i = 0; i < support.size(); ++i)
    order[static_cast<std::size_t>(first[static_cast<std::size_t>(top - support[i])]++)] =
        static_cast<int>(i);
  return order;
}

}  // namespace internal
}  // namespace mvfilter
