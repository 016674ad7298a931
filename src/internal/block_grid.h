// A uniform grid over a point set, for neighbourhoods of about a given size: a point's
// neighbours are the other points in the 3 x 3 cells around its own.
#ifndef MVFILTER_INTERNAL_BLOCK_GRID_H_
#define MVFILTER_INTERNAL_BLOCK_GRID_H_

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstddef>

#include "internal/scratch.h"
#include "mvfilter/types.h"

namespace mvfilter {
namespace internal {

class BlockGrid {
 public:
  BlockGrid(const Points2& points, double cell) : points_(points) {
    lo_ = points[0];
    Point2 hi = points[0];
    for (const Point2& p : points) {
      lo_ = lo_.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    cell_ = cell;
    cols_ = cells((hi.x() - lo_.x()) / cell_);
    rows_ = cells((hi.y() - lo_.y()) / cell_);
    start_.assign(static_cast<std::size_t>(cols_ * rows_) + 1, 0);
    ScratchVector<int> cell_of(points.size());
    for (std::size_t j = 0; j < points.size(); ++j) {
      cell_of[j] = row(points[j].y()) * cols_ + col(points[j].x());
      ++start_[static_cast<std::size_t>(cell_of[j]) + 1];
    }
    for (std::size_t c = 1; c < start_.size(); ++c) start_[c] += start_[c - 1];
    order_.resize(points.size());
    ScratchVector<int> fill(start_.begin(), start_.end() - 1);
    for (std::size_t j = 0; j < points.size(); ++j)
      order_[static_cast<std::size_t>(fill[static_cast<std::size_t>(cell_of[j])]++)] =
          static_cast<int>(j);
  }

  // The cells, row-major: cell_count() of them, each with the points that fall in it.
  int cell_count() const { return cols_ * rows_; }
  int cell_size(int cell) const {
    return start_[static_cast<std::size_t>(cell) + 1] - start_[static_cast<std::size_t>(cell)];
  }
  template <typename Visit>
  void for_each_in_cell(int cell, Visit visit) const {
    for (int e = start_[static_cast<std::size_t>(cell)];
         e < start_[static_cast<std::size_t>(cell) + 1]; ++e)
      visit(order_[static_cast<std::size_t>(e)]);
  }
  // Calls visit(j) for every point j in the 3 x 3 cells around `cell`, its own points included.
  template <typename Visit>
  void for_each_in_block(int cell, Visit visit) const {
    const int c = cell % cols_, r = cell / cols_;
    for (int y = std::max(r - 1, 0); y <= std::min(r + 1, rows_ - 1); ++y) {
      const std::size_t first = static_cast<std::size_t>(y * cols_ + std::max(c - 1, 0));
      const std::size_t last = static_cast<std::size_t>(y * cols_ + std::min(c + 1, cols_ - 1));
      for (int e = start_[first]; e < start_[last + 1]; ++e)
        visit(order_[static_cast<std::size_t>(e)]);
    }
  }

  // Calls visit(j) for every point j != i in the 3 x 3 cells around point i's.
  template <typename Visit>
  void for_each_neighbour(int i, Visit visit) const {
    const Point2& p = points_[static_cast<std::size_t>(i)];
    for_each_in_block(row(p.y()) * cols_ + col(p.x()), [&](int j) {
      if (j != i) visit(j);
    });
  }

 private:
  // Cells for a spread of `span` cells, 1 to kMaxCellsPerSide (the comparisons keep a NaN out of
  // the conversion).
  static int cells(double span) {
    return span >= 0.0 && span < kMaxCellsPerSide - 1 ? static_cast<int>(span) + 1
           : span >= 0.0                              ? kMaxCellsPerSide
                                                      : 1;
  }
  static int index(double v, int count) {
    return v >= 0.0 && v < count ? static_cast<int>(v) : v >= count ? count - 1 : 0;
  }
  int col(double x) const { return index((x - lo_.x()) / cell_, cols_); }
  int row(double y) const { return index((y - lo_.y()) / cell_, rows_); }

  // At most this many cells per side (a larger grid only for a radius far below the spread).
  static constexpr int kMaxCellsPerSide = 1024;
  const Points2& points_;
  Point2 lo_;
  double cell_ = 1.0;
  int cols_ = 1, rows_ = 1;
  ScratchVector<int> start_, order_;
};

// The cell side for which a 3 x 3 block holds `per_block` of the points (at least one) at their
// mean density over their bounding box; 0 when the box cannot be gridded (coordinates too far
// apart).
inline double block_cell_for(const Points2& points, int per_block) {
  Point2 lo = points[0], hi = points[0];
  for (const Point2& p : points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const Eigen::Vector2d extent = (hi - lo).cwiseMax(Eigen::Vector2d::Constant(1.0));
  const double cell =
      std::sqrt(extent.x() * extent.y() * per_block / (9.0 * static_cast<double>(points.size())));
  return cell > 0.0 && std::isfinite(cell) ? cell : 0.0;
}

}  // namespace internal
}  // namespace mvfilter

#endif  // MVFILTER_INTERNAL_BLOCK_GRID_H_
