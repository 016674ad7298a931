#include "mvfilter/matching.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <random>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "internal/descriptor_search.h"

namespace mvfilter {
namespace {

// A random texture: blurred noise plus discs, rich in corners.
cv::Mat texture(int width, int height, std::uint64_t seed) {
  cv::Mat img(height, width, CV_8UC1);
  cv::RNG rng(seed);
  rng.fill(img, cv::RNG::UNIFORM, 0, 255);
  cv::GaussianBlur(img, img, cv::Size(0, 0), 2.0);
  for (int k = 0; k < 300; ++k)
    cv::circle(img, cv::Point(rng.uniform(0, width), rng.uniform(0, height)), rng.uniform(2, 12),
               cv::Scalar(rng.uniform(0, 255)), cv::FILLED);
  return img;
}

// A keypoint found at pyramid level L is localised to about 1.2^L px; levels up to 5 give 2.5 px.
constexpr double kShiftTolPx = 3.0;
// The ratio test leaves a few mismatches on this repetitive texture (about 1 % measured).
constexpr double kMinCorrectFraction = 0.95;

TEST(MatchOrb, RecoversAKnownShift) {
  const cv::Mat a = texture(640, 480, 3);
  const cv::Mat M = (cv::Mat_<double>(2, 3) << 1, 0, 12, 0, 1, -7);
  cv::Mat b;
  cv::warpAffine(a, b, M, a.size());
  const MatchResult r = match_orb(a, b);
  EXPECT_GT(r.num_keypoints_a, 1000);
  ASSERT_GT(r.x_a.size(), 300u);
  ASSERT_EQ(r.x_a.size(), r.x_b.size());
  ASSERT_EQ(r.distances.size(), r.x_a.size());
  int correct = 0;
  for (std::size_t i = 0; i < r.x_a.size(); ++i)
    correct += (r.x_b[i] - r.x_a[i] - Point2(12, -7)).norm() < kShiftTolPx;
  EXPECT_GT(correct, kMinCorrectFraction * r.x_a.size());
  // Distances are Hamming distances of 256-bit descriptors.
  for (double d : r.distances) EXPECT_LE(d, 256.0);
}

// The pyramid level of each match's keypoints, and the noise scale it implies: on a known shift,
// matches between coarse keypoints are localised worse than between level-0 ones.
TEST(MatchOrb, OctavesAndNoiseScales) {
  const cv::Mat a = texture(640, 480, 3);
  const cv::Mat M = (cv::Mat_<double>(2, 3) << 1, 0, 12.3, 0, 1, -7.6);
  cv::Mat b;
  cv::warpAffine(a, b, M, a.size());
  MatchingOptions o;
  const MatchResult r = match_orb(a, b, o);
  ASSERT_EQ(r.octave_a.size(), r.x_a.size());
  ASSERT_EQ(r.octave_b.size(), r.x_a.size());
  const std::vector<double>& scales = r.noise_scales;
  ASSERT_EQ(scales.size(), r.x_a.size());
  const MatchPriors priors = r.priors();
  EXPECT_EQ(priors.noise_scales, r.noise_scales);
  EXPECT_EQ(priors.distances, r.distances);
  double fine_sq = 0.0, coarse_sq = 0.0;
  int fine = 0, coarse = 0;
  for (std::size_t i = 0; i < r.x_a.size(); ++i) {
    ASSERT_GE(r.octave_a[i], 0);
    ASSERT_LT(r.octave_a[i], o.num_levels);
    const double sa = std::pow(o.scale_factor, r.octave_a[i]);
    const double sb = std::pow(o.scale_factor, r.octave_b[i]);
    EXPECT_NEAR(scales[i], std::sqrt((sa * sa + sb * sb) / 2), 1e-5);
    const double err = (r.x_b[i] - r.x_a[i] - Point2(12.3, -7.6)).norm();
    if (err > kShiftTolPx * 2) continue;  // a mismatch
    if (scales[i] == 1.0) fine_sq += err * err, ++fine;
    if (scales[i] >= 2.0) coarse_sq += err * err, ++coarse;
  }
  ASSERT_GT(fine, 50);
  ASSERT_GT(coarse, 50);
  EXPECT_GT(std::sqrt(coarse_sq / coarse), 1.5 * std::sqrt(fine_sq / fine));
  // The scale factor comes with the features; a broken one is refused.
  OrbFeatures fa = detect_orb(a, o), fb = detect_orb(b, o);
  EXPECT_FLOAT_EQ(fa.scale_factor, o.scale_factor);
  fb.scale_factor = 0.5f;
  EXPECT_THROW(match_features(fa, fb, o), InvalidInput);
}

// The cross check by its definition: the cross-checked matches are the plain ones whose B
// feature has no A feature nearer than the match's own (among those in `window_px` of it, when
// given; ties may go either way). Checked by brute force over the descriptors.
void expect_cross_check_by_definition(const OrbFeatures& a, const OrbFeatures& b,
                                      const MatchResult& plain, const MatchResult& checked,
                                      double window_px) {
  std::set<std::pair<int, int>> kept;
  for (std::size_t i = 0; i < checked.index_a.size(); ++i)
    kept.insert({checked.index_a[i], checked.index_b[i]});
  std::set<std::pair<int, int>> plain_pairs;
  for (std::size_t i = 0; i < plain.index_a.size(); ++i)
    plain_pairs.insert({plain.index_a[i], plain.index_b[i]});
  for (const auto& m : kept) EXPECT_TRUE(plain_pairs.count(m)) << m.first << " " << m.second;
  const auto hamming = [&](int i, int j) {
    return static_cast<int>(cv::norm(a.descriptors.row(i), b.descriptors.row(j), cv::NORM_HAMMING));
  };
  for (const auto& [i, j] : plain_pairs) {
    const int own = hamming(i, j);
    int nearest_other = std::numeric_limits<int>::max();
    for (int k = 0; k < a.descriptors.rows; ++k) {
      if (k == i) continue;
      if (window_px > 0 && cv::norm(a.keypoints[static_cast<std::size_t>(k)].pt -
                                    b.keypoints[static_cast<std::size_t>(j)].pt) > window_px)
        continue;
      nearest_other = std::min(nearest_other, hamming(k, j));
    }
    if (nearest_other < own) {
      EXPECT_FALSE(kept.count({i, j})) << i << " " << j;
    } else if (nearest_other > own) {
      EXPECT_TRUE(kept.count({i, j})) << i << " " << j;
    }
  }
}

TEST(MatchOrb, CrossCheckKeepsTheMutualNearestNeighbours) {
  const cv::Mat a = texture(320, 240, 5);
  cv::Mat b;
  const cv::Mat M = (cv::Mat_<double>(2, 3) << 1, 0, 4, 0, 1, 3);
  cv::warpAffine(a, b, M, a.size());
  MatchingOptions o;
  const OrbFeatures fa = detect_orb(a, o), fb = detect_orb(b, o);
  const MatchResult plain = match_features(fa, fb, o);
  o.cross_check = true;
  const MatchResult checked = match_features(fa, fb, o);
  EXPECT_LT(checked.x_a.size(), plain.x_a.size());  // this pair has non-mutual matches
  expect_cross_check_by_definition(fa, fb, plain, checked, 0.0);
  EXPECT_EQ(match_orb(a, b, o).x_a.size(), checked.x_a.size());
}

// The windowed search (video) finds the same shift, only within its radius, and keeps nearly
// every correct match of the brute-force search. Its share of correct matches may fall a little
// below brute force's (measured 0.954 against 0.964 on three textures): the extra wrong ones are
// duplicate detections of a corner a few pixels off (Hamming distance < 16), not mismatches.
constexpr double kWindowPx = 20.0;
constexpr double kMinWindowedShareOfBruteForce = 0.98;
constexpr double kMaxPrecisionLoss = 0.02;

TEST(MatchFeatures, WindowedSearchMatchesBruteForceOnSmallMotion) {
  const cv::Mat a = texture(640, 480, 11);
  const cv::Mat M = (cv::Mat_<double>(2, 3) << 1, 0, 6, 0, 1, 3);
  cv::Mat b;
  cv::warpAffine(a, b, M, a.size());
  const OrbFeatures fa = detect_orb(a), fb = detect_orb(b);
  MatchingOptions windowed;
  windowed.search_radius_px = kWindowPx;
  const MatchResult brute = match_features(fa, fb);
  const MatchResult near = match_features(fa, fb, windowed);
  auto correct = [](const MatchResult& r) {
    int n = 0;
    for (std::size_t i = 0; i < r.x_a.size(); ++i)
      n += (r.x_b[i] - r.x_a[i] - Point2(6, 3)).norm() < kShiftTolPx;
    return n;
  };
  for (std::size_t i = 0; i < near.x_a.size(); ++i)
    EXPECT_LE((near.x_b[i] - near.x_a[i]).norm(), kWindowPx + 1e-4);
  EXPECT_GE(correct(near), kMinWindowedShareOfBruteForce * correct(brute));
  const double brute_precision = static_cast<double>(correct(brute)) / brute.x_a.size();
  EXPECT_GT(static_cast<double>(correct(near)) / near.x_a.size(),
            brute_precision - kMaxPrecisionLoss);
  windowed.cross_check = true;
  const MatchResult near_checked = match_features(fa, fb, windowed);
  EXPECT_LT(near_checked.x_a.size(), near.x_a.size());
  expect_cross_check_by_definition(fa, fb, near, near_checked, kWindowPx);
  windowed.search_radius_px = -1.0;
  EXPECT_THROW(match_features(fa, fb, windowed), InvalidInput);
}

// The windowed search is exact: it keeps the matches of a plain loop over every pair of
// features, with candidates within the radius and rivals for the ratio test within two radii;
// with a window wider than the image, those are the brute-force search's matches.
std::set<std::pair<int, int>> windowed_by_definition(const OrbFeatures& a, const OrbFeatures& b,
                                                     const MatchingOptions& o) {
  const float r2 = static_cast<float>(o.search_radius_px * o.search_radius_px);
  const float reach2 = 4.0f * r2;
  std::set<std::pair<int, int>> kept;
  for (int i = 0; i < a.descriptors.rows; ++i) {
    int best = -1, best_d = 1 << 30, second_d = 1 << 30;
    for (int j = 0; j < b.descriptors.rows; ++j) {
      const float dx = b.keypoints[j].pt.x - a.keypoints[i].pt.x;
      const float dy = b.keypoints[j].pt.y - a.keypoints[i].pt.y;
      const float d2 = dx * dx + dy * dy;
      if (d2 > reach2) continue;
      const int d =
          static_cast<int>(cv::norm(a.descriptors.row(i), b.descriptors.row(j), cv::NORM_HAMMING));
      if (d2 <= r2 && d < best_d) {
        second_d = std::min(second_d, best_d);
        best_d = d;
        best = j;
      } else {
        second_d = std::min(second_d, d);  // the second in the window, or a rival
      }
    }
    if (best >= 0 && (second_d == 1 << 30 || best_d < o.ratio * second_d)) kept.insert({i, best});
  }
  return kept;
}

TEST(MatchFeatures, WindowedSearchKeepsExactlyTheMatchesOfItsDefinition) {
  const cv::Mat a = texture(640, 480, 5);
  const cv::Mat M = (cv::Mat_<double>(2, 3) << 1, 0, -3, 0, 1, 2);
  cv::Mat b;
  cv::warpAffine(a, b, M, a.size());
  const OrbFeatures fa = detect_orb(a), fb = detect_orb(b);
  auto pairs = [](const MatchResult& m) {
    std::set<std::pair<int, int>> p;
    for (std::size_t k = 0; k < m.index_a.size(); ++k) p.insert({m.index_a[k], m.index_b[k]});
    return p;
  };
  for (double radius : {5.0, 16.0, 50.0, 1000.0}) {
    MatchingOptions o;
    o.search_radius_px = radius;
    const std::set<std::pair<int, int>> expected = windowed_by_definition(fa, fb, o);
    EXPECT_GT(expected.size(), 300u) << "radius " << radius;
    EXPECT_EQ(pairs(match_features(fa, fb, o)), expected) << "radius " << radius;
  }
  MatchingOptions wide, brute;
  wide.search_radius_px = 1000.0;
  EXPECT_EQ(pairs(match_features(fa, fb, wide)), pairs(match_features(fa, fb, brute)));
}

// The search's builds (plain, population count, AVX-512) differ only in speed: each returns the
// same best, best distance and second distance for every query, on ORB's 32-byte rows and on
// rows of another length, with rivals for the ratio test and without (a cross check's ratio 0).
TEST(MatchFeatures, EveryBuildOfTheWindowedSearchGivesTheSameNeighbours) {
  const cv::Mat a = texture(640, 480, 17);
  const cv::Mat M = (cv::Mat_<double>(2, 3) << 1, 0.02, 4, -0.02, 1, -5);
  cv::Mat b;
  cv::warpAffine(a, b, M, a.size());
  OrbFeatures fa = detect_orb(a), fb = detect_orb(b);
  OrbFeatures short_a = fa, short_b = fb;  // 20-byte rows: the looped distance
  short_a.descriptors = fa.descriptors.colRange(0, 20).clone();
  short_b.descriptors = fb.descriptors.colRange(0, 20).clone();
  using internal::SearchBuild;
  int builds = 0;
  for (SearchBuild build : {SearchBuild::kPopcnt, SearchBuild::kAvx512}) {
    if (!internal::search_build_available(build)) continue;
    ++builds;
    for (const auto& [qa, qb] : {std::pair(&fa, &fb), std::pair(&short_a, &short_b)})
      for (double radius : {5.0, 16.0, 50.0, 1000.0})
        for (double ratio : {0.0, 0.8, 1.0}) {
          const auto plain =
              internal::windowed_nearest(*qa, *qb, radius, ratio, SearchBuild::kPortable);
          const auto fast = internal::windowed_nearest(*qa, *qb, radius, ratio, build);
          ASSERT_EQ(plain.size(), fast.size());
          int differing = 0, found = 0;
          for (std::size_t i = 0; i < plain.size(); ++i) {
            found += plain[i].best >= 0;
            differing += plain[i].best != fast[i].best ||
                         plain[i].best_distance != fast[i].best_distance ||
                         plain[i].second_distance != fast[i].second_distance;
          }
          EXPECT_GT(found, 300) << "radius " << radius;
          EXPECT_EQ(differing, 0) << "build " << static_cast<int>(build) << ", "
                                  << qa->descriptors.cols << "-byte rows, radius " << radius
                                  << ", ratio " << ratio;
        }
  }
  if (builds == 0) GTEST_SKIP() << "this CPU has only the plain build";
}

// The reverse results of one windowed search are those of a second search the other way: for
// every train keypoint the same nearest query and distance, ties included. The query set holds
// each keypoint twice (a copy 0.5 px off, same descriptor), so that equally near queries abound.
TEST(MatchFeatures, OneWindowedSearchGivesTheCrossChecksReverseNeighbours) {
  const cv::Mat a = texture(640, 480, 23);
  const cv::Mat M = (cv::Mat_<double>(2, 3) << 1, -0.01, 3, 0.01, 1, 4);
  cv::Mat b;
  cv::warpAffine(a, b, M, a.size());
  const OrbFeatures fb = detect_orb(b);
  OrbFeatures fa = detect_orb(a);
  const std::size_t n = fa.keypoints.size();
  for (std::size_t i = 0; i < n; ++i) {
    cv::KeyPoint twin = fa.keypoints[i];
    twin.pt += cv::Point2f(0.5f, 0.0f);
    fa.keypoints.push_back(twin);
  }
  cv::vconcat(fa.descriptors, fa.descriptors.clone(), fa.descriptors);
  using internal::SearchBuild;
  for (SearchBuild build : {SearchBuild::kPortable, SearchBuild::kPopcnt, SearchBuild::kAvx512}) {
    if (!internal::search_build_available(build)) continue;
    for (double radius : {5.0, 16.0, 64.0})
      for (double ratio : {0.0, 0.8}) {
        std::vector<internal::Nearest> reverse;
        const auto forward = internal::windowed_nearest(fa, fb, radius, ratio, build, &reverse);
        const auto alone = internal::windowed_nearest(fa, fb, radius, ratio, build);
        const auto backward = internal::windowed_nearest(fb, fa, radius, 0.0, build);
        ASSERT_EQ(reverse.size(), fb.keypoints.size());
        ASSERT_EQ(backward.size(), fb.keypoints.size());
        int found = 0, differing = 0, forward_differing = 0;
        for (std::size_t j = 0; j < reverse.size(); ++j) {
          found += backward[j].best >= 0;
          differing += reverse[j].best != backward[j].best ||
                       reverse[j].best_distance != backward[j].best_distance;
        }
        for (std::size_t i = 0; i < forward.size(); ++i)
          forward_differing += forward[i].best != alone[i].best ||
                               forward[i].best_distance != alone[i].best_distance ||
                               forward[i].second_distance != alone[i].second_distance;
        EXPECT_GT(found, 300) << "radius " << radius;
        EXPECT_EQ(differing, 0) << "build " << static_cast<int>(build) << ", radius " << radius
                                << ", ratio " << ratio;
        EXPECT_EQ(forward_differing, 0) << "build " << static_cast<int>(build);
      }
  }
}

TEST(MatchOrb, BlankImagesGiveNoMatchesAndBadInputThrows) {
  const cv::Mat blank(240, 320, CV_8UC1, cv::Scalar(128));
  const MatchResult r = match_orb(blank, blank);
  EXPECT_EQ(r.num_keypoints_a, 0);
  // Smaller than ORB's patch: no features, not an OpenCV assertion.
  for (int side : {1, 4, 62}) {
    cv::Mat tiny(side, side, CV_8UC1);
    cv::randu(tiny, 0, 255);
    EXPECT_TRUE(detect_orb(tiny).keypoints.empty()) << side;
  }
  EXPECT_TRUE(r.x_a.empty());
  EXPECT_THROW(match_orb(cv::Mat(), blank), InvalidInput);
  EXPECT_THROW(match_orb(cv::Mat(10, 10, CV_32F), blank), InvalidInput);
  MatchingOptions bad;
  bad.ratio = 0;
  EXPECT_THROW(match_orb(blank, blank, bad), InvalidInput);
}

// Glints: white squares with sharp corners on the texture, whose grey levels stay below 255.
constexpr int kGlintLevel = 255;
// OpenCV applies the detection mask at each pyramid level, resized to it, so a keypoint of level o
// is kept off the glints to within one pixel of its level: f^o full-size pixels.
double level_pixel(const cv::KeyPoint& k, float scale_factor) {
  return std::pow(static_cast<double>(scale_factor), std::max(k.octave, 0));
}

TEST(DetectOrb, DetectsNoKeypointNearAGlint) {
  cv::Mat img = texture(640, 480, 11);
  std::vector<cv::Rect> glints;
  cv::RNG rng(5);
  for (int k = 0; k < 12; ++k) {
    const cv::Rect r(rng.uniform(40, 580), rng.uniform(40, 420), rng.uniform(4, 20),
                     rng.uniform(4, 20));
    cv::rectangle(img, r, cv::Scalar(255), cv::FILLED);
    glints.push_back(r);
  }
  const int white = cv::countNonZero(img == 255);
  // The distance in x and in y from a keypoint to the nearest glint pixel, the larger of the two.
  const auto distance = [&](const cv::KeyPoint& k) {
    double best = std::numeric_limits<double>::infinity();
    for (const cv::Rect& r : glints) {
      const double dx = std::max({r.x - k.pt.x, k.pt.x - (r.x + r.width - 1), 0.0f});
      const double dy = std::max({r.y - k.pt.y, k.pt.y - (r.y + r.height - 1), 0.0f});
      best = std::min(best, std::max(dx, dy));
    }
    return best;
  };
  MatchingOptions on;
  on.specular_level = kGlintLevel;
  const OrbFeatures plain = detect_orb(img), skipped = detect_orb(img, on);
  EXPECT_EQ(plain.specular_pixels, 0);
  EXPECT_EQ(skipped.specular_pixels, white);
  // Without the test the squares' corners draw keypoints; with it none lies near a glint.
  int near_plain = 0;
  for (const cv::KeyPoint& k : plain.keypoints) near_plain += distance(k) <= on.specular_margin_px;
  EXPECT_GE(near_plain, 12);
  for (const cv::KeyPoint& k : skipped.keypoints)
    EXPECT_GT(distance(k), on.specular_margin_px - level_pixel(k, on.scale_factor))
        << k.pt << " octave " << k.octave;
  // ORB's budget goes to the rest of the image.
  EXPECT_EQ(skipped.keypoints.size(), plain.keypoints.size());
  EXPECT_EQ(skipped.descriptors.rows, static_cast<int>(skipped.keypoints.size()));
  // A user's mask still holds: nothing in its zero half.
  cv::Mat mask(img.size(), CV_8UC1, cv::Scalar(0));
  mask(cv::Rect(0, 0, 320, 480)).setTo(255);
  const cv::Mat given = mask.clone();
  for (const cv::KeyPoint& k : detect_orb(img, on, mask).keypoints)
    EXPECT_LT(k.pt.x, 320 + level_pixel(k, on.scale_factor));
  EXPECT_EQ(cv::countNonZero(mask != given), 0);  // and the caller's mask is not written
}

TEST(DetectOrb, GlintOptionsAreValidated) {
  MatchingOptions bad;
  bad.specular_level = 256;
  std::string why;
  EXPECT_FALSE(bad.validate(&why));
  EXPECT_NE(why.find("specular_level"), std::string::npos) << why;
  bad.specular_level = 250;
  bad.specular_margin_px = -1.0;
  EXPECT_FALSE(bad.validate(&why));
  EXPECT_NE(why.find("specular_margin_px"), std::string::npos) << why;
  EXPECT_THROW(detect_orb(texture(128, 128, 1), bad), InvalidInput);
}

}  // namespace
}  // namespace mvfilter
