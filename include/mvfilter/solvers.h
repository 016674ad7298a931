// Minimal and least-squares solvers for two-view geometry. Each takes correspondences and returns
// every model that fits them; the robust stages (epipolar.h, homography.h) run them inside RANSAC.
#ifndef MVFILTER_SOLVERS_H_
#define MVFILTER_SOLVERS_H_

#include <Eigen/Core>
#include <vector>

#include "mvfilter/types.h"

namespace mvfilter {

// Least-squares normalised eight-point F from n >= 8 pixel correspondences (all of them are
// used; HZ Alg. 11.1): Hartley normalisation (centroid to the origin, mean distance sqrt(2)), the
// null vector of the N x 9 design matrix, rank 2 by zeroing the smallest singular value, then two
// rounds of Sampson reweighting (HZ Sec. 11.4.3) so that the fit minimises Sampson distances
// rather than algebraic residuals. Returns false when the points are degenerate (no spread, or a
// rank-deficient design matrix). Throws InvalidInput when the lists differ in size or a
// coordinate is not finite.
bool eight_point(const Points2& x_a, const Points2& x_b, Eigen::Matrix3d* F);

// Rank-2 matrices F with b_k^T F a_k = 0 for seven correspondences in homogeneous coordinates
// (HZ Sec. 11.1.2): the two-dimensional null space F1, F2 of the 7x9 design matrix, and the real
// roots of the cubic det(F2 + alpha (F1 - F2)) = 0. Appends one to three solutions of unit
// Frobenius norm to *solutions. Use normalised coordinates (Hartley, or K^-1 x): pixel
// coordinates make the design matrix ill-conditioned.
void seven_point(const Eigen::Vector3d a[7], const Eigen::Vector3d b[7],
                 std::vector<Eigen::Matrix3d>* solutions);

// Essential matrices (unit Frobenius norm) consistent with five normalised correspondences
// n = K^-1 [x; 1] (Nister 2004, in the action-matrix form of Stewenius et al. 2006). Each
// correspondence gives n_b^T E n_a = 0, so E lies in the 4-dimensional null space of the 5x9
// design matrix: E = x E1 + y E2 + z E3 + E4. The cubic constraints det(E) = 0 and
// 2 E E^T E - tr(E E^T) E = 0 are ten equations in the 20 monomials of degree <= 3 in (x, y, z).
// Eliminating the ten cubic monomials leaves each a combination of the ten monomials of degree
// <= 2, which gives the 10x10 matrix of multiplication by x; its real eigenvalues are the x of the
// solutions (found as the real roots of its characteristic polynomial, by Sturm sequences), and
// y, z follow linearly. Appends up to 10 of them to *solutions.
void five_point(const Eigen::Vector3d n_a[5], const Eigen::Vector3d n_b[5],
                std::vector<Eigen::Matrix3d>* solutions);

}  // namespace mvfilter

#endif  // MVFILTER_SOLVERS_H_
