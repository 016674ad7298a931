#include "mvfilter/rotation_compensation.h"

#include <Eigen/Dense>

#include "internal/checks.h"
#include "internal/geometry.h"
#include "internal/stages.h"

namespace mvfilter {
namespace {

// x_a' = H x_a for one point (Eq. 2 with H = K R K^-1); false when the rotated ray leaves the
// front half-space (w <= 0).
bool rotate_point(const Eigen::Matrix3d& H, const Point2& x_a, Point2* x_a_rotated) {
  const Eigen::Vector3d p = H * x_a.homogeneous();
  // w <= 0: the rotated ray points away from image B's front half-space.
  if (!(p.z() > 0.0)) return false;
  *x_a_rotated = p.head<2>() / p.z();
  return x_a_rotated->allFinite();
}

}  // namespace

CompensationResult compensate_rotation(const Points2& x_a, const Eigen::Matrix3d& K,
                                       const Eigen::Matrix3d& R) {
  internal::check_matches(x_a, x_a);
  internal::check_intrinsics(K);
  CompensationResult result;
  internal::compensate_rotation_core(x_a, K, R, &result);
  return result;
}

void internal::compensate_rotation_core(const Points2& x_a, const Eigen::Matrix3d& K,
                                        const Eigen::Matrix3d& R, CompensationResult* result) {
  if (!internal::is_rotation(R))
    throw InvalidInput("compensate_rotation: R is not a rotation matrix");
  const Eigen::Matrix3d H = K * R * K.inverse();
  result->x_a_rotated.assign(x_a.size(), Point2::Zero());
  result->valid.assign(x_a.size(), 0);
  for (std::size_t i = 0; i < x_a.size(); ++i)
    result->valid[i] = rotate_point(H, x_a[i], &result->x_a_rotated[i]) ? 1 : 0;
}

}  // namespace mvfilter
