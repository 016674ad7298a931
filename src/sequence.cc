#include "mvfilter/sequence.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include "internal/checks.h"
#include "internal/reference_age.h"
#include "internal/statistics.h"

namespace mvfilter {
namespace {

double ms_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

// The reference ages to try, in order and without repeats: the one chosen for its baseline (0 =
// none), 1, the previous frame's reference age plus one, then powers of two, all within [1,
// min(max_age, available)].
std::vector<int> candidate_ages(int preferred, int last_age, int max_age, int available) {
  const int bound = std::min(max_age, available);
  std::vector<int> ages;
  const auto add = [&](int age) {
    if (age >= 1 && age <= bound && std::find(ages.begin(), ages.end(), age) == ages.end())
      ages.push_back(age);
  };
  add(preferred);
  add(1);
  add(last_age + 1);
  for (int age = 2; age <= bound; age *= 2) add(age);
  return ages;
}

std::string size_text(const cv::Size& s) {
  return std::to_string(s.width) + "x" + std::to_string(s.height);
}

// An older reference's search window: the radius times its age, up to this factor.
constexpr int kMaxRadiusGrowth = 4;

// The median displacement |x_b - x_a| of a pair's matches, pixels (0 without matches).
double median_motion_px(const MatchResult& m) {
  std::vector<double> d(m.x_a.size());
  for (std::size_t i = 0; i < d.size(); ++i) d[i] = (m.x_b[i] - m.x_a[i]).norm();
  return internal::median_in_place(&d, 0.0);
}

}  // namespace

Options video_select_options() {
  Options o;
  o.motion_vector.noise_k = 4.5;
  o.depth_outlier_sigmas = 4.5;
  o.degeneracy.seed_fit_points = 300;
  o.final_epsilon_px = 2.0;
  o.scaled_noise_share = 0.25;
  o.motion_vector.rotation_uncertainty = true;
  return o;
}

bool SequenceOptions::validate(std::string* why) const {
  if (!matching.validate(why)) return false;
  if (!select.validate(why)) return false;
  if (max_reference_age < 1) {
    if (why) *why = "sequence.max_reference_age must be >= 1";
    return false;
  }
  if (min_windowed_matches < 0) {
    if (why) *why = "sequence.min_windowed_matches must be >= 0";
    return false;
  }
  if (!(reference_parallax_px >= 0.0) || !std::isfinite(reference_parallax_px)) {
    if (why) *why = "sequence.reference_parallax_px must be a finite number >= 0 (0 = off)";
    return false;
  }
  if (calibration_confirmations < 1 || calibration_recheck_interval < 0) {
    if (why)
      *why =
          "sequence.calibration_confirmations must be >= 1 and "
          "sequence.calibration_recheck_interval >= 0";
    return false;
  }
  return true;
}

bool ran_motion_vector_test(const Selection& s) {
  return s.status == Status::kOk && s.calibration != Calibration::kUncalibrated &&
         2 * s.counts.undetermined <= s.counts.final_epipolar;
}

double SequenceStats::flicker() const {
  if (tracked == 0) return std::numeric_limits<double>::quiet_NaN();
  return static_cast<double>(flipped) / static_cast<double>(tracked);
}

Sequence::Sequence(const Eigen::Matrix3d& K, const SequenceOptions& options, const cv::Mat& mask)
    : K_(K), options_(options), mask_(mask) {
  internal::check_intrinsics(K);
  std::string why;
  internal::check_options(options.validate(&why), why);
  if (!mask.empty() && mask.type() != CV_8UC1)
    throw InvalidInput("Sequence: the mask must be 8-bit single-channel");
}

FrameResult Sequence::add(const cv::Mat& frame) {
  if (frame.empty()) throw InvalidInput("Sequence::add: the frame is empty");
  if (!mask_.empty() && mask_.size() != frame.size())
    throw InvalidInput("Sequence::add: the frame is " + size_text(frame.size()) +
                       " but the mask is " + size_text(mask_.size()));
  check_frame_size(frame.size());
  const auto start = std::chrono::steady_clock::now();
  OrbFeatures features = detect_orb(frame, options_.matching, mask_);
  const double detect_ms = ms_since(start);
  FrameResult result = add(std::move(features));
  result.detect_ms = detect_ms;
  return result;
}

MatchResult Sequence::match_reference(const Frame& reference, int age,
                                      const OrbFeatures& current) const {
  MatchingOptions matching = options_.matching;
  matching.search_radius_px *= std::min(age, kMaxRadiusGrowth);
  MatchResult m = match_features(reference.features, current, matching);
  if (matching.search_radius_px > 0.0 &&
      static_cast<int>(m.x_a.size()) < options_.min_windowed_matches) {
    MatchingOptions everywhere = options_.matching;
    everywhere.search_radius_px = 0.0;
    MatchResult all = match_features(reference.features, current, everywhere);
    if (all.x_a.size() > m.x_a.size()) m = std::move(all);
  }
  return m;
}

Sequence::Candidate Sequence::try_reference(const Frame& reference, int age,
                                            const OrbFeatures& current, const Options& options,
                                            MatchResult* matched, FrameResult* result) const {
  Candidate c;
  auto start = std::chrono::steady_clock::now();
  c.matches = matched ? std::move(*matched) : match_reference(reference, age, current);
  result->match_ms += ms_since(start);
  start = std::chrono::steady_clock::now();
  MatchPriors priors = c.matches.priors();
  if (options_.warm_start && age == last_reference_age_) priors.pose = last_pose_;
  c.selection = select(c.matches.x_a, c.matches.x_b, K_, options, priors);
  result->select_ms += ms_since(start);
  ++result->references_tried;
  return c;
}

void Sequence::check_frame_size(const cv::Size& size) const {
  if (frame_size_.empty() || size.empty() || size == frame_size_) return;
  throw InvalidInput("Sequence::add: the frame is " + size_text(size) + " but the first frame is " +
                     size_text(frame_size_) + " (one Sequence per frame size: K belongs to one)");
}

FrameResult Sequence::add(OrbFeatures features) {
  check_frame_size(features.image_size);
  if (frame_size_.empty()) frame_size_ = features.image_size;
  FrameResult result;
  result.frame = next_index_++;
  result.num_keypoints = static_cast<int>(features.keypoints.size());
  result.specular_pixels = features.specular_pixels;
  ++stats_.frames;

  Frame current;
  current.index = result.frame;
  current.kept.assign(features.keypoints.size(), -1);

  if (!window_.empty()) {
    const int available = static_cast<int>(window_.size());
    // The calibration check, unless K has fit long enough and a recheck is not due.
    Options options = options_.select;
    const bool confirmed = options_.calibration_recheck_interval > 0 &&
                           calibration_streak_ >= options_.calibration_confirmations;
    const bool check =
        options.check_calibration &&
        (!confirmed || pairs_since_check_ + 1 >= options_.calibration_recheck_interval);
    options.check_calibration = check;
    // The focal length, too, belongs to the camera: it is estimated on the checked pairs only.
    if (!check) options.focal.mode = FocalMode::kGiven;
    // The reference for a baseline (internal/reference_age.h); the pairs matched to find it are
    // kept for the candidates below.
    std::vector<std::pair<int, MatchResult>> probed;
    int preferred = 0;
    const int bound = std::min(options_.max_reference_age, available);
    if (options_.reference_parallax_px > 0.0) {
      const auto probe = [&](int age) {
        const auto start = std::chrono::steady_clock::now();
        MatchResult m =
            match_reference(window_[static_cast<std::size_t>(available - age)], age, features);
        result.match_ms += ms_since(start);
        internal::ReferenceProbe p;
        p.usable =
            !m.x_a.empty() && static_cast<int>(m.x_a.size()) >= options_.min_windowed_matches;
        p.median_motion_px = median_motion_px(m);
        probed.emplace_back(age, std::move(m));
        return p;
      };
      preferred =
          internal::choose_reference_age(parallax_age_, bound, options_.reference_parallax_px,
                                         options_.select.degeneracy.no_motion_px, probe);
      parallax_age_ = preferred;
    }
    Candidate chosen;
    int chosen_age = 0;
    for (int age :
         candidate_ages(preferred, last_reference_age_, options_.max_reference_age, available)) {
      MatchResult* matched = nullptr;
      for (auto& p : probed)
        if (p.first == age) matched = &p.second;
      Candidate c = try_reference(window_[static_cast<std::size_t>(available - age)], age, features,
                                  options, matched, &result);
      // A K that does not fit is no matter of parallax: an older frame does not help.
      const bool wrong_k = c.selection.calibration == Calibration::kUncalibrated;
      const bool tested = ran_motion_vector_test(c.selection);
      if (chosen_age == 0 || tested) {  // the previous frame's pair, unless an older one tests
        chosen = std::move(c);
        chosen_age = age;
      }
      if (tested || wrong_k) break;
    }
    const Frame& reference = window_[static_cast<std::size_t>(available - chosen_age)];
    last_reference_age_ = chosen_age;
    const Selection& cs = chosen.selection;
    if (cs.status == Status::kOk && cs.calibration != Calibration::kUncalibrated)
      last_pose_ = Pose{cs.R, cs.t};
    else
      last_pose_.reset();
    result.reference = reference.index;
    result.matches = std::move(chosen.matches);
    result.selection = std::move(chosen.selection);
    result.motion_vector_tested = ran_motion_vector_test(result.selection);
    if (check) {
      pairs_since_check_ = 0;
      const Selection& cs = result.selection;
      if (cs.calibration != Calibration::kGiven)  // K as given does not fit this pair
        calibration_streak_ = 0;
      else if (cs.status == Status::kOk)
        ++calibration_streak_;  // statuses without a geometry say nothing about K
    } else {
      ++pairs_since_check_;
    }

    // Verdicts per keypoint, and the flips against the reference's own pair.
    const MatchResult& m = result.matches;
    for (std::size_t i = 0; i < m.index_a.size(); ++i) {
      const std::int8_t kept = result.selection.inlier_mask[i] ? 1 : 0;
      const std::int8_t before = reference.kept[static_cast<std::size_t>(m.index_a[i])];
      if (before >= 0) {
        ++result.tracked;
        result.flipped += before != kept;
      }
      current.kept[static_cast<std::size_t>(m.index_b[i])] = kept;
    }
    ++stats_.pairs;
    stats_.motion_vector_pairs += result.motion_vector_tested;
    stats_.tracked += result.tracked;
    stats_.flipped += result.flipped;
  } else {
    result.selection.status = Status::kTooFewMatches;
  }

  current.features = std::move(features);
  window_.push_back(std::move(current));
  while (static_cast<int>(window_.size()) > options_.max_reference_age) window_.pop_front();
  return result;
}

}  // namespace mvfilter
