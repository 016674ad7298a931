// Grid-based motion statistics (GMS; Bian, Lin, Matsushita, Yeung, Nguyen and Cheng, CVPR 2017),
// written from the paper as a comparison method: a spatial-coherence filter with no geometry.
//
// Each image is divided into a G x G grid. The matches leaving cell i of A mostly arrive in one
// cell j of B, its motion. The support of a match from i to j is the number of matches from the
// 3 x 3 cells around i to the corresponding cells around j (same offsets); true matches move
// coherently, so their support is large, while a wrong match's support is what chance gives. A
// match is kept when it goes from i to i's best cell j and the support exceeds alpha sqrt(n),
// n the mean number of matches per cell in the 3 x 3 neighbourhood of i. A's grid is also shifted
// by half a cell in x, in y and in both, and a match kept by any of the four grids is kept.
// (Debian's OpenCV has no xfeatures2d, so cv::xfeatures2d::matchGMS is not available.)
#ifndef MVFILTER_TOOLS_GMS_H_
#define MVFILTER_TOOLS_GMS_H_

#include <opencv2/core.hpp>

#include "mvfilter/types.h"

namespace mvfilter {
namespace tools {

struct GmsOptions {
  int grid = 20;       // cells per side (the paper's 20 x 20)
  double alpha = 6.0;  // threshold factor (the paper's 6)
};

// 1 = kept. size_a, size_b: the images' sizes in pixels.
Mask gms_inliers(const Points2& x_a, const Points2& x_b, const cv::Size& size_a,
                 const cv::Size& size_b, const GmsOptions& options = {});

}  // namespace tools
}  // namespace mvfilter

#endif  // MVFILTER_TOOLS_GMS_H_
