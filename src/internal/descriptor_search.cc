#include "internal/descriptor_search.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>

namespace mvfilter {
namespace internal {
namespace {

// The number of differing bits in bytes [0, bytes) of a and b; inlined into each version of the
// search below.
inline int hamming(const std::uint8_t* a, const std::uint8_t* b, int bytes) {
  int d = 0;
  int k = 0;
  for (; k + 8 <= bytes; k += 8) {
    std::uint64_t x, y;
    std::memcpy(&x, a + k, 8);
    std::memcpy(&y, b + k, 8);
    d += __builtin_popcountll(x ^ y);
  }
  for (; k < bytes; ++k) d += __builtin_popcount(static_cast<unsigned>(a[k] ^ b[k]));
  return d;
}

// Candidates come from within the radius; rivals for the ratio test from within this many radii.
// Without them, a window holds too few rivals and the ratio test passes more duplicate detections
// of one corner (other pyramid levels, a few pixels off); with 2 radii its precision matched the
// brute-force search's on the test textures.
constexpr double kRivalReach = 2.0;

// The search goes through a grid of radius-sized cells over the train keypoints. Always inlined
// into the two builds below, so that each compiles it for its own target.
__attribute__((always_inline)) inline std::vector<Nearest> search(const OrbFeatures& query,
                                                                  const OrbFeatures& train,
                                                                  double radius) {
  const auto& tk = train.keypoints;
  float min_x = tk[0].pt.x, min_y = tk[0].pt.y, max_x = min_x, max_y = min_y;
  for (const cv::KeyPoint& k : tk) {
    min_x = std::min(min_x, k.pt.x);
    min_y = std::min(min_y, k.pt.y);
    max_x = std::max(max_x, k.pt.x);
    max_y = std::max(max_y, k.pt.y);
  }
  const double cell = radius;
  const int cols = static_cast<int>(std::min(4096.0, (max_x - min_x) / cell)) + 1;
  const int rows = static_cast<int>(std::min(4096.0, (max_y - min_y) / cell)) + 1;
  auto cell_of = [&](double v, double lo, int count) {
    return std::clamp(static_cast<int>(std::floor((v - lo) / cell)), 0, count - 1);
  };
  // Counting sort of the train keypoints into cells, row-major: cell c holds entries
  // start[c] .. start[c + 1] of `sorted`, with each keypoint's position and descriptor copied in
  // that order, so that a row of cells is one contiguous span.
  std::vector<int> start(static_cast<std::size_t>(rows * cols) + 1, 0);
  std::vector<std::size_t> cell_index(tk.size());
  for (std::size_t j = 0; j < tk.size(); ++j) {
    cell_index[j] = static_cast<std::size_t>(cell_of(tk[j].pt.y, min_y, rows) * cols +
                                             cell_of(tk[j].pt.x, min_x, cols));
    ++start[cell_index[j] + 1];
  }
  for (std::size_t c = 1; c < start.size(); ++c) start[c] += start[c - 1];
  const std::size_t bytes = static_cast<std::size_t>(query.descriptors.cols);
  struct Entry {
    float x, y;
    int index;  // into train
  };
  std::vector<Entry> sorted(tk.size());
  std::vector<std::uint8_t> descriptors(tk.size() * bytes);
  {
    std::vector<int> fill(start.begin(), start.end() - 1);
    for (std::size_t j = 0; j < tk.size(); ++j) {
      const std::size_t k = static_cast<std::size_t>(fill[cell_index[j]]++);
      sorted[k] = Entry{tk[j].pt.x, tk[j].pt.y, static_cast<int>(j)};
      std::memcpy(descriptors.data() + k * bytes,
                  train.descriptors.ptr<std::uint8_t>(static_cast<int>(j)), bytes);
    }
  }

  const float r2 = static_cast<float>(radius * radius);
  const double reach = kRivalReach * radius;
  const float rival_r2 = static_cast<float>(reach * reach);
  std::vector<Nearest> nearest(query.keypoints.size());
  for (std::size_t i = 0; i < query.keypoints.size(); ++i) {
    const cv::Point2f& p = query.keypoints[i].pt;
    if (p.x + radius < min_x || p.x - radius > max_x || p.y + radius < min_y ||
        p.y - radius > max_y)
      continue;
    const int c0 = cell_of(p.x - reach, min_x, cols), c1 = cell_of(p.x + reach, min_x, cols);
    const int r0 = cell_of(p.y - reach, min_y, rows), r1 = cell_of(p.y + reach, min_y, rows);
    Nearest in_window;
    Nearest rival;  // the best candidate between radius and reach
    const std::uint8_t* d = query.descriptors.ptr<std::uint8_t>(static_cast<int>(i));
    for (int r = r0; r <= r1; ++r) {
      const int end = start[static_cast<std::size_t>(r * cols + c1) + 1];
      for (int k = start[static_cast<std::size_t>(r * cols + c0)]; k < end; ++k) {
        const Entry& e = sorted[static_cast<std::size_t>(k)];
        const float dx = e.x - p.x, dy = e.y - p.y;
        const float d2 = dx * dx + dy * dy;
        if (d2 > rival_r2) continue;
        const int distance = hamming(d, descriptors.data() + static_cast<std::size_t>(k) * bytes,
                                     static_cast<int>(bytes));
        if (d2 <= r2)
          in_window.offer(e.index, distance);
        else
          rival.offer(e.index, distance);
      }
    }
    // A rival beyond the window still counts for the ratio test, as in the brute-force search.
    if (rival.best >= 0 && rival.best_distance < in_window.second_distance)
      in_window.second_distance = rival.best_distance;
    nearest[i] = in_window;
  }
  return nearest;
}

std::vector<Nearest> search_portable(const OrbFeatures& query, const OrbFeatures& train,
                                     double radius) {
  return search(query, train, radius);
}

#if defined(__x86_64__) && defined(__GNUC__)
#define MVFILTER_HAVE_POPCNT_BUILD 1
__attribute__((target("popcnt"))) std::vector<Nearest> search_popcnt(const OrbFeatures& query,
                                                                     const OrbFeatures& train,
                                                                     double radius) {
  return search(query, train, radius);
}
#endif

}  // namespace

// The build for the CPU, chosen once at the first call (not by an ifunc resolver, which runs
// before a sanitizer's runtime is up and crashes an instrumented executable).
std::vector<Nearest> windowed_nearest(const OrbFeatures& query, const OrbFeatures& train,
                                      double radius) {
#ifdef MVFILTER_HAVE_POPCNT_BUILD
  static const bool popcnt = [] {
    __builtin_cpu_init();
    return __builtin_cpu_supports("popcnt") != 0;
  }();
  if (popcnt) return search_popcnt(query, train, radius);
#endif
  return search_portable(query, train, radius);
}

}  // namespace internal
}  // namespace mvfilter
