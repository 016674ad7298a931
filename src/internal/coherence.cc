#include "internal/coherence.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

#include "internal/scratch.h"

namespace mvfilter {
namespace internal {
namespace {

// A uniform grid over a point set; a point's neighbours are the other points in the 3 x 3 cells
// around its own.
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

  // Calls visit(j) for every point j != i in the 3 x 3 cells around point i's.
  template <typename Visit>
  void for_each_neighbour(int i, Visit visit) const {
    const Point2& p = points_[static_cast<std::size_t>(i)];
    const int c = col(p.x()), r = row(p.y());
    for (int y = std::max(r - 1, 0); y <= std::min(r + 1, rows_ - 1); ++y) {
      const std::size_t first = static_cast<std::size_t>(y * cols_ + std::max(c - 1, 0));
      const std::size_t last = static_cast<std::size_t>(y * cols_ + std::min(c + 1, cols_ - 1));
      for (int e = start_[first]; e < start_[last + 1]; ++e) {
        const int j = order_[static_cast<std::size_t>(e)];
        if (j != i) visit(j);
      }
    }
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

}  // namespace

Relabelled label_coherent_motion(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& F,
                                 const std::vector<double>& sampson_px, double sigma_px,
                                 const std::vector<double>& scales, std::vector<Verdict>* verdicts,
                                 std::vector<double>* offsets) {
  const std::size_t n = x_a.size();
  offsets->assign(n, std::numeric_limits<double>::quiet_NaN());
  if (n <= static_cast<std::size_t>(kCoherenceMinNeighbours) || !(sigma_px > 0.0) ||
      !std::isfinite(sigma_px))
    return {};
  ScratchVector<double> offset(n), sigma(n);
  Point2 lo = x_a[0], hi = x_a[0];
  for (std::size_t i = 0; i < n; ++i) {
    // The side of the epipolar line: the sign of x_b^T F x_a.
    const Eigen::Vector3d line = F * x_a[i].homogeneous();
    const double side = line.x() * x_b[i].x() + line.y() * x_b[i].y() + line.z();
    offset[i] = side < 0.0 ? -sampson_px[i] : sampson_px[i];
    sigma[i] = sigma_px * (scales.empty() ? 1.0 : scales[i]);
    lo = lo.cwiseMin(x_a[i]);
    hi = hi.cwiseMax(x_a[i]);
  }
  // Cells sized so that a 3 x 3 block holds kCoherenceNeighbours matches at the pair's mean
  // density.
  const Eigen::Vector2d extent = (hi - lo).cwiseMax(Eigen::Vector2d::Constant(1.0));
  const double cell =
      std::sqrt(extent.x() * extent.y() * kCoherenceNeighbours / (9.0 * static_cast<double>(n)));
  if (!(cell > 0.0) || !std::isfinite(cell)) return {};  // coordinates too far apart to grid
  const BlockGrid grid(x_a, cell);
  // Relabelled only after every test, so that each match is judged on the first verdicts.
  ScratchVector<std::size_t> coherent;
  for (std::size_t i = 0; i < n; ++i) {
    const Verdict v = (*verdicts)[i];
    if (v != Verdict::kEpipolarOutlier && v != Verdict::kMotionVectorOutlier) continue;
    const double side = offset[i] > 0.0 ? 1.0 : -1.0;
    const double window = std::max(2.0 * sigma[i], kCoherenceAgreement * std::abs(offset[i]));
    int neighbours = 0, agreeing = 0;
    double sum = 0.0;
    grid.for_each_neighbour(static_cast<int>(i), [&](int j) {
      const std::size_t k = static_cast<std::size_t>(j);
      ++neighbours;
      const bool agrees = side * offset[k] > sigma[k] && std::abs(offset[k] - offset[i]) < window;
      agreeing += agrees;
      sum += agrees ? offset[k] : 0.0;
    });
    if (neighbours < kCoherenceMinNeighbours || 2 * agreeing < neighbours ||
        agreeing < kCoherenceMinNeighbours)
      continue;
    coherent.push_back(i);
    (*offsets)[i] = sum / agreeing;
  }
  Relabelled relabelled;
  for (std::size_t i : coherent) {
    ++((*verdicts)[i] == Verdict::kEpipolarOutlier ? relabelled.epipolar
                                                   : relabelled.motion_vector);
    (*verdicts)[i] = Verdict::kCoherentMotion;
  }
  return relabelled;
}

}  // namespace internal
}  // namespace mvfilter
