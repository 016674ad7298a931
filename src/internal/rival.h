// The search for a second geometry among the matches a selection rejected
// (Options::rival_share, Selection::rival).
#ifndef MVFILTER_INTERNAL_RIVAL_H_
#define MVFILTER_INTERNAL_RIVAL_H_

#include <Eigen/Core>
#include <optional>
#include <vector>

#include "mvfilter/select.h"
#include "mvfilter/types.h"

namespace mvfilter {
namespace internal {

// At most this many RANSAC samples: a rival is a group of similar size, at least rival_share of
// the matches within the gate, so it is a large share of those outside and needs few samples.
constexpr int kRivalSamples = 200;
// A rival holds at least this many matches whatever the share asks.
constexpr int kMinRivalMatches = 16;

// The calibrated geometry with the most support among the matches outside the epipolar gate of
// `s` (Verdict::kEpipolarOutlier), when it holds at least options.rival_share of the matches
// within the gate (s.counts.final_epipolar) and kMinRivalMatches, and more than random matches
// can (chance_support); scored with the gate s applied (s.epsilon_px). s: a kOk selection.
std::optional<RivalGeometry> find_rival(const Points2& x_a, const Points2& x_b,
                                        const Eigen::Matrix3d& K, const Selection& s,
                                        const Options& options,
                                        const std::vector<double>& distances);

}  // namespace internal
}  // namespace mvfilter

#endif  // MVFILTER_INTERNAL_RIVAL_H_
