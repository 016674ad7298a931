#include "mvfilter/matching.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "internal/checks.h"

namespace mvfilter {
namespace {

// The two nearest descriptors per query: index and distance of the best, distance of the second
// (INT_MAX when there is none).
struct Nearest {
  int best = -1;
  int best_distance = std::numeric_limits<int>::max();
  int second_distance = std::numeric_limits<int>::max();
  void offer(int index, int distance) {
    if (distance < best_distance) {
      second_distance = best_distance;
      best_distance = distance;
      best = index;
    } else if (distance < second_distance) {
      second_distance = distance;
    }
  }
};

int hamming(const std::uint8_t* a, const std::uint8_t* b, int bytes) {
  int d = 0;
  int k = 0;
  for (; k + 8 <= bytes; k += 8) {
    std::uint64_t x, y;
    std::memcpy(&x, a + k, 8);
    std::memcpy(&y, b + k, 8);
    d += __builtin_popcountll(x ^ y);
  }
  for (; k < bytes; ++k) d += __builtin_popcount(static_cast<unsigned>(a[k] ^ b[k]));
  return d;
}

// Candidates come from within the radius; rivals for the ratio test from within this many radii.
// Without them, a window holds too few rivals and the ratio test passes more duplicate detections
// of one corner (other pyramid levels, a few pixels off); with 2 radii its precision matched the
// brute-force search's on the test textures.
constexpr double kRivalReach = 2.0;

// For each query keypoint, the two nearest train descriptors among the train keypoints within
// `radius` pixels (the second also among rivals up to kRivalReach radii), found through a grid of
// radius-sized cells over the train keypoints.
std::vector<Nearest> windowed_nearest(const OrbFeatures& query, const OrbFeatures& train,
                                      double radius) {
  const auto& tk = train.keypoints;
  float min_x = tk[0].pt.x, min_y = tk[0].pt.y, max_x = min_x, max_y = min_y;
  for (const cv::KeyPoint& k : tk) {
    min_x = std::min(min_x, k.pt.x);
    min_y = std::min(min_y, k.pt.y);
    max_x = std::max(max_x, k.pt.x);
    max_y = std::max(max_y, k.pt.y);
  }
  const double cell = radius;
  const int cols = static_cast<int>(std::min(4096.0, (max_x - min_x) / cell)) + 1;
  const int rows = static_cast<int>(std::min(4096.0, (max_y - min_y) / cell)) + 1;
  auto cell_of = [&](double v, double lo, int count) {
    return std::clamp(static_cast<int>(std::floor((v - lo) / cell)), 0, count - 1);
  };
  // Counting sort of the train keypoints into cells: start[c] .. start[c + 1] in `order`.
  std::vector<int> start(static_cast<std::size_t>(rows * cols) + 1, 0), order(tk.size());
  std::vector<int> cell_index(tk.size());
  for (std::size_t j = 0; j < tk.size(); ++j) {
    cell_index[j] = cell_of(tk[j].pt.y, min_y, rows) * cols + cell_of(tk[j].pt.x, min_x, cols);
    ++start[static_cast<std::size_t>(cell_index[j]) + 1];
  }
  for (std::size_t c = 1; c < start.size(); ++c) start[c] += start[c - 1];
  std::vector<int> fill(start.begin(), start.end() - 1);
  for (std::size_t j = 0; j < tk.size(); ++j)
    order[static_cast<std::size_t>(fill[static_cast<std::size_t>(cell_index[j])]++)] =
        static_cast<int>(j);

  const int bytes = query.descriptors.cols;
  const double r2 = radius * radius;
  const double reach = kRivalReach * radius, rival_r2 = reach * reach;
  std::vector<Nearest> nearest(query.keypoints.size());
  for (std::size_t i = 0; i < query.keypoints.size(); ++i) {
    const cv::Point2f& p = query.keypoints[i].pt;
    if (p.x + radius < min_x || p.x - radius > max_x || p.y + radius < min_y ||
        p.y - radius > max_y)
      continue;
    const int c0 = cell_of(p.x - reach, min_x, cols), c1 = cell_of(p.x + reach, min_x, cols);
    const int r0 = cell_of(p.y - reach, min_y, rows), r1 = cell_of(p.y + reach, min_y, rows);
    Nearest rival;  // the best candidate between radius and reach
    const std::uint8_t* d = query.descriptors.ptr<std::uint8_t>(static_cast<int>(i));
    for (int r = r0; r <= r1; ++r)
      for (int c = c0; c <= c1; ++c) {
        const std::size_t cell_id = static_cast<std::size_t>(r * cols + c);
        for (int k = start[cell_id]; k < start[cell_id + 1]; ++k) {
          const int j = order[static_cast<std::size_t>(k)];
          const float dx = tk[static_cast<std::size_t>(j)].pt.x - p.x;
          const float dy = tk[static_cast<std::size_t>(j)].pt.y - p.y;
          const float d2 = dx * dx + dy * dy;
          if (d2 > rival_r2) continue;
          const int distance = hamming(d, train.descriptors.ptr<std::uint8_t>(j), bytes);
          if (d2 <= r2)
            nearest[i].offer(j, distance);
          else
            rival.offer(j, distance);
        }
      }
    // A rival beyond the window still counts for the ratio test, as in the brute-force search.
    if (rival.best >= 0 && rival.best_distance < nearest[i].second_distance)
      nearest[i].second_distance = rival.best_distance;
  }
  return nearest;
}

// A match's keypoint noise relative to two level-0 keypoints (MatchResult::noise_scales).
double noise_scale(double step_a, int octave_a, double step_b, int octave_b) {
  const double sa = std::pow(step_a, std::max(octave_a, 0));
  const double sb = std::pow(step_b, std::max(octave_b, 0));
  return std::sqrt(0.5 * (sa * sa + sb * sb));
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
    forward = windowed_nearest(a, b, options.search_radius_px);
    if (options.cross_check) backward = windowed_nearest(b, a, options.search_radius_px);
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
