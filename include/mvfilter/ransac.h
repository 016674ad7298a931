// Generic RANSAC over a minimal solver, resolved at compile time (Fischler & Bolles 1981).
//
// An Estimator provides:
//   using Model = ...;
//   static constexpr int kSampleSize;   // points per minimal sample (8 for the eight-point F)
//   static constexpr int kMaxModels;    // most models one minimal sample can yield
//   int num_data() const;
//   // Appends the models of one minimal sample to *models (capacity kMaxModels is reserved, so an
//   // estimator that does not allocate keeps the loop allocation-free).
//   void solve_minimal(const int* sample, std::vector<Model>* models) const;
//   double squared_error(const Model& model, int i) const;   // in the estimator's units squared
//   // Optional: the models of two samples at once, each exactly what solve_minimal gives (a
//   // solver whose iterations wait on latency can interleave the two); RANSAC then draws the next
//   // sample together with the current one, in the same order from the same RNG.
//   void solve_minimal_pair(const int* sample_1, const int* sample_2, std::vector<Model>* models_1,
//                           std::vector<Model>* models_2) const;
//   // Optional: the squared errors of data i and j at once (two SIMD lanes, say), each exactly
//   // what squared_error gives; the scoring loops take data in pairs through it.
//   void squared_errors(const Model& model, int i, int j, double* r2) const;  // r2[0], r2[1]
//   // Least-squares fit on a set of inliers, starting from *model (the current best); false when
//   // the set is degenerate.
//   bool refit(const std::vector<int>& inliers, Model* model) const;
//   // Optional: the cost of one solve_minimal call in squared_error calls (SPRT uses it; 100 if
//   // absent).
//   static constexpr double kSolveCost;
//   // Optional: false for a model of `sample` that cannot be the scene's (e.g. no camera placement
//   // puts the sample in front of both cameras); such models are not scored while the SPRT is
//   // not yet active (see below). All models are plausible if absent.
//   bool plausible(const int* sample, const Model& model) const;
//
// Scoring is MSAC (Torr & Zisserman 2000): sum_i min(r_i^2, tau^2), lower is better, or plain
// inlier counting. The iteration count adapts to the inlier ratio w of the best model so far:
//   n = log(1 - confidence) / log(1 - w^kSampleSize), clamped to [min_iterations, max_iterations].
// Local optimisation refits a model on its inliers by least squares, repeatedly while the
// inlier set changes and the score does not get worse: on every new best (LO-RANSAC) when
// local_optimization is set (on a capped subsample, see RansacOptions), and on the final model
// over all its inliers when final_refit is set.
//
// With the SPRT on, a model is also dropped once its partial inlier count falls clearly below the
// best model's (Capel 2005; see kBailOutSigmas).
//
// SPRT (Matas & Chum 2005; Chum & Matas 2008): a model is verified point by point in a random
// order, and dropped as soon as the likelihood ratio of "bad model" (a point is consistent with
// probability delta) over "good model" (probability epsilon, the best model's inlier ratio)
// exceeds A. A is the optimum of the paper's cost model, A = K1 + 1 + log A with
// K1 = t_M C, C = (1 - delta) log((1 - delta) / (1 - epsilon)) + delta log(delta / epsilon),
// and t_M the solver's cost in point verifications. A good model is wrongly dropped with
// probability about 1 / A, which the iteration count allows for. delta is the mean consistency
// rate seen in dropped models, initially 0.05. The test runs only once a best model exists and
// its epsilon exceeds 1.5 delta: with a guessed epsilon instead, a true structure holding fewer
// matches than the guess would be rejected systematically (its likelihood ratio drifts upwards).
// Until then every model is scored in full, so with the SPRT on, models the estimator calls
// implausible are skipped unscored until it is active. Only until then: an implausible model
// is usually from an outlier-contaminated sample, but at small baselines keypoint noise can put
// a sample point of a near-true model behind a camera (measured for the oriented epipolar
// constraint, internal/geometry.h: 0.6-1.4 % of the near-true five-point solutions of noisy forward
// motions; dropping them throughout raised the JHU sinus errors of one sequence), and once the
// SPRT is active, scoring a bad model costs a few dozen points anyway.
#ifndef MVFILTER_RANSAC_H_
#define MVFILTER_RANSAC_H_

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <random>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "mvfilter/types.h"

namespace mvfilter {

enum class RansacScoring {
  kMsac,   // truncated quadratic cost (default)
  kCount,  // classic RANSAC: maximise the number of inliers
};

struct RansacOptions {
  double confidence = 0.999;   // probability of drawing one all-inlier sample, in (0, 1)
  int min_iterations = 20;     // iterations run even when the inlier ratio is high
  int max_iterations = 10000;  // hard cap on minimal samples drawn
  std::uint64_t seed = 0;      // seed of the per-call RNG: the same seed gives the same result
  RansacScoring scoring = RansacScoring::kMsac;
  bool final_refit = true;  // least-squares refit on all inliers of the best model
  // ... but only when the best model holds at least this share of the data (0 = always): a caller
  // that only asks whether a model holds a large share can leave a clearly smaller one unrefitted.
  double final_refit_min_inlier_ratio = 0.0;
  int refit_rounds = 10;           // at most this many refit / re-select rounds (>= 1)
  bool local_optimization = true;  // run the refit rounds on every new best model (LO-RANSAC)
  // Each LO refit uses at most this many of the inliers, evenly spread (0 = all), and on more than
  // 4x this many data LO selects inliers and compares refits on a random working set of that size,
  // then scores its result once on all data. The point of LO is a model near the optimum to judge
  // later samples by, and a few dozen inliers give that: 64 instead of 128 (working set 256
  // instead of 512) take 4.7 % fewer instructions per select() at 2000 matches, with the held-out
  // figures over 24 seeds the same or better (benchmarks/README.md); the refinement (stage 6) then
  // fits the pose on up to 1000 survivors.
  int local_optimization_points = 64;
  int local_optimization_rounds = 3;  // refit rounds per LO (the final refit: refit_rounds)
  bool sprt = true;  // early rejection of bad models by the sequential probability ratio test

  bool validate(std::string* why) const;
};

struct RansacStats {
  int iterations = 0;       // minimal samples drawn
  int num_inliers = 0;      // inliers of the returned model
  double inlier_ratio = 0;  // num_inliers / num_data
  double score = 0;         // MSAC cost or minus the inlier count of the returned model
  bool refit_accepted = false;
  bool success = false;  // a model with at least kSampleSize inliers was found
};

// Number of iterations needed so that, with probability `confidence`, at least one sample of
// `sample_size` points is all inliers when the inlier ratio is `inlier_ratio`.
inline int ransac_required_iterations(double inlier_ratio, int sample_size, double confidence,
                                      int min_iterations, int max_iterations) {
  if (inlier_ratio >= 1.0) return min_iterations;
  if (inlier_ratio <= 0.0) return max_iterations;
  const double p_good = std::pow(inlier_ratio, sample_size);
  const double denom = std::log1p(-p_good);
  if (!(denom < 0.0)) return max_iterations;  // p_good too small to register
  const double n = std::ceil(std::log(1.0 - confidence) / denom);
  if (!(n < static_cast<double>(max_iterations))) return max_iterations;
  return std::max(min_iterations, static_cast<int>(n));
}

namespace internal {

template <typename E, typename = void>
struct SolveCost {
  static constexpr double value = 100.0;
};
template <typename E>
struct SolveCost<E, std::void_t<decltype(E::kSolveCost)>> {
  static constexpr double value = E::kSolveCost;
};

// est.plausible(sample, model) when the estimator has it, else true.
template <typename E, typename = void>
struct HasPlausible : std::false_type {};
template <typename E>
struct HasPlausible<E, std::void_t<decltype(std::declval<const E&>().plausible(
                           std::declval<const int*>(), std::declval<const typename E::Model&>()))>>
    : std::true_type {};
template <typename Estimator>
bool plausible(const Estimator& est, const int* sample, const typename Estimator::Model& model) {
  if constexpr (HasPlausible<Estimator>::value)
    return est.plausible(sample, model);
  else
    return true;
}

// Whether the estimator solves two minimal samples at once (solve_minimal_pair).
template <typename E, typename = void>
struct HasPairSolve : std::false_type {};
template <typename E>
struct HasPairSolve<E, std::void_t<decltype(std::declval<const E&>().solve_minimal_pair(
                           std::declval<const int*>(), std::declval<const int*>(),
                           std::declval<std::vector<typename E::Model>*>(),
                           std::declval<std::vector<typename E::Model>*>()))>> : std::true_type {};

// est.squared_errors(model, i, j, r2) when the estimator has it, else two squared_error calls.
template <typename E, typename = void>
struct HasPairErrors : std::false_type {};
template <typename E>
struct HasPairErrors<E,
                     std::void_t<decltype(std::declval<const E&>().squared_errors(
                         std::declval<const typename E::Model&>(), 0, 0, std::declval<double*>()))>>
    : std::true_type {};
template <typename Estimator>
EIGEN_ALWAYS_INLINE void squared_errors(const Estimator& est,
                                        const typename Estimator::Model& model, int i, int j,
                                        double* r2) {
  if constexpr (HasPairErrors<Estimator>::value) {
    est.squared_errors(model, i, j, r2);
  } else {
    r2[0] = est.squared_error(model, i);
    r2[1] = est.squared_error(model, j);
  }
}

// The SPRT state: log of the likelihood-ratio steps and of the decision threshold A.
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
    // A = k1 + 1 + log A by fixed-point iteration, which contracts by 1 / A per step: stop once a
    // step moves A by less than 1e-9 relative (three or four steps; this runs after every SPRT
    // rejection, so its logarithms add up).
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

// PROSAC sampling (Chum & Matas 2005): the t-th sample comes from the top n(t) of the ranking,
// n growing from the sample size to all data on the schedule that makes the first T_N samples
// match, in expectation, T_N uniform ones (T_N = the iteration cap). Each sample holds the n-th
// ranked point while n has just grown, so that every subset size gets its share of samples.
class ProsacSampler {
 public:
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

// Adds one datum's squared error to an MSAC cost or an inlier count (minus); true for an inlier.
inline bool add_residual(double r2, double tau_sq, RansacScoring scoring, double* cost) {
  const bool inlier = r2 < tau_sq;
  if (scoring == RansacScoring::kMsac)
    *cost += inlier ? r2 : tau_sq;
  else if (inlier)
    *cost -= 1.0;
  return inlier;
}

// Cost of `model` over all data; stops early (returns +inf) once it exceeds `bail_out`.
template <typename Estimator>
double score_model(const Estimator& est, const typename Estimator::Model& model, double tau_sq,
                   RansacScoring scoring, double bail_out, int* num_inliers) {
  const int n = est.num_data();
  double cost = 0.0;
  int inliers = 0;
  for (int i = 0; i < n; i += 2) {  // in pairs, each datum in turn
    double r2[2];
    squared_errors(est, model, i, std::min(i + 1, n - 1), r2);
    for (int lane = 0; lane < 2 && i + lane < n; ++lane) {
      inliers += add_residual(r2[lane], tau_sq, scoring, &cost);
      // MSAC cost only grows: bail out once this model cannot win.
      if (scoring == RansacScoring::kMsac && cost > bail_out) {
        *num_inliers = inliers;
        return std::numeric_limits<double>::infinity();
      }
    }
  }
  *num_inliers = inliers;
  return cost;
}

// The partial-count bail-out (Capel 2005): in a random order, the first k points of a model
// holding as many inliers as the best (ratio p) show about k p of them, with hypergeometric
// variance k p (1 - p) (n - k) / (n - 1). A model that falls this many standard deviations below
// is dropped: the SPRT only separates good models from bad ones, and leaves a mediocre model
// (from a noisy all-inlier sample, say) to be scored in full. Tested every kBailOutStride points
// from kBailOutStart on; a model with as many inliers as the best crosses the bound with
// probability well below 1 % over all the tests. (So a model is judged by its inlier count
// first: one with clearly fewer inliers than the best is dropped even if its MSAC cost would
// have been lower, which takes inlier residuals far smaller than the best's.) Part of the SPRT's
// early rejection, so off with RansacOptions::sprt = false (paper mode).
constexpr double kBailOutSigmas = 4.0;
constexpr int kBailOutStart = 64, kBailOutStride = 16;

// Like score_model, in the order `order`, with the SPRT and the partial-count bail-out against
// the best model's inlier ratio `best_ratio`: returns +inf when the model is dropped (an SPRT
// rejection is recorded) or cannot beat `bail_out`.
template <typename Estimator>
double score_model_sprt(const Estimator& est, const typename Estimator::Model& model, double tau_sq,
                        RansacScoring scoring, double bail_out, double best_ratio,
                        const std::vector<int>& order, Sprt* sprt, int* num_inliers) {
  const int n = est.num_data();
  const double spread = best_ratio * (1.0 - best_ratio) / std::max(n - 1, 1);
  double cost = 0.0, log_lambda = 0.0;
  int inliers = 0;
  static_assert(kBailOutStart % kBailOutStride == 0, "the first test falls on the stride");
  int next_test = kBailOutStart - 1;  // the k at which seen = k + 1 is due for the next test
  const double inlier_step = sprt->inlier_step(), outlier_step = sprt->outlier_step();
  const double log_a = sprt->log_a();
  // Datum k (in `order`) with squared error r2; false once the model is dropped.
  const auto take = [&](int k, double r2) {
    if (k == next_test) {
      next_test += kBailOutStride;
      const int seen = k + 1;
      const double sd = std::sqrt(seen * spread * (n - seen));
      if (inliers < best_ratio * seen - kBailOutSigmas * sd) return false;
    }
    if (add_residual(r2, tau_sq, scoring, &cost)) {
      ++inliers;
      log_lambda += inlier_step;
    } else {
      log_lambda += outlier_step;
    }
    if (log_lambda > log_a) {
      sprt->record_rejection(k + 1, inliers);
      return false;
    }
    return !(scoring == RansacScoring::kMsac && cost > bail_out);
  };
  for (int k = 0; k < n; k += 2) {  // in pairs, each datum in turn
    double r2[2];
    squared_errors(est, model, order[static_cast<std::size_t>(k)],
                   order[static_cast<std::size_t>(std::min(k + 1, n - 1))], r2);
    if (!take(k, r2[0]) || (k + 1 < n && !take(k + 1, r2[1]))) {
      *num_inliers = inliers;
      return std::numeric_limits<double>::infinity();
    }
  }
  *num_inliers = inliers;
  return cost;
}

// LO's working set holds this many times local_optimization_points matches: at 25 % inliers it
// still gives each refit its full share.
constexpr int kLoWorkingFactor = 4;

// Cost of `model` over all data, or over the data `among` lists when it is given (no bail-out),
// its inlier indices into *inliers.
template <typename Estimator>
double score_and_collect(const Estimator& est, const typename Estimator::Model& model,
                         double tau_sq, RansacScoring scoring, std::vector<int>* inliers,
                         const std::vector<int>* among = nullptr) {
  // Every index is written and the count advances by the verdict: no branch on it, which
  // mispredicts on about every third match at 30 % outliers.
  const int n = est.num_data();
  inliers->resize(among ? among->size() : static_cast<std::size_t>(n));
  int* out = inliers->data();
  std::size_t count = 0;
  double cost = 0.0;
  const auto take_all = [&](int size, auto index) {  // data index(0 .. size), in pairs
    for (int k = 0; k < size; k += 2) {
      const int i = index(k), j = index(std::min(k + 1, size - 1));
      double r2[2];
      squared_errors(est, model, i, j, r2);
      out[count] = i;
      count += add_residual(r2[0], tau_sq, scoring, &cost);
      if (k + 1 == size) break;
      out[count] = j;
      count += add_residual(r2[1], tau_sq, scoring, &cost);
    }
  };
  if (among)
    take_all(static_cast<int>(among->size()),
             [among](int k) { return (*among)[static_cast<std::size_t>(k)]; });
  else
    take_all(n, [](int k) { return k; });
  inliers->resize(count);
  return cost;
}

// Iterated least squares from *model: refit on its inliers, take the new inliers, until they stop
// changing or the cost stops falling. Returns true when *model was improved. `inliers`, `next`
// and `subset` are scratch buffers with capacity num_data(), so the rounds do not allocate.
// `max_points` > 0 caps the inliers each refit sees (an even subsample, in `subset`).
// `working`, when given, is a random subset of the data on which the rounds select inliers and
// compare costs; the result is then scored once on all data and kept only if it beats *cost
// there. (A refit sees a few hundred inliers anyway, so re-scoring all data after every round
// buys nothing but time.)
template <typename Estimator>
bool local_optimize(const Estimator& est, double tau_sq, const RansacOptions& options,
                    int max_rounds, int max_points, typename Estimator::Model* model, double* cost,
                    int* num_inliers, std::vector<int>& inliers, std::vector<int>& next,
                    std::vector<int>& subset, const std::vector<int>* working = nullptr) {
  using Model = typename Estimator::Model;
  Model current = *model;
  // On all data the caller's *cost is this model's cost already; on a working set it is not.
  const double collected_cost =
      score_and_collect(est, current, tau_sq, options.scoring, &inliers, working);
  double current_cost = working ? collected_cost : *cost;
  bool improved = false;
  for (int round = 0; round < max_rounds; ++round) {
    const std::vector<int>* fit_on = &inliers;
    if (max_points > 0 && static_cast<int>(inliers.size()) > max_points) {
      subset.clear();
      const double step = static_cast<double>(inliers.size()) / max_points;
      for (int k = 0; k < max_points; ++k)
        subset.push_back(inliers[static_cast<std::size_t>(k * step)]);
      fit_on = &subset;
    }
    Model refit = current;
    if (!est.refit(*fit_on, &refit)) break;
    const double refit_cost =
        score_and_collect(est, refit, tau_sq, options.scoring, &next, working);
    if (!(refit_cost <= current_cost)) break;
    current = refit;
    current_cost = refit_cost;
    improved = true;
    const bool settled = next == inliers;
    inliers.swap(next);
    if (settled) break;
  }
  if (!improved) return false;
  if (working) {
    const double full_cost = score_and_collect(est, current, tau_sq, options.scoring, &next);
    if (!(full_cost <= *cost)) return false;
    current_cost = full_cost;
    inliers.swap(next);
  }
  *model = current;
  *cost = current_cost;
  *num_inliers = static_cast<int>(inliers.size());
  return true;
}

}  // namespace internal

// Runs RANSAC. `max_error` is the inlier threshold in the estimator's units (pixels for F).
// On return, *model holds the best model and *inlier_mask its inliers (size num_data()); pass a
// null inlier_mask when the caller scores the model itself.
// `order`, when not empty, ranks the data best first (a permutation of 0 .. num_data() - 1, e.g.
// by descriptor distance): samples are then drawn PROSAC-style from a growing top of the ranking.
template <typename Estimator>
RansacStats ransac(const Estimator& est, double max_error, const RansacOptions& options,
                   typename Estimator::Model* model, Mask* inlier_mask,
                   const std::vector<int>& order_by_quality = {}) {
  using Model = typename Estimator::Model;
  constexpr int kSample = Estimator::kSampleSize;
  RansacStats stats;
  const int n = est.num_data();
  if (inlier_mask) inlier_mask->assign(static_cast<std::size_t>(std::max(n, 0)), 0);
  if (n < kSample) return stats;

  const double tau_sq = max_error * max_error;
  std::mt19937_64 rng(options.seed);
  std::vector<Model> models, next_models;
  models.reserve(Estimator::kMaxModels);
  next_models.reserve(Estimator::kMaxModels);
  int sample[kSample], next_sample[kSample];
  bool have_next = false;
  std::vector<int> lo_inliers, lo_next, lo_subset;  // LO scratch, allocated once
  lo_inliers.reserve(static_cast<std::size_t>(n));
  lo_next.reserve(static_cast<std::size_t>(n));
  lo_subset.reserve(static_cast<std::size_t>(std::max(options.local_optimization_points, 0)));
  // The SPRT verifies points in a random order, so that structure in the input order (a sorted
  // list, a region of outliers) does not bias it.
  std::vector<int> order;
  internal::Sprt sprt(internal::SolveCost<Estimator>::value);
  if (options.sprt) {
    order.resize(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i) order[static_cast<std::size_t>(i)] = i;
    std::shuffle(order.begin(), order.end(), rng);
  }
  // LO's working set: a random subset of kLoWorkingFactor x local_optimization_points matches
  // (sorted, for memory order), when the data are larger than that.
  std::vector<int> lo_working;
  const int working_size = internal::kLoWorkingFactor * options.local_optimization_points;
  if (options.local_optimization_points > 0 && n > working_size) {
    if (order.empty()) {  // the SPRT's random order, made here too when the SPRT is off
      order.resize(static_cast<std::size_t>(n));
      for (int i = 0; i < n; ++i) order[static_cast<std::size_t>(i)] = i;
      std::shuffle(order.begin(), order.end(), rng);
    }
    // The first working_size of the random order, listed in index order: flag them, then collect
    // the flags (one pass over n bytes instead of sorting random indices, which mispredicts).
    std::vector<std::uint8_t> picked(static_cast<std::size_t>(n), 0);
    for (int k = 0; k < working_size; ++k) picked[static_cast<std::size_t>(order[k])] = 1;
    lo_working.reserve(static_cast<std::size_t>(working_size));
    for (int i = 0; i < n; ++i)
      if (picked[static_cast<std::size_t>(i)]) lo_working.push_back(i);
  }
  const std::vector<int>* working = lo_working.empty() ? nullptr : &lo_working;

  std::optional<internal::ProsacSampler> prosac;
  if (!order_by_quality.empty()) prosac.emplace(order_by_quality, kSample, options.max_iterations);

  double best_cost = std::numeric_limits<double>::infinity();
  int best_inliers = 0;
  Model best{};
  bool have_best = false;
  int polished_inliers = 0;  // inliers of the best model after its last LO
  int needed = options.max_iterations;
  const auto draw = [&](int* out) {
    if (prosac)
      prosac->draw(rng, out);
    else
      internal::draw_sample(n, kSample, rng, out);
  };
  int it = 0;
  for (; it < needed && it < options.max_iterations; ++it) {
    if (have_next) {  // drawn and solved with the previous sample
      std::copy(next_sample, next_sample + kSample, sample);
      models.swap(next_models);
      have_next = false;
    } else {
      draw(sample);
      models.clear();
      if constexpr (internal::HasPairSolve<Estimator>::value) {
        // The next sample too, when the loop will take it as things stand: the RNG gives the
        // same samples in the same order, and a pair left unused at the end changes nothing.
        if (it + 1 < needed && it + 1 < options.max_iterations) {
          draw(next_sample);
          next_models.clear();
          est.solve_minimal_pair(sample, next_sample, &models, &next_models);
          have_next = true;
        } else {
          est.solve_minimal(sample, &models);
        }
      } else {
        est.solve_minimal(sample, &models);
      }
    }
    for (const Model& m : models) {
      if (options.sprt && !sprt.active() && !internal::plausible(est, sample, m)) continue;
      int inliers = 0;
      const double cost =
          sprt.active()  // only ever with options.sprt: set_epsilon is called then alone
              ? internal::score_model_sprt(est, m, tau_sq, options.scoring, best_cost,
                                           static_cast<double>(best_inliers) / n, order, &sprt,
                                           &inliers)
              : internal::score_model(est, m, tau_sq, options.scoring, best_cost, &inliers);
      if (cost < best_cost) {
        best_cost = cost;
        best_inliers = inliers;
        best = m;
        have_best = true;
        // LO-RANSAC (Chum et al. 2003): polish a new best, so that later samples are judged
        // against a model near the optimum of its basin; but only one with clearly more inliers
        // (10 %) than the last polished one, and more than twice what a bad model explains
        // (delta n): polishing a chance model or one that barely edges out a polished one leads
        // nowhere, so LO runs a few times per call.
        if (options.local_optimization && inliers >= kSample && inliers > 2.0 * sprt.delta() * n &&
            inliers > polished_inliers + polished_inliers / 10) {
          internal::local_optimize(est, tau_sq, options, options.local_optimization_rounds,
                                   options.local_optimization_points, &best, &best_cost,
                                   &best_inliers, lo_inliers, lo_next, lo_subset, working);
          polished_inliers = best_inliers;
        }
        inliers = best_inliers;
        if (options.sprt) sprt.set_epsilon(static_cast<double>(inliers) / n);
        // A good sample is found and survives the SPRT with probability w^k (1 - 1/A).
        const double w =
            static_cast<double>(inliers) / n * std::pow(sprt.pass_probability(), 1.0 / kSample);
        needed = ransac_required_iterations(w, kSample, options.confidence, options.min_iterations,
                                            options.max_iterations);
      }
    }
  }
  stats.iterations = it;
  if (!have_best || best_inliers < kSample) return stats;

  if (options.final_refit &&
      best_inliers >= options.final_refit_min_inlier_ratio * static_cast<double>(n) &&
      internal::local_optimize(est, tau_sq, options, options.refit_rounds, 0, &best, &best_cost,
                               &best_inliers, lo_inliers, lo_next, lo_subset))
    stats.refit_accepted = true;

  if (inlier_mask)
    for (int i = 0; i < n; i += 2) {
      double r2[2];
      internal::squared_errors(est, best, i, std::min(i + 1, n - 1), r2);
      (*inlier_mask)[i] = r2[0] < tau_sq ? 1 : 0;
      if (i + 1 < n) (*inlier_mask)[i + 1] = r2[1] < tau_sq ? 1 : 0;
    }
  *model = best;
  stats.num_inliers = best_inliers;
  stats.inlier_ratio = static_cast<double>(best_inliers) / n;
  stats.score = best_cost;
  stats.success = best_inliers >= kSample;
  return stats;
}

inline bool RansacOptions::validate(std::string* why) const {
  auto fail = [why](const char* msg) {
    if (why) *why = msg;
    return false;
  };
  if (!(confidence > 0.0 && confidence < 1.0)) return fail("ransac.confidence must be in (0, 1)");
  if (min_iterations < 1) return fail("ransac.min_iterations must be >= 1");
  if (refit_rounds < 1) return fail("ransac.refit_rounds must be >= 1");
  if (!(final_refit_min_inlier_ratio >= 0.0 && final_refit_min_inlier_ratio <= 1.0))
    return fail("ransac.final_refit_min_inlier_ratio must be in [0, 1]");
  if (local_optimization_rounds < 1) return fail("ransac.local_optimization_rounds must be >= 1");
  if (local_optimization_points < 0)
    return fail("ransac.local_optimization_points must be >= 0 (0 = all)");
  if (max_iterations < min_iterations)
    return fail("ransac.max_iterations must be >= ransac.min_iterations");
  return true;
}

}  // namespace mvfilter

#endif  // MVFILTER_RANSAC_H_
