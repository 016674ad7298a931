// Minimal-sample drawing for RANSAC: uniform, and PROSAC (Chum & Matas 2005) over a ranking.
#ifndef MVFILTER_INTERNAL_SAMPLERS_H_
#define MVFILTER_INTERNAL_SAMPLERS_H_

#include <cmath>
#include <random>
#include <vector>

namespace mvfilter {
namespace internal {

// Draws `k` distinct indices from [0, n) into `out` without allocating.
template <typename Rng>
void draw_sample(int n, int k, Rng& rng, int* out) {
  std::uniform_int_distribution<int> dist(0, n - 1);
  for (int i = 0; i < k; ++i) {
    int candidate;
    bool fresh;
    do {
      candidate = dist(rng);
      fresh = true;
      for (int j = 0; j < i; ++j) fresh = fresh && out[j] != candidate;
    } while (!fresh);
    out[i] = candidate;
  }
}

// PROSAC: the t-th sample comes from the top n(t) of the ranking, n growing from the sample size
// to all data on the schedule that makes the first T_N samples match, in expectation, T_N uniform
// ones (T_N = the iteration cap). Each sample holds the n-th ranked point while n has just grown,
// so that every subset size gets its share of samples.
class ProsacSampler {
 public:
  // `order` ranks the data best first and must outlive the sampler.
  ProsacSampler(const std::vector<int>& order, int sample_size, int max_iterations)
      : order_(order), m_(sample_size), n_(sample_size) {
    const int big_n = static_cast<int>(order.size());
    // T_n for n = m: T_N * prod_{i < m} (m - i) / (N - i).
    t_n_ = static_cast<double>(max_iterations);
    for (int i = 0; i < m_; ++i) t_n_ *= static_cast<double>(m_ - i) / (big_n - i);
  }
  template <typename Rng>
  void draw(Rng& rng, int* out) {
    ++t_;
    const int big_n = static_cast<int>(order_.size());
    if (t_ >= t_prime_ && n_ < big_n) {  // grow the subset
      const double t_next = t_n_ * (n_ + 1) / (n_ + 1 - m_);
      t_prime_ += static_cast<int>(std::ceil(t_next - t_n_));
      t_n_ = t_next;
      ++n_;
    }
    if (t_prime_ < t_ || n_ == m_) {  // uniform from the top n
      draw_sample(n_, m_, rng, out);
    } else {  // m - 1 from the top n - 1, plus the n-th
      draw_sample(n_ - 1, m_ - 1, rng, out);
      out[m_ - 1] = n_ - 1;
    }
    for (int k = 0; k < m_; ++k) out[k] = order_[static_cast<std::size_t>(out[k])];
  }
  int subset_size() const { return n_; }

 private:
  const std::vector<int>& order_;
  int m_, n_;
  long t_ = 0;
  long t_prime_ = 1;
  double t_n_ = 0.0;
};

}  // namespace internal
}  // namespace mvfilter

#endif  // MVFILTER_INTERNAL_SAMPLERS_H_
