// The sequential probability ratio test for RANSAC (Matas & Chum 2005; Chum & Matas 2008).
//
// A model is verified point by point in a random order and dropped as soon as the likelihood
// ratio of "bad model" (a point is consistent with probability delta) over "good model"
// (probability epsilon, the best model's inlier ratio) exceeds A. A is the optimum of the paper's
// cost model, A = K1 + 1 + log A with K1 = t_M C,
//   C = (1 - delta) log((1 - delta) / (1 - epsilon)) + delta log(delta / epsilon),
// and t_M the solver's cost in point verifications. A good model is wrongly dropped with
// probability about 1 / A, which the iteration count allows for. delta is the mean consistency
// rate of the dropped models, initially 0.05. The test is active only once epsilon exceeds
// 1.5 delta: with a guessed epsilon instead, a true structure holding fewer matches than the guess
// would be rejected systematically (its likelihood ratio drifts upwards).
#ifndef MVFILTER_INTERNAL_SPRT_H_
#define MVFILTER_INTERNAL_SPRT_H_

#include <algorithm>
#include <cmath>

namespace mvfilter {
namespace internal {

class Sprt {
 public:
  explicit Sprt(double solve_cost) : solve_cost_(solve_cost) { update(); }
  bool active() const { return active_; }
  double log_a() const { return log_a_; }
  double inlier_step() const { return inlier_step_; }
  double outlier_step() const { return outlier_step_; }
  double delta() const { return delta_; }  // consistency rate of bad models
  // Probability that an all-inlier model survives the test.
  double pass_probability() const { return active_ ? 1.0 - 1.0 / std::exp(log_a_) : 1.0; }
  void set_epsilon(double epsilon) {
    epsilon_ = epsilon;
    update();
  }
  // A model dropped after `seen` points, `consistent` of them within the threshold.
  void record_rejection(int seen, int consistent) {
    seen_ += seen;
    consistent_ += consistent;
    delta_ = std::clamp(static_cast<double>(consistent_) / static_cast<double>(seen_), 0.01, 0.5);
    update();
  }

 private:
  void update() {
    active_ = epsilon_ > 1.5 * delta_ && epsilon_ < 1.0;
    if (!active_) return;
    inlier_step_ = std::log(delta_ / epsilon_);                   // < 0
    outlier_step_ = std::log((1.0 - delta_) / (1.0 - epsilon_));  // > 0
    const double c = (1.0 - delta_) * outlier_step_ + delta_ * inlier_step_;
    const double k1 = solve_cost_ * c;
    // A = k1 + 1 + log A by fixed-point iteration, which contracts by 1 / A per step: a relative
    // change below 1e-9 is reached in three or four steps.
    double a = k1 + 1.0;
    for (int k = 0; k < 10; ++k) {
      const double next = k1 + 1.0 + std::log(a);
      const bool settled = std::abs(next - a) <= 1e-9 * std::abs(next);
      a = next;
      if (settled) break;
    }
    log_a_ = std::log(std::max(a, 2.0));
  }
  double solve_cost_;
  double epsilon_ = 0.0, delta_ = 0.05;
  long seen_ = 0, consistent_ = 0;
  bool active_ = false;
  double log_a_ = 0.0, inlier_step_ = 0.0, outlier_step_ = 0.0;
};

}  // namespace internal
}  // namespace mvfilter

#endif  // MVFILTER_INTERNAL_SPRT_H_
