// Stage 1 and select() on a video: frames fed one at a time, each detected once.
//
//   features_k = ORB(frame_k)                                  (detected once, kept for a window)
//   r          = the youngest frame within max_reference_age whose matches with frame k move by
//                reference_parallax_px (a baseline), and whose pair can run the motion-vector
//                test (Eq. 3); else frame k - 1, then older ones
//   matches    = features_r -> features_k within a search window (MatchingOptions)
//   selection  = select(matches, K, match priors, and the last pair's pose as a warm start)
//
// A pair can run the motion-vector test when it has an epipole: select() finds a geometry with
// the given K (Status::kOk, Calibration::kGiven) and at most half of the epipolar inliers have
// motion vectors too short to test. Two frames a fraction of a second apart often have no such
// parallax (the camera turned, or barely moved): select() then returns kPureRotation and judges
// the matches by homography transfer alone. An older frame usually has the baseline that the
// previous one lacks, so the sequence compares with older frames, within a bounded window, and
// reports which frame it used.
//
// Stability: a keypoint of the reference frame that had a verdict in the reference's own pair and
// is matched again in the current pair is tracked over three frames; its verdict flips when it is
// kept in one pair and dropped in the other. Flicker is the share of tracked keypoints whose
// verdict flips.
#ifndef MVFILTER_SEQUENCE_H_
#define MVFILTER_SEQUENCE_H_

#include <Eigen/Core>
#include <cstdint>
#include <deque>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "mvfilter/matching.h"
#include "mvfilter/select.h"

namespace mvfilter {

// select()'s options for a video pair: the default mode's, with
//   - the noise-calibrated motion-vector test at MotionVectorOptions::noise_k = 4.5 sigmas
//     instead of 3: a video reference is chosen for a baseline, so most motion vectors are long
//     enough to test, and at 3 sigmas the test rejects 1.3 % of the rigid matches of rendered
//     sequences, five times the 0.27 % of Gaussian noise;
//   - the depth test at Options::depth_outlier_sigmas = 4.5: over that baseline a wrong match
//     that slid along its epipolar line has a depth of its own.
//   - the near-planar pose candidates told apart on a fit of 300 matches in one round
//     (DegeneracyOptions::seed_fit_points): a subset decides the choice as well, and select()
//     takes a fifth less time on endo.mp4;
//   - a match's noise growing more slowly with its keypoints' pyramid level
//     (Options::scaled_noise_share = 0.25), with the final gate from 2 px instead of 1.5
//     (Options::final_epsilon_px): the coarse levels' gates narrow and the fine levels' widen;
//   - the refined rotation's uncertainty in the motion-vector test
//     (MotionVectorOptions::rotation_uncertainty): a camera that pans or follows an object
//     leaves the rotation less determined than the keypoint noise, and the test without it
//     rejects the background for the rotation's error.
// docs/video.md ("The motion-vector bound", "The depth test", "Noise by pyramid level", "The
// rotation's uncertainty") has the measurements.
Options video_select_options();

struct SequenceOptions {
  // ORB and the matcher. Features move little between video frames, so the match search is a
  // window around each feature's position in the reference frame, in detection pixels (in the
  // 25 fps endo.mp4 at 640x360, of the kept matches between consecutive frames found in a 40 px
  // window, 99 % move less than 12.1 px and 99.9 % less than 17.7 px). A reference `age` frames
  // back is searched within search_radius_px * min(age, 4). MatchingOptions::specular_level
  // (off here too) keeps keypoints off glints; docs/video.md, Glints, has what it costs and gives.
  MatchingOptions matching = [] {
    MatchingOptions m;
    m.search_radius_px = 16.0;
    return m;
  }();
  Options select = video_select_options();  // select()'s options for every pair
  // The oldest frame a frame may be compared with, in frames back (>= 1; 1 = the previous frame
  // only). Candidates in order: 1, the age of the previous frame's reference plus one, then 2, 4,
  // 8, ... up to this bound; the first pair that runs the motion-vector test is taken, and when
  // none does, the pair with the previous frame.
  int max_reference_age = 8;
  // The baseline a reference should give, pixels (src/internal/reference_age.h): the reference
  // is the youngest frame, at ages 1, 2, 4, ... within max_reference_age, whose matches with
  // this frame move by a median of at least this much, found from the previous frame's age by at
  // most one octave a frame. Between neighbouring frames the camera moves a pixel or a few, too
  // little to tell its motion from the tissue's or an instrument's. A still camera keeps the
  // previous frame. 0 = no such choice: the previous frame first.
  double reference_parallax_px = 16.0;
  // A windowed match that leaves fewer matches than this is matched again over all of the
  // reference's features (a fast camera motion moves features beyond the window).
  int min_windowed_matches = 50;
  // K belongs to the camera, not to a pair: once the calibration check (Options::
  // check_calibration) has found that K fits on this many consecutive pairs, it runs on every
  // calibration_recheck_interval-th pair only, and on every pair again after a pair it fails.
  // 0 = check every pair. The focal length (Options::focal) is estimated on the checked pairs
  // only; a pair that takes an estimate (Calibration::kEstimated) is one on which K fails.
  int calibration_confirmations = 3;
  int calibration_recheck_interval = 25;
  // Warm start (MatchPriors::pose): a pair of the same age as the previous frame's chosen pair
  // starts RANSAC from that pair's pose, under constant velocity the nearest guess; it is kept
  // only while no sampled model explains the matches better.
  bool warm_start = true;

  bool validate(std::string* why) const;
};

// One frame's result.
struct FrameResult {
  int frame = 0;             // index of this frame, counting every frame fed from 0
  int reference = -1;        // index of the frame it was compared with; -1: none (first frame)
  int references_tried = 0;  // pairs matched and selected to choose the reference
  int num_keypoints = 0;     // ORB keypoints of this frame
  // Saturated pixels of this frame (MatchingOptions::specular_level; 0 when that is off), near
  // which no keypoint was detected.
  int specular_pixels = 0;
  MatchResult matches;  // A = the reference frame, B = this frame
  Selection selection;  // select() on `matches`; kTooFewMatches without a reference
  // Whether `selection` ran the motion-vector test (see the header comment).
  bool motion_vector_tested = false;
  // Stability against the reference's own pair (see the header comment).
  int tracked = 0;       // matches whose reference keypoint has a verdict from the reference's pair
  int flipped = 0;       // of those, the ones kept in one pair and dropped in the other
  double detect_ms = 0;  // ORB on this frame (0 when the features were given)
  double match_ms = 0;   // every match_features() call of this frame
  double select_ms = 0;  // every select() call of this frame
};

// Whether a selection ran the motion-vector test: kOk with the given K, and at most half of the
// final epipolar inliers undetermined (motion vectors too short to test).
bool ran_motion_vector_test(const Selection& selection);

// Totals over the frames fed so far.
struct SequenceStats {
  int frames = 0;               // frames fed
  int pairs = 0;                // frames with a reference
  int motion_vector_pairs = 0;  // of those, the ones whose selection ran the motion-vector test
  std::int64_t tracked = 0;     // sums of FrameResult::tracked and ::flipped
  std::int64_t flipped = 0;
  // flipped / tracked; NaN when nothing was tracked.
  double flicker() const;
};

// A video in, one FrameResult per frame out. Not thread-safe; one Sequence per video.
class Sequence {
 public:
  // K: the intrinsics in the pixels features are detected in (scale K with the frames). mask
  // (optional, 8-bit, the frame size): detect only where it is non-zero. Throws InvalidInput on
  // a K that is not an intrinsic matrix or invalid options.
  explicit Sequence(const Eigen::Matrix3d& K, const SequenceOptions& options = {},
                    const cv::Mat& mask = cv::Mat());

  // Detects ORB on the frame (grey or BGR, 8-bit, the size of the mask), chooses a reference,
  // matches and selects. Throws InvalidInput, and keeps the sequence as it was, on an empty
  // frame, one the mask does not fit, or one of another size than the first frame's (K belongs
  // to one frame size).
  FrameResult add(const cv::Mat& frame);
  // The same with the frame's features detected by the caller (e.g. detect_orb() on another
  // thread), with the options' matching. Features whose image_size is set must come from frames
  // of the first such frame's size (InvalidInput otherwise).
  FrameResult add(OrbFeatures features);

  const SequenceStats& stats() const { return stats_; }
  const Eigen::Matrix3d& K() const { return K_; }
  const SequenceOptions& options() const { return options_; }

 private:
  struct Frame {
    int index = 0;
    OrbFeatures features;
    // Per keypoint: 1 kept, 0 dropped in this frame's own pair, -1 not matched there.
    std::vector<std::int8_t> kept;
  };
  struct Candidate {
    MatchResult matches;
    Selection selection;
  };
  // Throws InvalidInput when `size` (if known) differs from the first frame's.
  void check_frame_size(const cv::Size& size) const;
  // The matches of `current` with the reference `age` frames back: within the search window
  // grown with the age, over all of the reference's features when that leaves too few.
  MatchResult match_reference(const Frame& reference, int age, const OrbFeatures& current) const;
  // Matches (unless `matched` holds them already) and selects one candidate pair.
  Candidate try_reference(const Frame& reference, int age, const OrbFeatures& current,
                          const Options& options, MatchResult* matched, FrameResult* result) const;

  Eigen::Matrix3d K_;
  SequenceOptions options_;
  cv::Mat mask_;
  cv::Size frame_size_;       // the first frame's, once known
  std::deque<Frame> window_;  // the newest max_reference_age frames, oldest first
  int next_index_ = 0;
  int last_reference_age_ = 1;
  int parallax_age_ = 1;           // the age the baseline search settled on (reference_age.h)
  std::optional<Pose> last_pose_;  // the previous frame's chosen pair's, when it had a geometry
  int calibration_streak_ = 0;     // consecutive checked pairs on which K fit
  int pairs_since_check_ = 0;
  SequenceStats stats_;
};

}  // namespace mvfilter

#endif  // MVFILTER_SEQUENCE_H_
