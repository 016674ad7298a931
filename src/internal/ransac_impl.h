// The RANSAC loop, generic over an estimator at compile time (Fischler & Bolles 1981), with
// MSAC scoring, LO-RANSAC, the SPRT (sprt.h) and PROSAC sampling (samplers.h). The options and
// the formulas are in mvfilter/ransac.h.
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
//   // Least-squares fit on a set of inliers, starting from *model (the current best); false when
//   // the set is degenerate.
//   bool refit(const std::vector<int>& inliers, Model* model) const;
//   // Optional: the squared errors of data i and j at once, each exactly what squared_error
//   // gives (a batch of two, which an estimator can evaluate in two SIMD lanes).
//   void squared_errors(const Model& model, int i, int j, double* r2) const;  // r2[0], r2[1]
//   // Optional: the cost of one solve_minimal call in squared_error calls (the SPRT's t_M; 100
//   // if absent).
//   static constexpr double kSolveCost;
//   // Optional: false for a model of `sample` that cannot be the scene's (e.g. no camera placement
//   // puts the sample in front of both cameras). Such models are skipped unscored while the SPRT
//   // is not yet active, and scored once it is: at small baselines keypoint noise can put a sample
//   // point of a near-true model behind a camera, and an active SPRT drops a bad model after a few
//   // dozen points anyway. All models are plausible if absent.
//   bool plausible(const int* sample, const Model& model) const;
//
// A model is also dropped once its partial inlier count falls clearly below the best model's
// (Capel 2005; see kBailOutSigmas), as part of the SPRT's early rejection.
#ifndef MVFILTER_INTERNAL_RANSAC_IMPL_H_
#define MVFILTER_INTERNAL_RANSAC_IMPL_H_

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <random>
#include <type_traits>
#include <utility>
#include <vector>

#include "internal/samplers.h"
#include "internal/sprt.h"
#include "mvfilter/ransac.h"
#include "mvfilter/types.h"

namespace mvfilter {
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

// PROSAC's non-randomness test (Chum & Matas 2005) at a one-sided 5 % level, by the normal
// approximation to the binomial: inliers of a wrong model among n ranked data are the sample's m
// plus Binomial(n - m, chance).
constexpr double kProsacNonRandomZ = 1.645;
// The chance inlier ratio when RansacOptions::give_up_inlier_ratio is not set.
constexpr double kProsacDefaultChance = 0.05;

// PROSAC's stopping rule for a new best model. The search may stop, while the sampler has drawn
// from at most the top n of the ranking, once it has drawn the standard sample count for the
// model's inlier ratio among the top n' of the ranking, for some n' >= n whose inlier count
// passes the non-randomness test. The count falls as the ratio grows, so the rule needs, per n,
// only the highest such ratio over n' >= n: (*ratio)[n] (0: no such n').
template <typename Estimator>
void prosac_stop_ratios(const Estimator& est, const typename Estimator::Model& model,
                        double tau_sq, const std::vector<int>& ranking,
                        const RansacOptions& options, std::vector<double>* ratio) {
  constexpr int m = Estimator::kSampleSize;
  const int n = static_cast<int>(ranking.size());
  const double chance =
      options.give_up_inlier_ratio > 0.0 ? options.give_up_inlier_ratio : kProsacDefaultChance;
  std::vector<int> top_inliers(static_cast<std::size_t>(n) + 1, 0);  // among the top k
  for (int k = 0; k < n; k += 2) {  // two ranked data per call, one per lane
    const int last = std::min(k + 1, n - 1);
    double r2[2];
    squared_errors(est, model, ranking[static_cast<std::size_t>(k)],
                   ranking[static_cast<std::size_t>(last)], r2);
    for (int j = k; j <= last; ++j)
      top_inliers[static_cast<std::size_t>(j) + 1] =
          top_inliers[static_cast<std::size_t>(j)] + (r2[j - k] < tau_sq ? 1 : 0);
  }
  ratio->assign(static_cast<std::size_t>(n) + 1, 0.0);
  for (int size = n; size > m; --size) {
    const int inliers = top_inliers[static_cast<std::size_t>(size)];
    const double trials = size - m;
    const double random_inliers =
        m + trials * chance + kProsacNonRandomZ * std::sqrt(trials * chance * (1.0 - chance));
    const double here = inliers > random_inliers ? static_cast<double>(inliers) / size : 0.0;
    (*ratio)[static_cast<std::size_t>(size)] =
        std::max(here, size < n ? (*ratio)[static_cast<std::size_t>(size) + 1] : 0.0);
  }
}

// Runs RANSAC. `max_error` is the inlier threshold in the estimator's units (pixels for F).
// On return, *model holds the best model and *inlier_mask its inliers (size num_data()); pass a
// null inlier_mask when the caller scores the model itself.
// `order`, when not empty, ranks the data best first (a permutation of 0 .. num_data() - 1, e.g.
// by descriptor distance): samples are then drawn PROSAC-style from a growing top of the ranking.
// `initial`, when given, is a model expected near the data's (e.g. the previous video pair's):
// it is scored before any sample is drawn and kept as the best so far when it explains more
// than a bad model (2 delta n, the SPRT's) and than chance (the give-up support) do, so that it
// competes with the sampled models on their terms and cannot turn a hopeless problem into one.
template <typename Estimator>
RansacStats ransac(const Estimator& est, double max_error, const RansacOptions& options,
                   typename Estimator::Model* model, Mask* inlier_mask,
                   const std::vector<int>& order_by_quality = {},
                   const typename Estimator::Model* initial = nullptr) {
  using Model = typename Estimator::Model;
  constexpr int kSample = Estimator::kSampleSize;
  RansacStats stats;
  const int n = est.num_data();
  if (inlier_mask) inlier_mask->assign(static_cast<std::size_t>(std::max(n, 0)), 0);
  if (n < kSample) return stats;

  const double tau_sq = max_error * max_error;
  std::mt19937_64 rng(options.seed);
  std::vector<Model> models;
  models.reserve(Estimator::kMaxModels);
  int sample[kSample];
  std::vector<int> lo_inliers, lo_next, lo_subset;  // LO scratch, allocated once
  lo_inliers.reserve(static_cast<std::size_t>(n));
  lo_next.reserve(static_cast<std::size_t>(n));
  lo_subset.reserve(static_cast<std::size_t>(std::max(options.local_optimization_points, 0)));
  // The SPRT verifies points in a random order, so that structure in the input order (a sorted
  // list, a region of outliers) does not bias it.
  std::vector<int> order;
  Sprt sprt(SolveCost<Estimator>::value);
  if (options.sprt) {
    order.resize(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i) order[static_cast<std::size_t>(i)] = i;
    std::shuffle(order.begin(), order.end(), rng);
  }
  // LO's working set: a random subset of kLoWorkingFactor x local_optimization_points matches
  // (sorted, for memory order), when the data are larger than that.
  std::vector<int> lo_working;
  const int working_size = kLoWorkingFactor * options.local_optimization_points;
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

  std::optional<ProsacSampler> prosac;
  if (!order_by_quality.empty()) prosac.emplace(order_by_quality, kSample, options.max_iterations);

  double best_cost = std::numeric_limits<double>::infinity();
  int best_inliers = 0;
  Model best{};
  bool have_best = false;
  int polished_inliers = 0;  // inliers of the best model after its last LO
  int needed = options.max_iterations;
  // PROSAC's stopping rule for the best model (prosac_stop_ratios), the SPRT's factor on its
  // ratios, and the subset size its count was last computed for.
  std::vector<double> prosac_ratio;
  double prosac_pass = 1.0;
  int prosac_size = -1;
  const auto draw = [&](int* out) {
    if (prosac)
      prosac->draw(rng, out);
    else
      draw_sample(n, kSample, rng, out);
  };
  // A problem is hopeless when, after give_up_iterations samples, no model explains more than
  // chance does.
  const double give_up_support = options.give_up_inlier_ratio * static_cast<double>(n);
  const auto hopeless = [&](int iterations) {
    return options.give_up_iterations > 0 && iterations >= options.give_up_iterations &&
           static_cast<double>(best_inliers) <= give_up_support;
  };
  // A new best: LO, then the SPRT's inlier ratio and the iteration count follow it.
  const auto adopt = [&](const Model& m, double cost, int inliers) {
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
      local_optimize(est, tau_sq, options, options.local_optimization_rounds,
                     options.local_optimization_points, &best, &best_cost, &best_inliers,
                     lo_inliers, lo_next, lo_subset, working);
      polished_inliers = best_inliers;
    }
    inliers = best_inliers;
    if (options.sprt) sprt.set_epsilon(static_cast<double>(inliers) / n);
    // A good sample is found and survives the SPRT with probability w^k (1 - 1/A).
    const double w =
        static_cast<double>(inliers) / n * std::pow(sprt.pass_probability(), 1.0 / kSample);
    needed = ransac_required_iterations(w, kSample, options.confidence, options.min_iterations,
                                        options.max_iterations);
    // (The rule cannot stop before min_iterations: with the global count there already, it is
    // not worth a pass over the data.)
    if (prosac && options.prosac_stop_share > 0.0 && needed > options.min_iterations) {
      prosac_stop_ratios(est, best, tau_sq, order_by_quality, options, &prosac_ratio);
      prosac_pass = std::pow(sprt.pass_probability(), 1.0 / kSample);
      prosac_size = -1;
    } else {
      prosac_ratio.clear();
    }
  };
  // PROSAC's rule, for the subset the sampler has reached or the share's floor; the count is
  // recomputed only when that subset grows.
  const int prosac_floor = static_cast<int>(std::ceil(options.prosac_stop_share * n));
  int prosac_needed = 0;
  const auto prosac_done = [&](int iterations) {
    if (prosac_ratio.empty()) return false;
    const int size = std::min(n, std::max(prosac->subset_size(), prosac_floor));
    if (size != prosac_size) {
      prosac_size = size;
      const double w = prosac_ratio[static_cast<std::size_t>(size)];
      prosac_needed = w > 0.0 ? ransac_required_iterations(w * prosac_pass, kSample,
                                                           options.confidence,
                                                           options.min_iterations,
                                                           options.max_iterations)
                              : std::numeric_limits<int>::max();
    }
    return prosac_needed <= iterations;
  };
  if (initial) {
    int inliers = 0;
    const double cost = score_model(est, *initial, tau_sq, options.scoring, best_cost, &inliers);
    if (inliers > 2.0 * sprt.delta() * n && inliers > give_up_support)
      adopt(*initial, cost, inliers);
  }
  int it = 0;
  for (; it < needed && it < options.max_iterations && !hopeless(it) && !prosac_done(it); ++it) {
    draw(sample);
    models.clear();
    est.solve_minimal(sample, &models);
    for (const Model& m : models) {
      if (options.sprt && !sprt.active() && !plausible(est, sample, m)) continue;
      int inliers = 0;
      const double cost =
          sprt.active()  // only ever with options.sprt: set_epsilon is called then alone
              ? score_model_sprt(est, m, tau_sq, options.scoring, best_cost,
                                 static_cast<double>(best_inliers) / n, order, &sprt, &inliers)
              : score_model(est, m, tau_sq, options.scoring, best_cost, &inliers);
      if (cost < best_cost) adopt(m, cost, inliers);
    }
  }
  stats.iterations = it;
  stats.gave_up = it < options.max_iterations && hopeless(it);
  if (!have_best || best_inliers < kSample) return stats;

  if (options.final_refit &&
      best_inliers >= options.final_refit_min_inlier_ratio * static_cast<double>(n) &&
      local_optimize(est, tau_sq, options, options.refit_rounds, 0, &best, &best_cost,
                     &best_inliers, lo_inliers, lo_next, lo_subset))
    stats.refit_accepted = true;

  if (inlier_mask)
    for (int i = 0; i < n; i += 2) {
      double r2[2];
      squared_errors(est, best, i, std::min(i + 1, n - 1), r2);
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

}  // namespace internal
}  // namespace mvfilter

#endif  // MVFILTER_INTERNAL_RANSAC_IMPL_H_
