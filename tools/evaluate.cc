// mvfilter_evaluate DATASET [--mode default|paper] [--compare LIST] [--json FILE] [--draw DIR];
// --help
//
// Runs select() on each pair and prints the paper's Table 1 per pair and the mean, then the
// compared methods on the same matches and threshold. Positive = outlier. Pairs without labels
// are scored by their annotated correspondences (gt_matches.csv) and, with pose.txt, by rotation.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <iostream>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <set>
#include <sstream>

#include "annotated_pair.h"
#include "cli.h"
#include "drawing.h"
#include "evaluation.h"
#include "report.h"
#include "track_scoring.h"

namespace mvfilter {
namespace tools {
namespace {

// Annotated correspondences count as fitting when their mean Sampson distance is below this.
constexpr double kAnnotatedFitPx = 3.0;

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

// A method of the comparison: its --compare key, its row name, and how it runs on a pair.
struct Method {
  std::string key, name;
  std::function<MethodRun(const AnnotatedPair&)> run;
};

const char* const kMethodKeys = "default, paper, epipolar, magsac, fm_ransac, gms, one_sigma";

Method make_method(const std::string& key, const SelectFlags& flags) {
  const Options mode_options = options_from_flags(flags, key == "paper" ? "paper" : "default");
  const double eps = options_from_flags(flags).epipolar.epsilon_px;
  if (key == "default" || key == "paper") {
    const std::string name = "mvfilter " + key;
    return {key, name, [=](const AnnotatedPair& p) { return run_mvfilter(p, mode_options, name); }};
  }
  if (key == "one_sigma") {
    // The default mode without the per-match noise scales (one sigma for every keypoint), to
    // show what MatchPriors::noise_scales changes; the same as the default row without them.
    Options o = mode_options;
    o.use_noise_scales = false;
    return {key, "mvfilter default 1 sigma",
            [=](const AnnotatedPair& p) { return run_mvfilter(p, o, "mvfilter default 1 sigma"); }};
  }
  if (key == "epipolar") {
    const Options o = options_from_flags(flags);
    return {key, "mvfilter epipolar stage",
            [=](const AnnotatedPair& p) { return run_epipolar_stage(p, o); }};
  }
  if (key == "magsac")
    return {key, "OpenCV USAC_MAGSAC", [=](const AnnotatedPair& p) {
              return run_opencv_fundamental(p, cv::USAC_MAGSAC, eps, "OpenCV USAC_MAGSAC");
            }};
  if (key == "fm_ransac")
    return {key, "OpenCV FM_RANSAC", [=](const AnnotatedPair& p) {
              return run_opencv_fundamental(p, cv::FM_RANSAC, eps, "OpenCV FM_RANSAC");
            }};
  if (key == "gms") return {key, "GMS", [](const AnnotatedPair& p) { return run_gms(p); }};
  throw UsageError("--compare: unknown method '" + key + "' (known: " + kMethodKeys + ", all)");
}

// Columns: the label ones when any pair has labels, "annot. px" when any has gt_matches.csv.
void print_table1_row(const std::string& name, const std::string& status, std::size_t n,
                      const AnnotatedPair& pair, const MethodRun& run, bool labels,
                      bool annotated) {
  std::printf("| %-24s | %-17s | %6zu |", name.c_str(), status.c_str(), n);
  if (!labels) {
  } else if (pair.has_labels) {
    const Confusion c = confusion(pair.outlier, run.flagged);
    std::printf(" %5ld | %5ld | %7s | %9s | %7s | %7s |", c.tp, c.fp, pct(c.fp_rate()).c_str(),
                pct(c.precision()).c_str(), pct(c.recall()).c_str(), pct(c.miss_rate()).c_str());
  } else {
    std::printf(" %5s | %5s | %7s | %9s | %7s | %7s |", "-", "-", "-", "-", "-", "-");
  }
  if (annotated) std::printf(" %9s |", fixed(annotated_sampson_px(pair, run), 2).c_str());
  std::printf("\n");
}

Json confusion_json(const Confusion& c) {
  return Json{{"tp", c.tp},
              {"fp", c.fp},
              {"tn", c.tn},
              {"fn", c.fn},
              {"fp_rate", c.fp_rate()},
              {"precision", c.precision()},
              {"recall", c.recall()},
              {"miss_rate", c.miss_rate()}};
}

int share_below(const std::vector<double>& v, double bound) {
  int n = 0;
  for (double x : v) n += x < bound;
  return n;
}

// Recall per outlier kind and bin of the true epipolar offset, one row per method and kind: the
// share of a bin's outliers that the method rejects, and how many the bin holds.
void print_recall_by_offset(const std::vector<MethodSummary>& summaries) {
  std::printf(
      "\nRecall by kind and true epipolar offset, percent (n: outliers of the kind in the bin):\n\n"
      "| %-24s | %-9s |",
      "method", "kind");
  for (int b = 0; b < kOffsetBins; ++b) {
    char label[32];
    if (b + 1 < kOffsetBins)
      std::snprintf(label, sizeof label, "%g-%g px", kOffsetBinEdgesPx[b],
                    kOffsetBinEdgesPx[b + 1]);
    else
      std::snprintf(label, sizeof label, ">= %g px", kOffsetBinEdgesPx[b]);
    std::printf(" %14s |", label);
  }
  std::printf("\n|--------------------------|-----------|");
  for (int b = 0; b < kOffsetBins; ++b) std::printf("----------------|");
  std::printf("\n");
  for (const MethodSummary& s : summaries)
    for (const auto& kv : s.per_kind_offset) {
      std::printf("| %-24s | %-9s |", s.method.c_str(), kv.first.c_str());
      for (const Confusion& c : kv.second) {
        const long n = c.tp + c.fn;
        char cell[32];
        if (n == 0)
          std::snprintf(cell, sizeof cell, "- (n 0)");
        else
          std::snprintf(cell, sizeof cell, "%.1f (n %ld)", 100.0 * c.recall(), n);
        std::printf(" %14s |", cell);
      }
      std::printf("\n");
    }
}

// How many of each method's rejections carry Verdict::kCoherentMotion, per true kind and in all.
void print_coherent_labels(const std::vector<MethodSummary>& summaries) {
  std::set<std::string> kinds;
  for (const MethodSummary& s : summaries)
    for (const auto& kv : s.coherent_per_kind) kinds.insert(kv.first);
  if (kinds.empty()) return;
  std::printf(
      "\nRejections labelled coherent_motion (labelled of rejected, percent), by true kind:\n\n");
  std::printf("| %-24s |", "method");
  for (const std::string& k : kinds) std::printf(" %20s |", k.c_str());
  std::printf("\n|--------------------------|");
  for (std::size_t k = 0; k < kinds.size(); ++k) std::printf("----------------------|");
  std::printf("\n");
  for (const MethodSummary& s : summaries) {
    if (s.coherent_per_kind.empty()) continue;
    std::printf("| %-24s |", s.method.c_str());
    for (const std::string& k : kinds) {
      const auto it = s.coherent_per_kind.find(k);
      char cell[48] = "-";
      if (it != s.coherent_per_kind.end() && it->second.first > 0)
        std::snprintf(cell, sizeof cell, "%ld of %ld (%.1f)", it->second.second, it->second.first,
                      100.0 * it->second.second / it->second.first);
      std::printf(" %20s |", cell);
    }
    std::printf("\n");
  }
}

int run(int argc, char** argv) {
  CLI::App app(
      "Runs select() on each pair and prints the paper's Table 1 per pair, then the compared\n"
      "methods on the same matches and threshold (positive = outlier). Pairs without labels are\n"
      "scored by gt_matches.csv and pose.txt where present.\n"
      "Exit codes: 0 done, 2 bad input or argument, 1 an internal error, 3 (with --targets) a\n"
      "target was not met (the JSON is written first).",
      "mvfilter_evaluate");
  std::string dataset, json_path, draw_dir, view = "auto";
  std::vector<std::string> compare = {"default", "paper", "epipolar", "magsac"};
  SelectFlags flags;
  bool quiet = false, targets = false;
  app.add_option("DATASET", dataset,
                 "a folder of pair folders, one pair folder (K.txt, matches.csv, optional "
                 "pose.txt, gt_matches.csv, a.*, b.*), or a pair's matches.csv")
      ->required();
  add_select_flags(&app, &flags);
  app.add_option("--compare", compare,
                 std::string("the methods of the comparison table, comma-separated: ") +
                     kMethodKeys + ", or all")
      ->delimiter(',')
      ->capture_default_str();
  app.add_option("--json", json_path, "write per-pair results and the summary as JSON");
  app.add_option("--draw", draw_dir,
                 "write <pair>_matches.png (coloured TP/FP/FN against the labels, by verdict "
                 "without them) and <pair>_cos_hist.png per pair into this folder");
  app.add_option("--view", view, "the drawings' layout: auto, flow or sides")
      ->check(CLI::IsMember({"auto", "sides", "flow"}))
      ->capture_default_str();
  app.add_flag("--quiet", quiet, "no progress lines on stderr");
  std::string track_path;
  app.add_option(
      "--track", track_path,
      "score this mvfilter_track --matches output against DATASET, a sequence that "
      "mvfilter_render --sequence wrote, beside the true geometry (at 1.25 px and at a 1 % "
      "FP rate) and OpenCV's E on the same matches (of the other options, --json writes "
      "the counts and --labels the truth per match)");
  std::string labels_path;
  app.add_option("--labels", labels_path,
                 std::string("with --track: write the truth of every scored match as CSV (") +
                     kLabelsHeader + ")");
  app.add_flag("--targets", targets,
               "also print the default mode's accuracy targets with PASS or FAIL, beside the "
               "two-view limit at a 1 % FP rate (needs epi_offset); exit 3 when one is missed");
  parse(app, argc, argv);
  if (!labels_path.empty() && track_path.empty())
    throw UsageError("--labels needs --track: it labels the matches of a track");
  if (!track_path.empty()) {
    if (!json_path.empty()) check_output_path(json_path, "--json");
    if (!labels_path.empty()) check_output_path(labels_path, "--labels");
    std::string labels;
    const Json counts = score_track(dataset, track_path, labels_path.empty() ? nullptr : &labels);
    if (!json_path.empty()) write_json_atomic(json_path, counts);
    if (!labels_path.empty()) write_file_atomic(labels_path, labels);
    return kExitOk;
  }
  const std::string mode = flags.mode;
  const Options options = options_from_flags(flags);
  if (!json_path.empty()) check_output_path(json_path, "--json");
  if (!draw_dir.empty() && !std::filesystem::is_directory(draw_dir))
    throw FormatError(draw_dir, 0, "--draw folder does not exist");
  if (!draw_dir.empty())
    check_output_path((std::filesystem::path(draw_dir) / "x.png").string(), "--draw");
  const DrawView draw_view = parse_draw_view(view);

  // The --mode method first (the per-pair table), then the compared ones in the given order.
  std::vector<std::string> keys = {mode};
  for (const std::string& k : compare) {
    if (k == "all") {
      for (const char* a :
           {"default", "paper", "epipolar", "magsac", "fm_ransac", "gms", "one_sigma"})
        if (std::find(keys.begin(), keys.end(), a) == keys.end()) keys.emplace_back(a);
    } else if (std::find(keys.begin(), keys.end(), k) == keys.end()) {
      keys.push_back(k);
    }
  }
  std::vector<Method> methods;
  for (const std::string& k : keys) methods.push_back(make_method(k, flags));

  const std::vector<std::string> dirs = list_pairs(dataset);
  std::vector<AnnotatedPair> pairs;
  for (const std::string& d : dirs) pairs.push_back(read_pair(d));  // all input checked first
  bool any_labels = false, any_offset = false, any_pose = false, any_annotated = false;
  std::set<std::string> kinds;
  for (const AnnotatedPair& p : pairs) {
    any_labels = any_labels || p.has_labels;
    any_offset = any_offset || (p.has_labels && !p.epi_offset.empty());
    any_pose = any_pose || p.has_pose;
    any_annotated = any_annotated || !p.gt_a.empty();
    if (p.has_labels) kinds.insert(p.kind.begin(), p.kind.end());
  }

  std::vector<MethodSummary> summaries(methods.size());
  for (std::size_t m = 0; m < methods.size(); ++m) summaries[m].method = methods[m].name;

  std::printf("Per pair, mvfilter %s mode, epsilon %.2f px. Positive = outlier.\n\n", mode.c_str(),
              options.epipolar.epsilon_px);
  std::printf("| %-24s | %-17s | %6s |%s%s\n", "pair", "status", "N",
              any_labels ? "    TP |    FP | FP rate | precision |  recall |    miss |" : "",
              any_annotated ? " annot. px |" : "");
  std::printf("|%s|%s|--------|%s%s\n", std::string(26, '-').c_str(), std::string(19, '-').c_str(),
              any_labels ? "-------|-------|---------|-----------|---------|---------|" : "",
              any_annotated ? "-----------|" : "");
  double mean[4] = {0, 0, 0, 0};
  int mean_n[4] = {0, 0, 0, 0};
  Json json_pairs = Json::array();
  const auto start = std::chrono::steady_clock::now();
  for (std::size_t p = 0; p < pairs.size(); ++p) {
    const AnnotatedPair& pair = pairs[p];
    Selection selection;
    std::vector<MethodRun> runs;
    runs.push_back(run_mvfilter(pair, options, methods[0].name, &selection));
    for (std::size_t m = 1; m < methods.size(); ++m) runs.push_back(methods[m].run(pair));
    for (std::size_t m = 0; m < methods.size(); ++m) summaries[m].add(pair, runs[m]);
    print_table1_row(pair.name, runs[0].status, pair.x_a.size(), pair, runs[0], any_labels,
                     any_annotated);
    if (pair.has_labels) {
      const Confusion c = confusion(pair.outlier, runs[0].flagged);
      const double v[4] = {c.fp_rate(), c.precision(), c.recall(), c.miss_rate()};
      for (int k = 0; k < 4; ++k)
        if (!std::isnan(v[k])) mean[k] += v[k], ++mean_n[k];
    }
    if (!quiet) {
      const double s =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      std::fprintf(stderr, "[%zu/%zu] %s: %s, %.1f s elapsed\n", p + 1, pairs.size(),
                   pair.name.c_str(), runs[0].status.c_str(), s);
    }
    if (!json_path.empty()) {
      Json e;
      e["name"] = pair.name;
      e.update(selection_json(selection, pair.K, pair.K_b ? &*pair.K_b : nullptr));
      if (pair.has_labels) e["labels"] = confusion_json(confusion(pair.outlier, runs[0].flagged));
      if (pair.has_pose)
        e["rotation_error_deg"] = runs[0].has_pose ? rotation_error_deg(runs[0].R, pair.b_from_a.R)
                                                   : std::numeric_limits<double>::infinity();
      if (!pair.gt_a.empty()) e["annotated_sampson_px"] = annotated_sampson_px(pair, runs[0]);
      json_pairs.push_back(std::move(e));
    }
    if (!draw_dir.empty()) {
      const cv::Mat a = pair.image_a.empty() ? cv::Mat() : cv::imread(pair.image_a);
      const cv::Mat b = pair.image_b.empty() ? cv::Mat() : cv::imread(pair.image_b);
      if (!pair.image_a.empty() && a.empty())
        throw FormatError(pair.image_a, 0, "cannot read image");
      if (!pair.image_b.empty() && b.empty())
        throw FormatError(pair.image_b, 0, "cannot read image");
      const std::filesystem::path dir(draw_dir);
      const Colouring colouring = pair.has_labels
                                      ? by_label(pair.outlier, runs[0].flagged)
                                      : by_verdict(selection.verdicts, selection.inlier_mask);
      write_image_atomic((dir / (pair.name + "_matches.png")).string(),
                         draw_matches(a, b, pair.x_a, pair.x_b, colouring,
                                      pair.name + ", mvfilter " + mode, draw_view));
      write_image_atomic(
          (dir / (pair.name + "_cos_hist.png")).string(),
          draw_cos_histogram(
              selection.abs_cos_alpha, pair.has_labels ? pair.kind : std::vector<std::string>{},
              selection.lambda, pair.name + ", mvfilter " + mode, selection.lambda_i));
    }
  }
  auto mean_of = [&](int k) { return mean_n[k] > 0 ? mean[k] / mean_n[k] : std::nan(""); };
  std::printf("| %-24s | %-17s | %6s |", any_labels ? "mean over pairs" : "median over pairs", "",
              "");
  if (any_labels)
    std::printf(" %5s | %5s | %7s | %9s | %7s | %7s |", "", "", pct(mean_of(0)).c_str(),
                pct(mean_of(1)).c_str(), pct(mean_of(2)).c_str(), pct(mean_of(3)).c_str());
  if (any_annotated)
    std::printf(" %9s |", fixed(median(summaries[0].annotated_sampson_px), 2).c_str());
  std::printf("\n");
  if (any_annotated && any_labels)
    std::printf("(annot. px: its last row is the median over pairs)\n");

  // The two-view limit at the target FP rate: what a per-match test given the true geometry
  // reaches (only when every pair has labels and the epi_offset column).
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
  std::printf("\nThe methods on the same %zu pairs, epsilon %.2f px%s.\n\n", pairs.size(),
              options.epipolar.epsilon_px,
              any_labels ? ", micro-averaged over the labelled matches" : "");
  std::ostringstream head, rule;
  head << "| method                   |";
  rule << "|--------------------------|";
  if (any_labels) {
    head << "     TP |     FP | FP rate | precision | recall |";
    rule << "--------|--------|---------|-----------|--------|";
  }
  if (any_offset) head << " recall >=2px |", rule << "-------------|";
  for (const std::string& k : kinds)
    if (k != "rigid")
      head << " " << k << " recall |", rule << std::string(k.size() + 9, '-') << "|";
  if (any_pose) head << " median R err deg |", rule << "------------------|";
  if (any_annotated)
    head << " annot. median px | annot. < 3 px |", rule << "------------------|---------------|";
  head << " failed | ms/pair |";
  rule << "--------|---------|";
  std::printf("%s\n%s\n", head.str().c_str(), rule.str().c_str());
  for (const MethodSummary& s : summaries) {
    std::printf("| %-24s |", s.method.c_str());
    if (any_labels)
      std::printf(" %6ld | %6ld | %7s | %9s | %6s |", s.total.tp, s.total.fp,
                  pct(s.total.fp_rate()).c_str(), pct(s.total.precision()).c_str(),
                  pct(s.total.recall()).c_str());
    if (any_offset) std::printf(" %11s |", pct(s.detectable.recall()).c_str());
    for (const std::string& k : kinds) {
      if (k == "rigid") continue;
      const auto it = s.per_kind.find(k);
      std::printf(" %*s |", static_cast<int>(k.size() + 7),
                  it == s.per_kind.end() ? "-" : pct(it->second.recall()).c_str());
    }
    if (any_pose) std::printf(" %16s |", fixed(median(s.rotation_errors_deg), 3).c_str());
    if (any_annotated)
      std::printf(" %16s | %7d of %3zu |", fixed(median(s.annotated_sampson_px), 2).c_str(),
                  share_below(s.annotated_sampson_px, kAnnotatedFitPx),
                  s.annotated_sampson_px.size());
    std::printf(" %6d | %7.2f |\n", s.failures,
                s.total_ms / std::max<std::size_t>(1, pairs.size()));
  }
  if (any_labels)
    std::printf(
        "\nPercentages. FP rate = FP/(FP+TN), precision = TP/(TP+FP), recall = TP/(TP+FN).\n");
  if (any_offset)
    std::printf("recall >=2px: outliers whose true epipolar offset is at least %.0f px.\n",
                kDetectableOffsetPx);
  if (any_annotated)
    std::printf(
        "annot.: the mean Sampson distance, px, of a pair's annotated correspondences "
        "(gt_matches.csv) under the\nmethod's F; its median over pairs, and the pairs under "
        "%.0f px (fail: no F).\n",
        kAnnotatedFitPx);
  if (!limit.empty())
    std::printf(
        "limit: flags a match when its true epipolar offset exceeds c s_i (s_i its noise scale), "
        "c = %.2f px the smallest\nthat keeps the FP rate at %.0f %%. It is given the true "
        "geometry, which a two-view test can only estimate,\nand it cannot see a displacement "
        "along the epipolar line.\n",
        limit_c, 100 * kTargetFpRate);

  if (any_offset) print_recall_by_offset(summaries);
  print_coherent_labels(summaries);

  bool target_missed = false;
  if (targets) {
    // summaries[0] is the --mode method; the rotation target needs OpenCV USAC_MAGSAC's row.
    const MethodSummary& m = summaries[0];
    double magsac_rot = std::nan("");
    for (std::size_t k = 0; k < methods.size(); ++k)
      if (methods[k].key == "magsac") magsac_rot = median(summaries[k].rotation_errors_deg);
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
      target_missed |= !pass;  // a figure that cannot be measured (NaN) misses its target too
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
  if (!json_path.empty()) {
    Json j = document_head("mvfilter_evaluate", mode, options);
    j["pairs"] = std::move(json_pairs);
    Json rows = Json::array();
    for (const MethodSummary& s : summaries) {
      Json m;
      m["method"] = s.method;
      if (any_labels) {
        m.update(confusion_json(s.total));
        m["recall_detectable"] = s.detectable.recall();
        m["recall_per_kind"] = Json::object();
        for (const auto& kv : s.per_kind) m["recall_per_kind"][kv.first] = kv.second.recall();
        if (any_offset) {
          m["recall_by_offset"] = Json::object();
          m["outliers_by_offset"] = Json::object();
          for (const auto& kv : s.per_kind_offset) {
            Json r = Json::array(), n = Json::array();
            for (const Confusion& c : kv.second) {
              r.push_back(c.recall());
              n.push_back(c.tp + c.fn);
            }
            m["recall_by_offset"][kv.first] = std::move(r);
            m["outliers_by_offset"][kv.first] = std::move(n);
          }
        }
      }
      if (any_pose) m["median_rotation_error_deg"] = median(s.rotation_errors_deg);
      if (any_annotated) {
        m["median_annotated_sampson_px"] = median(s.annotated_sampson_px);
        m["pairs_annotated_below_3px"] = share_below(s.annotated_sampson_px, kAnnotatedFitPx);
      }
      m["failures"] = s.failures;
      m["time_ms_per_pair"] = s.total_ms / std::max<std::size_t>(1, pairs.size());
      rows.push_back(std::move(m));
    }
    j["summary"]["methods"] = std::move(rows);
    write_json_atomic(json_path, j);
  }
  return target_missed ? kExitTargetMissed : kExitOk;
}

}  // namespace
}  // namespace tools
}  // namespace mvfilter

int main(int argc, char** argv) {
  return mvfilter::tools::run_tool("mvfilter_evaluate", mvfilter::tools::run, argc, argv);
}
