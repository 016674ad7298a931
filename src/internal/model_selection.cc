#include "internal/model_selection.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "internal/estimators.h"
#include "internal/geometry.h"
#include "internal/sampson.h"
#include "internal/scratch.h"
#include "internal/stages.h"
#include "mvfilter/essential.h"
#include "mvfilter/homography.h"

namespace mvfilter {
namespace internal {
namespace {

// Near-planar scenes make E two-fold ambiguous: refine from the E pose and from each of the
// homography's decompositions, and keep the one whose refined pose has the most epipolar
// inliers in front of both cameras (ties: the lower cost). The depth test matters: a Sampson
// distance cannot tell t from -t.
Pose best_seed(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& K,
               const Mask& inliers, const Pose& from_e, const Eigen::Matrix3d& H,
               const Options& options) {
  std::vector<Pose> seeds = {from_e};
  for (const Pose& p : decompose_homography(H, K)) seeds.push_back(p);
  Pose best = from_e;
  int best_support = -1;
  double best_cost = std::numeric_limits<double>::infinity();
  RefineOptions quick = options.refine;
  quick.enabled = true;
  if (options.degeneracy.seed_fit_points > 0) {
    quick.max_points = options.degeneracy.seed_fit_points;
    quick.rejection_px = 0.0;  // one round
  }
  const Eigen::Matrix3d K_inv = K.inverse();
  for (const Pose& seed : seeds) {
    const RefineResult r = refine_pose_core(x_a, x_b, inliers, K, seed, quick, false);
    const Eigen::Matrix3d F = fundamental_from_essential(essential_from_pose(r.b_from_a), K);
    const MidpointTriangulator triangulate(r.b_from_a);
    int support = 0;
    for (std::size_t i = 0; i < x_a.size(); ++i) {
      if (!(std::sqrt(sampson_squared(F, x_a[i], x_b[i])) < options.epipolar.epsilon_px)) continue;
      Eigen::Vector3d X;
      double za, zb;
      support +=
          triangulate(K_inv * x_a[i].homogeneous(), K_inv * x_b[i].homogeneous(), &X, &za, &zb) &&
          za > 0.0 && zb > 0.0;
    }
    const double cost = r.num_points > 0 ? r.final_cost / r.num_points : best_cost;
    if (support > best_support || (support == best_support && cost < best_cost)) {
      best = r.b_from_a;
      best_support = support;
      best_cost = cost;
    }
  }
  return best;
}

// Model selection asks whether one homography holds most of the epipolar support. Those matches
// are epipolar inliers, so the search runs on an even subsample of at most this many of them,
// drawing the samples that finding planar_share of them needs; the winner is then counted on all
// matches. The share is a proportion: 256 points estimate it to within about 3 % (one standard
// deviation at a share of 0.7).
constexpr int kModelSelectionPoints = 256;

// Only a homography holding at least this fraction of the share that a decision needs (the
// smaller of planar_share and pure_rotation_share) on the subsample is refitted and counted on all
// matches; a smaller one means a general scene. A refit moves a minimal-sample homography's
// support by some percent, not by a factor of two.
constexpr double kCandidateFraction = 0.5;

HomographyResult homography_on_support(const Points2& x_a, const Points2& x_b,
                                       const Eigen::Matrix3d& K, const Mask& support,
                                       const Options& options) {
  ScratchVector<int> chosen;
  chosen.reserve(support.size());
  for (std::size_t i = 0; i < support.size(); ++i)
    if (support[i]) chosen.push_back(static_cast<int>(i));
  const std::size_t stride = (chosen.size() + kModelSelectionPoints - 1) / kModelSelectionPoints;
  Points2 sub_a, sub_b;
  for (std::size_t k = 0; k < chosen.size(); k += std::max<std::size_t>(stride, 1)) {
    sub_a.push_back(x_a[chosen[k]]);
    sub_b.push_back(x_b[chosen[k]]);
  }
  RansacOptions h_ransac = options.epipolar.ransac;
  h_ransac.local_optimization = false;  // a decision, not an estimate: the final refit suffices
  h_ransac.final_refit = true;
  h_ransac.refit_rounds = 3;  // the support settles within a few rounds; a share is all we need
  h_ransac.final_refit_min_inlier_ratio =
      kCandidateFraction *
      std::min(options.degeneracy.planar_share, options.degeneracy.pure_rotation_share);
  h_ransac.max_iterations = ransac_required_iterations(
      options.degeneracy.planar_share, HomographyEstimator::kSampleSize, h_ransac.confidence,
      h_ransac.min_iterations, h_ransac.max_iterations);
  const double tau = kTransferPerSampson * options.epipolar.epsilon_px;
  HomographyResult h = estimate_homography_core(sub_a, sub_b, K, tau, h_ransac);
  if (h.status != Status::kOk) return h;
  if (!(h.ransac.inlier_ratio >= h_ransac.final_refit_min_inlier_ratio)) {
    h.status = Status::kEstimationFailed;  // no candidate: neither verdict can be reached
    return h;
  }
  // Counts over all matches, as the caller compares them with the full epipolar support.
  const Eigen::Matrix3d H_rot = K * h.rotation * K.inverse();
  const double tau_sq = tau * tau;
  h.inlier_mask.assign(x_a.size(), 0);
  h.num_inliers = h.rotation_inliers = 0;
  for (std::size_t i = 0; i < x_a.size(); ++i) {
    if (!(transfer_error_squared(h.H, x_a[i], x_b[i]) < tau_sq)) continue;
    h.inlier_mask[i] = 1;
    ++h.num_inliers;
    h.rotation_inliers += transfer_error_squared(H_rot, x_a[i], x_b[i]) < tau_sq;
  }
  return h;
}

}  // namespace

ModelSelection select_model(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& K,
                            const EpipolarResult& epipolar, const Pose& from_e,
                            const Options& options) {
  ModelSelection m;
  const double support = epipolar.num_inliers;
  const HomographyResult h = homography_on_support(x_a, x_b, K, epipolar.inlier_mask, options);
  if (h.status != Status::kOk) return m;
  if (h.rotation_inliers >= options.degeneracy.pure_rotation_share * support) {
    m.scene = Scene::kPureRotation;
    m.rotation = h.rotation;
    return m;
  }
  if (h.num_inliers >= options.degeneracy.planar_share * support) {
    m.scene = Scene::kNearPlanar;
    m.seed = best_seed(x_a, x_b, K, epipolar.inlier_mask, from_e, h.H, options);
  }
  return m;
}

Mask rotation_inliers(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& K,
                      const Eigen::Matrix3d& R, double epsilon_px) {
  const Eigen::Matrix3d H = K * R * K.inverse();
  const double tau = kTransferPerSampson * epsilon_px;
  Mask keep(x_a.size(), 0);
  for (std::size_t i = 0; i < x_a.size(); ++i)
    keep[i] = transfer_error_squared(H, x_a[i], x_b[i]) < tau * tau ? 1 : 0;
  return keep;
}

}  // namespace internal
}  // namespace mvfilter
