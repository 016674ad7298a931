#include "mvfilter/essential.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

#include "internal/checks.h"
#include "internal/geometry.h"
#include "internal/scratch.h"
#include "internal/stages.h"

namespace mvfilter {

Eigen::Matrix3d essential_from_pose(const Pose& b_from_a) {
  return internal::skew(b_from_a.t) * b_from_a.R;
}

Eigen::Matrix3d fundamental_from_essential(const Eigen::Matrix3d& E, const Eigen::Matrix3d& K) {
  const Eigen::Matrix3d K_inv = K.inverse();
  Eigen::Matrix3d F = K_inv.transpose() * E * K_inv;
  const double norm = F.norm();
  return norm > 0.0 ? Eigen::Matrix3d(F / norm) : F;
}

Eigen::Matrix3d project_to_essential(const Eigen::Matrix3d& E) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(E, Eigen::ComputeFullU | Eigen::ComputeFullV);
  return svd.matrixU() * Eigen::Vector3d(1.0, 1.0, 0.0).asDiagonal() * svd.matrixV().transpose();
}

Eigen::Matrix3d essential_from_fundamental(const Eigen::Matrix3d& F, const Eigen::Matrix3d& K) {
  return project_to_essential(K.transpose() * F * K);
}

std::array<Pose, 4> decompose_essential(const Eigen::Matrix3d& E) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(E, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d U = svd.matrixU();
  Eigen::Matrix3d V = svd.matrixV();
  // E is defined up to sign, so U and V may be flipped to make both proper rotations.
  if (U.determinant() < 0.0) U = -U;
  if (V.determinant() < 0.0) V = -V;
  Eigen::Matrix3d W;
  W << 0, -1, 0, 1, 0, 0, 0, 0, 1;
  const Eigen::Matrix3d R1 = U * W * V.transpose();
  const Eigen::Matrix3d R2 = U * W.transpose() * V.transpose();
  const Eigen::Vector3d t = U.col(2).normalized();
  std::array<Pose, 4> poses;
  poses[0] = {R1, t};
  poses[1] = {R1, -t};
  poses[2] = {R2, t};
  poses[3] = {R2, -t};
  return poses;
}

bool triangulate_midpoint(const Pose& b_from_a, const Eigen::Vector3d& n_a,
                          const Eigen::Vector3d& n_b, Eigen::Vector3d* X_a, double* depth_a,
                          double* depth_b) {
  return internal::MidpointTriangulator(b_from_a)(n_a, n_b, X_a, depth_a, depth_b);
}

namespace {

// Both rotations vote on this many inliers before the leader is counted alone: by then the
// winner of a geometry with any support is clear.
constexpr std::size_t kDecidePoints = 256;

}  // namespace

bool EssentialOptions::validate(std::string* why) const {
  if (!(max_depth > 0.0)) {
    if (why) *why = "essential.max_depth must be > 0";
    return false;
  }
  return true;
}

EssentialResult recover_pose(const Eigen::Matrix3d& F, const Eigen::Matrix3d& K, const Points2& x_a,
                             const Points2& x_b, const Mask& inliers,
                             const EssentialOptions& options) {
  internal::check_matches(x_a, x_b);
  internal::check_intrinsics(K);
  if (!inliers.empty() && inliers.size() != x_a.size())
    throw InvalidInput("recover_pose: inlier mask size differs from the number of matches");
  std::string why;
  internal::check_options(options.validate(&why), why);
  return internal::recover_pose_core(F, K, x_a, x_b, inliers, options);
}

EssentialResult internal::recover_pose_core(const Eigen::Matrix3d& F, const Eigen::Matrix3d& K,
                                            const Points2& x_a, const Points2& x_b,
                                            const Mask& inliers, const EssentialOptions& options) {
  EssentialResult result;
  result.in_front.assign(x_a.size(), 0);
  if (!F.allFinite() || F.isZero(0.0)) return result;
  result.E = essential_from_fundamental(F, K);
  const std::array<Pose, 4> candidates = decompose_essential(result.E);
  const Eigen::Matrix3d K_inv = K.inverse();

  // Flipping t flips the midpoint (X -> -X, both depths change sign), so one triangulation per
  // rotation decides both (R, t) and (R, -t): two per match instead of four. The rays are made in
  // the loop (no per-call copies of them).
  const double max_depth_sq = options.max_depth * options.max_depth;
  const std::size_t n = x_a.size();
  internal::ScratchVector<std::uint8_t> side(n * 2, 0);  // per match and rotation: 1 = +t, 2 = -t
  const internal::MidpointTriangulator triangulate[2] = {
      internal::MidpointTriangulator(candidates[0]), internal::MidpointTriangulator(candidates[2])};
  // Votes of the matches from `begin` on (inliers only) under the rotations in [r0, r1); stops
  // after `limit` inliers and returns the index after the last one taken.
  const auto vote = [&](std::size_t begin, int r0, int r1, std::size_t limit, std::size_t* taken) {
    std::size_t i = begin;
    for (; i < n && *taken < limit; ++i) {
      if (!inliers.empty() && !inliers[i]) continue;
      ++*taken;
      const Eigen::Vector3d n_a = K_inv * x_a[i].homogeneous();
      const Eigen::Vector3d n_b = K_inv * x_b[i].homogeneous();
      for (int r = r0; r < r1; ++r) {
        Eigen::Vector3d X;
        double za, zb;
        if (!triangulate[r](n_a, n_b, &X, &za, &zb) || !(X.squaredNorm() < max_depth_sq)) continue;
        std::uint8_t& v = side[2 * i + static_cast<std::size_t>(r)];
        if (za > 0.0 && zb > 0.0) v = 1;
        if (za < 0.0 && zb < 0.0) v = 2;
        if (v) ++result.votes[2 * r + v - 1];
      }
    }
    return i;
  };
  const auto leader = [&result] {
    int best = 0;
    for (int c = 1; c < 4; ++c)
      if (result.votes[c] > result.votes[best]) best = c;
    return best;
  };
  const std::size_t all = std::numeric_limits<std::size_t>::max();
  // Both rotations on the first kDecidePoints inliers, then the leading rotation alone; the
  // other is counted on the rest as well unless even all the inliers it skipped could not lift it
  // to the leader's final count, so the winner is the one a full vote picks.
  std::size_t taken = 0;
  const std::size_t resume = vote(0, 0, 2, kDecidePoints, &taken);
  const int lead = leader() / 2, other = 1 - lead;
  std::size_t skipped = 0;
  vote(resume, lead, lead + 1, all, &skipped);
  const int lead_votes = std::max(result.votes[2 * lead], result.votes[2 * lead + 1]);
  const int other_bound =
      std::max(result.votes[2 * other], result.votes[2 * other + 1]) + static_cast<int>(skipped);
  if (!(lead_votes > other_bound)) {
    std::size_t again = 0;
    vote(resume, other, other + 1, all, &again);
  }
  const int best = leader();
  if (result.votes[best] == 0) return result;
  result.b_from_a = candidates[best];
  result.num_in_front = result.votes[best];
  const std::size_t r = static_cast<std::size_t>(best / 2);
  const std::uint8_t want = static_cast<std::uint8_t>(best % 2 + 1);
  for (std::size_t i = 0; i < n; ++i) result.in_front[i] = side[2 * i + r] == want ? 1 : 0;
  result.status = Status::kOk;
  return result;
}

}  // namespace mvfilter
