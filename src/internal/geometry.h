// Small geometry helpers shared by the stages.
#ifndef MVFILTER_INTERNAL_GEOMETRY_H_
#define MVFILTER_INTERNAL_GEOMETRY_H_

#include <Eigen/Core>

namespace mvfilter {
namespace internal {

// [v]x, the cross-product matrix: skew(v) * w = v x w.
inline Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d S;
  S << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return S;
}

}  // namespace internal
}  // namespace mvfilter

#endif  // MVFILTER_INTERNAL_GEOMETRY_H_
