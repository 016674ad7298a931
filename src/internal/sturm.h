// Real roots of a polynomial by Sturm's theorem: the number of distinct real roots in (a, b] is
// V(a) - V(b), where V(x) counts the sign changes along the Sturm chain p, p', -rem(p, p'), ...
// Bisection on V isolates each root in an interval with a sign change of p, and a safeguarded
// Newton iteration (bisection when Newton leaves the bracket) refines it.
#ifndef MVFILTER_INTERNAL_STURM_H_
#define MVFILTER_INTERNAL_STURM_H_

namespace mvfilter {
namespace internal {

// The most degree real_roots() accepts.
constexpr int kMaxSturmDegree = 10;

// The distinct real roots of sum_i c[i] x^i, i = 0 .. degree (c[degree] != 0, degree <=
// kMaxSturmDegree), into roots (room for `degree` of them) in ascending order; returns how many.
// Roots closer together than about 1e-13 of the root bound come out once. Returns 0 for a degree
// outside [1, 10] or for coefficients that are not all finite.
int real_roots(const double* c, int degree, double* roots);

}  // namespace internal
}  // namespace mvfilter

#endif  // MVFILTER_INTERNAL_STURM_H_
