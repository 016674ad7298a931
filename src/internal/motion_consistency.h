// A ranking of matches by how many of their neighbours move with them, for PROSAC when no
// descriptor distances rank them.
//
// Neighbouring points of a surface move nearly alike between two views: within a small
// neighbourhood, depth, rotation and zoom change the displacement x_b - x_a by about the
// neighbourhood's size or less. A mismatch's point in image B is unrelated to its neighbours',
// so few of them move with it. A match's support is the number of other matches within r of it
// in image A whose displacement differs from its own by at most r, where r is the radius that
// holds kMotionNeighbours matches at the pair's mean density in A. A rigid scene's matches get a
// support near their inlier share times kMotionNeighbours; a mismatch gets the chance that a
// random point in B lands in a disc of radius r, times kMotionNeighbours.
//
// It is a ranking, not a test: matches on an instrument or a deforming region move with their
// neighbours as well, so the ranking puts coherent groups first, rigid or not. RANSAC's
// consensus, not the ranking, decides which group is the rigid geometry.
#ifndef MVFILTER_INTERNAL_MOTION_CONSISTENCY_H_
#define MVFILTER_INTERNAL_MOTION_CONSISTENCY_H_

#include <cstdint>
#include <vector>

#include "mvfilter/types.h"

namespace mvfilter {
namespace internal {

// Matches per neighbourhood in image A at the pair's mean density.
constexpr double kMotionNeighbours = 12.0;

// Indices 0 .. N - 1, the highest support first; within one support a random order drawn from
// `seed`, so that the ranking carries no order of the input (a list sorted by position or by
// detector response would otherwise bias PROSAC's first samples).
std::vector<int> rank_by_motion_consistency(const Points2& x_a, const Points2& x_b,
                                            std::uint64_t seed);

// A match with less support than this has (nearly) no neighbour moving with it: under a rigid
// motion with inlier ratio w it is an inlier with about w * kMotionNeighbours such neighbours, a
// mismatch with well under one.
constexpr int kMinConsistentSupport = 2;

// The same ranking, built only when at least min_share of the matches have less than
// kMinConsistentSupport support (about the outlier ratio), as estimated over all of them or, when
// there are more, over max_queries drawn at random from `seed`; empty otherwise.
std::vector<int> rank_when_inconsistent(const Points2& x_a, const Points2& x_b, std::uint64_t seed,
                                        int max_queries, double min_share);

// Whether the pairing of x_a with x_b has local structure: whether more pairs of matches lie
// close together in both images than a random pairing of the same points puts there. Close
// means within the radius that holds kMotionNeighbours matches at the image's mean density.
// The test is blind to rotation (it compares distances, not displacements); under a zoom by s
// it sees about 1 / s^2 of a rigid group's pairs. Random matches (smoke, a camera cut, a wrong
// pair) have none.
struct LocalStructure {
  double pairs_close_in_both = 0.0;  // unordered pairs of matches close in A and in B
  double chance_mean = 0.0;          // their mean under a random pairing
};
LocalStructure local_structure(const Points2& x_a, const Points2& x_b);

// The variance of the chance count over its mean. The count is nearly Poisson; the factor
// covers the pairs that clusters of keypoints make dependent (throwaway simulation: see the test
// MotionConsistency.RandomMatchesHaveNoLocalStructure).
constexpr double kStructureDispersion = 2.0;

// local_structure()'s count beats its chance mean by more than `sigmas` standard deviations.
bool has_local_structure(const Points2& x_a, const Points2& x_b, double sigmas);

}  // namespace internal
}  // namespace mvfilter

#endif  // MVFILTER_INTERNAL_MOTION_CONSISTENCY_H_
