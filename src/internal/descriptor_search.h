// The descriptor search of match_features() within a window: for each feature of one image, the
// two nearest descriptors among the other image's features near its position. The loop is built
// three times: plain, with the CPU's population-count instruction (x86-64 before x86-64-v2 lacks
// it, and the compiler's portable fallback is a library call per 64 bits), and eight keypoints
// at a time with AVX-512; the first call picks the fastest the CPU has. Within the loop, a
// keypoint's ring (window, rival, neither) selects its distance without a branch: about half of
// the keypoints a query scans fall outside the rival reach, in no predictable pattern, so a
// branch there mispredicts often.
#ifndef MVFILTER_INTERNAL_DESCRIPTOR_SEARCH_H_
#define MVFILTER_INTERNAL_DESCRIPTOR_SEARCH_H_

#include <limits>
#include <vector>

#include "mvfilter/matching.h"

namespace mvfilter {
namespace internal {

// The two nearest descriptors per query: index and distance of the best, distance of the second
// (INT_MAX when there is none).
struct Nearest {
  int best = -1;
  int best_distance = std::numeric_limits<int>::max();
  int second_distance = std::numeric_limits<int>::max();
  void offer(int index, int distance) {
    if (distance < best_distance) {
      second_distance = best_distance;
      best_distance = distance;
      best = index;
    } else if (distance < second_distance) {
      second_distance = distance;
    }
  }
};

// For each query keypoint, the two nearest train descriptors among the train keypoints within
// `radius` pixels; the second also among rivals up to kRivalReach radii (see the .cc). The rivals
// serve Lowe's ratio test with bound `ratio` only: the second distance is exact where the best
// passes the test, and where it fails it is a distance at which it fails (the window's second, or
// the first rival found that fails it). ratio <= 0: no rivals are searched (the best alone is
// wanted, as in a cross check).
//
// With `reverse`, it also receives, for each train keypoint, the nearest query keypoint within the
// radius (best and best_distance; second_distance is not searched and stays INT_MAX): the best of
// windowed_nearest(train, query, radius, 0), ties included, from the same distance tests, which
// is what a cross check needs at the cost of one search instead of two.
std::vector<Nearest> windowed_nearest(const OrbFeatures& query, const OrbFeatures& train,
                                      double radius, double ratio,
                                      std::vector<Nearest>* reverse = nullptr);

// The builds of the search: plain C++, with the population-count instruction, and eight entries
// at a time with AVX-512 (ORB's 32-byte rows; other lengths use the population-count build).
// Every build returns the same result; windowed_nearest() above takes the fastest the CPU has.
enum class SearchBuild { kPortable, kPopcnt, kAvx512 };
bool search_build_available(SearchBuild build);
// build: one that search_build_available() accepts.
std::vector<Nearest> windowed_nearest(const OrbFeatures& query, const OrbFeatures& train,
                                      double radius, double ratio, SearchBuild build,
                                      std::vector<Nearest>* reverse = nullptr);

}  // namespace internal
}  // namespace mvfilter

#endif  // MVFILTER_INTERNAL_DESCRIPTOR_SEARCH_H_
