// Stage 1: ORB features and matches between two images (Rublee et al. 2011).
//
// OpenCV's ORB detector and descriptor, a Hamming k = 2 nearest-neighbour search from A to B, and
// Lowe's ratio test: a match is kept when its best distance is below `ratio` times the second
// best. The search is brute force over all of B, or, with search_radius_px > 0 (consecutive video
// frames, where features move little), over the B keypoints within that radius of the A
// keypoint's position, found through a grid of half-radius cells: a few dozen distances per
// feature instead of one per feature of B. The ratio test then compares the two best candidates in
// the window, as tracking front ends do (ORB-SLAM's search by projection), and the best one with
// the nearest rival up to twice the radius away, so that a window does not pass a feature whose
// twin lies just outside it. The Hamming distances come back too; a smaller distance is a more
// reliable match, so later stages can use them as a quality order.
#ifndef MVFILTER_MATCHING_H_
#define MVFILTER_MATCHING_H_

#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <string>
#include <vector>

#include "mvfilter/select.h"
#include "mvfilter/types.h"

namespace mvfilter {

struct MatchingOptions {
  int num_features = 2000;    // ORB features per image (paper Sec. 3: 2000)
  float scale_factor = 1.2f;  // ORB pyramid scale step (> 1)
  int num_levels = 8;         // ORB pyramid levels (>= 1)
  int fast_threshold = 10;    // FAST corner threshold, grey levels: low, for smooth tissue
  double ratio = 0.8;         // Lowe's ratio-test bound, in (0, 1]
  bool cross_check = false;   // also require B's best match to be the same point of A
  // > 0: candidates in B lie within this many pixels of the A keypoint (video); 0 = all of B.
  double search_radius_px = 0.0;
  // Specular highlights. A pixel whose grey level is at least specular_level is saturated: on wet
  // tissue or metal that is a glint, which moves with the light and not with the surface, so a
  // corner on its rim follows the light. detect_orb then detects no keypoint within
  // specular_margin_px (in x and in y, full-size pixels) of a saturated pixel, and ORB's keypoint
  // budget goes to the rest of the image. 0 = no such test (the default, for pairs and video).
  int specular_level = 0;
  double specular_margin_px = 4.0;

  bool validate(std::string* why) const;
};

struct OrbFeatures {
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;        // CV_8U, one 32-byte row per keypoint
  float scale_factor = 1.2f;  // the pyramid step the keypoints' octaves refer to
  cv::Size image_size;        // the image detected on (detect_orb sets it); empty = unknown
  // Saturated pixels found (MatchingOptions::specular_level); no keypoint lies near one.
  int specular_pixels = 0;
};

struct MatchResult {
  Points2 x_a, x_b;               // matched keypoint positions, pixels
  std::vector<double> distances;  // Hamming distance per match
  // The keypoint noise of each match relative to two full-resolution keypoints: a keypoint
  // found at level o of a pyramid with step f sits on a grid f^o times coarser, so its position
  // error is f^o times larger (ORB-SLAM weighs its residuals by the same factor). The match's
  // epipolar residual mixes both keypoints' errors: s = sqrt((f^(2 o_a) + f^(2 o_b)) / 2), which
  // is 1 for two level-0 keypoints.
  std::vector<double> noise_scales;
  std::vector<int> index_a;   // keypoint index in A per match
  std::vector<int> index_b;   // keypoint index in B per match
  std::vector<int> octave_a;  // pyramid level of the A keypoint per match (0 = full size)
  std::vector<int> octave_b;  // pyramid level of the B keypoint per match
  int num_keypoints_a = 0;
  int num_keypoints_b = 0;

  // The side information select() takes: PROSAC order by distance, noise by pyramid level.
  MatchPriors priors() const {
    MatchPriors p;
    p.distances = distances;
    p.noise_scales = noise_scales;
    return p;
  }
};

// ORB on one image (grey or BGR, 8-bit). `mask` (optional, 8-bit, same size) limits detection to
// its non-zero pixels, e.g. an endoscope's circular field of view. Throws InvalidInput on an
// empty image, a mask of the wrong size or type, or bad options.
OrbFeatures detect_orb(const cv::Mat& image, const MatchingOptions& options = {},
                       const cv::Mat& mask = cv::Mat());

// Ratio-test matches from a to b, with their priors (distances and noise scales from a's and
// b's scale_factor); an empty feature set gives no matches.
MatchResult match_features(const OrbFeatures& a, const OrbFeatures& b,
                           const MatchingOptions& options = {});

// Stage 1 on two images: detect_orb on each, then match_features.
MatchResult match_orb(const cv::Mat& image_a, const cv::Mat& image_b,
                      const MatchingOptions& options = {}, const cv::Mat& mask_a = cv::Mat(),
                      const cv::Mat& mask_b = cv::Mat());

// select() (select.h) on OpenCV points and intrinsics, with optional priors.
Selection select(const std::vector<cv::Point2f>& x_a, const std::vector<cv::Point2f>& x_b,
                 const cv::Matx33d& K, const Options& options = {}, const MatchPriors& priors = {});

}  // namespace mvfilter

#endif  // MVFILTER_MATCHING_H_
