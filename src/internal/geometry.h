// Small geometry helpers shared by the stages.
#ifndef MVFILTER_INTERNAL_GEOMETRY_H_
#define MVFILTER_INTERNAL_GEOMETRY_H_

#include <Eigen/Core>
#include <Eigen/Geometry>  // cross
#include <cmath>

#include "mvfilter/essential.h"
#include "mvfilter/types.h"

namespace mvfilter {
namespace internal {

// The mean of a non-empty point list.
inline Eigen::Vector2d centroid(const Points2& points) {
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  for (const Point2& p : points) sum += p;
  return sum / static_cast<double>(points.size());
}

// Whether R is a rotation: finite, orthonormal to within 1e-6 (|R^T R - I|_F, which a rotation
// estimate in double precision meets with room to spare) and of determinant +1.
inline bool is_rotation(const Eigen::Matrix3d& R) {
  constexpr double kTolerance = 1e-6;
  return R.allFinite() && (R.transpose() * R - Eigen::Matrix3d::Identity()).norm() <= kTolerance &&
         R.determinant() > 0.0;
}

// [v]x, the cross-product matrix: skew(v) * w = v x w.
inline Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d S;
  S << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return S;
}

// The oriented epipolar constraint (Chum, Werner & Matas 2004) on rays a_k, b_k that E fits:
// with e the epipole in image B (E^T e = 0), a point in front of both cameras has
// (e x b_k) . (E a_k) of one sign for all k, since lambda_b (t x b) = lambda_a E a for
// E = [t]x R and depths lambda_a, lambda_b > 0. False when two of the points disagree: no
// placement of the cameras puts them all in front, so E cannot be the scene's. A point on an
// epipole (a product that vanishes) casts no vote; so does every point when E has no epipole.
inline bool oriented_epipolar_consistent(const Eigen::Matrix3d& E, const Eigen::Vector3d* a,
                                         const Eigen::Vector3d* b, int count) {
  // e is orthogonal to E's columns: the longest cross product of two of them.
  const Eigen::Vector3d c01 = E.col(0).cross(E.col(1)), c02 = E.col(0).cross(E.col(2)),
                        c12 = E.col(1).cross(E.col(2));
  const double n01 = c01.squaredNorm(), n02 = c02.squaredNorm(), n12 = c12.squaredNorm();
  const Eigen::Vector3d& e = n01 >= n02 ? (n01 >= n12 ? c01 : c12) : (n02 >= n12 ? c02 : c12);
  bool positive = false, negative = false;
  for (int k = 0; k < count; ++k) {
    const double s = e.cross(b[k]).dot(E * a[k]);
    positive = positive || s > 0.0;
    negative = negative || s < 0.0;
  }
  return !(positive && negative);
}

// Midpoint triangulation against one pose (mvfilter::triangulate_midpoint), with the per-pose
// terms computed once, for loops over many matches.
class MidpointTriangulator {
 public:
  explicit MidpointTriangulator(const Pose& b_from_a)
      : Rt_(b_from_a.R.transpose()),
        C_b_(-(b_from_a.R.transpose() * b_from_a.t)),
        R_row2_(b_from_a.R.row(2).transpose()),
        t_z_(b_from_a.t.z()) {}

  // Ray A: s_a f_a from the origin; ray B: C_b + s_b g_b, all in A's frame. False when the rays
  // are closer than 1e-12 rad^2 to parallel (no depth) or the point is not finite.
  bool operator()(const Eigen::Vector3d& f_a, const Eigen::Vector3d& n_b, Eigen::Vector3d* X_a,
                  double* depth_a, double* depth_b) const {
    const Eigen::Vector3d g_b = Rt_ * n_b;
    const double a = f_a.dot(f_a), b = f_a.dot(g_b), c = g_b.dot(g_b);
    const double d = f_a.dot(C_b_), e = g_b.dot(C_b_);
    const double D = b * b - a * c;
    if (!(std::abs(D) > 1e-12 * a * c)) return false;
    const double s_a = (b * e - c * d) / D;
    const double s_b = (a * e - b * d) / D;
    *X_a = 0.5 * (s_a * f_a + C_b_ + s_b * g_b);
    *depth_a = X_a->z();
    *depth_b = R_row2_.dot(*X_a) + t_z_;
    return X_a->allFinite();
  }

 private:
  Eigen::Matrix3d Rt_;
  Eigen::Vector3d C_b_, R_row2_;
  double t_z_;
};

}  // namespace internal
}  // namespace mvfilter

#endif  // MVFILTER_INTERNAL_GEOMETRY_H_
