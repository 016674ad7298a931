#include "internal/motion_consistency.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "internal/scratch.h"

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

// The matches sorted into cells of side r, the radius holding kMotionNeighbours at the mean
// density over A's bounding box, so that every match within r of one lies in the 3 x 3 cells
// around its own. Each cell's matches are stored together (counting sort, row-major) as
// position in A and displacement, so that a row of three cells is one contiguous span.
class MotionGrid {
 public:
  MotionGrid(const Points2& x_a, const Points2& x_b) : n_(x_a.size()) {
    if (n_ < 2) return;
    Point2 lo = x_a[0], hi = x_a[0];
    for (const Point2& p : x_a) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    const Eigen::Vector2d extent = (hi - lo).cwiseMax(Eigen::Vector2d::Constant(1.0));
    const double r = std::sqrt(extent.x() * extent.y() * kMotionNeighbours /
                               (3.14159265358979323846 * static_cast<double>(n_)));
    if (!(r > 0.0) || !std::isfinite(r)) return;  // coordinates too far apart to grid
    r_sq_ = static_cast<float>(r * r);
    cols_ = cell_count((hi.x() - lo.x()) / r);
    rows_ = cell_count((hi.y() - lo.y()) / r);
    start_.assign(static_cast<std::size_t>(cols_) * rows_ + 1, 0);
    cell_.resize(n_);
    for (std::size_t i = 0; i < n_; ++i) {
      cell_[i] = cell_index((x_a[i].y() - lo.y()) / r, rows_) * cols_ +
                 cell_index((x_a[i].x() - lo.x()) / r, cols_);
      ++start_[static_cast<std::size_t>(cell_[i]) + 1];
    }
    for (std::size_t c = 1; c < start_.size(); ++c) start_[c] += start_[c - 1];
    sorted_.resize(n_);
    slot_.resize(n_);
    ScratchVector<int> fill(start_.begin(), start_.end() - 1);
    for (std::size_t i = 0; i < n_; ++i) {
      slot_[i] = fill[static_cast<std::size_t>(cell_[i])]++;
      const Point2 d = x_b[i] - x_a[i];
      const Entry entry{static_cast<float>(x_a[i].x()), static_cast<float>(x_a[i].y()),
                        static_cast<float>(d.x()), static_cast<float>(d.y())};
      // Beyond float's range a match would not count as its own neighbour (inf - inf): no grid.
      if (!std::isfinite(entry.x) || !std::isfinite(entry.y) || !std::isfinite(entry.dx) ||
          !std::isfinite(entry.dy)) {
        sorted_.clear();
        return;
      }
      sorted_[static_cast<std::size_t>(slot_[i])] = entry;
    }
  }

  bool usable() const { return !sorted_.empty(); }
  float radius_squared() const { return r_sq_; }

  // Of the other matches within r of match i in this grid's image, how many there are, and how
  // many of them also lie within sqrt(other_r_sq) of it in the other image (usable() only).
  struct Close {
    int here = 0, both = 0;
  };
  Close close(std::size_t i, float other_r_sq) const {
    Close count;
    scan(i, [&](const Entry& e, const Entry& o) {
      const float ax = o.x - e.x, ay = o.y - e.y;
      const float bx = ax + (o.dx - e.dx), by = ay + (o.dy - e.dy);  // in the other image
      const int here = static_cast<int>(ax * ax + ay * ay <= r_sq_);
      count.here += here;
      count.both += here & static_cast<int>(bx * bx + by * by <= other_r_sq);
    });
    --count.here;  // not itself
    --count.both;
    return count;
  }

  // Match i's support (usable() only).
  int support(std::size_t i) const {
    int count = 0;
    scan(i, [&](const Entry& e, const Entry& o) {
      const float ax = o.x - e.x, ay = o.y - e.y, mx = o.dx - e.dx, my = o.dy - e.dy;
      // Without a branch: about half of the candidates fail one of the two tests, in no
      // predictable order.
      count += static_cast<int>(ax * ax + ay * ay <= r_sq_) &
               static_cast<int>(mx * mx + my * my <= r_sq_);
    });
    return count - 1;  // not itself
  }

 private:
  struct Entry {  // float: differences of pixel coordinates, compared with r^2
    float x, y, dx, dy;
  };
  // visit(match i's entry, candidate) for every match in the 3 x 3 cells around match i's (the
  // cells of a row are one contiguous span), i itself included.
  template <typename Visit>
  void scan(std::size_t i, Visit&& visit) const {
    const Entry& e = sorted_[static_cast<std::size_t>(slot_[i])];
    const int c = cell_[i] % cols_, row = cell_[i] / cols_;
    const int c0 = std::max(c - 1, 0), c1 = std::min(c + 1, cols_ - 1);
    for (int y = std::max(row - 1, 0); y <= std::min(row + 1, rows_ - 1); ++y) {
      const int end = start_[static_cast<std::size_t>(y * cols_ + c1) + 1];
      for (int k = start_[static_cast<std::size_t>(y * cols_ + c0)]; k < end; ++k)
        visit(e, sorted_[static_cast<std::size_t>(k)]);
    }
  }
  std::size_t n_;
  float r_sq_ = 0.0f;
  int cols_ = 1, rows_ = 1;
  ScratchVector<int> start_, cell_, slot_;
  ScratchVector<Entry> sorted_;
};

// Of max_queries matches drawn from `seed` (all of them when there are fewer), the share with less
// than kMinConsistentSupport support. Random probes: an even stride can alias with a regular
// structure of the input.
double inconsistent_share(const MotionGrid& grid, std::size_t n, int max_queries,
                          std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<std::size_t> pick(0, n - 1);
  const int queries = static_cast<int>(std::min<std::size_t>(n, max_queries));
  int inconsistent = 0;
  for (int q = 0; q < queries; ++q)
    inconsistent +=
        grid.support(queries == static_cast<int>(n) ? static_cast<std::size_t>(q) : pick(rng)) <
        kMinConsistentSupport;
  return static_cast<double>(inconsistent) / queries;
}

// The ranking from the grid's supports (see rank_by_motion_consistency).
std::vector<int> rank(const MotionGrid& grid, std::size_t n, std::uint64_t seed) {
  ScratchVector<int> support(n, 0);
  if (grid.usable())
    for (std::size_t i = 0; i < n; ++i) support[i] = grid.support(i);
  // A seeded random order first, so that within one support the order carries no structure of
  // the input (a list sorted by position or by detector response).
  ScratchVector<int> shuffled(n);
  for (std::size_t k = 0; k < n; ++k) shuffled[k] = static_cast<int>(k);
  std::mt19937_64 rng(seed);
  std::shuffle(shuffled.begin(), shuffled.end(), rng);
  // A counting sort by support, highest first; within a support the shuffled order.
  const int top = support.empty() ? 0 : *std::max_element(support.begin(), support.end());
  std::vector<int> first(static_cast<std::size_t>(top) + 2, 0);  // by top - support
  for (int s : support) ++first[static_cast<std::size_t>(top - s) + 1];
  for (std::size_t k = 1; k < first.size(); ++k) first[k] += first[k - 1];
  std::vector<int> order(n);
  for (int i : shuffled) {
    const std::size_t slot = static_cast<std::size_t>(top - support[static_cast<std::size_t>(i)]);
    order[static_cast<std::size_t>(first[slot]++)] = i;
  }
  return order;
}

}  // namespace

LocalStructure local_structure(const Points2& x_a, const Points2& x_b) {
  LocalStructure s;
  const MotionGrid in_a(x_a, x_b), in_b(x_b, x_a);
  const std::size_t n = x_a.size();
  if (!in_a.usable() || !in_b.usable()) return s;
  double pairs_a = 0.0, pairs_b = 0.0, both = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const MotionGrid::Close a = in_a.close(i, in_b.radius_squared());
    pairs_a += a.here;
    both += a.both;
    pairs_b += in_b.close(i, 0.0f).here;
  }
  // Under a random pairing, a given pair of matches is close in B with probability
  // pairs_b / (n (n - 1)) whichever pair it is, so the count of pairs close in both images has
  // this mean whatever the layout of either image.
  const double nd = static_cast<double>(n);
  s.pairs_close_in_both = both / 2.0;  // the counts above are of ordered pairs
  s.chance_mean = pairs_a * pairs_b / (nd * (nd - 1.0)) / 2.0;
  return s;
}

bool has_local_structure(const Points2& x_a, const Points2& x_b, double sigmas) {
  const LocalStructure s = local_structure(x_a, x_b);
  return s.pairs_close_in_both >
         s.chance_mean + sigmas * std::sqrt(kStructureDispersion * s.chance_mean);
}

std::vector<int> rank_by_motion_consistency(const Points2& x_a, const Points2& x_b,
                                            std::uint64_t seed) {
  return rank(MotionGrid(x_a, x_b), x_a.size(), seed);
}

std::vector<int> rank_when_inconsistent(const Points2& x_a, const Points2& x_b, std::uint64_t seed,
                                        int max_queries, double min_share) {
  const MotionGrid grid(x_a, x_b);
  if (!grid.usable() || max_queries < 1 ||
      inconsistent_share(grid, x_a.size(), max_queries, seed) < min_share)
    return {};
  return rank(grid, x_a.size(), seed);
}

}  // namespace internal
}  // namespace mvfilter
