// Pictures like the paper's Figs. 3, 5 and 6: matches coloured by verdict (or against labels),
// side by side or as motion vectors on image B, and the |cos alpha| histogram.
#ifndef MVFILTER_TOOLS_DRAWING_H_
#define MVFILTER_TOOLS_DRAWING_H_

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "mvfilter/select.h"

namespace mvfilter {
namespace tools {

// How the matches are laid out.
enum class DrawView {
  kAuto,        // kFlow when the median motion is below kFlowMotionShare of B's diagonal
  kSideBySide,  // A and B side by side, a line per match
  kFlow,        // B alone (dimmed), each match its motion vector x_a -> x_b (video, small motion)
};
constexpr double kFlowMotionShare = 0.05;
DrawView parse_draw_view(const std::string& name);  // "auto", "sides" or "flow"; else UsageError

// A colour class of matches with its legend name.
struct MatchClass {
  std::string name;
  cv::Scalar colour;  // BGR
};

// Each match's class and the classes, drawn in order (the last lies on top), each listed in the
// legend with its count.
struct Colouring {
  std::vector<MatchClass> classes;
  std::vector<int> class_of;  // one index into classes per match
};

// By verdict: kept (green) at the bottom, then undetermined (grey), motion vector (yellow) and
// epipolar (red) on top, so that rejections show through a dense kept set.
Colouring by_verdict(const std::vector<Verdict>& verdicts, const Mask& kept);

// Against labels (positive = outlier): rigid kept (TN, green), outlier rejected (TP, blue),
// outlier kept (FN, orange) and rigid rejected (FP, magenta) on top.
Colouring by_label(const Mask& outlier, const Mask& rejected);

// The matches, laid out by `view`, with the title and a legend of counts below. Missing images
// (empty Mats) are drawn as grey canvases sized to the points.
cv::Mat draw_matches(const cv::Mat& image_a, const cv::Mat& image_b, const Points2& x_a,
                     const Points2& x_b, const Colouring& colouring, const std::string& title,
                     DrawView view = DrawView::kAuto);

// The histogram's x range [lo, 1] and its tick step: lo is the 2nd percentile of the values
// (NaN ignored), with a lambda in (0, 1) kept within [1 - 6 (1 - lambda), 1 - 1.5 (1 - lambda)],
// rounded down to a power-of-ten step; ticks are 1, 2 or 5 times a power of ten.
struct HistogramRange {
  double lo = 0.0;
  double tick = 0.1;
};
HistogramRange cos_histogram_range(const std::vector<double>& abs_cos, double lambda);

// Histogram of |cos alpha| of the tested matches, one colour per kind (one series, "tested
// matches", when kinds are empty), over cos_histogram_range (anything lower falls in the first
// bin), with lambda marked. When the per-match thresholds lambda_i differ (the default mode's
// noise-calibrated test), the line is their median and a band spans their 5th to 95th
// percentile, and the picture says that each match is judged by its own lambda_i.
cv::Mat draw_cos_histogram(const std::vector<double>& abs_cos, const std::vector<std::string>& kind,
                           double lambda, const std::string& title,
                           const std::vector<double>& lambda_i = {});

// check_output_path (report.h), and the extension must name an image format OpenCV can write.
// Image output lives here with the drawings, so that a tool without it does not link OpenCV's
// image codecs, whose Debian build loads over a hundred more libraries at start-up.
void check_image_output_path(const std::string& path, const std::string& what);

// Encodes by the path's extension (".png", ".jpg" at quality 90, ...) and writes through a
// temporary file and a rename.
void write_image_atomic(const std::string& path, const cv::Mat& image);

// The same with the encoding named separately (`ext`, e.g. ".png").
void write_image_atomic(const std::string& path, const std::string& ext, const cv::Mat& image);

}  // namespace tools
}  // namespace mvfilter

#endif  // MVFILTER_TOOLS_DRAWING_H_
