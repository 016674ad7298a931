// mvfilter_select MATCHES.csv --K K.txt [--K-b K_B.txt] [--json FILE] [--out FILE.csv] [options];
// --help
//
// select() on matches from any matcher (SuperPoint, LightGlue, LoFTR, SIFT, ...), given as a
// CSV with the columns xa,ya,xb,yb and optionally distance (smaller = better, for PROSAC) and
// noise_scale (keypoint noise relative to a full-resolution keypoint). Writes the verdicts in
// the annotated-pair format and as JSON (docs/json.md).
#include <cstdio>
#include <fstream>
#include <optional>

#include "annotated_pair.h"
#include "cli.h"
#include "report.h"

namespace mvfilter {
namespace tools {
namespace {

int run(int argc, char** argv) {
  CLI::App app(
      "select() on matches from any matcher: MATCHES.csv has the columns xa,ya,xb,yb (pixels)\n"
      "and optionally distance (smaller = better) and noise_scale (> 0). Other columns are\n"
      "ignored. Exit codes: 0 done, 2 bad input or argument, 1 an internal error.",
      "mvfilter_select");
  std::string csv_path, k_path, k_b_path, out_path, json_path;
  SelectFlags flags;
  app.add_option("MATCHES", csv_path, "the matches, a CSV file")->required();
  app.add_option("--K", k_path, "the intrinsics, 3 rows of 3 numbers")->required();
  app.add_option("--K-b", k_b_path,
                 "image B's intrinsics when B was seen through another camera (then --K is A's); "
                 "distances stay in A's pixels");
  app.add_option("--out", out_path,
                 "the matches in the annotated-pair format, outlier = the verdict (0 keep, 1 "
                 "reject), kind = the verdict's name");
  app.add_option("--json", json_path, "the result as JSON (docs/json.md)");
  add_select_flags(&app, &flags);
  parse(app, argc, argv);
  const Options options = options_from_flags(flags);
  // Everything that can fail on input fails before any work and before any file is written.
  if (!out_path.empty()) check_output_path(out_path, "--out");
  if (!json_path.empty()) check_output_path(json_path, "--json");
  const Eigen::Matrix3d K = read_intrinsics(k_path);
  const std::optional<Eigen::Matrix3d> K_b =
      k_b_path.empty() ? std::nullopt : std::optional<Eigen::Matrix3d>(read_intrinsics(k_b_path));
  AnnotatedPair pair;
  {
    std::ifstream in(csv_path, std::ios::binary);
    if (!in) throw FormatError(csv_path, 0, "cannot open");
    parse_matches_csv(in, csv_path, &pair);
  }
  MatchPriors priors;
  priors.distances = pair.distance;
  priors.noise_scales = pair.noise_scale;
  const Selection s = K_b ? select(pair.x_a, pair.x_b, K, *K_b, options, priors)
                          : select(pair.x_a, pair.x_b, K, options, priors);
  std::printf(
      "%s: %zu matches; status %s; kept %d, epipolar %d, motion vector %d, coherent motion %d, "
      "depth %d, undetermined %d; sigma %.3f px; lambda %.4f%s; %.1f ms\n",
      flags.mode.c_str(), pair.x_a.size(), to_string(s.status), s.counts.kept,
      s.counts.rejected_epipolar, s.counts.rejected_motion_vector, s.counts.rejected_coherent,
      s.counts.rejected_depth, s.counts.undetermined, s.sigma_px, s.lambda, pose_sd_text(s).c_str(),
      s.time_ms);

  if (!out_path.empty())
    write_file_atomic(out_path,
                      format_matches_csv(verdicts_as_pair(pair.x_a, pair.x_b, s, priors)));
  if (!json_path.empty()) {
    Json j = document_head("mvfilter_select", flags.mode, options);
    j["input"] = csv_path;
    j.update(selection_json(s, K, K_b ? &*K_b : nullptr));
    write_json_atomic(json_path, j);
  }
  return kExitOk;
}

}  // namespace
}  // namespace tools
}  // namespace mvfilter

int main(int argc, char** argv) {
  return mvfilter::tools::run_tool("mvfilter_select", mvfilter::tools::run, argc, argv);
}
