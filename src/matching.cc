#include "mvfilter/matching.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "internal/checks.h"
#include "internal/descriptor_search.h"

namespace mvfilter {
namespace {

using internal::Nearest;

// A match's keypoint noise relative to two level-0 keypoints (MatchResult::noise_scales).
double noise_scale(double step_a, int octave_a, double step_b, int octave_b) {
  const double sa = std::pow(step_a, std::max(octave_a, 0));
  const double sb = std::pow(step_b, std::max(octave_b, 0));
  return std::sqrt(0.5 * (sa * sa + sb * sb));
}

// The detection mask off the glints (MatchingOptions::specular_level) into *out: 0 within r
// pixels, in x and in y, of a pixel of grey level >= level (a square dilation), and where `mask`
// (if given) is 0; 255 elsewhere. Returns the glint pixels; with none, *out is left untouched.
int glint_mask(const cv::Mat& grey, int level, int r, const cv::Mat& mask, cv::Mat* out) {
  cv::Mat glints;
  cv::threshold(grey, glints, level - 1, 255, cv::THRESH_BINARY);
  const int count = cv::countNonZero(glints);
  if (count == 0) return 0;
  cv::dilate(glints, glints,
             cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * r + 1, 2 * r + 1)));
  *out = glints == 0;
  if (!mask.empty()) *out &= mask != 0;
  return count;
}

}  // namespace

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
  if (!(search_radius_px >= 0.0) || !std::isfinite(search_radius_px))
    return fail("matching.search_radius_px must be a finite number >= 0 (0 = all of B)");
  if (specular_level < 0 || specular_level > 255)
    return fail("matching.specular_level must be in [0, 255] (0 = keep keypoints on glints)");
  if (!(specular_margin_px >= 0.0) || !std::isfinite(specular_margin_px))
    return fail("matching.specular_margin_px must be a finite number >= 0");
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
  OrbFeatures features;
  features.scale_factor = options.scale_factor;
  features.image_size = image.size();
  // ORB needs its 31 px patch plus a border at the finest level; a smaller image has no
  // features (and OpenCV's pyramid would shrink it to nothing).
  constexpr int kMinSidePx = 2 * 31 + 1;
  if (image.cols < kMinSidePx || image.rows < kMinSidePx) return features;
  cv::Mat grey;
  if (image.channels() == 3)
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  else
    grey = image;
  cv::Ptr<cv::ORB> orb =
      cv::ORB::create(options.num_features, options.scale_factor, options.num_levels, 31, 0, 2,
                      cv::ORB::HARRIS_SCORE, 31, options.fast_threshold);
  // Glints (MatchingOptions::specular_level): detection skips the saturated pixels and a margin
  // around them, so that the keypoint budget goes to the surface.
  cv::Mat detect_mask = mask;  // the caller's; replaced, never written, below
  if (options.specular_level > 0) {
    cv::Mat off_glints;
    features.specular_pixels =
        glint_mask(grey, options.specular_level,
                   static_cast<int>(std::ceil(options.specular_margin_px)), mask, &off_glints);
    if (features.specular_pixels > 0) detect_mask = off_glints;
  }
  if (detect_mask.empty())
    orb->detectAndCompute(grey, cv::noArray(), features.keypoints, features.descriptors);
  else
    orb->detectAndCompute(grey, detect_mask, features.keypoints, features.descriptors);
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

  if (a.descriptors.type() != CV_8U || b.descriptors.type() != CV_8U ||
      a.descriptors.cols != b.descriptors.cols)
    throw InvalidInput("match_features: descriptors must be 8-bit rows of one length");
  if (!(a.scale_factor >= 1.0f) || !(b.scale_factor >= 1.0f) || !std::isfinite(a.scale_factor) ||
      !std::isfinite(b.scale_factor))
    throw InvalidInput("match_features: a feature set's scale_factor is not a finite number >= 1");

  // The two nearest neighbours in B of each A feature, and (cross check) the nearest in A of each
  // B feature.
  std::vector<Nearest> forward, backward;
  if (options.search_radius_px > 0.0) {
    // One search gives both directions: a pair within the radius is one pair either way.
    forward = internal::windowed_nearest(a, b, options.search_radius_px, options.ratio,
                                         options.cross_check ? &backward : nullptr);
  } else {
    cv::BFMatcher matcher(cv::NORM_HAMMING, false);
    std::vector<std::vector<cv::DMatch>> knn;
    matcher.knnMatch(a.descriptors, b.descriptors, knn, 2);
    forward.resize(a.keypoints.size());
    for (const std::vector<cv::DMatch>& m : knn)
      for (const cv::DMatch& d : m)
        forward[static_cast<std::size_t>(d.queryIdx)].offer(d.trainIdx,
                                                            static_cast<int>(d.distance));
    if (options.cross_check) {
      std::vector<cv::DMatch> back;
      matcher.match(b.descriptors, a.descriptors, back);
      backward.resize(b.keypoints.size());
      for (const cv::DMatch& m : back)
        backward[static_cast<std::size_t>(m.queryIdx)].offer(m.trainIdx,
                                                             static_cast<int>(m.distance));
    }
  }
  for (std::size_t i = 0; i < forward.size(); ++i) {
    const Nearest& m = forward[i];
    if (m.best < 0) continue;
    // With a single candidate there is no second neighbour to compare against.
    if (m.second_distance != std::numeric_limits<int>::max() &&
        !(m.best_distance < options.ratio * m.second_distance))
      continue;
    if (options.cross_check &&
        backward[static_cast<std::size_t>(m.best)].best != static_cast<int>(i))
      continue;
    const cv::Point2f& pa = a.keypoints[i].pt;
    const cv::Point2f& pb = b.keypoints[static_cast<std::size_t>(m.best)].pt;
    result.x_a.emplace_back(pa.x, pa.y);
    result.x_b.emplace_back(pb.x, pb.y);
    result.distances.push_back(m.best_distance);
    result.index_a.push_back(static_cast<int>(i));
    result.index_b.push_back(m.best);
    result.octave_a.push_back(a.keypoints[i].octave);
    result.octave_b.push_back(b.keypoints[static_cast<std::size_t>(m.best)].octave);
    result.noise_scales.push_back(noise_scale(a.scale_factor, result.octave_a.back(),
                                              b.scale_factor, result.octave_b.back()));
  }
  return result;
}

MatchResult match_orb(const cv::Mat& image_a, const cv::Mat& image_b,
                      const MatchingOptions& options, const cv::Mat& mask_a,
                      const cv::Mat& mask_b) {
  return match_features(detect_orb(image_a, options, mask_a), detect_orb(image_b, options, mask_b),
                        options);
}

Selection select(const std::vector<cv::Point2f>& x_a, const std::vector<cv::Point2f>& x_b,
                 const cv::Matx33d& K, const Options& options, const MatchPriors& priors) {
  Points2 a, b;
  a.reserve(x_a.size());
  b.reserve(x_b.size());
  for (const cv::Point2f& p : x_a) a.emplace_back(p.x, p.y);
  for (const cv::Point2f& p : x_b) b.emplace_back(p.x, p.y);
  Eigen::Matrix3d K_e;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) K_e(r, c) = K(r, c);
  return select(a, b, K_e, options, priors);
}

}  // namespace mvfilter
