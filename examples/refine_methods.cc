// The refinement methods compared on synthetic scenes with known truth: every scene is run
// through select() with default options but the refinement method, and the pose errors and the
// time per call are printed as a table (docs/default-mode.md, "Refinement").
//
//   mvfilter_refine_methods [SCENES]   (default 40; scene seeds 1..SCENES)
//
// Scenes: 1000 matches, 1 px noise, 30 % mismatches, 10 % non-rigid. The three methods run one
// after another on each scene, so that their times share the machine's state.
#include <mvfilter/mvfilter.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "synthetic.h"

namespace {

struct Errors {
  std::vector<double> rotation_deg, direction_deg, time_ms;
};

double mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0.0 : s / static_cast<double>(v.size());
}

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  using namespace mvfilter;
  const int scenes = argc > 1 ? std::atoi(argv[1]) : 40;
  if (scenes < 1) {
    std::fprintf(stderr, "mvfilter_refine_methods: SCENES must be a positive number\n");
    return 2;
  }
  const RefineMethod methods[] = {RefineMethod::kSampson, RefineMethod::kTwoViewBundle,
                                  RefineMethod::kPoseOnly};
  const char* names[] = {"Sampson, LM (default)", "two-view bundle adjustment (kTwoViewBundle)",
                         "pose only, Eq. 5 (kPoseOnly)"};
  Errors errors[3];
  int failed[3] = {0, 0, 0};
  for (int seed = 1; seed <= scenes; ++seed) {
    synthetic::SceneOptions o;
    o.num_points = 1000;
    o.noise_px = 1.0;
    o.outlier_ratio = 0.3;
    o.nonrigid_ratio = 0.1;
    o.seed = static_cast<std::uint64_t>(seed);
    const synthetic::Scene scene = synthetic::make_scene(o);
    for (int m = 0; m < 3; ++m) {
      Options options;
      options.refine.method = methods[m];
      const Selection s = select(scene.x_a, scene.x_b, scene.K, options);
      if (s.status != Status::kOk) {
        ++failed[m];
        continue;
      }
      errors[m].rotation_deg.push_back(synthetic::rotation_error_deg(s.R, scene.b_from_a.R));
      errors[m].direction_deg.push_back(synthetic::direction_error_deg(s.t, scene.b_from_a.t));
      errors[m].time_ms.push_back(s.time_ms);
    }
  }
  std::printf("%d scenes (1000 matches, 1 px noise, 30 %% mismatches, 10 %% non-rigid)\n\n",
              scenes);
  std::printf(
      "| refinement | mean rotation error | median | mean t error | mean time per select() | not "
      "ok |\n");
  std::printf("|---|---|---|---|---|---|\n");
  for (int m = 0; m < 3; ++m)
    std::printf("| %s | %.3f° | %.3f° | %.2f° | %.1f ms | %d |\n", names[m],
                mean(errors[m].rotation_deg), median(errors[m].rotation_deg),
                mean(errors[m].direction_deg), mean(errors[m].time_ms), failed[m]);
  return 0;
}
