// select() from 8 threads on different data gives exactly the serial results: no global mutable
// state, one RNG per call.
#include <gtest/gtest.h>

#include <thread>
#include <vector>

#include "mvfilter/select.h"
#include "synthetic.h"

namespace mvfilter {
namespace {

TEST(Threads, EightConcurrentSelectsMatchSerialRuns) {
  constexpr int kThreads = 8;
  std::vector<synthetic::Scene> scenes;
  for (int k = 0; k < kThreads; ++k) {
    synthetic::SceneOptions o;
    o.num_points = 300;
    o.noise_px = 0.5;
    o.outlier_ratio = 0.1 * (k % 5);
    o.seed = 100 + k;
    scenes.push_back(synthetic::make_scene(o));
  }
  auto options_for = [](int k) {
    Options o = k % 2 ? Options::paper() : Options{};
    o.epipolar.ransac.seed = static_cast<std::uint64_t>(k);
    return o;
  };
  std::vector<Selection> serial(kThreads), parallel(kThreads);
  for (int k = 0; k < kThreads; ++k)
    serial[k] = select(scenes[k].x_a, scenes[k].x_b, scenes[k].K, options_for(k));
  std::vector<std::thread> threads;
  for (int k = 0; k < kThreads; ++k)
    threads.emplace_back([&, k] {
      parallel[k] = select(scenes[k].x_a, scenes[k].x_b, scenes[k].K, options_for(k));
    });
  for (std::thread& t : threads) t.join();
  for (int k = 0; k < kThreads; ++k) {
    EXPECT_EQ(parallel[k].status, serial[k].status) << "thread " << k;
    EXPECT_EQ(parallel[k].inlier_mask, serial[k].inlier_mask) << "thread " << k;
    EXPECT_EQ(parallel[k].R, serial[k].R) << "thread " << k;
    EXPECT_EQ(parallel[k].t, serial[k].t) << "thread " << k;
  }
}

}  // namespace
}  // namespace mvfilter
