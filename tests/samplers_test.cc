// RANSAC's samplers (internal/samplers.h): uniform and PROSAC.
#include "internal/samplers.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <vector>

namespace mvfilter {
namespace internal {
namespace {

// Uniform samples hold distinct indices within [0, n), and every index turns up: 2000 samples of
// 5 from 20 give each index 500 draws on average, so none is missing by chance.
TEST(DrawSample, DistinctIndicesCoveringTheRange) {
  std::mt19937_64 rng(3);
  std::vector<int> seen(20, 0);
  int sample[5];
  for (int t = 0; t < 2000; ++t) {
    draw_sample(20, 5, rng, sample);
    for (int k = 0; k < 5; ++k) {
      ASSERT_GE(sample[k], 0);
      ASSERT_LT(sample[k], 20);
      for (int j = 0; j < k; ++j) EXPECT_NE(sample[j], sample[k]);
      ++seen[sample[k]];
    }
  }
  for (int i = 0; i < 20; ++i) EXPECT_GT(seen[i], 350) << "index " << i;
}

// PROSAC samples come from the top of the ranking, which grows to all data within the iteration
// cap; each holds distinct indices.
TEST(ProsacSampler, SamplesAreDistinctAndFromTheTopOfTheRanking) {
  std::vector<int> order(50);
  for (int i = 0; i < 50; ++i) order[i] = 49 - i;  // reversed ranking
  ProsacSampler sampler(order, 5, 1000);
  std::mt19937_64 rng(1);
  int sample[5];
  int previous_size = sampler.subset_size();
  for (int t = 0; t < 1000; ++t) {
    sampler.draw(rng, sample);
    EXPECT_GE(sampler.subset_size(), previous_size);  // the subset only grows
    previous_size = sampler.subset_size();
    for (int k = 0; k < 5; ++k) {
      EXPECT_GE(sample[k], 50 - sampler.subset_size());  // within the top of the ranking
      for (int j = 0; j < k; ++j) EXPECT_NE(sample[j], sample[k]);
    }
  }
  EXPECT_EQ(sampler.subset_size(), 50);  // grown to all data
}

// The schedule grows the subset to m + 1 at the first draw, and a sample drawn as the subset
// grows holds its newest datum: the first sample is the (m + 1)-th ranked datum and m - 1 of the
// m best.
TEST(ProsacSampler, FirstSampleIsFromTheTopOfTheRanking) {
  const std::vector<int> order = {7, 3, 9, 1, 0, 2, 4, 5, 6, 8};
  ProsacSampler sampler(order, 4, 100);
  std::mt19937_64 rng(2);
  int sample[4];
  sampler.draw(rng, sample);
  EXPECT_EQ(sampler.subset_size(), 5);
  EXPECT_EQ(sample[3], 0);  // order[4], the newest
  for (int k = 0; k < 3; ++k)
    EXPECT_NE(std::find(order.begin(), order.begin() + 4, sample[k]), order.begin() + 4);
}

}  // namespace
}  // namespace internal
}  // namespace mvfilter
