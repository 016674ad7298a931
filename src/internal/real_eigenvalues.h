// Real eigenvalues of a 10x10 matrix, as the five-point solver needs them: reduction to Hessenberg
// form, then Francis QR on fixed-size storage.
#ifndef MVFILTER_INTERNAL_REAL_EIGENVALUES_H_
#define MVFILTER_INTERNAL_REAL_EIGENVALUES_H_

#include <Eigen/Core>

namespace mvfilter {
namespace internal {

// Upper Hessenberg form of *A by a similarity transform, in place.
void to_hessenberg(Eigen::Matrix<double, 10, 10>* A);

// The real eigenvalues of an upper Hessenberg H (overwritten). Returns their number, or -1 when
// the QR iteration did not converge.
int hessenberg_real_eigenvalues(Eigen::Matrix<double, 10, 10>& H, double* roots);

// The real eigenvalues of M (complex pairs skipped), at most 10 into roots; returns how many.
int real_eigenvalues(const Eigen::Matrix<double, 10, 10>& M, double* roots);

}  // namespace internal
}  // namespace mvfilter

#endif  // MVFILTER_INTERNAL_REAL_EIGENVALUES_H_
