// mvfilter_evaluate DATASET [--mode default|paper] [--json FILE] [--draw DIR] [options]; --help
//
// Runs select() on each annotated pair and prints the paper's Table 1 per pair and the mean,
// then every method on the same matches and threshold. Positive = outlier.
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <limits>
#include <nlohmann/json.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <set>
#include <sstream>

#include "annotated_pair.h"
#include "cli.h"
#include "drawing.h"
#include "evaluation.h"

namespace mvfilter {
namespace tools {
namespace {

std::string pct(double v) {
  char buf[16];
  if (std::isnan(v)) return "-";
  std::snprintf(buf, sizeof buf, "%.1f", 100.0 * v);
  return buf;
}

std::string fixed(double v, int digits) {
  char buf[32];
  if (std::isnan(v)) return "-";
  if (std::isinf(v)) return "fail";
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

void print_table1_row(const std::string& name, const std::string& status, std::size_t n,
                      const Confusion& c) {
  std::printf("| %-24s | %-17s | %5zu | %5ld | %5ld | %7s | %9s | %7s | %7s |\n", name.c_str(),
              status.c_str(), n, c.tp, c.fp, pct(c.fp_rate()).c_str(), pct(c.precision()).c_str(),
              pct(c.recall()).c_str(), pct(c.miss_rate()).c_str());
}

void write_json(const std::string& path, const std::string& mode, const Options& options,
                const std::vector<AnnotatedPair>& pairs, const std::vector<MethodRun>& runs,
                const std::vector<MethodSummary>& summaries) {
  nlohmann::ordered_json j;  // NaN and inf are written as null
  j["mode"] = mode;
  j["epsilon_px"] = options.epipolar.epsilon_px;
  j["pairs"] = nlohmann::ordered_json::array();
  for (std::size_t p = 0; p < pairs.size(); ++p) {
    const Confusion c = confusion(pairs[p].outlier, runs[p].flagged);
    nlohmann::ordered_json e;
    e["name"] = pairs[p].name;
    e["status"] = runs[p].status;
    e["matches"] = pairs[p].x_a.size();
    e["outlier"] = std::vector<int>(runs[p].flagged.begin(), runs[p].flagged.end());
    e["tp"] = c.tp;
    e["fp"] = c.fp;
    e["tn"] = c.tn;
    e["fn"] = c.fn;
    e["fp_rate"] = c.fp_rate();
    e["precision"] = c.precision();
    e["recall"] = c.recall();
    e["miss_rate"] = c.miss_rate();
    if (pairs[p].has_pose)
      e["rotation_error_deg"] = runs[p].has_pose
                                    ? rotation_error_deg(runs[p].R, pairs[p].b_from_a.R)
                                    : std::numeric_limits<double>::infinity();
    e["time_ms"] = runs[p].ms;
    j["pairs"].push_back(e);
  }
  nlohmann::ordered_json methods = nlohmann::ordered_json::array();
  for (const MethodSummary& s : summaries) {
    nlohmann::ordered_json m;
    m["method"] = s.method;
    m["tp"] = s.total.tp;
    m["fp"] = s.total.fp;
    m["tn"] = s.total.tn;
    m["fn"] = s.total.fn;
    m["fp_rate"] = s.total.fp_rate();
    m["precision"] = s.total.precision();
    m["recall"] = s.total.recall();
    m["miss_rate"] = s.total.miss_rate();
    m["recall_detectable"] = s.detectable.recall();
    m["recall_per_kind"] = nlohmann::ordered_json::object();
    for (const auto& kv : s.per_kind) m["recall_per_kind"][kv.first] = kv.second.recall();
    m["median_rotation_error_deg"] = median(s.rotation_errors_deg);
    m["failures"] = s.failures;
    m["time_ms_per_pair"] = s.total_ms / std::max<std::size_t>(1, pairs.size());
    methods.push_back(m);
  }
  j["summary"]["methods"] = methods;
  write_file_atomic(path, j.dump(2) + "\n");
}

int run(int argc, char** argv) {
  CLI::App app(
      "Runs select() on each annotated pair and prints the paper's Table 1 per pair, then every\n"
      "method on the same matches and threshold (positive = outlier).",
      "mvfilter_evaluate");
  std::string dataset, json_path, draw_dir;
  SelectFlags flags;
  bool quiet = false, targets = false;
  app.add_option("DATASET", dataset,
                 "a folder of pair folders, or one pair folder (K.txt, matches.csv, a.*, b.*)")
      ->required();
  add_select_flags(&app, &flags);
  app.add_option("--json", json_path, "write per-pair verdicts and the summary as JSON");
  app.add_option("--draw", draw_dir,
                 "write <pair>_matches.png and <pair>_cos_hist.png per pair into this folder");
  app.add_flag("--quiet", quiet, "no progress lines on stderr");
  app.add_flag("--targets", targets,
               "also print the default mode's accuracy targets with PASS or FAIL, beside the "
               "two-view limit at a 1 % FP rate (needs epi_offset)");
  parse(app, argc, argv);
  const std::string mode = flags.mode;
  const Options options = options_from_flags(flags);
  // The other mode, with the same threshold and seed, for the comparison rows.
  const Options other = options_from_flags(flags, mode == "paper" ? "default" : "paper");
  if (!draw_dir.empty() && !std::filesystem::is_directory(draw_dir))
    throw FormatError(draw_dir, 0, "--draw folder does not exist");

  const std::vector<std::string> dirs = list_pairs(dataset);
  std::vector<AnnotatedPair> pairs;
  for (const std::string& d : dirs) pairs.push_back(read_pair(d));  // all input checked first

  // The default mode without the per-match noise scales (one sigma for every keypoint), to show
  // what MatchPriors::noise_scales changes; the same as the default row when a file has none.
  Options one_sigma = mode == "paper" ? other : options;
  one_sigma.use_noise_scales = false;
  std::vector<MethodSummary> summaries(6);
  summaries[0].method = "mvfilter " + mode;
  summaries[1].method = std::string("mvfilter ") + (mode == "paper" ? "default" : "paper");
  summaries[2].method = "mvfilter epipolar stage";
  summaries[3].method = "OpenCV FM_RANSAC";
  summaries[4].method = "OpenCV USAC_MAGSAC";
  summaries[5].method = "mvfilter default 1 sigma";
  std::vector<MethodRun> main_runs;
  const bool progress = pairs.size() > 5 && !quiet;

  std::printf("Per pair, mvfilter %s mode, epsilon %.2f px. Positive = outlier.\n\n", mode.c_str(),
              options.epipolar.epsilon_px);
  std::printf("| %-24s | %-17s | %5s | %5s | %5s | %7s | %9s | %7s | %7s |\n", "pair", "status",
              "N", "TP", "FP", "FP rate", "precision", "recall", "miss");
  std::printf("|%s|%s|%s|%s|%s|%s|%s|%s|%s|\n", std::string(26, '-').c_str(),
              std::string(19, '-').c_str(), "-------", "-------", "-------", "---------",
              "-----------", "---------", "---------");
  double mean[4] = {0, 0, 0, 0};
  int mean_n[4] = {0, 0, 0, 0};
  for (std::size_t p = 0; p < pairs.size(); ++p) {
    const AnnotatedPair& pair = pairs[p];
    if (progress) std::fprintf(stderr, "[%zu/%zu] %s\n", p + 1, pairs.size(), pair.name.c_str());
    Selection selection;
    MethodRun runs[6] = {run_mvfilter(pair, options, summaries[0].method, &selection),
                         run_mvfilter(pair, other, summaries[1].method, nullptr),
                         run_epipolar_stage(pair, options),
                         run_opencv_fundamental(pair, cv::FM_RANSAC, options.epipolar.epsilon_px,
                                                summaries[3].method),
                         run_opencv_fundamental(pair, cv::USAC_MAGSAC, options.epipolar.epsilon_px,
                                                summaries[4].method),
                         run_mvfilter(pair, one_sigma, summaries[5].method, nullptr)};
    for (int m = 0; m < 6; ++m) summaries[m].add(pair, runs[m]);
    const Confusion c = confusion(pair.outlier, runs[0].flagged);
    print_table1_row(pair.name, runs[0].status, pair.x_a.size(), c);
    const double v[4] = {c.fp_rate(), c.precision(), c.recall(), c.miss_rate()};
    for (int k = 0; k < 4; ++k)
      if (!std::isnan(v[k])) mean[k] += v[k], ++mean_n[k];
    main_runs.push_back(runs[0]);

    if (!draw_dir.empty()) {
      const cv::Mat a = pair.image_a.empty() ? cv::Mat() : cv::imread(pair.image_a);
      const cv::Mat b = pair.image_b.empty() ? cv::Mat() : cv::imread(pair.image_b);
      if (!pair.image_a.empty() && a.empty())
        throw FormatError(pair.image_a, 0, "cannot read image");
      if (!pair.image_b.empty() && b.empty())
        throw FormatError(pair.image_b, 0, "cannot read image");
      const std::filesystem::path dir(draw_dir);
      write_png_atomic((dir / (pair.name + "_matches.png")).string(),
                       draw_matches(a, b, pair.x_a, pair.x_b, selection.verdicts,
                                    selection.inlier_mask, pair.name + " (" + mode + ")"));
      write_png_atomic(
          (dir / (pair.name + "_cos_hist.png")).string(),
          draw_cos_histogram(selection.abs_cos_alpha, pair.kind, selection.lambda, pair.name));
    }
  }
  std::printf("| %-24s | %-17s | %5s | %5s | %5s | %7s | %9s | %7s | %7s |\n", "mean over pairs",
              "", "", "", "", pct(mean[0] / std::max(1, mean_n[0])).c_str(),
              pct(mean[1] / std::max(1, mean_n[1])).c_str(),
              pct(mean[2] / std::max(1, mean_n[2])).c_str(),
              pct(mean[3] / std::max(1, mean_n[3])).c_str());

  // The two-view limit at the target FP rate: what a per-match test given the true geometry
  // reaches (only when every pair has the epi_offset column).
  constexpr double kTargetFpRate = 0.01;
  double limit_c = 0;
  const std::vector<MethodRun> limit =
      two_view_limit(pairs, kTargetFpRate, "limit: true offset > c s", &limit_c);
  if (!limit.empty()) {
    summaries.emplace_back();
    summaries.back().method = limit.front().method;
    for (std::size_t p = 0; p < pairs.size(); ++p) summaries.back().add(pairs[p], limit[p]);
  }

  // Comparison over all matches of all pairs.
  std::set<std::string> kinds;
  for (const AnnotatedPair& p : pairs) kinds.insert(p.kind.begin(), p.kind.end());
  bool any_offset = false, any_pose = false;
  for (const AnnotatedPair& p : pairs) {
    any_offset = any_offset || !p.epi_offset.empty();
    any_pose = any_pose || p.has_pose;
  }
  std::printf(
      "\nAll methods on the same %zu pairs, epsilon %.2f px, micro-averaged over matches.\n\n",
      pairs.size(), options.epipolar.epsilon_px);
  std::ostringstream head, rule;
  head << "| method                   |     TP |     FP | FP rate | precision | recall |";
  rule << "|--------------------------|--------|--------|---------|-----------|--------|";
  if (any_offset) head << " recall >=2px |", rule << "-------------|";
  for (const std::string& k : kinds)
    if (k != "rigid")
      head << " " << k << " recall |", rule << std::string(k.size() + 9, '-') << "|";
  if (any_pose) head << " median R err deg |", rule << "------------------|";
  head << " failed | ms/pair |";
  rule << "--------|---------|";
  std::printf("%s\n%s\n", head.str().c_str(), rule.str().c_str());
  for (const MethodSummary& s : summaries) {
    std::printf("| %-24s | %6ld | %6ld | %7s | %9s | %6s |", s.method.c_str(), s.total.tp,
                s.total.fp, pct(s.total.fp_rate()).c_str(), pct(s.total.precision()).c_str(),
                pct(s.total.recall()).c_str());
    if (any_offset) std::printf(" %11s |", pct(s.detectable.recall()).c_str());
    for (const std::string& k : kinds) {
      if (k == "rigid") continue;
      const auto it = s.per_kind.find(k);
      std::printf(" %*s |", static_cast<int>(k.size() + 7),
                  it == s.per_kind.end() ? "-" : pct(it->second.recall()).c_str());
    }
    if (any_pose) std::printf(" %16s |", fixed(median(s.rotation_errors_deg), 3).c_str());
    std::printf(" %6d | %7.2f |\n", s.failures,
                s.total_ms / std::max<std::size_t>(1, pairs.size()));
  }
  std::printf(
      "\nPercentages. FP rate = FP/(FP+TN), precision = TP/(TP+FP), recall = TP/(TP+FN).\n");
  if (any_offset)
    std::printf("recall >=2px: outliers whose true epipolar offset is at least %.0f px.\n",
                kDetectableOffsetPx);
  if (!limit.empty())
    std::printf(
        "limit: flags a match when its true epipolar offset exceeds c s_i (s_i its noise scale), "
        "c = %.2f px the smallest\nthat keeps the FP rate at %.0f %%. It is given the true "
        "geometry, which a two-view test can only estimate,\nand it cannot see a displacement "
        "along the epipolar line.\n",
        limit_c, 100 * kTargetFpRate);

  if (targets) {
    // summaries[0] is the --mode method; summaries[4] is OpenCV USAC_MAGSAC.
    const MethodSummary& m = summaries[0];
    const double magsac_rot = median(summaries[4].rotation_errors_deg);
    struct Target {
      const char* name;
      double value, bound;
      bool at_least;
      double limit;  // the two-view limit's figure, NaN without it
    };
    const double nan = std::nan("");
    const MethodSummary* lim = limit.empty() ? nullptr : &summaries.back();
    auto nonrigid_recall = [](const MethodSummary& s) {
      const auto it = s.per_kind.find("nonrigid");
      return it == s.per_kind.end() ? std::nan("") : it->second.recall();
    };
    const Target targets[] = {
        {"outlier precision", m.total.precision(), 0.96, true, lim ? lim->total.precision() : nan},
        {"outlier recall", m.total.recall(), 0.65, true, lim ? lim->total.recall() : nan},
        {"recall, true epipolar offset >= 2 px", m.detectable.recall(), 0.95, true,
         lim ? lim->detectable.recall() : nan},
        {"FP rate", m.total.fp_rate(), kTargetFpRate, false, lim ? lim->total.fp_rate() : nan},
        {"non-rigid recall", nonrigid_recall(m), 0.45, true, lim ? nonrigid_recall(*lim) : nan},
        {"median rotation error, deg", median(m.rotation_errors_deg), 0.5 * magsac_rot, false, nan},
    };
    std::printf("\nAccuracy targets for %s, micro-averaged over %zu pairs:\n\n", m.method.c_str(),
                pairs.size());
    std::printf(
        "| figure | measured | target | | two-view limit at FP %.0f %% |\n"
        "|---|---|---|---|---|\n",
        100 * kTargetFpRate);
    for (const Target& t : targets) {
      const bool pass = t.at_least ? t.value >= t.bound : t.value <= t.bound;
      std::printf("| %s | %.3f | %s %.3f | %s | %s |\n", t.name, t.value,
                  t.at_least ? ">=" : "<=", t.bound,
                  std::isnan(t.value) ? "n/a"
                  : pass              ? "PASS"
                                      : "FAIL",
                  std::isnan(t.limit) ? "-" : fixed(t.limit, 3).c_str());
    }
    std::printf("\n(median rotation error target: half of OpenCV USAC_MAGSAC's %.3f deg)\n",
                magsac_rot);
  }
  if (!json_path.empty()) write_json(json_path, mode, options, pairs, main_runs, summaries);
  return kExitOk;
}

}  // namespace
}  // namespace tools
}  // namespace mvfilter

int main(int argc, char** argv) {
  return mvfilter::tools::run_tool("mvfilter_evaluate", mvfilter::tools::run, argc, argv);
}
