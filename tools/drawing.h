// Pictures like the paper's Figs. 3, 5 and 6: matches side by side coloured by verdict, and the
// |cos alpha| histogram.
#ifndef MVFILTER_TOOLS_DRAWING_H_
#define MVFILTER_TOOLS_DRAWING_H_

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "mvfilter/select.h"

namespace mvfilter {
namespace tools {

// The two images side by side; kept matches green, rejected ones coloured by reason (epipolar
// red, motion vector yellow, undetermined grey), a legend and the counts. Missing images
// (empty Mats) are drawn as grey canvases sized to the points.
cv::Mat draw_matches(const cv::Mat& image_a, const cv::Mat& image_b, const Points2& x_a,
                     const Points2& x_b, const std::vector<Verdict>& verdicts, const Mask& kept,
                     const std::string& title);

// Histogram of |cos alpha| over [0, 1], one colour per kind (all "match" when kinds are empty).
cv::Mat draw_cos_histogram(const std::vector<double>& abs_cos, const std::vector<std::string>& kind,
                           double lambda, const std::string& title);

// Encodes as PNG and writes through a temporary file and a rename.
void write_png_atomic(const std::string& path, const cv::Mat& image);

// Encodes by the extension `ext` (".png", ".jpg" at quality 90, ...) and writes through a
// temporary file and a rename.
void write_image_atomic(const std::string& path, const std::string& ext, const cv::Mat& image);

}  // namespace tools
}  // namespace mvfilter

#endif  // MVFILTER_TOOLS_DRAWING_H_
