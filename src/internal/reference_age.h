// A video frame's reference, chosen for its baseline.
//
// Between neighbouring frames of a video the camera moves by a pixel or a few, and the tissue's
// own motion and the keypoints' noise are of the same size: the pair cannot tell the camera's
// motion from the rest (its translation direction is barely determined), so what moves on its own
// passes the epipolar and motion-vector tests. An older reference has the longer baseline that
// can tell them apart. The reference ages are the powers of two a = 1, 2, 4, ... within the bound
// (SequenceOptions::max_reference_age); with m(a) the median displacement |x_b - x_a| of the
// pair's matches and P the parallax wanted (SequenceOptions::reference_parallax_px), the age
// sought is the youngest with m(a) >= P, or the oldest when none reaches it. A camera moves
// smoothly, so the search starts at the previous frame's age and moves by at most one octave a
// frame, matching at most two pairs:
//
//   m(a) >= P:  a / 2 when m(a / 2) >= P as well, else a;
//   m(a) <  P:  2a when 2a is within the bound and its pair has matches, else a.
//
// A still camera (m(a) below the no-motion bound, DegeneracyOptions::no_motion_px) has no
// baseline at any age, and an older reference only loses what moved: the age is then 1. A pair
// with too few matches to judge (a probe that is not usable) is not chosen: from an unusable
// age the search steps down an octave, and it steps up only to a usable one.
#ifndef MVFILTER_INTERNAL_REFERENCE_AGE_H_
#define MVFILTER_INTERNAL_REFERENCE_AGE_H_

#include <functional>

namespace mvfilter {
namespace internal {

struct ReferenceProbe {
  bool usable = false;          // enough matches to judge the pair
  double median_motion_px = 0;  // m(a)
};

// The reference age for this frame (see above). last_age: the previous frame's result (any
// value >= 1; it is rounded down to a power of two); bound >= 1: the oldest age available;
// probe(a) matches the pair of age a. Returns a power of two in [1, bound].
int choose_reference_age(int last_age, int bound, double parallax_px, double still_px,
                         const std::function<ReferenceProbe(int)>& probe);

}  // namespace internal
}  // namespace mvfilter

#endif  // MVFILTER_INTERNAL_REFERENCE_AGE_H_
