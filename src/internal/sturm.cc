#include "internal/sturm.h"

#include <algorithm>
#include <cmath>

namespace mvfilter {
namespace internal {
namespace {

constexpr int kMaxChain = kMaxSturmDegree + 1;

// A remainder whose coefficients all fall below this share of the dividend's largest ends the
// chain (the last member is then the polynomial's gcd with its derivative, up to rounding).
constexpr double kChainEnd = 1e-13;
// An interval narrower than this share of the root bound is not bisected further: the roots it
// still counts come out once, at its midpoint.
constexpr double kNarrowest = 1e-13;
// Newton's iteration stops when its step falls below this share of |x| (or of 1, near zero).
constexpr double kStepTolerance = 1e-15;
constexpr int kMaxRefineSteps = 100;
// ... or when |p(x)| falls within a few roundings of sum |c_i| |x|^i: beyond that its sign is
// noise.
constexpr double kRoundingFloor = 4e-16;

double horner(const double* c, int degree, double x) {
  double v = c[degree];
  for (int i = degree - 1; i >= 0; --i) v = v * x + c[i];
  return v;
}

// The Sturm chain, each member scaled to a largest coefficient of 1 (a positive factor keeps
// every sign).
struct Chain {
  double p[kMaxChain][kMaxSturmDegree + 1];
  int degree[kMaxChain];
  int length = 0;

  void append(const double* c, int d) {
    double scale = 0.0;
    for (int i = 0; i <= d; ++i) scale = std::max(scale, std::abs(c[i]));
    const double inv = 1.0 / scale;
    for (int i = 0; i <= d; ++i) p[length][i] = c[i] * inv;
    degree[length++] = d;
  }
  // Sign changes along the chain at x, zeros skipped.
  int sign_changes(double x) const {
    int changes = 0;
    double last = 0.0;
    for (int k = 0; k < length; ++k) {
      const double v = horner(p[k], degree[k], x);
      if (v == 0.0) continue;
      changes += last != 0.0 && (v > 0.0) != (last > 0.0);
      last = v;
    }
    return changes;
  }
};

void build_chain(const double* c, int degree, Chain* s) {
  s->append(c, degree);
  double derivative[kMaxSturmDegree];
  for (int i = 1; i <= degree; ++i) derivative[i - 1] = i * c[i];
  s->append(derivative, degree - 1);
  while (s->degree[s->length - 1] > 0) {
    const double* a = s->p[s->length - 2];
    const double* b = s->p[s->length - 1];
    const int da = s->degree[s->length - 2], db = s->degree[s->length - 1];
    double r[kMaxSturmDegree + 1];
    std::copy(a, a + da + 1, r);
    const double inv_lead = 1.0 / b[db];
    for (int i = da; i >= db; --i) {  // long division; r keeps the remainder's db entries
      const double q = r[i] * inv_lead;
      for (int j = 0; j <= db; ++j) r[i - db + j] -= q * b[j];
    }
    int dr = db - 1;
    double largest = 0.0;
    for (int i = 0; i <= dr; ++i) largest = std::max(largest, std::abs(r[i]));
    if (!(largest > kChainEnd)) break;  // the members are scaled to 1: a relative test
    while (dr > 0 && std::abs(r[dr]) <= kChainEnd) --dr;
    for (int i = 0; i <= dr; ++i) r[i] = -r[i];
    s->append(r, dr);
  }
}

// The root of p in (lo, hi] where p changes sign; false when it does not (rounding made the
// chain count a root that p does not show).
bool refine(const double* c, int degree, double lo, double hi, double* root) {
  double f_lo = horner(c, degree, lo), f_hi = horner(c, degree, hi);
  if (f_hi == 0.0) {
    *root = hi;
    return true;
  }
  if ((f_lo > 0.0) == (f_hi > 0.0)) return false;
  if (f_lo > 0.0) std::swap(lo, hi);  // p(lo) < 0 < p(hi) from here on
  double x = 0.5 * (lo + hi);
  for (int step = 0; step < kMaxRefineSteps; ++step) {
    // p(x), p'(x), and sum |c_i| |x|^i, which bounds p(x)'s rounding error.
    double f = c[degree], df = 0.0, magnitude = std::abs(c[degree]);
    const double ax = std::abs(x);
    for (int i = degree - 1; i >= 0; --i) {
      df = df * x + f;
      f = f * x + c[i];
      magnitude = magnitude * ax + std::abs(c[i]);
    }
    if (std::abs(f) <= kRoundingFloor * magnitude) break;  // x is a root as far as p can tell
    (f < 0.0 ? lo : hi) = x;
    double next = x - f / df;
    const bool inside = (next - lo) * (next - hi) < 0.0;
    if (!inside || !(df != 0.0)) next = 0.5 * (lo + hi);
    const double moved = std::abs(next - x);
    x = next;
    if (moved <= kStepTolerance * std::max(1.0, std::abs(x)) || lo == hi) break;
  }
  *root = x;
  return true;
}

}  // namespace

int real_roots(const double* c, int degree, double* roots) {
  if (degree < 1 || degree > kMaxSturmDegree) return 0;
  for (int i = 0; i <= degree; ++i)
    if (!std::isfinite(c[i])) return 0;
  if (!(c[degree] != 0.0)) return 0;
  // Fujiwara's bound: every root lies within 2 max_i |c_{n-i} / c_n|^(1/i). The search runs on
  // y = x / bound, whose polynomial has its roots in [-1, 1] and coefficients of a like size.
  double bound = 0.0;
  for (int i = 1; i <= degree; ++i) {
    double ratio = std::abs(c[degree - i] / c[degree]);
    if (i == degree) ratio *= 0.5;
    bound = std::max(bound, std::pow(ratio, 1.0 / i));
  }
  bound *= 2.0;
  if (!std::isfinite(bound)) return 0;
  if (!(bound > 0.0)) {  // c[degree] x^degree: the root 0
    roots[0] = 0.0;
    return 1;
  }
  double scaled[kMaxSturmDegree + 1];
  double power = 1.0;
  for (int i = 0; i <= degree; ++i, power *= bound) scaled[i] = c[i] * power;
  c = scaled;
  Chain chain;
  build_chain(c, degree, &chain);

  struct Interval {
    double a, b;
    int va, vb;  // sign changes at a and b: va - vb roots in (a, b]
  };
  // Depth first, left half first: the stack holds at most one pending right half per level of
  // bisection, and kNarrowest ends the bisection within 45 levels.
  Interval stack[64];
  int top = 0, count = 0;
  // Just beyond the bound, so that no root sits on an end.
  constexpr double kEnd = 1.0 + 1e-9;
  stack[top++] = {-kEnd, kEnd, chain.sign_changes(-kEnd), chain.sign_changes(kEnd)};
  while (top > 0) {
    const Interval in = stack[--top];
    const int inside = in.va - in.vb;
    if (inside <= 0) continue;
    if (inside == 1) {
      double r;
      if (refine(c, degree, in.a, in.b, &r)) roots[count++] = r * bound;
      continue;
    }
    const double mid = 0.5 * (in.a + in.b);
    if (in.b - in.a <= kNarrowest) {
      roots[count++] = mid * bound;
      continue;
    }
    const int vm = chain.sign_changes(mid);
    stack[top++] = {mid, in.b, vm, in.vb};  // the right half after the left: ascending order
    stack[top++] = {in.a, mid, in.va, vm};
  }
  return count;
}

}  // namespace internal
}  // namespace mvfilter
