// Stage 4: rotation compensation, paper Eq. 2: x_a' = s K R K^-1 x_a with s = 1.
//
// The infinite homography H = K R K^-1 maps x_a to where it would appear in image B if the camera
// had only rotated. What is left of the displacement, x_b - x_a', is then due to translation only:
// for a rigid point it lies on the line through x_a' and the epipole e = K t.
#ifndef MVFILTER_ROTATION_COMPENSATION_H_
#define MVFILTER_ROTATION_COMPENSATION_H_

#include <Eigen/Core>

#include "mvfilter/types.h"

namespace mvfilter {

struct CompensationResult {
  Points2 x_a_rotated;  // x_a' per match, in image B's pixels
  Mask valid;           // 0 where K R K^-1 x_a maps to infinity or behind the camera (w <= 0)
};

// Stage 4 on its own: x_a' = K R K^-1 x_a for every point. Throws InvalidInput on a non-finite
// point, an invalid K, or an R that is not a rotation.
CompensationResult compensate_rotation(const Points2& x_a, const Eigen::Matrix3d& K,
                                       const Eigen::Matrix3d& R);

}  // namespace mvfilter

#endif  // MVFILTER_ROTATION_COMPENSATION_H_
