// The gates before and after RANSAC: data that cannot carry a two-view geometry (too few
// matches, identical or collinear points, parallel rays, no motion), and support that random
// matches could give. Each is a data outcome, a status, never an exception.
#ifndef MVFILTER_INTERNAL_GATES_H_
#define MVFILTER_INTERNAL_GATES_H_

#include <Eigen/Core>

#include "mvfilter/select.h"
#include "mvfilter/types.h"

namespace mvfilter {
namespace internal {

// kOk, or the status that makes estimation pointless: kTooFewMatches, kDegenerate (a point
// spread or a ray spread below min_spread_px), kNoMotion (median |x_b - x_a| below
// no_motion_px). Above 256 matches the spreads and the median are taken over an even subsample.
Status check_pair(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& K,
                  const DegeneracyOptions& options);

// The most support an epipolar model of random matches has; a model's support is significant
// when it exceeds this. A random x_b falls within epsilon of a given epipolar line with
// probability p ~ 2 epsilon L / A, with A the area of the B points' bounding box and L its
// diagonal (the longest line through it). Beyond the minimal sample of s matches (which a model
// always fits), the support must exceed the binomial mean of the other n - s matches by
// significance_sigmas standard deviations, plus s again for the maximum that RANSAC takes over
// many random models.
double chance_support(const Points2& x_b, const Options& options);

}  // namespace internal
}  // namespace mvfilter

#endif  // MVFILTER_INTERNAL_GATES_H_
