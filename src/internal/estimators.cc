#include "internal/estimators.h"

#include <Eigen/Dense>
#include <array>

#include "internal/geometry.h"
#include "internal/sampson_fit.h"
#include "mvfilter/essential.h"

namespace mvfilter {
namespace internal {

CalibratedData::CalibratedData(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& K)
    : x_a_(x_a), x_b_(x_b), K_(K), K_inv_(K.inverse()) {}

void CalibratedData::rays(const int* sample, int count, Eigen::Vector3d* a,
                          Eigen::Vector3d* b) const {
  // The rays of the sampled matches only: a sample is a handful of points, so there is nothing to
  // gain from holding the rays of all the data.
  for (int k = 0; k < count; ++k) {
    a[k] = K_inv_ * x_a_[sample[k]].homogeneous();
    b[k] = K_inv_ * x_b_[sample[k]].homogeneous();
  }
}

void CalibratedData::to_pixels(std::vector<Eigen::Matrix3d>* models, std::size_t first) const {
  for (std::size_t k = first; k < models->size(); ++k) {
    const Eigen::Matrix3d F = K_inv_.transpose() * (*models)[k] * K_inv_;
    (*models)[k] = F / F.norm();
  }
}

bool CalibratedData::oriented(const int* sample, int count, const Eigen::Matrix3d& F) const {
  // In pixels: for F = K^-T E K^-1 the products (e x x_b) . (F x_a) of an exact fit have the signs
  // of the ray products, K having a positive determinant.
  Eigen::Vector3d a[7], b[7];
  for (int k = 0; k < count; ++k) {
    a[k] = x_a_[sample[k]].homogeneous();
    b[k] = x_b_[sample[k]].homogeneous();
  }
  return oriented_epipolar_consistent(F, a, b, count);
}

bool CalibratedData::refit(const std::vector<int>& inliers, Eigen::Matrix3d* F) const {
  if (inliers.size() < 6) return false;
  // Levenberg-Marquardt on the essential manifold (internal/sampson_fit.h), minimising the sum of
  // squared Sampson distances in pixels of the inliers, from *F.
  const Eigen::Matrix3d E0 = K_.transpose() * *F * K_;
  if (!E0.allFinite() || E0.norm() == 0.0) return false;
  const std::array<Pose, 4> candidates = decompose_essential(project_to_essential(E0));
  SampsonFitOptions fit;
  fit.max_iterations = 5;
  // RANSAC refits alternate with re-selecting the inliers, so a cost settled to 1e-4 is enough;
  // the refinement stage polishes the final pose.
  fit.function_tolerance = 1e-4;
  const SampsonFitResult r = fit_sampson(
      x_a_, x_b_, inliers.data(), static_cast<int>(inliers.size()), K_inv_, candidates[0], fit);
  const Eigen::Matrix3d E = essential_from_pose(r.pose);
  const Eigen::Matrix3d F_px = K_inv_.transpose() * E * K_inv_;
  *F = F_px / F_px.norm();
  return F->allFinite();
}

}  // namespace internal
}  // namespace mvfilter
