// Small robust statistics shared by the stages.
#ifndef MVFILTER_INTERNAL_STATISTICS_H_
#define MVFILTER_INTERNAL_STATISTICS_H_

#include <algorithm>
#include <vector>

namespace mvfilter {
namespace internal {

// The upper median of v (v reordered); `empty` when v is empty.
inline double median_in_place(std::vector<double>* v, double empty) {
  if (v->empty()) return empty;
  const auto mid = v->begin() + static_cast<std::ptrdiff_t>(v->size() / 2);
  std::nth_element(v->begin(), mid, v->end());
  return *mid;
}

}  // namespace internal
}  // namespace mvfilter

#endif  // MVFILTER_INTERNAL_STATISTICS_H_
