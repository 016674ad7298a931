// Real eigenvalues of a 10x10 matrix, as the five-point solver needs them: reduction to Hessenberg
// form, its characteristic polynomial, and that polynomial's real roots by Sturm's theorem
// (sturm.h).
#ifndef MVFILTER_INTERNAL_REAL_EIGENVALUES_H_
#define MVFILTER_INTERNAL_REAL_EIGENVALUES_H_

#include <Eigen/Core>

namespace mvfilter {
namespace internal {

// Upper Hessenberg form of *A by a similarity transform, in place.
void to_hessenberg(Eigen::Matrix<double, 10, 10>* A);

// det(x I - H) of an upper Hessenberg H, coefficients ascending: c[0] + c[1] x + ... + c[10] x^10,
// c[10] = 1.
void hessenberg_characteristic_polynomial(const Eigen::Matrix<double, 10, 10>& H, double* c);

// The distinct real eigenvalues of M (complex pairs skipped), at most 10 into roots in ascending
// order; returns how many.
int real_eigenvalues(const Eigen::Matrix<double, 10, 10>& M, double* roots);

}  // namespace internal
}  // namespace mvfilter

#endif  // MVFILTER_INTERNAL_REAL_EIGENVALUES_H_
