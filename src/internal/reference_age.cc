#include "internal/reference_age.h"

#include <algorithm>

namespace mvfilter {
namespace internal {

int choose_reference_age(int last_age, int bound, double parallax_px, double still_px,
                         const std::function<ReferenceProbe(int)>& probe) {
  bound = std::max(bound, 1);
  int age = 1;  // the largest power of two within both the previous age and the bound
  while (2 * age <= std::min(std::max(last_age, 1), bound)) age *= 2;
  const ReferenceProbe here = probe(age);
  if (!here.usable) return age > 1 ? age / 2 : 1;  // the previous octave had matches
  if (here.median_motion_px < still_px) return 1;
  if (here.median_motion_px >= parallax_px) {
    if (age == 1) return 1;
    const ReferenceProbe younger = probe(age / 2);
    return younger.usable && younger.median_motion_px >= parallax_px ? age / 2 : age;
  }
  if (2 * age > bound) return age;
  return probe(2 * age).usable ? 2 * age : age;
}

}  // namespace internal
}  // namespace mvfilter
