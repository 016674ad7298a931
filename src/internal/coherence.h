// Why a match was rejected: alone, or as part of a spatially coherent group.
//
// Keypoint noise is independent from match to match; the displacement of deforming tissue or of
// a moving instrument is shared by neighbouring matches. So a rejected match's neighbours in
// image A tell the two apart. On rigid surroundings a neighbour sits more than one sigma off its
// epipolar line, on a given side, with probability 0.16, and its offset is unrelated to the
// rejected match's; on a coherent group most neighbours sit on the match's side, by about its
// offset. A match rejected by the epipolar or the motion-vector test becomes
// Verdict::kCoherentMotion when at least half of its neighbours (and at least 4) are such
// agreeing neighbours: more than one sigma off on its side, within max(2 sigma, half its
// offset) of its offset. Its group's offset is their mean offset. Neighbours are the matches in
// the 3 x 3 grid cells around its own, the cells sized so that such a block holds 8 matches at
// the pair's mean density. Counts, not sums of offsets: a mismatch among the neighbours, hundreds
// of pixels off, counts once.
#ifndef MVFILTER_INTERNAL_COHERENCE_H_
#define MVFILTER_INTERNAL_COHERENCE_H_

#include <Eigen/Core>
#include <vector>

#include "mvfilter/types.h"

namespace mvfilter {
namespace internal {

// Matches per neighbourhood at the pair's mean density.
constexpr int kCoherenceNeighbours = 8;
// At least this many neighbours, and as many agreeing ones. Under rigid noise a neighbour agrees
// with probability below 0.16; 4 of 8 then happen with probability 0.01, before the offset
// window, which most of them miss.
constexpr int kCoherenceMinNeighbours = 4;
// An agreeing neighbour's offset is within this share of the match's own offset (or 2 of its
// sigmas): a mismatch among a coherent group has an offset of its own.
constexpr double kCoherenceAgreement = 0.5;

// Relabels, in *verdicts, the kEpipolarOutlier and kMotionVectorOutlier matches that belong to a
// coherent group as kCoherentMotion, and writes their group's offset into *offsets (size N, NaN
// elsewhere). A match's offset is its Sampson distance to F (sampson_px, pixels, as the gate and
// sigma measure it), signed by the side of its epipolar line (the sign of x_b^T F x_a: F's
// convention; only agreement between matches matters). sigma_px: the keypoint noise of a match
// of scale 1; scales: empty or one noise scale per match. Returns how many it relabelled, by the
// verdict they had.
struct Relabelled {
  int epipolar = 0, motion_vector = 0;
};
Relabelled label_coherent_motion(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& F,
                                 const std::vector<double>& sampson_px, double sigma_px,
                                 const std::vector<double>& scales, std::vector<Verdict>* verdicts,
                                 std::vector<double>* offsets);

}  // namespace internal
}  // namespace mvfilter

#endif  // MVFILTER_INTERNAL_COHERENCE_H_
