// Small robust statistics shared by the stages.
#ifndef MVFILTER_INTERNAL_STATISTICS_H_
#define MVFILTER_INTERNAL_STATISTICS_H_

#include <algorithm>
#include <cstddef>
#include <vector>

namespace mvfilter {
namespace internal {

// Moves the values of a[lo .. hi) that satisfy `before` to the front, branch-free: a[s] and a[i]
// swap unconditionally and s advances by the test. Returns the end of the front part.
template <typename Before>
std::size_t partition_branch_free(double* a, std::size_t lo, std::size_t hi, Before before) {
  std::size_t s = lo;
  for (std::size_t i = lo; i < hi; ++i) {  // a[lo .. s) before, a[s .. i) not
    const double v = a[i];
    a[i] = a[s];
    a[s] = v;
    s += before(v);
  }
  return s;
}

// The k-th smallest of a[0 .. n) (a reordered), k < n: the value std::nth_element would put at
// a + k. Quickselect with branch-free partitions, so that the hot loop has no data-dependent
// branch: std::nth_element mispredicts about every other comparison on residuals, and the
// medians of the noise estimate run on every pass over the matches.
inline double kth_smallest(double* a, std::size_t n, std::size_t k) {
  std::size_t lo = 0, hi = n;  // k in [lo, hi)
  while (hi - lo > 32) {
    const double x = a[lo], y = a[lo + (hi - lo) / 2], z = a[hi - 1];
    const double pivot = std::max(std::min(x, y), std::min(std::max(x, y), z));  // median of 3
    std::size_t s = partition_branch_free(a, lo, hi, [pivot](double v) { return v < pivot; });
    if (k < s) {
      hi = s;
      continue;
    }
    if (s == lo) {  // pivot is the least value: split off the values equal to it
      s = partition_branch_free(a, lo, hi, [pivot](double v) { return v <= pivot; });
      if (s == lo) break;  // no order among the values (NaN): leave it to std::nth_element
      if (k < s) return pivot;
    }
    lo = s;
  }
  std::nth_element(a + lo, a + k, a + hi);
  return a[k];
}

// The upper median of v (v reordered); `empty` when v is empty. Any vector of doubles.
template <typename Vector>
double median_in_place(Vector* v, double empty) {
  if (v->empty()) return empty;
  return kth_smallest(v->data(), v->size(), v->size() / 2);
}

}  // namespace internal
}  // namespace mvfilter

#endif  // MVFILTER_INTERNAL_STATISTICS_H_
