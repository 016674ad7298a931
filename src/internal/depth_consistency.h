// A kept match's depth against its neighbours' depths.
//
// Under the pose b_from_a = (R, t), |t| = 1, a match's x_b lies on the epipolar line of x_a at
// the position that the point's inverse depth rho in camera A gives (u = K^-1 x_a, homogeneous):
//
//   x_b ~ K (R u + rho t),
//
// a line from the point at infinity (rho = 0) to the epipole. The epipolar and motion-vector
// tests judge the offset across the line and the direction along it; where along the line x_b
// sits is the point's depth, which they take as it comes. A wrong match that lands near the
// epipolar line of its reference keypoint (repeated texture, a neighbouring corner) passes them
// with a depth of its own. Surfaces are smooth almost everywhere, so a kept match's neighbours in
// image A tell it apart: with rho_i its inverse depth, sd_i the deviation of rho_i (the
// keypoints' noise along the line, sqrt(2) sigma, over the pixels per unit of inverse depth
// |d x_b / d rho| there), and m_i, w_i the median and the MAD-sigma of its neighbours' inverse
// depths, the match is inconsistent when
//
//   |rho_i - m_i| > k sqrt(sd_i^2 + w_i^2).
//
// w_i takes in the neighbours' own noise and the slope of the surface across the neighbourhood;
// it is never taken below the median of all the matches' w_i, since a few neighbours can agree
// closely by chance.
// The neighbours are the kept, tested matches in the 3 x 3 grid cells around the match's own,
// sized for 8 at their mean density over their bounding box, and at least 4 of them; their
// median is that of the side of a depth edge that most of them are on. Where the matches fill
// only part of the box (an endoscope's round field of view, textured patches) a block holds
// more: 30 on average on endo.mp4. Grids resized to the density found, 8 a block, found fewer
// mismatches at the same FP rate on the rendered sequences (0.586 against 0.618 at 4.5). Deforming
// tissue changes its depth smoothly too, so the test leaves it to the other tests: it catches what
// slid along its epipolar line alone.
//
// sd_i uses the noise of a finest-level keypoint for every match, not its pyramid level's
// (MatchPriors::noise_scales). On rendered sequences (seeds 1-3) that finds more of the
// mismatches at the same share of rigid matches: with the levels' noise, 3 deviations gave an FP
// rate of 0.011 and 0.623 of the mismatches rejected, 3.5 gave 0.009 and 0.576; without, 4.5
// (video_select_options()) gives 0.008 and 0.618.
#ifndef MVFILTER_INTERNAL_DEPTH_CONSISTENCY_H_
#define MVFILTER_INTERNAL_DEPTH_CONSISTENCY_H_

#include <Eigen/Core>
#include <vector>

#include "internal/block_grid.h"
#include "mvfilter/types.h"

namespace mvfilter {
namespace internal {

// Neighbours per block at the kept matches' mean density, and the fewest that judge a match.
constexpr int kDepthNeighbours = 8;
constexpr int kDepthMinNeighbours = 4;

// The inverse depth rho of x_a in camera A from x_b (Gauss-Newton on the pixel distance along
// the line, from the algebraic solution), and |d x_b / d rho| there, pixels per unit of inverse
// depth. Returns false where the pair does not observe the depth (x_b on the epipole, a line of
// no length).
bool inverse_depth(const Point2& x_a, const Point2& x_b, const Eigen::Matrix3d& K,
                   const Pose& b_from_a, double* rho, double* px_per_rho);

// For each point j of the grid: median[j] and spread[j], the upper median and the MAD-sigma
// (1.4826 times the upper median of the absolute deviations) of values[k] over its neighbours k,
// the other points of the 3 x 3 cells around its own; NaN for both with fewer than
// min_neighbours of them.
void neighbour_statistics(const BlockGrid& grid, const double* values, std::size_t count,
                          int min_neighbours, double* median, double* spread);

// Turns the kKept matches whose inverse depth disagrees with their neighbours' by more than
// `sigmas` deviations into kDepthOutlier, and clears them in *keep. sigma_px: the keypoint noise
// of a finest-level keypoint. Returns how many it turned.
int flag_depth_outliers(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& K,
                        const Pose& b_from_a, double sigma_px, double sigmas,
                        std::vector<Verdict>* verdicts, Mask* keep);

}  // namespace internal
}  // namespace mvfilter

#endif  // MVFILTER_INTERNAL_DEPTH_CONSISTENCY_H_
