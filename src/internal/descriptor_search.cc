#include "internal/descriptor_search.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

namespace mvfilter {
namespace internal {
namespace {

// The number of differing bits between two descriptors of `Words` 64-bit words (ORB's 32 bytes:
// 4), or of `bytes` bytes when Words is 0; inlined into each version of the search below.
template <int Words>
inline int hamming(const std::uint64_t* a, const std::uint64_t* b, int bytes) {
  int d = 0;
  if constexpr (Words > 0) {
    for (int k = 0; k < Words; ++k) d += __builtin_popcountll(a[k] ^ b[k]);
  } else {
    const int words = bytes / 8;
    for (int k = 0; k < words; ++k) d += __builtin_popcountll(a[k] ^ b[k]);
    const auto* pa = reinterpret_cast<const std::uint8_t*>(a + words);
    const auto* pb = reinterpret_cast<const std::uint8_t*>(b + words);
    for (int k = 0; k < bytes % 8; ++k)
      d += __builtin_popcount(static_cast<unsigned>(pa[k] ^ pb[k]));
  }
  return d;
}

// Candidates come from within the radius; rivals for the ratio test from within this many radii.
// Without them, a window holds too few rivals and the ratio test passes more duplicate detections
// of one corner (other pyramid levels, a few pixels off); with 2 radii its precision matched the
// brute-force search's on the test textures.
constexpr double kRivalReach = 2.0;
// Grid cells are this many per radius: a query scans the cells that its reach touches, and
// smaller cells waste fewer distance tests on keypoints in the corners beyond the reach.
constexpr double kCellsPerRadius = 2;

// A feature set's descriptors as rows of 64-bit words, in a given order of its keypoints.
struct WordRows {
  std::size_t words = 0;  // per row, rounded up
  std::vector<std::uint64_t> data;
  const std::uint64_t* row(std::size_t k) const { return data.data() + k * words; }
};

WordRows copy_rows(const cv::Mat& descriptors, const std::vector<int>& order) {
  WordRows rows;
  const std::size_t bytes = static_cast<std::size_t>(descriptors.cols);
  rows.words = (bytes + 7) / 8;
  rows.data.assign(order.size() * rows.words, 0);
  for (std::size_t k = 0; k < order.size(); ++k)
    std::memcpy(rows.data.data() + k * rows.words, descriptors.ptr<std::uint8_t>(order[k]), bytes);
  return rows;
}

// Keypoints sorted into square cells, row-major: cell c holds entries start[c] .. start[c + 1] of
// `order` (indices into the keypoints), so that a row of cells is one contiguous span.
struct Grid {
  float min_x = 0, min_y = 0, max_x = 0, max_y = 0;
  double cell = 1;
  int cols = 1, rows = 1;
  std::vector<int> start;
  std::vector<int> order;
  int col_of(double x) const { return clamp_cell((x - min_x) / cell, cols); }
  int row_of(double y) const { return clamp_cell((y - min_y) / cell, rows); }
  static int clamp_cell(double v, int count) {
    return std::clamp(static_cast<int>(std::floor(v)), 0, count - 1);
  }
};

// keypoints: not empty.
Grid make_grid(const std::vector<cv::KeyPoint>& keypoints, double cell) {
  Grid g;
  g.cell = cell;
  g.min_x = g.max_x = keypoints[0].pt.x;
  g.min_y = g.max_y = keypoints[0].pt.y;
  for (const cv::KeyPoint& k : keypoints) {
    g.min_x = std::min(g.min_x, k.pt.x);
    g.min_y = std::min(g.min_y, k.pt.y);
    g.max_x = std::max(g.max_x, k.pt.x);
    g.max_y = std::max(g.max_y, k.pt.y);
  }
  g.cols = static_cast<int>(std::min(4096.0, (g.max_x - g.min_x) / cell)) + 1;
  g.rows = static_cast<int>(std::min(4096.0, (g.max_y - g.min_y) / cell)) + 1;
  // Counting sort; within a cell the keypoints keep their order.
  g.start.assign(static_cast<std::size_t>(g.rows * g.cols) + 1, 0);
  std::vector<int> cell_index(keypoints.size());
  for (std::size_t j = 0; j < keypoints.size(); ++j) {
    cell_index[j] = g.row_of(keypoints[j].pt.y) * g.cols + g.col_of(keypoints[j].pt.x);
    ++g.start[static_cast<std::size_t>(cell_index[j]) + 1];
  }
  for (std::size_t c = 1; c < g.start.size(); ++c) g.start[c] += g.start[c - 1];
  g.order.resize(keypoints.size());
  std::vector<int> fill(g.start.begin(), g.start.end() - 1);
  for (std::size_t j = 0; j < keypoints.size(); ++j)
    g.order[static_cast<std::size_t>(fill[static_cast<std::size_t>(cell_index[j])]++)] =
        static_cast<int>(j);
  return g;
}

// The search through the train grid. Queries go in the order of their own cells, so that
// neighbouring queries scan the same train entries while they are in the cache. Always inlined
// into the two builds below, so that each compiles it for its own target.
//
// Two phases per query. The window's cells come first: they hold every candidate, so after them
// the best and the second within the radius are final, and a query whose best fails the ratio
// test against that second fails it whatever the rivals are. Only the other queries scan the
// rest of the rival reach, and they stop after a row once a rival has failed them. Within the
// window the cells go row by row as in one scan of the reach, so that of equally distant
// candidates the same one comes first and is kept.
template <int Words>
__attribute__((always_inline)) inline std::vector<Nearest> search(const OrbFeatures& query,
                                                                  const OrbFeatures& train,
                                                                  double radius, double ratio) {
  const auto& tk = train.keypoints;
  const Grid grid = make_grid(tk, radius / kCellsPerRadius);
  const int bytes = query.descriptors.cols;
  const WordRows train_rows = copy_rows(train.descriptors, grid.order);
  struct Entry {
    float x, y;
    int index;  // into train
  };
  std::vector<Entry> sorted(tk.size());
  for (std::size_t k = 0; k < tk.size(); ++k) {
    const cv::Point2f& p = tk[static_cast<std::size_t>(grid.order[k])].pt;
    sorted[k] = Entry{p.x, p.y, grid.order[k]};
  }
  const std::vector<int> query_order = make_grid(query.keypoints, radius).order;
  const WordRows query_rows = copy_rows(query.descriptors, query_order);

  const float r2 = static_cast<float>(radius * radius);
  const double reach = kRivalReach * radius;
  const float rival_r2 = static_cast<float>(reach * reach);
  constexpr int kFar = std::numeric_limits<int>::max();
  std::vector<Nearest> nearest(query.keypoints.size());
  for (std::size_t q = 0; q < query_order.size(); ++q) {
    const std::size_t i = static_cast<std::size_t>(query_order[q]);
    const cv::Point2f& p = query.keypoints[i].pt;
    if (p.x + radius < grid.min_x || p.x - radius > grid.max_x || p.y + radius < grid.min_y ||
        p.y - radius > grid.max_y)
      continue;
    // The window's cells, widened by more than the float rounding of a squared distance, so
    // that no keypoint the distance test puts within the radius lies outside them.
    const double slack = 1e-5 * (std::abs(p.x) + std::abs(p.y) + radius);
    const int w_c0 = grid.col_of(p.x - radius - slack), w_c1 = grid.col_of(p.x + radius + slack);
    const int w_r0 = grid.row_of(p.y - radius - slack), w_r1 = grid.row_of(p.y + radius + slack);
    const int c0 = grid.col_of(p.x - reach), c1 = grid.col_of(p.x + reach);
    const int r0 = grid.row_of(p.y - reach), r1 = grid.row_of(p.y + reach);
    // The two nearest within the radius and the nearest rival, kept without branches on the
    // data: a distance outside its ring counts as kFar.
    int best = kFar, second = kFar, best_index = -1, rival = kFar;
    const std::uint64_t* d = query_rows.row(q);
    auto scan = [&](int r, int from_col, int to_col) {
      const std::size_t row = static_cast<std::size_t>(r * grid.cols);
      const int end = grid.start[row + static_cast<std::size_t>(to_col) + 1];
      int b = best, s = second, b_index = best_index, v = rival;  // in registers in the loop
      for (int k = grid.start[row + static_cast<std::size_t>(from_col)]; k < end; ++k) {
        const Entry& e = sorted[static_cast<std::size_t>(k)];
        const float dx = e.x - p.x, dy = e.y - p.y;
        const float d2 = dx * dx + dy * dy;
        const int distance = hamming<Words>(d, train_rows.row(static_cast<std::size_t>(k)), bytes);
        const int in = d2 <= r2 ? distance : kFar;
        const int out = d2 > r2 && d2 <= rival_r2 ? distance : kFar;
        s = std::min(s, std::max(b, in));
        b_index = in < b ? e.index : b_index;
        b = std::min(b, in);
        v = std::min(v, out);
      }
      best = b;
      second = s;
      best_index = b_index;
      rival = v;
    };
    for (int r = w_r0; r <= w_r1; ++r) scan(r, w_c0, w_c1);
    auto fails = [&](int rival_distance) {
      const int s = std::min(second, rival_distance);
      return s != kFar && !(best < ratio * s);
    };
    if (ratio > 0.0 && best != kFar && !fails(kFar)) {
      for (int r = r0; r <= r1 && !fails(rival); ++r) {
        if (r < w_r0 || r > w_r1) {
          scan(r, c0, c1);
        } else {
          if (c0 < w_c0) scan(r, c0, w_c0 - 1);
          if (w_c1 < c1) scan(r, w_c1 + 1, c1);
        }
      }
    }
    Nearest in_window;
    in_window.best = best_index;
    in_window.best_distance = best;
    // A rival beyond the window still counts for the ratio test, as in the brute-force search.
    in_window.second_distance = std::min(second, rival);
    nearest[i] = in_window;
  }
  return nearest;
}

// ORB's 32-byte rows unrolled, any other length looped.
__attribute__((always_inline)) inline std::vector<Nearest> search_any(const OrbFeatures& query,
                                                                      const OrbFeatures& train,
                                                                      double radius, double ratio) {
  if (query.descriptors.cols == 32) return search<4>(query, train, radius, ratio);
  return search<0>(query, train, radius, ratio);
}

std::vector<Nearest> search_portable(const OrbFeatures& query, const OrbFeatures& train,
                                     double radius, double ratio) {
  return search_any(query, train, radius, ratio);
}

#if defined(__x86_64__) && defined(__GNUC__)
#define MVFILTER_HAVE_POPCNT_BUILD 1
__attribute__((target("popcnt"))) std::vector<Nearest> search_popcnt(const OrbFeatures& query,
                                                                     const OrbFeatures& train,
                                                                     double radius, double ratio) {
  return search_any(query, train, radius, ratio);
}
#endif

}  // namespace

// The build for the CPU, chosen once at the first call (not by an ifunc resolver, which runs
// before a sanitizer's runtime is up and crashes an instrumented executable).
std::vector<Nearest> windowed_nearest(const OrbFeatures& query, const OrbFeatures& train,
                                      double radius, double ratio) {
#ifdef MVFILTER_HAVE_POPCNT_BUILD
  static const bool popcnt = [] {
    __builtin_cpu_init();
    return __builtin_cpu_supports("popcnt") != 0;
  }();
  if (popcnt) return search_popcnt(query, train, radius, ratio);
#endif
  return search_portable(query, train, radius, ratio);
}

}  // namespace internal
}  // namespace mvfilter
