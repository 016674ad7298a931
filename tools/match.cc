// mvfilter_match A B --K K.txt [--out matches.csv] [--json FILE] [--draw out.png] [--mode ...]
//
// ORB matching and select() on two images. --out writes the matches in the annotated-pair format
// with the library's verdict in the outlier column, ready to be corrected by hand.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "annotated_pair.h"
#include "cli.h"
#include "drawing.h"
#include "json.h"
#include "mvfilter/matching.h"
#include "mvfilter/select.h"

namespace mvfilter {
namespace tools {
namespace {

const char* kUsage =
    "usage: mvfilter_match A B --K K.txt [--out matches.csv] [--json FILE] [--draw out.png]\n"
    "                      [--mode default|paper] [--features N] [--ratio R] [--fast T]\n"
    "                      [--mask MASK.png] [--scale S] [--radius PX]\n"
    "                      [--epsilon PX] [--lambda X] [--seed N] [--no-refine]\n"
    "  --out   matches.csv in the annotated-pair format, outlier = the library's verdict\n"
    "  --json  status, R, t, F, counts and the per-match outlier list\n"
    "  --draw  the matches coloured by verdict; the |cos alpha| histogram goes next to it as\n"
    "          <name>_cos_hist.png\n"
    "  --mask  detect features only where MASK (grey, same size) is > 127, eroded by 15 px so\n"
    "          that the rim of an endoscope's field of view gives no corners\n"
    "  --scale detect and match on the images resized by S in (0, 1] (for HD video); the\n"
    "          matches are reported, and select() runs, in the original pixels\n"
    "  --radius match only within PX pixels of each feature's position in A (consecutive video\n"
    "          frames; in the pixels features are detected in); default: all of B\n";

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
  const Args args(argc, argv,
                  {"--K", "--out", "--json", "--draw", "--mode", "--features", "--ratio", "--fast",
                   "--mask", "--scale", "--radius", "--epsilon", "--lambda", "--seed"},
                  {"--no-refine", "--help"});
  if (args.has("--help")) {
    std::fputs(kUsage, stdout);
    return kExitOk;
  }
  if (args.positional.size() != 2) throw UsageError("expected two images A and B");
  if (!args.has("--K")) throw UsageError("--K K.txt is required");
  const Options options = options_from_args(args);
  MatchingOptions matching;
  matching.num_features = static_cast<int>(args.number("--features", matching.num_features));
  matching.ratio = args.number("--ratio", matching.ratio);
  matching.fast_threshold = static_cast<int>(args.number("--fast", matching.fast_threshold));
  matching.search_radius_px = args.number("--radius", matching.search_radius_px);
  std::string why;
  if (!matching.validate(&why)) throw UsageError(why);

  const Eigen::Matrix3d K = read_intrinsics(args.get("--K"));
  const cv::Mat a = read_image(args.positional[0]);
  const cv::Mat b = read_image(args.positional[1]);

  cv::Mat mask;
  if (args.has("--mask")) {
    mask = read_image(args.get("--mask"));
    if (mask.size() != a.size() || mask.size() != b.size())
      throw FormatError(args.get("--mask"), 0, "mask size differs from the images");
    cv::threshold(mask, mask, 127, 255, cv::THRESH_BINARY);
    cv::erode(mask, mask, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(31, 31)));
  }
  const double scale = args.number("--scale", 1.0);
  if (!(scale > 0.0 && scale <= 1.0)) throw UsageError("--scale must be in (0, 1]");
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
  MatchPriors priors;  // PROSAC by distance; per-match noise from the keypoints' pyramid levels
  priors.distances.assign(m.distances.begin(), m.distances.end());
  priors.noise_scales = orb_noise_scales(m, matching.scale_factor);
  const Selection s = select(m.x_a, m.x_b, K, options, priors);
  std::printf(
      "%s: %d keypoints in A, %d in B, %zu matches; status %s; kept %d, epipolar %d, "
      "motion vector %d, undetermined %d; lambda %.4f; %.1f ms\n",
      args.get("--mode", "default").c_str(), m.num_keypoints_a, m.num_keypoints_b, m.x_a.size(),
      to_string(s.status), s.counts.kept, s.counts.rejected_epipolar,
      s.counts.rejected_motion_vector, s.counts.undetermined, s.lambda, s.time_ms);

  if (args.has("--out")) {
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
    write_file_atomic(args.get("--out"), format_matches_csv(out));
  }
  if (args.has("--json")) {
    Json j;
    j.begin_object();
    j.key("status").value(to_string(s.status));
    j.key("matches").value(static_cast<long>(m.x_a.size()));
    j.key("keypoints_a").value(m.num_keypoints_a).key("keypoints_b").value(m.num_keypoints_b);
    std::vector<double> R_rows, F_rows;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) R_rows.push_back(s.R(r, c)), F_rows.push_back(s.F(r, c));
    j.key("R").array(R_rows);  // row-major
    j.key("t").array(std::vector<double>{s.t.x(), s.t.y(), s.t.z()});
    j.key("F").array(F_rows);  // row-major
    j.key("lambda").value(s.lambda);
    j.key("kept").value(s.counts.kept);
    j.key("rejected_epipolar").value(s.counts.rejected_epipolar);
    j.key("rejected_motion_vector").value(s.counts.rejected_motion_vector);
    j.key("undetermined").value(s.counts.undetermined);
    std::vector<int> outlier;
    for (std::uint8_t k : s.inlier_mask) outlier.push_back(k ? 0 : 1);
    j.key("outlier").array(outlier);
    j.end_object();
    write_file_atomic(args.get("--json"), j.str() + "\n");
  }
  if (args.has("--draw")) {
    const cv::Mat colour_a = cv::imread(args.positional[0]),
                  colour_b = cv::imread(args.positional[1]);
    write_png_atomic(args.get("--draw"),
                     draw_matches(colour_a, colour_b, m.x_a, m.x_b, s.verdicts, s.inlier_mask,
                                  std::string("mvfilter ") + args.get("--mode", "default")));
    write_png_atomic(histogram_path(args.get("--draw")),
                     draw_cos_histogram(s.abs_cos_alpha, {}, s.lambda, "pair"));
  }
  return kExitOk;
}

}  // namespace
}  // namespace tools
}  // namespace mvfilter

int main(int argc, char** argv) {
  return mvfilter::tools::run_tool("mvfilter_match", mvfilter::tools::kUsage, mvfilter::tools::run,
                                   argc, argv);
}
