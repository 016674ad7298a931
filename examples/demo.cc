// Demo: the paper's pipeline and the default mode on one synthetic laparoscopy-like pair with
// known truth (rigid matches, random mismatches and small non-rigid displacements).
#include <mvfilter/mvfilter.h>

#include <cstdio>

#include "synthetic.h"

namespace {

void report(const char* name, const mvfilter::synthetic::Scene& scene,
            const mvfilter::Selection& s) {
  int tp = 0, fp = 0, fn = 0, tn = 0, nonrigid = 0, nonrigid_found = 0;
  for (std::size_t i = 0; i < scene.x_a.size(); ++i) {
    const bool outlier = scene.is_outlier[i], flagged = !s.inlier_mask[i];
    tp += outlier && flagged;
    fp += !outlier && flagged;
    fn += outlier && !flagged;
    tn += !outlier && !flagged;
    if (scene.kind[i] == mvfilter::synthetic::kNonRigid) {
      ++nonrigid;
      nonrigid_found += flagged;
    }
  }
  auto ratio = [](int a, int b) { return b > 0 ? 100.0 * a / b : 0.0; };
  std::printf("| %-8s | %-6s | %4d | %4d | %6.1f | %9.1f | %6.1f | %9.1f | %8.3f | %7.1f |\n", name,
              mvfilter::to_string(s.status), tp, fp, ratio(fp, fp + tn), ratio(tp, tp + fp),
              ratio(tp, tp + fn), ratio(nonrigid_found, nonrigid),
              mvfilter::synthetic::rotation_error_deg(s.R, scene.b_from_a.R), s.time_ms);
}

}  // namespace

int main() {
  mvfilter::synthetic::SceneOptions o;
  o.num_points = 1000;
  o.noise_px = 0.5;
  o.outlier_ratio = 0.2;
  o.nonrigid_ratio = 0.1;
  o.seed = 2024;
  const mvfilter::synthetic::Scene scene = mvfilter::synthetic::make_scene(o);
  std::printf(
      "Synthetic pair: %d matches, 0.5 px noise, 20 %% mismatches, 10 %% non-rigid (1-4 px)\n\n",
      o.num_points);
  std::printf(
      "| mode     | status |   TP |   FP | FP %%   | precision | recall | non-rigid | R err deg | "
      "time ms |\n");
  std::printf(
      "|----------|--------|------|------|--------|-----------|--------|-----------|-----------|---"
      "------|\n");
  report("default", scene, mvfilter::select(scene.x_a, scene.x_b, scene.K));
  report("paper", scene,
         mvfilter::select(scene.x_a, scene.x_b, scene.K, mvfilter::Options::paper()));
  std::printf("\nPositive = outlier. Precision and recall are of the outlier class, in %%.\n");
  return 0;
}
