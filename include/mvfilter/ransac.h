// RANSAC's options and statistics, shared by every stage that estimates a model robustly.
//
// Scoring is MSAC (Torr & Zisserman 2000): sum_i min(r_i^2, tau^2), lower is better, or plain
// inlier counting. The iteration count adapts to the inlier ratio w of the best model so far:
//   n = log(1 - confidence) / log(1 - w^s),  s = the minimal sample size,
// clamped to [min_iterations, max_iterations]. LO-RANSAC (Chum et al. 2003) refits every clearly
// better model on its inliers; the SPRT (Matas & Chum 2005) drops bad models after a few points.
// The loop itself is internal (src/internal/ransac_impl.h).
#ifndef MVFILTER_RANSAC_H_
#define MVFILTER_RANSAC_H_

#include <cstdint>
#include <string>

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
  // Each LO refit uses at most this many of the inliers, evenly spread (0 = all); on more than
  // 4x this many data, LO selects inliers and compares refits on a random working set of that
  // size and scores its result once on all data. LO only has to bring the model near the
  // optimum of its basin, which a few dozen inliers do; stage 6 fits the final pose.
  int local_optimization_points = 64;
  int local_optimization_rounds = 3;  // refit rounds per LO (the final refit: refit_rounds)
  bool sprt = true;  // early rejection of bad models by the sequential probability ratio test
  // Give up on a hopeless problem: stop after give_up_iterations samples when no model so far
  // holds more than give_up_inlier_ratio of the data (0 iterations = never give up). select()
  // sets the ratio to what random matches can explain.
  int give_up_iterations = 0;
  double give_up_inlier_ratio = 0.0;
  // With a PROSAC ranking, the search also ends by PROSAC's own rule (Chum & Matas 2005): once,
  // for some top subset of the ranking that holds at least this share of the data (and all that
  // the sampler has drawn from), the best model's inliers in it are more than chance explains,
  // and the samples drawn are as many as their ratio in that subset asks for at `confidence`.
  // Chance is give_up_inlier_ratio when it is set, 5 % otherwise. A smaller subset can be held
  // by one coherent group (an instrument, a deforming region), so the share is half; 0 = the
  // rule above alone. The epipolar stage applies it to its motion-consistency ranking only
  // (EpipolarOptions::motion_ranking).
  double prosac_stop_share = 0.5;

  bool validate(std::string* why) const;
};

struct RansacStats {
  int iterations = 0;       // minimal samples drawn
  int num_inliers = 0;      // inliers of the returned model
  double inlier_ratio = 0;  // num_inliers / num_data
  double score = 0;         // MSAC cost or minus the inlier count of the returned model
  bool refit_accepted = false;
  bool success = false;  // a model with at least a minimal sample's inliers was found
  // The search ended by the give-up (give_up_iterations), before max_iterations: no model held
  // more than give_up_inlier_ratio of the data.
  bool gave_up = false;
};

// Number of iterations needed so that, with probability `confidence`, at least one sample of
// `sample_size` points is all inliers when the inlier ratio is `inlier_ratio`.
int ransac_required_iterations(double inlier_ratio, int sample_size, double confidence,
                               int min_iterations, int max_iterations);

}  // namespace mvfilter

#endif  // MVFILTER_RANSAC_H_
