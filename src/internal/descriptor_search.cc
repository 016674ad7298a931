#include "internal/descriptor_search.h"

#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#endif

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

constexpr int kFar = std::numeric_limits<int>::max();

// One query's running result: the two nearest within the radius and the nearest rival.
struct Running {
  int best = kFar, second = kFar, best_index = -1, rival = kFar;
};

// The reverse search folded into the forward one: per train entry (in the train grid's order),
// the smallest distance to a query within the radius and that query's rank, the rank breaking
// ties as the scan order of a search the other way does (see search() below). Null arrays:
// no reverse search.
struct Reverse {
  int* distance = nullptr;  // kFar: no query within the radius yet
  int* rank = nullptr;
  int query_rank = 0;  // the current query's
};
constexpr int kNoRank = std::numeric_limits<int>::max();

// The scan over spans of train entries, one entry at a time. Each entry's ring (window, rival,
// neither) selects its distance without a branch: a distance outside its ring counts as kFar.
template <int Words>
class ScalarKernel {
  struct Entry {
    float x, y;
    int index;  // into train
  };

 public:
  ScalarKernel(const OrbFeatures& train, const Grid& grid)
      : words_(copy_rows(train.descriptors, grid.order)), bytes_(train.descriptors.cols) {
    entries_.resize(grid.order.size());
    for (std::size_t k = 0; k < grid.order.size(); ++k) {
      const cv::Point2f& p = train.keypoints[static_cast<std::size_t>(grid.order[k])].pt;
      entries_[k] = Entry{p.x, p.y, grid.order[k]};
    }
  }

  // One query at p with descriptor words d.
  class Probe {
   public:
    Probe(const ScalarKernel& kernel, cv::Point2f p, const std::uint64_t* d, float r2,
          float rival_r2, Reverse reverse)
        : kernel_(kernel), p_(p), d_(d), r2_(r2), rival_r2_(rival_r2), reverse_(reverse) {}

    // Entries from .. end - 1.
    void scan(int from, int end) {
      // The running values in locals, so that they stay in registers in the loop.
      int best = run_.best, second = run_.second, best_index = run_.best_index;
      int rival = run_.rival;
      for (int k = from; k < end; ++k) {
        const Entry& e = kernel_.entries_[static_cast<std::size_t>(k)];
        const float dx = e.x - p_.x, dy = e.y - p_.y;
        const float d2 = dx * dx + dy * dy;
        const int distance =
            hamming<Words>(d_, kernel_.words_.row(static_cast<std::size_t>(k)), kernel_.bytes_);
        const int in = d2 <= r2_ ? distance : kFar;
        const int out = d2 > r2_ && d2 <= rival_r2_ ? distance : kFar;
        second = std::min(second, std::max(best, in));
        best_index = in < best ? e.index : best_index;
        best = std::min(best, in);
        rival = std::min(rival, out);
        if (reverse_.distance != nullptr) {
          int& entry_distance = reverse_.distance[k];
          int& entry_rank = reverse_.rank[k];
          if (in < entry_distance ||
              (in == entry_distance && in != kFar && reverse_.query_rank < entry_rank)) {
            entry_distance = in;
            entry_rank = reverse_.query_rank;
          }
        }
      }
      run_ = Running{best, second, best_index, rival};
    }
    Running result() const { return run_; }
    int rival() const { return run_.rival; }

   private:
    const ScalarKernel& kernel_;
    cv::Point2f p_;
    const std::uint64_t* d_;
    float r2_, rival_r2_;
    Reverse reverse_;
    Running run_;
  };
  Probe probe(cv::Point2f p, const std::uint64_t* d, float r2, float rival_r2,
              Reverse reverse) const {
    return Probe(*this, p, d, r2, rival_r2, reverse);
  }

 private:
  WordRows words_;
  int bytes_ = 0;
  std::vector<Entry> entries_;
};

// The search through the train grid. Queries go in the order of their own cells, so that
// neighbouring queries scan the same train entries while they are in the cache. Always inlined
// into the builds below, so that each compiles it for its own target.
//
// Two phases per query. The window's cells come first: they hold every candidate, so after them
// the best and the second within the radius are final, and a query whose best fails the ratio
// test against that second fails it whatever the rivals are. Only the other queries scan the
// rest of the rival reach, and they stop after a row once a rival has failed them. Within the
// window the cells go row by row as in one scan of the reach, so that of equally distant
// candidates the same one comes first and is kept.
//
// With `reverse`, every distance within the radius also goes to its train entry, which keeps the
// nearest query. A search the other way would visit the same pairs: the window is symmetric, and
// so are the squared distance's float arithmetic and the Hamming distance. That search keeps, of
// equally near queries, the first in the order of a train grid built over the queries, so a
// query's rank in that grid breaks the ties here.
template <class Kernel>
__attribute__((always_inline)) inline std::vector<Nearest> search(const OrbFeatures& query,
                                                                  const OrbFeatures& train,
                                                                  double radius, double ratio,
                                                                  std::vector<Nearest>* reverse) {
  const Grid grid = make_grid(train.keypoints, radius / kCellsPerRadius);
  const Kernel kernel(train, grid);
  const std::vector<int> query_order = make_grid(query.keypoints, radius).order;
  const WordRows query_rows = copy_rows(query.descriptors, query_order);
  // The reverse search's order of the queries, and its running results per train entry.
  std::vector<int> reverse_order, query_rank, entry_distance, entry_rank;
  if (reverse != nullptr) {
    reverse_order = make_grid(query.keypoints, radius / kCellsPerRadius).order;
    query_rank.resize(reverse_order.size());
    for (std::size_t k = 0; k < reverse_order.size(); ++k)
      query_rank[static_cast<std::size_t>(reverse_order[k])] = static_cast<int>(k);
    entry_distance.assign(grid.order.size(), kFar);
    entry_rank.assign(grid.order.size(), kNoRank);
  }

  const float r2 = static_cast<float>(radius * radius);
  const double reach = kRivalReach * radius;
  const float rival_r2 = static_cast<float>(reach * reach);
  std::vector<Nearest> nearest(query.keypoints.size());
  for (std::size_t q = 0; q < query_order.size(); ++q) {
    const std::size_t i = static_cast<std::size_t>(query_order[q]);
    const cv::Point2f p = query.keypoints[i].pt;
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
    Reverse to_train;
    if (reverse != nullptr)
      to_train = Reverse{entry_distance.data(), entry_rank.data(), query_rank[i]};
    auto probe = kernel.probe(p, query_rows.row(q), r2, rival_r2, to_train);
    auto scan = [&](int r, int from_col, int to_col) {
      const std::size_t row = static_cast<std::size_t>(r * grid.cols);
      probe.scan(grid.start[row + static_cast<std::size_t>(from_col)],
                 grid.start[row + static_cast<std::size_t>(to_col) + 1]);
    };
    for (int r = w_r0; r <= w_r1; ++r) scan(r, w_c0, w_c1);
    auto fails = [&](const Running& run, int rival) {
      const int s = std::min(run.second, rival);
      return s != kFar && !(run.best < ratio * s);
    };
    // The window holds every candidate: its best and second are final.
    const Running window = probe.result();
    if (ratio > 0.0 && window.best != kFar && !fails(window, kFar)) {
      for (int r = r0; r <= r1; ++r) {
        if (fails(window, probe.rival())) break;
        if (r < w_r0 || r > w_r1) {
          scan(r, c0, c1);
        } else {
          if (c0 < w_c0) scan(r, c0, w_c0 - 1);
          if (w_c1 < c1) scan(r, w_c1 + 1, c1);
        }
      }
    }
    Nearest in_window;
    in_window.best = window.best_index;
    in_window.best_distance = window.best;
    // A rival beyond the window still counts for the ratio test, as in the brute-force search.
    in_window.second_distance = std::min(window.second, probe.rival());
    nearest[i] = in_window;
  }
  if (reverse != nullptr) {
    reverse->assign(train.keypoints.size(), Nearest{});
    for (std::size_t k = 0; k < grid.order.size(); ++k) {
      if (entry_rank[k] == kNoRank) continue;
      Nearest& n = (*reverse)[static_cast<std::size_t>(grid.order[k])];
      n.best = reverse_order[static_cast<std::size_t>(entry_rank[k])];
      n.best_distance = entry_distance[k];
    }
  }
  return nearest;
}

// ORB's 32-byte rows unrolled, any other length looped.
__attribute__((always_inline)) inline std::vector<Nearest> search_scalar(
    const OrbFeatures& query, const OrbFeatures& train, double radius, double ratio,
    std::vector<Nearest>* reverse) {
  if (query.descriptors.cols == 32)
    return search<ScalarKernel<4>>(query, train, radius, ratio, reverse);
  return search<ScalarKernel<0>>(query, train, radius, ratio, reverse);
}

std::vector<Nearest> search_portable(const OrbFeatures& query, const OrbFeatures& train,
                                     double radius, double ratio, std::vector<Nearest>* reverse) {
  return search_scalar(query, train, radius, ratio, reverse);
}

#if defined(__x86_64__) && defined(__GNUC__)
#define MVFILTER_HAVE_X86_BUILDS 1
__attribute__((target("popcnt"))) std::vector<Nearest> search_popcnt(
    const OrbFeatures& query, const OrbFeatures& train, double radius, double ratio,
    std::vector<Nearest>* reverse) {
  return search_scalar(query, train, radius, ratio, reverse);
}

#define MVFILTER_AVX512 "avx512f,avx512vl,avx512bw,avx512vpopcntdq,popcnt"

// The scan eight entries at a time (AVX-512, ORB's 32-byte rows only): the entries' positions
// and descriptor words are stored by column, so that one register holds one word of eight
// descriptors, and the eight distances come from four XORs and four population counts. Each
// lane keeps its own best, second and nearest rival; entries reach a lane in the order of the
// scan, so a lane keeps the earlier of two equal bests, as the scalar scan does. The lanes merge
// when the result is read: the best of all, the earliest entry on a tie, and the second smallest
// of every lane's best and second.
class Avx512Kernel {
 public:
  __attribute__((target(MVFILTER_AVX512)))
  Avx512Kernel(const OrbFeatures& train, const Grid& grid) {
    const std::size_t n = grid.order.size();
    x_.resize(n);
    y_.resize(n);
    index_.resize(n);
    for (auto& w : words_) w.resize(n);
    for (std::size_t k = 0; k < n; ++k) {
      const std::size_t j = static_cast<std::size_t>(grid.order[k]);
      x_[k] = train.keypoints[j].pt.x;
      y_[k] = train.keypoints[j].pt.y;
      index_[k] = grid.order[k];
      std::uint64_t row[4];
      std::memcpy(row, train.descriptors.ptr<std::uint8_t>(static_cast<int>(j)), sizeof(row));
      for (int w = 0; w < 4; ++w) words_[w][k] = row[w];
    }
  }

  // One query at p with descriptor words d: its words and position in every lane.
  class Probe {
   public:
    __attribute__((target(MVFILTER_AVX512)))
    Probe(const Avx512Kernel& kernel, cv::Point2f p, const std::uint64_t* d, float r2,
          float rival_r2, Reverse reverse)
        : kernel_(kernel),
          reverse_(reverse),
          px_(_mm256_set1_ps(p.x)),
          py_(_mm256_set1_ps(p.y)),
          window_(_mm256_set1_ps(r2)),
          reach_(_mm256_set1_ps(rival_r2)),
          best_(_mm256_set1_epi32(kFar)),
          second_(best_),
          rival_(best_),
          best_entry_(_mm256_set1_epi32(std::numeric_limits<int>::max())) {
      for (int w = 0; w < 4; ++w) q_[w] = _mm512_set1_epi64(static_cast<long long>(d[w]));
    }

    // Entries from .. end - 1.
    __attribute__((target(MVFILTER_AVX512))) void scan(int from, int end) {
      const __m256i far = _mm256_set1_epi32(kFar);
      const __m256i lane_offsets = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
      const __m256i query_rank = _mm256_set1_epi32(reverse_.query_rank);
      __m256i best = best_, second = second_, rival = rival_, best_entry = best_entry_;
      for (int k = from; k < end; k += 8) {
        const __mmask8 lanes = end - k >= 8 ? static_cast<__mmask8>(0xFF)
                                            : static_cast<__mmask8>((1u << (end - k)) - 1);
        const __m256 dx = _mm256_sub_ps(_mm256_maskz_loadu_ps(lanes, kernel_.x_.data() + k), px_);
        const __m256 dy = _mm256_sub_ps(_mm256_maskz_loadu_ps(lanes, kernel_.y_.data() + k), py_);
        const __m256 d2 = _mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy));
        const __mmask8 in = _mm256_mask_cmp_ps_mask(lanes, d2, window_, _CMP_LE_OQ);
        const __mmask8 out = _mm256_mask_cmp_ps_mask(
            _mm256_mask_cmp_ps_mask(lanes, d2, window_, _CMP_GT_OQ), d2, reach_, _CMP_LE_OQ);
        const __m512i sum = _mm512_add_epi64(_mm512_add_epi64(differing_bits(lanes, 0, k, q_[0]),
                                                              differing_bits(lanes, 1, k, q_[1])),
                                             _mm512_add_epi64(differing_bits(lanes, 2, k, q_[2]),
                                                              differing_bits(lanes, 3, k, q_[3])));
        const __m256i distance = _mm512_maskz_cvtepi64_epi32(lanes, sum);
        const __m256i in_distance = _mm256_mask_blend_epi32(in, far, distance);
        rival = _mm256_min_epi32(rival, _mm256_mask_blend_epi32(out, far, distance));
        second = _mm256_min_epi32(second, _mm256_max_epi32(best, in_distance));
        const __mmask8 better = _mm256_cmplt_epi32_mask(in_distance, best);
        best_entry = _mm256_mask_blend_epi32(better, best_entry,
                                             _mm256_add_epi32(_mm256_set1_epi32(k), lane_offsets));
        best = _mm256_min_epi32(best, in_distance);
        if (reverse_.distance != nullptr) {  // each entry within the radius keeps its nearest
          int* entry_distance = reverse_.distance + k;
          int* entry_rank = reverse_.rank + k;
          const __m256i held = _mm256_maskz_loadu_epi32(in, entry_distance);
          const __mmask8 closer = _mm256_mask_cmplt_epi32_mask(in, distance, held);
          const __mmask8 earlier =
              _mm256_mask_cmplt_epi32_mask(_mm256_mask_cmpeq_epi32_mask(in, distance, held),
                                           query_rank, _mm256_maskz_loadu_epi32(in, entry_rank));
          _mm256_mask_storeu_epi32(entry_distance, closer | earlier, distance);
          _mm256_mask_storeu_epi32(entry_rank, closer | earlier, query_rank);
        }
      }
      best_ = best;
      second_ = second;
      rival_ = rival;
      best_entry_ = best_entry;
    }

    // The lanes merged.
    __attribute__((target(MVFILTER_AVX512))) Running result() const {
      Running run;
      run.best = smallest(best_);
      // Of the lanes holding that best, the earliest entry; its lane's best is not a second.
      const __m256i max = _mm256_set1_epi32(std::numeric_limits<int>::max());
      const int entry = smallest(_mm256_mask_blend_epi32(
          _mm256_cmpeq_epi32_mask(best_, _mm256_set1_epi32(run.best)), max, best_entry_));
      const __m256i others =
          _mm256_mask_blend_epi32(_mm256_cmpeq_epi32_mask(best_entry_, _mm256_set1_epi32(entry)),
                                  best_, _mm256_set1_epi32(kFar));
      run.second = smallest(_mm256_min_epi32(others, second_));
      run.best_index = run.best == kFar ? -1 : kernel_.index_[static_cast<std::size_t>(entry)];
      run.rival = smallest(rival_);
      return run;
    }

    __attribute__((target(MVFILTER_AVX512))) int rival() const { return smallest(rival_); }

   private:
    // The differing bits between query word w and word w of entries k .. k + 7.
    __attribute__((target(MVFILTER_AVX512))) __m512i differing_bits(__mmask8 lanes, int w, int k,
                                                                    __m512i q) const {
      return _mm512_popcnt_epi64(
          _mm512_xor_si512(_mm512_maskz_loadu_epi64(lanes, kernel_.words_[w].data() + k), q));
    }
    __attribute__((target(MVFILTER_AVX512))) static int smallest(__m256i v) {
      __m128i m = _mm_min_epi32(_mm256_castsi256_si128(v), _mm256_extracti128_si256(v, 1));
      m = _mm_min_epi32(m, _mm_shuffle_epi32(m, 0x4E));
      m = _mm_min_epi32(m, _mm_shuffle_epi32(m, 0xB1));
      return _mm_cvtsi128_si32(m);
    }

    const Avx512Kernel& kernel_;
    Reverse reverse_;
    __m256 px_, py_, window_, reach_;
    __m512i q_[4];
    __m256i best_, second_, rival_;  // per lane
    __m256i best_entry_;             // per lane, the entry holding its best
  };
  __attribute__((target(MVFILTER_AVX512))) Probe probe(cv::Point2f p, const std::uint64_t* d,
                                                       float r2, float rival_r2,
                                                       Reverse reverse) const {
    return Probe(*this, p, d, r2, rival_r2, reverse);
  }

 private:
  std::vector<float> x_, y_;
  std::vector<int> index_;
  std::vector<std::uint64_t> words_[4];  // word w of every entry's descriptor
};

__attribute__((target(MVFILTER_AVX512))) std::vector<Nearest> search_avx512(
    const OrbFeatures& query, const OrbFeatures& train, double radius, double ratio,
    std::vector<Nearest>* reverse) {
  return search<Avx512Kernel>(query, train, radius, ratio, reverse);
}
#endif

}  // namespace

bool search_build_available(SearchBuild build) {
  switch (build) {
    case SearchBuild::kPortable:
      return true;
#ifdef MVFILTER_HAVE_X86_BUILDS
    case SearchBuild::kPopcnt: {
      static const bool popcnt = [] {
        __builtin_cpu_init();
        return __builtin_cpu_supports("popcnt") != 0;
      }();
      return popcnt;
    }
    case SearchBuild::kAvx512: {
      static const bool avx512 = [] {
        __builtin_cpu_init();
        return __builtin_cpu_supports("popcnt") && __builtin_cpu_supports("avx512f") &&
               __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512bw") &&
               __builtin_cpu_supports("avx512vpopcntdq");
      }();
      return avx512;
    }
#else
    case SearchBuild::kPopcnt:
    case SearchBuild::kAvx512:
      return false;
#endif
  }
  return false;
}

std::vector<Nearest> windowed_nearest(const OrbFeatures& query, const OrbFeatures& train,
                                      double radius, double ratio, SearchBuild build,
                                      std::vector<Nearest>* reverse) {
#ifdef MVFILTER_HAVE_X86_BUILDS
  if (build == SearchBuild::kAvx512 && query.descriptors.cols == 32)
    return search_avx512(query, train, radius, ratio, reverse);
  if (build != SearchBuild::kPortable) return search_popcnt(query, train, radius, ratio, reverse);
#endif
  return search_portable(query, train, radius, ratio, reverse);
}

// The fastest build for the CPU, chosen once at the first call (not by an ifunc resolver, which
// runs before a sanitizer's runtime is up and crashes an instrumented executable).
std::vector<Nearest> windowed_nearest(const OrbFeatures& query, const OrbFeatures& train,
                                      double radius, double ratio, std::vector<Nearest>* reverse) {
  static const SearchBuild build =
      search_build_available(SearchBuild::kAvx512)   ? SearchBuild::kAvx512
      : search_build_available(SearchBuild::kPopcnt) ? SearchBuild::kPopcnt
                                                     : SearchBuild::kPortable;
  return windowed_nearest(query, train, radius, ratio, build, reverse);
}

}  // namespace internal
}  // namespace mvfilter
