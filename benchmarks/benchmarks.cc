// Google Benchmark suite: mvfilter end to end, per stage, and OpenCV on identical data.
//
// Every benchmark of a family sees the same synthetic pair (fixed seed): a rigid scene at 0.5 px
// keypoint noise plus random mismatches. Each reports the inlier precision and recall it achieved
// as user counters, so that speed is never bought with accuracy. OpenCV runs on one thread.
#include <benchmark/benchmark.h>
#include <mvfilter/mvfilter.h>
#include <pthread.h>
#include <sys/resource.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <condition_variable>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>
#include <thread>
#include <tuple>

#include "internal/coherence.h"
#include "internal/descriptor_search.h"
#include "internal/estimators.h"
#include "internal/ransac_impl.h"
#include "internal/sampson.h"
#include "synthetic.h"
#include "video.h"

namespace {

using mvfilter::synthetic::Scene;

constexpr double kThresholdPx = 1.5;  // the same pixel threshold for every method
constexpr double kConfidence = 0.999;

const Scene& scene(int matches, int outlier_pct) {
  static std::map<std::pair<int, int>, Scene> cache;
  const auto key = std::make_pair(matches, outlier_pct);
  auto it = cache.find(key);
  if (it == cache.end()) {
    mvfilter::synthetic::SceneOptions o;
    o.num_points = matches;
    o.noise_px = 0.5;
    o.outlier_ratio = outlier_pct / 100.0;
    o.seed = 12345;
    it = cache.emplace(key, mvfilter::synthetic::make_scene(o)).first;
  }
  return it->second;
}

// Inlier precision and recall of keep masks against the truth, pooled over scenes.
struct KeepCounts {
  long kept = 0, kept_good = 0, good = 0;
  void add(const Scene& s, const mvfilter::Mask& keep) {
    for (std::size_t i = 0; i < keep.size(); ++i) {
      const bool inlier = !s.is_outlier[i];
      good += inlier;
      kept += keep[i] != 0;
      kept_good += inlier && keep[i];
    }
  }
  void report(benchmark::State& state) const {
    state.counters["precision"] = kept ? static_cast<double>(kept_good) / kept : 0.0;
    state.counters["recall"] = good ? static_cast<double>(kept_good) / good : 0.0;
  }
};

void report(benchmark::State& state, const Scene& s, const mvfilter::Mask& keep) {
  KeepCounts counts;
  counts.add(s, keep);
  counts.report(state);
}

std::vector<cv::Point2d> to_cv(const mvfilter::Points2& p) {
  std::vector<cv::Point2d> out;
  for (const auto& q : p) out.emplace_back(q.x(), q.y());
  return out;
}

void Sizes(benchmark::internal::Benchmark* b) {
  for (int m : {250, 1000, 2000, 5000, 20000})
    for (int o : {10, 30, 50}) b->Args({m, o});
  // Hard pairs: few matches, most of them wrong, or all of them (no geometry at all).
  for (int m : {250, 1000})
    for (int o : {70, 100}) b->Args({m, o});
  b->Unit(benchmark::kMillisecond);
}

void run_select(benchmark::State& state, const mvfilter::Options& options) {
  const Scene& s = scene(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  mvfilter::Selection sel;
  for (auto _ : state) {
    sel = mvfilter::select(s.x_a, s.x_b, s.K, options);
    benchmark::DoNotOptimize(sel.inlier_mask.data());
  }
  report(state, s, sel.inlier_mask);
  state.counters["us_per_match"] = benchmark::Counter(
      static_cast<double>(s.x_a.size()),
      benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

void BM_Select(benchmark::State& state) { run_select(state, mvfilter::Options{}); }

// The reliability bound: one million matches (30 % outliers) in one call. RANSAC sees a 20000
// subsample; every other stage is linear in N.
void BM_SelectMillion(benchmark::State& state) { run_select(state, mvfilter::Options{}); }
BENCHMARK(BM_SelectMillion)->Args({1000000, 30})->Iterations(3)->Unit(benchmark::kMillisecond);

long minor_faults_of_this_thread() {
  rusage usage;
  getrusage(RUSAGE_THREAD, &usage);
  return usage.ru_minflt;
}

// Runs jobs on one long-lived thread, as a worker of a thread pool does.
class Worker {
 public:
  explicit Worker(const cpu_set_t& cpus)
      : thread_([this, cpus] {
          pthread_setaffinity_np(pthread_self(), sizeof(cpus), &cpus);
          loop();
        }) {}
  ~Worker() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    wake_.notify_all();
    thread_.join();
  }
  void run(const std::function<void()>& job) {
    std::unique_lock<std::mutex> lock(mutex_);
    job_ = &job;
    wake_.notify_all();
    wake_.wait(lock, [this] { return job_ == nullptr; });
  }

 private:
  void loop() {
    std::unique_lock<std::mutex> lock(mutex_);
    for (;;) {
      wake_.wait(lock, [this] { return stop_ || job_ != nullptr; });
      if (stop_) return;
      (*job_)();
      job_ = nullptr;
      wake_.notify_all();
    }
  }
  std::mutex mutex_;
  std::condition_variable wake_;
  const std::function<void()>* job_ = nullptr;
  bool stop_ = false;
  std::thread thread_;
};

// select() on the benchmark's own (main) thread against the same call on a worker thread, at
// 30 % outliers: Args({matches, where}), where 0 = main thread, 1 = a worker, 2 = the main thread
// writing into one reused Selection. glibc hands the freed top of the main thread's heap back to
// the system and a worker's arena keeps its pages, so memory that a call gets afresh is faulted
// in again on the main thread only. Both threads are pinned to the first CPU the process may use:
// the two vCPUs of a VM can differ by 15 %, and the comparison is of threads, not CPUs.
void BM_SelectOnThread(benchmark::State& state) {
  const Scene& s = scene(static_cast<int>(state.range(0)), 30);
  const int where = static_cast<int>(state.range(1));
  cpu_set_t before, one;
  pthread_getaffinity_np(pthread_self(), sizeof(before), &before);
  CPU_ZERO(&one);
  int first = 0;
  while (first < CPU_SETSIZE - 1 && !CPU_ISSET(first, &before)) ++first;
  CPU_SET(first, &one);
  pthread_setaffinity_np(pthread_self(), sizeof(one), &one);
  mvfilter::Selection sel;
  {
    std::unique_ptr<Worker> worker;
    if (where == 1) worker = std::make_unique<Worker>(one);
    long faults = 0;  // minor page faults of the calling thread, over the timed calls
    const std::function<void()> call = [&] {
      const long before = minor_faults_of_this_thread();
      if (where == 2)
        mvfilter::select(s.x_a, s.x_b, s.K, mvfilter::Options{}, mvfilter::MatchPriors{}, &sel);
      else
        sel = mvfilter::select(s.x_a, s.x_b, s.K);
      faults += minor_faults_of_this_thread() - before;
    };
    const auto run = [&] { worker ? worker->run(call) : call(); };
    run();  // the thread's first call: its arena and working storage start empty
    faults = 0;
    for (auto _ : state) {
      run();
      benchmark::DoNotOptimize(sel.inlier_mask.data());
    }
    state.counters["faults_per_call"] =
        benchmark::Counter(static_cast<double>(faults), benchmark::Counter::kAvgIterations);
  }
  pthread_setaffinity_np(pthread_self(), sizeof(before), &before);
  report(state, s, sel.inlier_mask);
}
BENCHMARK(BM_SelectOnThread)
    ->ArgNames({"matches", "where"})
    ->Args({50000, 0})
    ->Args({50000, 1})
    ->Args({50000, 2})
    ->Args({1000000, 0})
    ->Args({1000000, 1})
    ->Args({1000000, 2})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Select)->Apply(Sizes);

void BM_SelectPaper(benchmark::State& state) { run_select(state, mvfilter::Options::paper()); }
BENCHMARK(BM_SelectPaper)->Apply(Sizes);

// The default mode with the seven-point minimal solver (MinimalSolver::kSevenPoint).
mvfilter::Options seven_point_options() {
  mvfilter::Options o;
  o.epipolar.solver = mvfilter::MinimalSolver::kSevenPoint;
  return o;
}
void BM_SelectSevenPoint(benchmark::State& state) { run_select(state, seven_point_options()); }
BENCHMARK(BM_SelectSevenPoint)->Apply(Sizes);

void run_opencv_f(benchmark::State& state, int method) {
  cv::setNumThreads(1);
  const Scene& s = scene(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  const auto a = to_cv(s.x_a), b = to_cv(s.x_b);
  cv::Mat mask;
  for (auto _ : state) {
    cv::Mat F = cv::findFundamentalMat(a, b, method, kThresholdPx, kConfidence, mask);
    benchmark::DoNotOptimize(F.data);
  }
  mvfilter::Mask keep(s.x_a.size(), 0);
  for (std::size_t i = 0; i < keep.size() && !mask.empty(); ++i)
    keep[i] = mask.at<unsigned char>(static_cast<int>(i));
  report(state, s, keep);
}

void BM_OpenCV_FM_RANSAC(benchmark::State& state) { run_opencv_f(state, cv::FM_RANSAC); }
BENCHMARK(BM_OpenCV_FM_RANSAC)->Apply(Sizes);
void BM_OpenCV_USAC_MAGSAC(benchmark::State& state) { run_opencv_f(state, cv::USAC_MAGSAC); }
BENCHMARK(BM_OpenCV_USAC_MAGSAC)->Apply(Sizes);
void BM_OpenCV_USAC_ACCURATE(benchmark::State& state) { run_opencv_f(state, cv::USAC_ACCURATE); }
BENCHMARK(BM_OpenCV_USAC_ACCURATE)->Apply(Sizes);

// The hard cells over kScenes scenes of the same kind (seeds 1 .. kScenes), one scene per
// iteration in turn, so that the time is the mean over scenes: one scene's time depends on its
// draw (the near-miss band of the calibration check fills by chance on some). Precision and
// recall pool the last call on each scene.
constexpr int kScenes = 16;
const std::vector<Scene>& scene_set(int matches, int outlier_pct) {
  static std::map<std::pair<int, int>, std::vector<Scene>> cache;
  std::vector<Scene>& set = cache[std::make_pair(matches, outlier_pct)];
  if (set.empty())
    for (int seed = 1; seed <= kScenes; ++seed) {
      mvfilter::synthetic::SceneOptions o;
      o.num_points = matches;
      o.noise_px = 0.5;
      o.outlier_ratio = outlier_pct / 100.0;
      o.seed = static_cast<std::uint64_t>(seed);
      set.push_back(mvfilter::synthetic::make_scene(o));
    }
  return set;
}

// Runs `keep_of(k)` on scene k of the set, the scenes in turn; reports pooled precision and
// recall.
template <typename Keep>
void run_scenes(benchmark::State& state, const std::vector<Scene>& set, Keep keep_of) {
  std::vector<mvfilter::Mask> last(set.size());
  std::size_t k = 0;
  for (auto _ : state) {
    last[k] = keep_of(k);
    benchmark::DoNotOptimize(last[k].data());
    k = (k + 1) % set.size();
  }
  KeepCounts counts;
  for (std::size_t j = 0; j < set.size(); ++j) counts.add(set[j], last[j]);
  counts.report(state);
}

void SceneSets(benchmark::internal::Benchmark* b) {
  for (auto [m, o] : {std::pair{250, 50}, {250, 70}, {1000, 50}, {1000, 70}, {2000, 30}})
    b->Args({m, o});
  b->Unit(benchmark::kMillisecond);
}

void BM_SelectScenes(benchmark::State& state) {
  const std::vector<Scene>& set =
      scene_set(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  run_scenes(state, set, [&set](std::size_t k) {
    return mvfilter::select(set[k].x_a, set[k].x_b, set[k].K).inlier_mask;
  });
}
BENCHMARK(BM_SelectScenes)->Apply(SceneSets);

void BM_OpenCV_USAC_MAGSAC_Scenes(benchmark::State& state) {
  cv::setNumThreads(1);
  const std::vector<Scene>& set =
      scene_set(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  std::vector<std::vector<cv::Point2d>> a, b;
  for (const Scene& s : set) a.push_back(to_cv(s.x_a)), b.push_back(to_cv(s.x_b));
  run_scenes(state, set, [&](std::size_t k) {
    cv::Mat mask;
    cv::findFundamentalMat(a[k], b[k], cv::USAC_MAGSAC, kThresholdPx, kConfidence, mask);
    mvfilter::Mask keep(a[k].size(), 0);
    for (std::size_t i = 0; i < keep.size() && !mask.empty(); ++i)
      keep[i] = mask.at<unsigned char>(static_cast<int>(i));
    return keep;
  });
}
BENCHMARK(BM_OpenCV_USAC_MAGSAC_Scenes)->Apply(SceneSets);

void BM_OpenCV_FindEssentialMat(benchmark::State& state) {
  cv::setNumThreads(1);
  const Scene& s = scene(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  const auto a = to_cv(s.x_a), b = to_cv(s.x_b);
  cv::Mat K;
  cv::eigen2cv(s.K, K);
  cv::Mat mask;
  for (auto _ : state) {
    cv::Mat E = cv::findEssentialMat(a, b, K, cv::RANSAC, kConfidence, kThresholdPx, mask);
    cv::Mat R, t;
    if (E.rows == 3) cv::recoverPose(E, a, b, K, R, t, mask);
    benchmark::DoNotOptimize(R.data);
  }
  mvfilter::Mask keep(s.x_a.size(), 0);
  for (std::size_t i = 0; i < keep.size() && !mask.empty(); ++i)
    keep[i] = mask.at<unsigned char>(static_cast<int>(i)) != 0;
  report(state, s, keep);
}
BENCHMARK(BM_OpenCV_FindEssentialMat)->Apply(Sizes);

// ---- per stage, on the 2000-match, 30 % outlier pair ----------------------------------------

void BM_EightPointSolve(benchmark::State& state) {
  const Scene& s = scene(2000, 30);
  mvfilter::internal::FundamentalEstimator est(s.x_a, s.x_b);
  std::vector<Eigen::Matrix3d> models;
  models.reserve(1);
  const int sample[8] = {1, 2, 3, 4, 5, 6, 7, 8};
  for (auto _ : state) {
    models.clear();
    est.solve_minimal(sample, &models);
    benchmark::DoNotOptimize(models.data());
  }
}
BENCHMARK(BM_EightPointSolve);

void BM_FivePointSolve(benchmark::State& state) {
  const Scene& s = scene(2000, 30);
  mvfilter::internal::EssentialEstimator est(s.x_a, s.x_b, s.K);
  std::vector<Eigen::Matrix3d> models;
  models.reserve(10);
  const int sample[5] = {1, 2, 3, 4, 5};
  for (auto _ : state) {
    models.clear();
    est.solve_minimal(sample, &models);
    benchmark::DoNotOptimize(models.data());
  }
}
BENCHMARK(BM_FivePointSolve);

void BM_SevenPointSolve(benchmark::State& state) {
  const Scene& s = scene(2000, 30);
  mvfilter::internal::SevenPointEssentialEstimator est(s.x_a, s.x_b, s.K);
  std::vector<Eigen::Matrix3d> models;
  models.reserve(3);
  const int sample[7] = {1, 2, 3, 4, 5, 6, 7};
  for (auto _ : state) {
    models.clear();
    est.solve_minimal(sample, &models);
    benchmark::DoNotOptimize(models.data());
  }
}
BENCHMARK(BM_SevenPointSolve);

template <typename Estimator>
void run_ransac(benchmark::State& state, const Estimator& est, const Scene& s) {
  Eigen::Matrix3d F;
  mvfilter::Mask mask;
  for (auto _ : state) {
    mvfilter::internal::ransac(est, kThresholdPx, mvfilter::RansacOptions{}, &F, &mask);
    benchmark::DoNotOptimize(F.data());
  }
  report(state, s, mask);
}

void BM_RansacEightPoint(benchmark::State& state) {
  const Scene& s = scene(2000, 30);
  run_ransac(state, mvfilter::internal::FundamentalEstimator(s.x_a, s.x_b), s);
}
BENCHMARK(BM_RansacEightPoint)->Unit(benchmark::kMillisecond);

void BM_RansacFivePoint(benchmark::State& state) {
  const Scene& s = scene(2000, 30);
  run_ransac(state, mvfilter::internal::EssentialEstimator(s.x_a, s.x_b, s.K), s);
}
BENCHMARK(BM_RansacFivePoint)->Unit(benchmark::kMillisecond);

void BM_RansacSevenPoint(benchmark::State& state) {
  const Scene& s = scene(2000, 30);
  run_ransac(state, mvfilter::internal::SevenPointEssentialEstimator(s.x_a, s.x_b, s.K), s);
}
BENCHMARK(BM_RansacSevenPoint)->Unit(benchmark::kMillisecond);

void BM_DecomposeEssential(benchmark::State& state) {
  const Scene& s = scene(2000, 30);
  mvfilter::Mask inliers(s.x_a.size());
  for (std::size_t i = 0; i < inliers.size(); ++i) inliers[i] = !s.is_outlier[i];
  for (auto _ : state) {
    const auto r = mvfilter::recover_pose(s.F, s.K, s.x_a, s.x_b, inliers);
    benchmark::DoNotOptimize(r.num_in_front);
  }
}
BENCHMARK(BM_DecomposeEssential)->Unit(benchmark::kMicrosecond);

void BM_CompensateAndMotionVector(benchmark::State& state) {
  const Scene& s = scene(2000, 30);
  for (auto _ : state) {
    const auto c = mvfilter::compensate_rotation(s.x_a, s.K, s.b_from_a.R);
    const auto r = mvfilter::motion_vector_test(c, s.x_b, s.K * s.b_from_a.t, {}, {}, 0.5);
    benchmark::DoNotOptimize(r.num_kept);
  }
}
BENCHMARK(BM_CompensateAndMotionVector)->Unit(benchmark::kMicrosecond);

void BM_Refine(benchmark::State& state) {
  const Scene& s = scene(2000, 30);
  mvfilter::Mask inliers(s.x_a.size());
  for (std::size_t i = 0; i < inliers.size(); ++i) inliers[i] = !s.is_outlier[i];
  mvfilter::Pose start = s.b_from_a;
  start.R = mvfilter::synthetic::rotation_from_axis_angle(Eigen::Vector3d(0.003, -0.002, 0.001)) *
            start.R;
  for (auto _ : state) {
    const auto r = mvfilter::refine_pose(s.x_a, s.x_b, inliers, s.K, start);
    benchmark::DoNotOptimize(r.final_cost);
  }
}
BENCHMARK(BM_Refine)->Unit(benchmark::kMillisecond);

// The coherent-motion labels (select()'s last step) on 2000/30 with the true F: 600 rejected
// matches, each with its neighbours in the 3 x 3 grid cells around it (8 at the mean density).
void BM_LabelCoherentMotion(benchmark::State& state) {
  const Scene& s = scene(2000, 30);
  std::vector<mvfilter::Verdict> start(s.x_a.size(), mvfilter::Verdict::kKept);
  for (std::size_t i = 0; i < start.size(); ++i)
    if (s.is_outlier[i]) start[i] = mvfilter::Verdict::kEpipolarOutlier;
  std::vector<double> sampson(s.x_a.size());
  mvfilter::internal::sampson_distances(s.F, s.x_a, s.x_b, sampson.data());
  std::vector<mvfilter::Verdict> verdicts;
  std::vector<double> offsets;
  for (auto _ : state) {
    verdicts = start;
    const auto n = mvfilter::internal::label_coherent_motion(s.x_a, s.x_b, s.F, sampson, 0.5, {},
                                                             &verdicts, &offsets);
    benchmark::DoNotOptimize(n.epipolar);
  }
}
BENCHMARK(BM_LabelCoherentMotion)->Unit(benchmark::kMicrosecond);

// ---- images: ORB matching and one frame of a 640x480 video ----------------------------------

cv::Mat texture(int width, int height, std::uint64_t seed) {
  cv::Mat img(height, width, CV_8UC1);
  cv::RNG rng(seed);
  rng.fill(img, cv::RNG::UNIFORM, 0, 255);
  cv::GaussianBlur(img, img, cv::Size(0, 0), 2.0);
  return img;
}

struct VideoPair {
  cv::Mat a, b;
  VideoPair() {
    const cv::Mat big = texture(700, 540, 5);
    a = big(cv::Rect(20, 20, 640, 480)).clone();
    b = big(cv::Rect(26, 23, 640, 480)).clone();  // the camera moved 6 px sideways, 3 px down
  }
};
const VideoPair& video() {
  static const VideoPair v;
  return v;
}

void BM_OrbMatch(benchmark::State& state) {
  cv::setNumThreads(1);
  const VideoPair& v = video();
  std::size_t matches = 0;
  for (auto _ : state) {
    const auto m = mvfilter::match_orb(v.a, v.b);
    matches = m.x_a.size();
    benchmark::DoNotOptimize(m.x_a.data());
  }
  state.counters["matches"] = static_cast<double>(matches);
}
BENCHMARK(BM_OrbMatch)->Unit(benchmark::kMillisecond);

// Matching alone, 2000 x 2000 features: brute force (radius 0) and the video window (20 px).
void BM_MatchFeatures(benchmark::State& state) {
  const VideoPair& v = video();
  static const mvfilter::OrbFeatures a = mvfilter::detect_orb(v.a), b = mvfilter::detect_orb(v.b);
  cv::setNumThreads(1);
  mvfilter::MatchingOptions o;
  o.search_radius_px = static_cast<double>(state.range(0));
  std::size_t matches = 0;
  for (auto _ : state) {
    const auto m = mvfilter::match_features(a, b, o);
    matches = m.x_a.size();
    benchmark::DoNotOptimize(m.x_a.data());
  }
  state.counters["matches"] = static_cast<double>(matches);
}
BENCHMARK(BM_MatchFeatures)->Arg(0)->Arg(20)->Unit(benchmark::kMillisecond);

// The windowed search with a cross check, 2000 x 2000 features, at the video's radii (16 px, and
// 64 px for a reference 4 or more frames back): /R/0 searches each way (two searches, the peer),
// /R/1 once with its reverse neighbours (what match_features() does).
void BM_WindowedCrossCheck(benchmark::State& state) {
  const VideoPair& v = video();
  static const mvfilter::OrbFeatures a = mvfilter::detect_orb(v.a), b = mvfilter::detect_orb(v.b);
  const double radius = static_cast<double>(state.range(0));
  const bool one_search = state.range(1) != 0;
  const double ratio = mvfilter::MatchingOptions().ratio;
  std::vector<mvfilter::internal::Nearest> forward, backward;
  for (auto _ : state) {
    if (one_search) {
      forward = mvfilter::internal::windowed_nearest(a, b, radius, ratio, &backward);
    } else {
      forward = mvfilter::internal::windowed_nearest(a, b, radius, ratio);
      backward = mvfilter::internal::windowed_nearest(b, a, radius, 0.0);
    }
    benchmark::DoNotOptimize(forward.data());
    benchmark::DoNotOptimize(backward.data());
  }
}
BENCHMARK(BM_WindowedCrossCheck)
    ->Args({16, 0})
    ->Args({16, 1})
    ->Args({64, 0})
    ->Args({64, 1})
    ->Unit(benchmark::kMillisecond);

void BM_Pipeline640(benchmark::State& state) {
  cv::setNumThreads(1);
  const VideoPair& v = video();
  Eigen::Matrix3d K;
  K << 520, 0, 320, 0, 520, 240, 0, 0, 1;
  // Video: features move a few pixels between frames, so matching searches a window around each
  // feature's previous position (20 px here; the frames move 6.7 px).
  mvfilter::MatchingOptions matching;
  matching.search_radius_px = 20.0;
  const mvfilter::OrbFeatures previous = mvfilter::detect_orb(v.a);  // the last frame's features
  int kept = 0;
  for (auto _ : state) {
    const mvfilter::OrbFeatures current = mvfilter::detect_orb(v.b);
    const mvfilter::MatchResult m = mvfilter::match_features(previous, current, matching);
    const mvfilter::Selection s = mvfilter::select(m.x_a, m.x_b, K);
    kept = s.counts.kept;
    benchmark::DoNotOptimize(s.inlier_mask.data());
  }
  state.counters["kept"] = kept;
}
BENCHMARK(BM_Pipeline640)->Unit(benchmark::kMillisecond);

// ---- video: the sequence front end against ORB detection on the same frames -----------------

// 16 frames of the synthetic video (640x480, a textured surface with relief), the camera moving
// sideways and turning a little, rendered once.
const std::vector<cv::Mat>& video_frames() {
  static const std::vector<cv::Mat> frames = [] {
    const mvfilter::synthetic::SyntheticVideo video;
    std::vector<cv::Mat> f;
    for (int k = 0; k < 16; ++k) {
      mvfilter::Pose p;
      p.R = Eigen::AngleAxisd(0.1 * k * M_PI / 180.0, Eigen::Vector3d::UnitX()).toRotationMatrix();
      p.t = p.R * Eigen::Vector3d(-0.03 * k, -0.005 * k, 0.0);
      f.push_back(video.render(p));
    }
    return f;
  }();
  return frames;
}

// ORB alone per frame: the floor for BM_Sequence640.
void BM_OrbDetect640(benchmark::State& state) {
  cv::setNumThreads(1);
  const std::vector<cv::Mat>& frames = video_frames();
  const mvfilter::SequenceOptions options;  // the sequence's ORB settings
  std::size_t k = 0, keypoints = 0;
  for (auto _ : state) {
    const mvfilter::OrbFeatures f =
        mvfilter::detect_orb(frames[k++ % frames.size()], options.matching);
    keypoints = f.keypoints.size();
    benchmark::DoNotOptimize(f.keypoints.data());
  }
  state.counters["keypoints"] = static_cast<double>(keypoints);
}
BENCHMARK(BM_OrbDetect640)->Unit(benchmark::kMillisecond);

// Sequence::add per frame: ORB, windowed matching against the reference, select(). The 16
// frames are fed in order; a new sequence starts (untimed) when they run out.
void BM_Sequence640(benchmark::State& state) {
  cv::setNumThreads(1);
  const std::vector<cv::Mat>& frames = video_frames();
  const Eigen::Matrix3d K = mvfilter::synthetic::SyntheticVideo().K();
  auto sequence = std::make_unique<mvfilter::Sequence>(K);
  std::size_t k = 0;
  double kept = 0, pairs = 0, tested = 0;
  for (auto _ : state) {
    if (k == frames.size()) {
      state.PauseTiming();
      sequence = std::make_unique<mvfilter::Sequence>(K);
      k = 0;
      state.ResumeTiming();
    }
    const mvfilter::FrameResult r = sequence->add(frames[k++]);
    if (r.reference >= 0) {
      kept += r.selection.counts.kept;
      pairs += 1;
      tested += r.motion_vector_tested;
    }
    benchmark::DoNotOptimize(r.selection.inlier_mask.data());
  }
  state.counters["kept"] = pairs > 0 ? kept / pairs : 0.0;
  state.counters["mv_tested"] = pairs > 0 ? tested / pairs : 0.0;
}
BENCHMARK(BM_Sequence640)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
