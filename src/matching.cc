#include "mvfilter/matching.h"

#include <opencv2/imgproc.hpp>

#include "internal/checks.h"

namespace mvfilter {

bool MatchingOptions::validate(std::string* why) const {
  auto fail = [why](const char* msg) {
    if (why) *why = msg;
    return false;
  };
  if (num_features < 1) return fail("matching.num_features must be >= 1");
  if (!(scale_factor > 1.0f)) return fail("matching.scale_factor must be > 1");
  if (num_levels < 1) return fail("matching.num_levels must be >= 1");
  if (fast_threshold < 1) return fail("matching.fast_threshold must be >= 1");
  if (!(ratio > 0.0 && ratio <= 1.0)) return fail("matching.ratio must be in (0, 1]");
  return true;
}

OrbFeatures detect_orb(const cv::Mat& image, const MatchingOptions& options, const cv::Mat& mask) {
  std::string why;
  internal::check_options(options.validate(&why), why);
  if (image.empty()) throw InvalidInput("detect_orb: the image is empty");
  if (image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3))
    throw InvalidInput("detect_orb: the image must be 8-bit grey or 8-bit BGR");
  if (!mask.empty() && (mask.size() != image.size() || mask.type() != CV_8UC1))
    throw InvalidInput(
        "detect_orb: the mask must be 8-bit single-channel and as large as the image");
  cv::Mat grey;
  if (image.channels() == 3)
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  else
    grey = image;
  cv::Ptr<cv::ORB> orb =
      cv::ORB::create(options.num_features, options.scale_factor, options.num_levels, 31, 0, 2,
                      cv::ORB::HARRIS_SCORE, 31, options.fast_threshold);
  OrbFeatures features;
  if (mask.empty())
    orb->detectAndCompute(grey, cv::noArray(), features.keypoints, features.descriptors);
  else
    orb->detectAndCompute(grey, mask, features.keypoints, features.descriptors);
  return features;
}

MatchResult match_features(const OrbFeatures& a, const OrbFeatures& b,
                           const MatchingOptions& options) {
  std::string why;
  internal::check_options(options.validate(&why), why);
  MatchResult result;
  result.num_keypoints_a = static_cast<int>(a.keypoints.size());
  result.num_keypoints_b = static_cast<int>(b.keypoints.size());
  if (a.descriptors.empty() || b.descriptors.empty()) return result;
  if (a.descriptors.rows != result.num_keypoints_a || b.descriptors.rows != result.num_keypoints_b)
    throw InvalidInput("match_features: descriptor rows differ from the keypoint count");

  cv::BFMatcher matcher(cv::NORM_HAMMING, false);
  std::vector<std::vector<cv::DMatch>> knn;
  matcher.knnMatch(a.descriptors, b.descriptors, knn, 2);
  std::vector<int> best_a_for_b;
  if (options.cross_check) {
    std::vector<cv::DMatch> back;
    matcher.match(b.descriptors, a.descriptors, back);
    best_a_for_b.assign(b.keypoints.size(), -1);
    for (const cv::DMatch& m : back) best_a_for_b[m.queryIdx] = m.trainIdx;
  }
  for (const std::vector<cv::DMatch>& m : knn) {
    if (m.empty()) continue;
    // With a single candidate in B there is no second neighbour to compare against.
    if (m.size() > 1 && !(m[0].distance < options.ratio * m[1].distance)) continue;
    if (options.cross_check && best_a_for_b[m[0].trainIdx] != m[0].queryIdx) continue;
    const cv::Point2f& pa = a.keypoints[m[0].queryIdx].pt;
    const cv::Point2f& pb = b.keypoints[m[0].trainIdx].pt;
    result.x_a.emplace_back(pa.x, pa.y);
    result.x_b.emplace_back(pb.x, pb.y);
    result.distances.push_back(m[0].distance);
    result.index_a.push_back(m[0].queryIdx);
    result.index_b.push_back(m[0].trainIdx);
  }
  return result;
}

MatchResult match_orb(const cv::Mat& image_a, const cv::Mat& image_b,
                      const MatchingOptions& options, const cv::Mat& mask_a,
                      const cv::Mat& mask_b) {
  return match_features(detect_orb(image_a, options, mask_a), detect_orb(image_b, options, mask_b),
                        options);
}

}  // namespace mvfilter
