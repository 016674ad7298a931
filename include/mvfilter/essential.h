// Stage 3: the essential matrix E = K^T F K, its projection onto the essential manifold, its four
// (R, t) decompositions and the cheirality choice between them (HZ Sec. 9.6, Result 9.19).
//
// Projection: with E = U diag(s1, s2, s3) V^T, the closest essential matrix in Frobenius norm is
// U diag(s, s, 0) V^T with s = (s1 + s2) / 2 (HZ Sec. 11.7.3); it is returned with s = 1.
// Decomposition: with W = [0 -1 0; 1 0 0; 0 0 1], R in {U W V^T, U W^T V^T}, t = +-u3.
// Cheirality: each candidate triangulates the epipolar inliers; the one with the most points in
// front of both cameras wins.
#ifndef MVFILTER_ESSENTIAL_H_
#define MVFILTER_ESSENTIAL_H_

#include <Eigen/Core>
#include <array>
#include <string>

#include "mvfilter/types.h"

namespace mvfilter {

// E = [t]x R.
Eigen::Matrix3d essential_from_pose(const Pose& b_from_a);

// F = K^-T E K^-1, unit Frobenius norm.
Eigen::Matrix3d fundamental_from_essential(const Eigen::Matrix3d& E, const Eigen::Matrix3d& K);

// Closest essential matrix (singular values 1, 1, 0).
Eigen::Matrix3d project_to_essential(const Eigen::Matrix3d& E);

// E = K^T F K, projected onto the essential manifold.
Eigen::Matrix3d essential_from_fundamental(const Eigen::Matrix3d& F, const Eigen::Matrix3d& K);

// The four (R, t) candidates of an essential matrix, det(R) = +1, |t| = 1.
std::array<Pose, 4> decompose_essential(const Eigen::Matrix3d& E);

// Midpoint triangulation of one correspondence in normalised coordinates (n = K^-1 [x; 1]).
// Returns false when the rays are parallel. *X_a is the point in camera A's frame; *depth_a and
// *depth_b are its depths along the two rays (negative = behind that camera).
bool triangulate_midpoint(const Pose& b_from_a, const Eigen::Vector3d& n_a,
                          const Eigen::Vector3d& n_b, Eigen::Vector3d* X_a, double* depth_a,
                          double* depth_b);

struct EssentialOptions {
  // Points farther than this many baselines count as at infinity: their depth sign is noise, so
  // they do not vote in the cheirality test. Unit: multiples of |t| = 1.
  double max_depth = 1000.0;

  bool validate(std::string* why) const;
};

struct EssentialResult {
  Status status = Status::kEstimationFailed;
  Eigen::Matrix3d E = Eigen::Matrix3d::Zero();  // projected, singular values (1, 1, 0)
  Pose b_from_a;                                // the candidate that won the cheirality vote
  // Points in front of both cameras per candidate. The losing rotation's two candidates are
  // counted on the first 256 inliers only, once they cannot catch up with the leader.
  std::array<int, 4> votes{{0, 0, 0, 0}};
  int num_in_front = 0;  // votes of the winner
  Mask in_front;         // per match: inlier and in front under the winner
};

// Stage 3 on its own: E from F and K, decomposition, cheirality over the matches in `inliers`
// (an empty mask means all matches). Throws InvalidInput on a contract violation.
EssentialResult recover_pose(const Eigen::Matrix3d& F, const Eigen::Matrix3d& K, const Points2& x_a,
                             const Points2& x_b, const Mask& inliers,
                             const EssentialOptions& options = {});

}  // namespace mvfilter

#endif  // MVFILTER_ESSENTIAL_H_
