// mvfilter_match A B --K K.txt [--K-b K_B.txt] [--out matches.csv] [--json FILE] [--draw out.png]
//                [...]; --help
//
// ORB matching and select() on two images. --out writes the matches in the annotated-pair format
// with the library's verdict in the outlier column, ready to be corrected by hand.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>

#include "annotated_pair.h"
#include "cli.h"
#include "drawing.h"
#include "mvfilter/matching.h"
#include "mvfilter/select.h"
#include "report.h"

namespace mvfilter {
namespace tools {
namespace {

cv::Mat read_image(const std::string& path) {
  if (!std::filesystem::exists(path)) throw FormatError(path, 0, "no such file");
  if (std::filesystem::is_directory(path)) throw FormatError(path, 0, "is a folder, not an image");
  const cv::Mat img = cv::imread(path, cv::IMREAD_GRAYSCALE);
  if (img.empty()) throw FormatError(path, 0, "cannot read image (empty, corrupt or not an image)");
  return img;
}

// <stem>_cos_hist<ext> beside the drawing.
std::string histogram_path(const std::string& draw) {
  const std::filesystem::path p(draw);
  return (p.parent_path() / (p.stem().string() + "_cos_hist" + p.extension().string())).string();
}

int run(int argc, char** argv) {
  CLI::App app(
      "ORB matching and select() on two images. --out writes the matches in the annotated-pair\n"
      "format with the library's verdict in the outlier column, ready to be corrected by hand.\n"
      "Exit codes: 0 done, 2 bad input or argument, 1 an internal error.",
      "mvfilter_match");
  std::string path_a, path_b, k_path, k_b_path, out_path, json_path, draw_path, mask_path,
      view = "auto";
  SelectFlags flags;
  MatchingOptions matching;
  double scale = 1.0;
  app.add_option("A", path_a, "image A")->required();
  app.add_option("B", path_b, "image B")->required();
  app.add_option("--K", k_path, "the intrinsics, 3 rows of 3 numbers")->required();
  app.add_option("--K-b", k_b_path,
                 "image B's intrinsics when B was seen through another camera (then --K is A's); "
                 "distances stay in A's pixels");
  app.add_option("--out", out_path,
                 "matches.csv in the annotated-pair format, outlier = the library's verdict");
  app.add_option("--json", json_path, "the result as JSON (docs/json.md)");
  app.add_option("--draw", draw_path,
                 "the matches coloured by verdict, in the format its extension names (.png, "
                 ".jpg); the |cos alpha| histogram goes next to it as <name>_cos_hist.<ext>");
  app.add_option("--view", view,
                 "the drawing's layout: flow (motion vectors on B), sides (A | B), or auto (flow "
                 "when the median motion is under 5 % of the image diagonal)")
      ->check(CLI::IsMember({"auto", "sides", "flow"}))
      ->capture_default_str();
  add_select_flags(&app, &flags);
  app.add_option("--features", matching.num_features, "ORB features per image")
      ->capture_default_str();
  app.add_option("--ratio", matching.ratio, "Lowe's ratio test")->capture_default_str();
  app.add_option("--fast", matching.fast_threshold, "FAST corner threshold, grey levels")
      ->capture_default_str();
  app.add_option("--mask", mask_path,
                 "detect features only where MASK (grey, same size) is > 127, eroded by 15 px so "
                 "that the rim of an endoscope's field of view gives no corners");
  app.add_option("--scale", scale,
                 "detect and match on the images resized by S in (0, 1] (for HD video); the "
                 "matches are reported, and select() runs, in the original pixels")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  app.add_option("--radius", matching.search_radius_px,
                 "match only within PX pixels of each feature's position in A (consecutive video "
                 "frames; in the pixels features are detected in); default: all of B");
  parse(app, argc, argv);
  const Options options = options_from_flags(flags);
  std::string why;
  if (!matching.validate(&why)) throw UsageError(why);
  if (!(scale > 0.0)) throw UsageError("--scale must be in (0, 1]");
  // Every output path is checked before any work.
  if (!out_path.empty()) check_output_path(out_path, "--out");
  if (!json_path.empty()) check_output_path(json_path, "--json");
  if (!draw_path.empty()) {
    check_image_output_path(draw_path, "--draw");
    check_image_output_path(histogram_path(draw_path), "--draw");
  }

  const Eigen::Matrix3d K = read_intrinsics(k_path);
  const std::optional<Eigen::Matrix3d> K_b =
      k_b_path.empty() ? std::nullopt : std::optional<Eigen::Matrix3d>(read_intrinsics(k_b_path));
  const cv::Mat a = read_image(path_a);
  const cv::Mat b = read_image(path_b);
  // Suspicious but legal: one camera's K cannot fit two image sizes, nor a principal point
  // outside the image.
  if (a.size() != b.size() && !K_b)
    std::fprintf(stderr, "mvfilter_match: warning: A is %dx%d, B is %dx%d; one K serves both\n",
                 a.cols, a.rows, b.cols, b.rows);
  if (!(K(0, 2) >= 0 && K(0, 2) <= a.cols && K(1, 2) >= 0 && K(1, 2) <= a.rows))
    std::fprintf(stderr,
                 "mvfilter_match: warning: K's principal point (%.1f, %.1f) lies outside the "
                 "%dx%d image; is K made for another resolution?\n",
                 K(0, 2), K(1, 2), a.cols, a.rows);

  cv::Mat mask;
  if (!mask_path.empty()) {
    mask = read_image(mask_path);
    if (mask.size() != a.size() || mask.size() != b.size())
      throw FormatError(mask_path, 0, "mask size differs from the images");
    cv::threshold(mask, mask, 127, 255, cv::THRESH_BINARY);
    cv::erode(mask, mask, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(31, 31)));
  }
  const auto start = std::chrono::steady_clock::now();
  MatchResult m;
  // An image that the scale would shrink below one pixel is matched as it is (it is tiny
  // anyway, and gives a status).
  const bool scalable = scale * std::min({a.cols, a.rows, b.cols, b.rows}) >= 2.0;
  if (scale < 1.0 && scalable) {
    cv::Mat sa, sb, smask;
    cv::resize(a, sa, cv::Size(), scale, scale, cv::INTER_AREA);
    cv::resize(b, sb, cv::Size(), scale, scale, cv::INTER_AREA);
    if (!mask.empty()) cv::resize(mask, smask, sa.size(), 0, 0, cv::INTER_NEAREST);
    m = match_orb(sa, sb, matching, smask, smask);
    // Pixel centres: x_original = (x_scaled + 0.5) / scale - 0.5.
    for (Point2& p : m.x_a) p = (p.array() + 0.5) / scale - 0.5;
    for (Point2& p : m.x_b) p = (p.array() + 0.5) / scale - 0.5;
  } else {
    m = match_orb(a, b, matching, mask, mask);
  }
  const double matching_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  // PROSAC by distance; per-match noise from the keypoints' pyramid levels.
  const MatchPriors priors = m.priors();
  const Selection s = K_b ? select(m.x_a, m.x_b, K, *K_b, options, priors)
                          : select(m.x_a, m.x_b, K, options, priors);
  std::printf(
      "%s: %d keypoints in A, %d in B, %zu matches; status %s; kept %d, epipolar %d, "
      "motion vector %d, coherent motion %d, depth %d, undetermined %d; lambda %.4f%s; %.1f ms\n",
      flags.mode.c_str(), m.num_keypoints_a, m.num_keypoints_b, m.x_a.size(), to_string(s.status),
      s.counts.kept, s.counts.rejected_epipolar, s.counts.rejected_motion_vector,
      s.counts.rejected_coherent, s.counts.rejected_depth, s.counts.undetermined, s.lambda,
      pose_sd_text(s).c_str(), s.time_ms);

  if (!out_path.empty())
    write_file_atomic(out_path, format_matches_csv(verdicts_as_pair(m.x_a, m.x_b, s, priors)));
  if (!json_path.empty()) {
    Json j = document_head("mvfilter_match", flags.mode, options);
    j["image_a"] = path_a;
    j["image_b"] = path_b;
    j["keypoints_a"] = m.num_keypoints_a;
    j["keypoints_b"] = m.num_keypoints_b;
    j["matching_ms"] = matching_ms;
    j.update(selection_json(s, K, K_b ? &*K_b : nullptr));
    write_json_atomic(json_path, j);
  }
  if (!draw_path.empty()) {
    const cv::Mat colour_a = cv::imread(path_a), colour_b = cv::imread(path_b);
    const std::string name = std::filesystem::path(path_a).filename().string() + " -> " +
                             std::filesystem::path(path_b).filename().string();
    write_image_atomic(
        draw_path,
        draw_matches(colour_a, colour_b, m.x_a, m.x_b, by_verdict(s.verdicts, s.inlier_mask),
                     name + ", mvfilter " + flags.mode, parse_draw_view(view)));
    write_image_atomic(histogram_path(draw_path),
                       draw_cos_histogram(s.abs_cos_alpha, {}, s.lambda, name, s.lambda_i));
  }
  return kExitOk;
}

}  // namespace
}  // namespace tools
}  // namespace mvfilter

int main(int argc, char** argv) {
  return mvfilter::tools::run_tool("mvfilter_match", mvfilter::tools::run, argc, argv);
}
