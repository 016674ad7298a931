#include "drawing.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <numeric>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "annotated_pair.h"
#include "cli.h"
#include "report.h"

namespace mvfilter {
namespace tools {
namespace {

cv::Mat as_bgr(const cv::Mat& image, const Points2& pts) {
  if (image.empty()) {
    int w = 320, h = 240;
    for (const Point2& p : pts) {
      w = std::max(w, static_cast<int>(std::ceil(p.x())) + 1);
      h = std::max(h, static_cast<int>(std::ceil(p.y())) + 1);
    }
    return cv::Mat(std::min(h, 4096), std::min(w, 4096), CV_8UC3, cv::Scalar(60, 60, 60));
  }
  cv::Mat bgr;
  if (image.channels() == 1)
    cv::cvtColor(image, bgr, cv::COLOR_GRAY2BGR);
  else
    bgr = image.clone();
  return bgr;
}

const cv::Scalar kGreen(60, 200, 60), kRed(40, 40, 230), kYellow(0, 220, 255), kGrey(170, 170, 170),
    kBlue(230, 140, 30), kOrange(0, 140, 255), kMagenta(220, 60, 220), kWhite(255, 255, 255);

void label(cv::Mat& img, const std::string& text, cv::Point at, const cv::Scalar& c) {
  cv::putText(img, text, at, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 3, cv::LINE_AA);
  cv::putText(img, text, at, cv::FONT_HERSHEY_SIMPLEX, 0.5, c, 1, cv::LINE_AA);
}

double median_motion(const Points2& x_a, const Points2& x_b) {
  std::vector<double> d;
  d.reserve(x_a.size());
  for (std::size_t i = 0; i < x_a.size() && i < x_b.size(); ++i)
    d.push_back((x_b[i] - x_a[i]).norm());
  if (d.empty()) return 0.0;
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  return d[d.size() / 2];
}

cv::Point pixel(const Point2& p, int dx = 0) {
  return cv::Point(cvRound(p.x()) + dx, cvRound(p.y()));
}

}  // namespace

DrawView parse_draw_view(const std::string& name) {
  if (name == "auto") return DrawView::kAuto;
  if (name == "sides") return DrawView::kSideBySide;
  if (name == "flow") return DrawView::kFlow;
  throw UsageError("the drawing view '" + name + "' is none of auto, sides, flow");
}

Colouring by_verdict(const std::vector<Verdict>& verdicts, const Mask& kept) {
  Colouring c;
  c.classes = {{"kept", kGreen},   {"undetermined, dropped", kGrey}, {"motion vector", kYellow},
               {"epipolar", kRed}, {"coherent motion", kMagenta},    {"depth", kOrange}};
  c.class_of.resize(verdicts.size());
  for (std::size_t i = 0; i < verdicts.size(); ++i) {
    if (i < kept.size() && kept[i])
      c.class_of[i] = 0;
    else if (verdicts[i] == Verdict::kEpipolarOutlier)
      c.class_of[i] = 3;
    else if (verdicts[i] == Verdict::kMotionVectorOutlier)
      c.class_of[i] = 2;
    else if (verdicts[i] == Verdict::kCoherentMotion)
      c.class_of[i] = 4;
    else if (verdicts[i] == Verdict::kDepthOutlier)
      c.class_of[i] = 5;
    else
      c.class_of[i] = 1;
  }
  return c;
}

Colouring by_label(const Mask& outlier, const Mask& rejected) {
  Colouring c;
  c.classes = {{"TN rigid kept", kGreen},
               {"TP outlier rejected", kBlue},
               {"FN outlier kept", kOrange},
               {"FP rigid rejected", kMagenta}};
  c.class_of.resize(outlier.size());
  for (std::size_t i = 0; i < outlier.size(); ++i) {
    const bool out = outlier[i] != 0, rej = i < rejected.size() && rejected[i] != 0;
    c.class_of[i] = out ? (rej ? 1 : 2) : (rej ? 3 : 0);
  }
  return c;
}

cv::Mat draw_matches(const cv::Mat& image_a, const cv::Mat& image_b, const Points2& x_a,
                     const Points2& x_b, const Colouring& colouring, const std::string& title,
                     DrawView view) {
  const cv::Mat b = as_bgr(image_b, x_b);
  if (view == DrawView::kAuto)
    view = median_motion(x_a, x_b) < kFlowMotionShare * std::hypot(b.cols, b.rows)
               ? DrawView::kFlow
               : DrawView::kSideBySide;
  cv::Mat a;
  int offset = 0;  // x offset of image B on the canvas
  int h = b.rows, w = b.cols;
  if (view == DrawView::kSideBySide) {
    a = as_bgr(image_a, x_a);
    offset = a.cols;
    h = std::max(a.rows, b.rows);
    w = a.cols + b.cols;
  }
  // The legend: the title, then the classes with their counts, wrapped to the canvas width.
  const int canvas_w = std::max(w, 640);
  std::vector<std::string> entries;
  std::vector<cv::Point> at;
  {
    int x = 8, row = 0;
    for (const MatchClass& c : colouring.classes) {
      entries.push_back(c.name + " 0000000");  // room for the count
      int baseline = 0;
      const int width =
          cv::getTextSize(entries.back(), cv::FONT_HERSHEY_SIMPLEX, 0.5, 1, &baseline).width;
      if (x > 8 && x + width > canvas_w) x = 8, ++row;
      at.emplace_back(x, 50 + 24 * row);
      x += width + 16;
    }
  }
  const int legend_h = (at.empty() ? 50 : at.back().y) + 20;
  cv::Mat canvas(h + legend_h, canvas_w, CV_8UC3, cv::Scalar(30, 30, 30));
  if (view == DrawView::kSideBySide) {
    a.copyTo(canvas(cv::Rect(0, 0, a.cols, a.rows)));
    b.copyTo(canvas(cv::Rect(offset, 0, b.cols, b.rows)));
  } else {
    // Dimmed, so that thin coloured vectors stand out on textured tissue.
    cv::Mat dim;
    b.convertTo(dim, -1, 0.55, 0);
    dim.copyTo(canvas(cv::Rect(0, 0, b.cols, b.rows)));
  }
  const std::size_t n = std::min({x_a.size(), x_b.size(), colouring.class_of.size()});
  std::vector<int> count(colouring.classes.size(), 0);
  for (std::size_t k = 0; k < colouring.classes.size(); ++k) {
    const cv::Scalar colour = colouring.classes[k].colour;
    for (std::size_t i = 0; i < n; ++i) {
      if (colouring.class_of[i] != static_cast<int>(k)) continue;
      ++count[k];
      if (view == DrawView::kSideBySide) {
        const cv::Point pa = pixel(x_a[i]), pb = pixel(x_b[i], offset);
        cv::line(canvas, pa, pb, colour, 1, cv::LINE_AA);
        cv::circle(canvas, pa, 2, colour, 1, cv::LINE_AA);
        cv::circle(canvas, pb, 2, colour, 1, cv::LINE_AA);
      } else {
        const cv::Point pa = pixel(x_a[i]), pb = pixel(x_b[i]);
        cv::line(canvas, pa, pb, colour, 1, cv::LINE_AA);
        cv::circle(canvas, pb, 1, colour, -1, cv::LINE_AA);
      }
    }
  }
  const std::string layout =
      view == DrawView::kFlow ? "motion vectors x_a -> x_b on image B" : "A | B";
  label(canvas, title + "  (" + layout + ")", cv::Point(8, h + 20), kWhite);
  for (std::size_t k = 0; k < colouring.classes.size(); ++k)
    label(canvas, colouring.classes[k].name + " " + std::to_string(count[k]),
          at[k] + cv::Point(0, h), colouring.classes[k].colour);
  return canvas;
}

HistogramRange cos_histogram_range(const std::vector<double>& abs_cos, double lambda) {
  // From the 2nd percentile of the data to 1, but no lower than six times lambda's distance
  // from 1 (the noise-calibrated lambda lies close to 1), and below lambda.
  std::vector<double> values;
  for (double v : abs_cos)
    if (!std::isnan(v)) values.push_back(v);
  double lo = 0.0;
  if (!values.empty()) {
    const std::size_t k = values.size() / 50;
    std::nth_element(values.begin(), values.begin() + k, values.end());
    lo = values[k];
  }
  if (lambda > 0 && lambda < 1)
    lo = std::min(std::max(lo, 1.0 - 6.0 * (1.0 - lambda)), 1.0 - 1.5 * (1.0 - lambda));
  // Down to a round number: the largest power-of-ten step of at most a fifth of the span.
  const double step = std::pow(10.0, std::floor(std::log10(std::max(1e-4, (1.0 - lo) / 5.0))));
  HistogramRange range;
  range.lo = std::clamp(std::floor(lo / step) * step, 0.0, 1.0 - step);
  // Ticks on round values: 1, 2 or 5 times a power of ten, at most six of them.
  range.tick = step;
  for (double m : {1.0, 2.0, 5.0, 10.0, 20.0, 50.0})
    if ((1.0 - range.lo) / (step * m) <= 6.0) {
      range.tick = step * m;
      break;
    }
  return range;
}

cv::Mat draw_cos_histogram(const std::vector<double>& abs_cos, const std::vector<std::string>& kind,
                           double lambda, const std::string& title,
                           const std::vector<double>& lambda_i) {
  constexpr int kBins = 50, kW = 640, kH = 380, kLeft = 50, kBottom = 40, kTop = 56;
  std::vector<double> thresholds;
  for (double l : lambda_i)
    if (std::isfinite(l)) thresholds.push_back(l);
  std::sort(thresholds.begin(), thresholds.end());
  const bool per_match = !thresholds.empty() && thresholds.back() > thresholds.front();
  const auto percentile = [&](double q) {
    return thresholds[static_cast<std::size_t>(q * static_cast<double>(thresholds.size() - 1))];
  };
  const HistogramRange range = cos_histogram_range(abs_cos, lambda);
  const double lo = range.lo;
  const bool has_lambda = lambda > 0 && lambda < 1;
  const double span = 1.0 - lo;

  std::map<std::string, std::vector<int>> counts;
  for (std::size_t i = 0; i < abs_cos.size(); ++i) {
    if (std::isnan(abs_cos[i])) continue;
    const std::string k = kind.size() == abs_cos.size() ? kind[i] : "tested matches";
    auto& c = counts[k];
    c.resize(kBins, 0);
    const int bin = static_cast<int>((abs_cos[i] - lo) / span * kBins);
    ++c[std::clamp(bin, 0, kBins - 1)];
  }
  int peak = 1;
  for (const auto& kv : counts)
    for (int c : kv.second) peak = std::max(peak, c);
  cv::Mat img(kH, kW, CV_8UC3, cv::Scalar(255, 255, 255));
  const cv::Scalar palette[] = {cv::Scalar(200, 120, 40), cv::Scalar(40, 40, 220),
                                cv::Scalar(40, 160, 40),  cv::Scalar(0, 160, 230),
                                cv::Scalar(160, 60, 160), cv::Scalar(90, 90, 90)};
  const int plot_w = kW - kLeft - 10;
  const double bin_w = static_cast<double>(plot_w) / kBins;
  const int plot_h = kH - kBottom - kTop;
  auto x_of = [&](double v) { return kLeft + static_cast<int>((v - lo) / span * plot_w); };
  int series = 0;
  for (const auto& kv : counts) {
    const cv::Scalar c = palette[series % 6];
    for (int b = 0; b < kBins; ++b) {
      // sqrt scale so that the small tail below lambda stays visible next to the peak near 1
      const int bar = static_cast<int>(plot_h * std::sqrt(kv.second[b] / double(peak)));
      const int x0 = kLeft + static_cast<int>(b * bin_w) + series;
      cv::rectangle(img, cv::Point(x0, kH - kBottom - bar),
                    cv::Point(x0 + std::max(1, static_cast<int>(bin_w) - 2), kH - kBottom), c, 1);
    }
    cv::putText(
        img,
        kv.first + " " + std::to_string(std::accumulate(kv.second.begin(), kv.second.end(), 0)),
        cv::Point(10 + 150 * series, 38), cv::FONT_HERSHEY_SIMPLEX, 0.45, c, 1, cv::LINE_AA);
    ++series;
  }
  cv::line(img, cv::Point(kLeft, kH - kBottom), cv::Point(kW - 10, kH - kBottom),
           cv::Scalar(0, 0, 0));
  const double tick = range.tick;
  const int digits = std::max(1, static_cast<int>(std::ceil(-std::log10(tick) - 1e-9)));
  for (double v = std::ceil(lo / tick - 1e-9) * tick; v <= 1.0 + 1e-9; v += tick)
    cv::putText(img, cv::format("%.*f", digits, v), cv::Point(x_of(v) - 14, kH - kBottom + 18),
                cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  if (lo > 0)
    cv::putText(img, cv::format("(the first bin holds everything below %g)", lo),
                cv::Point(kLeft, kH - 6), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0), 1,
                cv::LINE_AA);
  if (per_match) {
    // The band of the per-match thresholds, under the bars' outlines.
    const int x0 = std::max(kLeft, x_of(percentile(0.05))),
              x1 = std::max(x0 + 1, x_of(percentile(0.95)));
    cv::Mat band = img(cv::Rect(x0, kTop + 8, std::min(x1, kW - 10) - x0, kH - kBottom - kTop - 8));
    cv::Mat tint(band.size(), band.type(), cv::Scalar(200, 200, 255));
    cv::min(band, tint, band);
  }
  if (has_lambda) {
    const int x = x_of(lambda);
    cv::line(img, cv::Point(x, kTop + 8), cv::Point(x, kH - kBottom), cv::Scalar(0, 0, 200), 1);
    const std::string text =
        per_match ? cv::format("median lambda_i %.4f", lambda) : cv::format("lambda %.4f", lambda);
    cv::putText(img, text, cv::Point(std::clamp(x + 4, kLeft, kW - 170), kTop + 22),
                cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 200), 1, cv::LINE_AA);
  }
  if (per_match)
    cv::putText(img,
                cv::format("each match is judged by its own lambda_i; shaded: 5-95 %% of them, "
                           "%.4f-%.4f",
                           percentile(0.05), percentile(0.95)),
                cv::Point(10, kTop - 4), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 200), 1,
                cv::LINE_AA);
  cv::putText(img, title + "  |cos alpha| (bar height ~ sqrt(count))", cv::Point(10, 18),
              cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  return img;
}

void check_image_output_path(const std::string& path, const std::string& what) {
  check_output_path(path, what);
  const std::string ext = std::filesystem::path(path).extension().string();
  if (ext.empty() || !cv::haveImageWriter(path))
    throw FormatError(path, 0,
                      what + ": the extension '" + ext +
                          "' names no image format that can be written (use .png or .jpg)");
}

void write_image_atomic(const std::string& path, const std::string& ext, const cv::Mat& image) {
  std::vector<unsigned char> buffer;
  const bool jpeg = ext == ".jpg" || ext == ".jpeg" || ext == ".JPG" || ext == ".JPEG";
  const std::vector<int> params =
      jpeg ? std::vector<int>{cv::IMWRITE_JPEG_QUALITY, 90} : std::vector<int>{};
  if (!cv::imencode(ext, image, buffer, params))
    throw std::runtime_error(path + ": " + ext + " encoding failed");
  write_file_atomic(path, std::string(buffer.begin(), buffer.end()));
}

void write_image_atomic(const std::string& path, const cv::Mat& image) {
  write_image_atomic(path, std::filesystem::path(path).extension().string(), image);
}

}  // namespace tools
}  // namespace mvfilter
