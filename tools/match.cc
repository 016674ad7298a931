// mvfilter_match A B --K K.txt [--out matches.csv] [--json FILE] [--draw out.png] [...]; --help
//
// ORB matching and select() on two images. --out writes the matches in the annotated-pair format
// with the library's verdict in the outlier column, ready to be corrected by hand.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "annotated_pair.h"
#include "cli.h"
#include "drawing.h"
#include "mvfilter/matching.h"
#include "mvfilter/select.h"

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

std::string histogram_path(const std::string& draw) {
  const std::filesystem::path p(draw);
  return (p.parent_path() / (p.stem().string() + "_cos_hist.png")).string();
}

int run(int argc, char** argv) {
  CLI::App app(
      "ORB matching and select() on two images. --out writes the matches in the annotated-pair\n"
      "format with the library's verdict in the outlier column, ready to be corrected by hand.",
      "mvfilter_match");
  std::string path_a, path_b, k_path, out_path, json_path, draw_path, mask_path;
  SelectFlags flags;
  MatchingOptions matching;
  double scale = 1.0;
  app.add_option("A", path_a, "image A")->required();
  app.add_option("B", path_b, "image B")->required();
  app.add_option("--K", k_path, "the intrinsics, 3 rows of 3 numbers")->required();
  app.add_option("--out", out_path,
                 "matches.csv in the annotated-pair format, outlier = the library's verdict");
  app.add_option("--json", json_path, "status, R, t, F, counts and the per-match outlier list");
  app.add_option("--draw", draw_path,
                 "the matches coloured by verdict (PNG); the |cos alpha| histogram goes next to "
                 "it as <name>_cos_hist.png");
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

  const Eigen::Matrix3d K = read_intrinsics(k_path);
  const cv::Mat a = read_image(path_a);
  const cv::Mat b = read_image(path_b);

  cv::Mat mask;
  if (!mask_path.empty()) {
    mask = read_image(mask_path);
    if (mask.size() != a.size() || mask.size() != b.size())
      throw FormatError(mask_path, 0, "mask size differs from the images");
    cv::threshold(mask, mask, 127, 255, cv::THRESH_BINARY);
    cv::erode(mask, mask, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(31, 31)));
  }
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
  // PROSAC by distance; per-match noise from the keypoints' pyramid levels.
  const MatchPriors priors = m.priors();
  const Selection s = select(m.x_a, m.x_b, K, options, priors);
  std::printf(
      "%s: %d keypoints in A, %d in B, %zu matches; status %s; kept %d, epipolar %d, "
      "motion vector %d, undetermined %d; lambda %.4f; %.1f ms\n",
      flags.mode.c_str(), m.num_keypoints_a, m.num_keypoints_b, m.x_a.size(), to_string(s.status),
      s.counts.kept, s.counts.rejected_epipolar, s.counts.rejected_motion_vector,
      s.counts.undetermined, s.lambda, s.time_ms);

  if (!out_path.empty()) {
    AnnotatedPair out;
    out.x_a = m.x_a;
    out.x_b = m.x_b;
    out.outlier.resize(m.x_a.size());
    out.kind.resize(m.x_a.size());
    for (std::size_t i = 0; i < m.x_a.size(); ++i) {
      out.outlier[i] = s.inlier_mask[i] ? 0 : 1;
      out.kind[i] = to_string(s.verdicts[i]);  // a starting label for hand correction
    }
    out.distance = priors.distances;
    out.noise_scale = priors.noise_scales;
    write_file_atomic(out_path, format_matches_csv(out));
  }
  if (!json_path.empty()) {
    nlohmann::ordered_json j;  // NaN and inf are written as null
    j["status"] = to_string(s.status);
    j["matches"] = m.x_a.size();
    j["keypoints_a"] = m.num_keypoints_a;
    j["keypoints_b"] = m.num_keypoints_b;
    std::vector<double> R_rows, F_rows;  // row-major
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) R_rows.push_back(s.R(r, c)), F_rows.push_back(s.F(r, c));
    j["R"] = R_rows;
    j["t"] = {s.t.x(), s.t.y(), s.t.z()};
    j["F"] = F_rows;
    j["lambda"] = s.lambda;
    j["kept"] = s.counts.kept;
    j["rejected_epipolar"] = s.counts.rejected_epipolar;
    j["rejected_motion_vector"] = s.counts.rejected_motion_vector;
    j["undetermined"] = s.counts.undetermined;
    std::vector<int> outlier;
    for (std::uint8_t k : s.inlier_mask) outlier.push_back(k ? 0 : 1);
    j["outlier"] = outlier;
    write_file_atomic(json_path, j.dump(2) + "\n");
  }
  if (!draw_path.empty()) {
    const cv::Mat colour_a = cv::imread(path_a), colour_b = cv::imread(path_b);
    write_png_atomic(draw_path, draw_matches(colour_a, colour_b, m.x_a, m.x_b, s.verdicts,
                                             s.inlier_mask, "mvfilter " + flags.mode));
    write_png_atomic(histogram_path(draw_path),
                     draw_cos_histogram(s.abs_cos_alpha, {}, s.lambda, "pair"));
  }
  return kExitOk;
}

}  // namespace
}  // namespace tools
}  // namespace mvfilter

int main(int argc, char** argv) {
  return mvfilter::tools::run_tool("mvfilter_match", mvfilter::tools::run, argc, argv);
}
