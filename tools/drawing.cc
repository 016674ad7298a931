#include "drawing.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "annotated_pair.h"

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
    kWhite(255, 255, 255);

cv::Scalar colour(Verdict v, bool kept) {
  if (kept) return kGreen;
  switch (v) {
    case Verdict::kEpipolarOutlier:
      return kRed;
    case Verdict::kMotionVectorOutlier:
      return kYellow;
    default:
      return kGrey;
  }
}

void label(cv::Mat& img, const std::string& text, cv::Point at, const cv::Scalar& c) {
  cv::putText(img, text, at, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 3, cv::LINE_AA);
  cv::putText(img, text, at, cv::FONT_HERSHEY_SIMPLEX, 0.5, c, 1, cv::LINE_AA);
}

}  // namespace

cv::Mat draw_matches(const cv::Mat& image_a, const cv::Mat& image_b, const Points2& x_a,
                     const Points2& x_b, const std::vector<Verdict>& verdicts, const Mask& kept,
                     const std::string& title) {
  const cv::Mat a = as_bgr(image_a, x_a), b = as_bgr(image_b, x_b);
  const int h = std::max(a.rows, b.rows);
  cv::Mat canvas(h + 70, a.cols + b.cols, CV_8UC3, cv::Scalar(30, 30, 30));
  a.copyTo(canvas(cv::Rect(0, 0, a.cols, a.rows)));
  b.copyTo(canvas(cv::Rect(a.cols, 0, b.cols, b.rows)));
  int n_kept = 0, n_epi = 0, n_mv = 0, n_und = 0;
  // Rejected first, kept on top.
  for (int pass = 0; pass < 2; ++pass) {
    for (std::size_t i = 0; i < x_a.size(); ++i) {
      const bool k = i < kept.size() && kept[i];
      if ((pass == 1) != k) continue;
      const Verdict v = i < verdicts.size() ? verdicts[i] : Verdict::kUndetermined;
      const cv::Point pa(cvRound(x_a[i].x()), cvRound(x_a[i].y()));
      const cv::Point pb(cvRound(x_b[i].x()) + a.cols, cvRound(x_b[i].y()));
      cv::line(canvas, pa, pb, colour(v, k), 1, cv::LINE_AA);
      cv::circle(canvas, pa, 2, colour(v, k), 1, cv::LINE_AA);
      cv::circle(canvas, pb, 2, colour(v, k), 1, cv::LINE_AA);
      if (k)
        ++n_kept;
      else if (v == Verdict::kEpipolarOutlier)
        ++n_epi;
      else if (v == Verdict::kMotionVectorOutlier)
        ++n_mv;
      else
        ++n_und;
    }
  }
  label(canvas, title, cv::Point(8, h + 20), kWhite);
  label(canvas, "kept " + std::to_string(n_kept), cv::Point(8, h + 45), kGreen);
  label(canvas, "epipolar " + std::to_string(n_epi), cv::Point(120, h + 45), kRed);
  label(canvas, "motion vector " + std::to_string(n_mv), cv::Point(250, h + 45), kYellow);
  label(canvas, "undetermined, dropped " + std::to_string(n_und), cv::Point(430, h + 45), kGrey);
  return canvas;
}

cv::Mat draw_cos_histogram(const std::vector<double>& abs_cos, const std::vector<std::string>& kind,
                           double lambda, const std::string& title) {
  constexpr int kBins = 50, kW = 640, kH = 360, kLeft = 50, kBottom = 40, kTop = 50;
  std::map<std::string, std::vector<int>> counts;
  for (std::size_t i = 0; i < abs_cos.size(); ++i) {
    if (std::isnan(abs_cos[i])) continue;
    const std::string k = kind.size() == abs_cos.size() ? kind[i] : "match";
    auto& c = counts[k];
    c.resize(kBins, 0);
    const int bin = std::min(kBins - 1, static_cast<int>(abs_cos[i] * kBins));
    ++c[std::max(bin, 0)];
  }
  int peak = 1;
  for (const auto& kv : counts)
    for (int c : kv.second) peak = std::max(peak, c);
  cv::Mat img(kH, kW, CV_8UC3, cv::Scalar(255, 255, 255));
  const cv::Scalar palette[] = {cv::Scalar(200, 120, 40), cv::Scalar(40, 40, 220),
                                cv::Scalar(40, 160, 40),  cv::Scalar(0, 160, 230),
                                cv::Scalar(160, 60, 160), cv::Scalar(90, 90, 90)};
  const double bin_w = static_cast<double>(kW - kLeft - 10) / kBins;
  const int plot_h = kH - kBottom - kTop;
  int series = 0;
  for (const auto& kv : counts) {
    const cv::Scalar c = palette[series % 6];
    for (int b = 0; b < kBins; ++b) {
      // sqrt scale so that the small tail below lambda stays visible next to the peak near 1
      const int bar = static_cast<int>(plot_h * std::sqrt(kv.second[b] / double(peak)));
      const int x0 = kLeft + static_cast<int>(b * bin_w) + series;
      cv::rectangle(img, cv::Point(x0, kH - kBottom - bar),
                    cv::Point(x0 + static_cast<int>(bin_w) - 2, kH - kBottom), c, 1);
    }
    cv::putText(img, kv.first, cv::Point(kLeft + 10 + 110 * series, 40), cv::FONT_HERSHEY_SIMPLEX,
                0.45, c, 1, cv::LINE_AA);
    ++series;
  }
  cv::line(img, cv::Point(kLeft, kH - kBottom), cv::Point(kW - 10, kH - kBottom),
           cv::Scalar(0, 0, 0));
  for (int t = 0; t <= 10; ++t) {
    const int x = kLeft + static_cast<int>(t * (kW - kLeft - 10) / 10.0);
    cv::putText(img, cv::format("%.1f", t / 10.0), cv::Point(x - 10, kH - kBottom + 18),
                cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  if (lambda > 0 && lambda <= 1) {
    const int x = kLeft + static_cast<int>(lambda * (kW - kLeft - 10));
    cv::line(img, cv::Point(x, kTop), cv::Point(x, kH - kBottom), cv::Scalar(0, 0, 0), 1);
    cv::putText(img, cv::format("lambda %.3f", lambda),
                cv::Point(std::max(kLeft, x - 90), kTop - 5), cv::FONT_HERSHEY_SIMPLEX, 0.4,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  cv::putText(img, title + "  |cos alpha| (bar height ~ sqrt(count))", cv::Point(10, 18),
              cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  return img;
}

void write_image_atomic(const std::string& path, const std::string& ext, const cv::Mat& image) {
  std::vector<unsigned char> buffer;
  const std::vector<int> params =
      ext == ".jpg" ? std::vector<int>{cv::IMWRITE_JPEG_QUALITY, 90} : std::vector<int>{};
  if (!cv::imencode(ext, image, buffer, params))
    throw std::runtime_error(path + ": " + ext + " encoding failed");
  write_file_atomic(path, std::string(buffer.begin(), buffer.end()));
}

void write_png_atomic(const std::string& path, const cv::Mat& image) {
  write_image_atomic(path, ".png", image);
}

}  // namespace tools
}  // namespace mvfilter
