// The sequence front end on synthetic video with known truth.
#include "mvfilter/sequence.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <random>
#include <vector>

#include "mvfilter/epipolar.h"
#include "mvfilter/essential.h"
#include "synthetic.h"
#include "video.h"

namespace mvfilter {
namespace {

using synthetic::relative_pose;
using synthetic::SyntheticVideo;

// A camera whose centre moved by (tx, ty, 0) and which turned by `pitch_deg` about its x axis.
// (Sideways motion with a turn about the y axis would be nearly the bas-relief ambiguity: both
// move the image sideways, and two views cannot tell them apart well.)
Pose camera(double tx, double ty, double pitch_deg) {
  Pose p;
  p.R = Eigen::AngleAxisd(pitch_deg * M_PI / 180.0, Eigen::Vector3d::UnitX()).toRotationMatrix();
  p.t = p.R * Eigen::Vector3d(-tx, -ty, 0.0);  // the camera centre moves by (tx, ty, 0)
  return p;
}

// A pose estimate's rotation within this many degrees of the truth, its translation direction
// within this many.
constexpr double kMaxRotationErrorDeg = 0.2;
constexpr double kMaxDirectionErrorDeg = 5.0;

TEST(Sequence, ComparesWithAnOlderFrameWhenThePreviousOneHasNoParallax) {
  const SyntheticVideo video;
  // Frame 1 moves sideways; frame 2 only turns, so its pair with frame 1 is a pure rotation.
  const std::vector<Pose> poses = {camera(0, 0, 0), camera(0.08, 0, 0), camera(0.08, 0, 0.4)};
  std::vector<cv::Mat> frames;
  for (const Pose& p : poses) frames.push_back(video.render(p));

  // The previous frame first (no reference chosen for a baseline): the window's fallback.
  SequenceOptions window_options;
  window_options.reference_parallax_px = 0.0;
  Sequence with_window(video.K(), window_options);
  SequenceOptions previous_only_options = window_options;
  previous_only_options.max_reference_age = 1;
  Sequence previous_only(video.K(), previous_only_options);
  std::vector<FrameResult> window_results, previous_results;
  for (const cv::Mat& f : frames) {
    window_results.push_back(with_window.add(f));
    previous_results.push_back(previous_only.add(f));
  }

  EXPECT_EQ(window_results[0].reference, -1);
  EXPECT_EQ(window_results[1].reference, 0);
  EXPECT_TRUE(window_results[1].motion_vector_tested);

  // The previous frame alone: a pure rotation, judged by homography transfer.
  EXPECT_EQ(previous_results[2].reference, 1);
  EXPECT_EQ(previous_results[2].selection.status, Status::kPureRotation);
  EXPECT_FALSE(previous_results[2].motion_vector_tested);

  // With the window: frame 0, which has the baseline, and the true pose from frame 0 to 2.
  const FrameResult& r = window_results[2];
  EXPECT_EQ(r.reference, 0);
  EXPECT_EQ(r.references_tried, 2);
  ASSERT_EQ(r.selection.status, Status::kOk);
  EXPECT_TRUE(r.motion_vector_tested);
  const Pose truth = relative_pose(poses[0], poses[2]);
  EXPECT_LT(synthetic::rotation_error_deg(r.selection.R, truth.R), kMaxRotationErrorDeg);
  EXPECT_LT(synthetic::direction_error_deg(r.selection.t, truth.t), kMaxDirectionErrorDeg);

  EXPECT_EQ(with_window.stats().frames, 3);
  EXPECT_EQ(with_window.stats().pairs, 2);
  EXPECT_EQ(with_window.stats().motion_vector_pairs, 2);
  EXPECT_EQ(previous_only.stats().motion_vector_pairs, 1);
}

// On a rigid scene under smooth motion nearly every tracked keypoint keeps its verdict (2.9 % flip
// here: ORB mismatches on the random texture, which a pair rejects and the next may not see).
constexpr double kMaxRigidFlicker = 0.05;

TEST(Sequence, RigidVideoKeepsItsVerdicts) {
  const SyntheticVideo video;
  SequenceOptions previous_frame;  // every pair with the previous frame: tracks over 3 frames
  previous_frame.reference_parallax_px = 0.0;
  Sequence sequence(video.K(), previous_frame);
  for (int k = 0; k < 5; ++k) {
    const FrameResult r = sequence.add(video.render(camera(0.06 * k, 0.01 * k, 0.2 * k)));
    EXPECT_EQ(r.reference, k - 1);
    if (k == 0) continue;
    EXPECT_TRUE(r.motion_vector_tested) << "frame " << k;
    EXPECT_GT(r.matches.x_a.size(), 500u) << "frame " << k;
    EXPECT_LE(r.flipped, r.tracked);
    EXPECT_LE(r.tracked, static_cast<int>(r.matches.x_a.size()));
    if (k >= 2) {
      EXPECT_GT(r.tracked, 300) << "frame " << k;
    }
  }
  EXPECT_LT(sequence.stats().flicker(), kMaxRigidFlicker);
}

// A camera that moves a few pixels a frame: the reference becomes an older frame, whose matches
// move by the parallax wanted, and that pair's translation direction is closer to the truth than
// the previous frame's. A still camera keeps the previous frame.
constexpr int kSlowFrames = 10;
TEST(Sequence, TheReferenceIsChosenForItsBaseline) {
  const SyntheticVideo video;
  std::vector<Pose> poses;
  for (int k = 0; k < kSlowFrames; ++k) poses.push_back(camera(0.06 * k, 0.01 * k, 0.1 * k));
  SequenceOptions previous_frame;
  previous_frame.reference_parallax_px = 0.0;
  Sequence chosen(video.K()), previous(video.K(), previous_frame);
  double error_chosen = 0, error_previous = 0;
  int older = 0;
  for (int k = 0; k < kSlowFrames; ++k) {
    const cv::Mat frame = video.render(poses[static_cast<std::size_t>(k)]);
    const FrameResult c = chosen.add(frame), p = previous.add(frame);
    if (k == 0) continue;
    EXPECT_EQ(p.reference, k - 1);
    ASSERT_GE(c.reference, std::max(0, k - chosen.options().max_reference_age));
    ASSERT_LT(c.reference, k);
    if (k < kSlowFrames / 2) continue;  // once the window holds older frames
    older += c.reference < k - 1;
    ASSERT_EQ(c.selection.status, Status::kOk) << "frame " << k;
    ASSERT_EQ(p.selection.status, Status::kOk) << "frame " << k;
    // The chosen pair's matches move by the parallax wanted (the window reaches that far).
    double moved = 0;
    std::vector<double> d;
    for (std::size_t i = 0; i < c.matches.x_a.size(); ++i)
      d.push_back((c.matches.x_b[i] - c.matches.x_a[i]).norm());
    std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
    moved = d[d.size() / 2];
    EXPECT_GE(moved, chosen.options().reference_parallax_px) << "frame " << k;
    error_chosen += synthetic::direction_error_deg(
        c.selection.t, relative_pose(poses[static_cast<std::size_t>(c.reference)],
                                     poses[static_cast<std::size_t>(k)])
                           .t);
    error_previous += synthetic::direction_error_deg(
        p.selection.t,
        relative_pose(poses[static_cast<std::size_t>(k - 1)], poses[static_cast<std::size_t>(k)])
            .t);
  }
  EXPECT_EQ(older, kSlowFrames - kSlowFrames / 2);
  EXPECT_LT(error_chosen, error_previous);

  Sequence still(video.K());
  const cv::Mat frame = video.render(camera(0, 0, 0));
  for (int k = 0; k < 4; ++k) {
    const FrameResult r = still.add(frame);
    EXPECT_EQ(r.reference, k - 1);
  }
}

// Features of a point cloud seen from three poses, one random descriptor per 3D point, so that
// every keypoint matches its own point and the verdicts follow the geometry alone.
OrbFeatures project(const std::vector<Eigen::Vector3d>& X, const Pose& pose, const cv::Mat& desc,
                    const Eigen::Matrix3d& K, const std::vector<Eigen::Vector2d>& offset) {
  OrbFeatures f;
  for (std::size_t i = 0; i < X.size(); ++i) {
    const Eigen::Vector2d x = (K * (pose.R * X[i] + pose.t)).hnormalized() + offset[i];
    f.keypoints.emplace_back(static_cast<float>(x.x()), static_cast<float>(x.y()), 31.0f);
  }
  f.descriptors = desc.clone();
  return f;
}

// A cloud of n points at depth 4-8 in front of the first camera, drawn from rng, and one random
// ORB-sized descriptor per point (cv::RNG seeded with descriptor_seed).
struct Cloud {
  std::vector<Eigen::Vector3d> X;
  cv::Mat descriptors;
};
Cloud random_cloud(int n, std::mt19937_64& rng, std::uint64_t descriptor_seed) {
  std::uniform_real_distribution<double> u(-1.0, 1.0), depth(4.0, 8.0);
  Cloud c;
  for (int i = 0; i < n; ++i) {
    const double z = depth(rng);
    c.X.emplace_back(0.6 * z * u(rng), 0.45 * z * u(rng), z);
  }
  c.descriptors.create(n, 32, CV_8U);
  cv::RNG(descriptor_seed).fill(c.descriptors, cv::RNG::UNIFORM, 0, 256);
  return c;
}

TEST(Sequence, FlickerCountsTheTrackedKeypointsWhoseVerdictFlips) {
  const Eigen::Matrix3d K = synthetic::default_K();
  std::mt19937_64 rng(7);
  constexpr int kPoints = 300, kMoved = 20;
  const Cloud cloud = random_cloud(kPoints, rng, 3);
  const std::vector<Eigen::Vector3d>& X = cloud.X;
  const cv::Mat& desc = cloud.descriptors;
  const std::vector<Eigen::Vector2d> none(kPoints, Eigen::Vector2d::Zero());
  std::vector<Eigen::Vector2d> moved = none;  // in frame 2, kMoved points jump 12 px
  for (int i = 0; i < kMoved; ++i) moved[static_cast<std::size_t>(i)] = Eigen::Vector2d(9, -8);

  SequenceOptions options;
  options.matching.search_radius_px = 0.0;  // every feature of the reference is a candidate
  Sequence sequence(K, options);
  const Pose p0 = camera(0, 0, 0), p1 = camera(0.3, 0.05, 1.0), p2 = camera(0.6, 0.1, 2.0);
  sequence.add(project(X, p0, desc, K, none));
  const FrameResult r1 = sequence.add(project(X, p1, desc, K, none));
  const FrameResult r2 = sequence.add(project(X, p2, desc, K, moved));

  ASSERT_EQ(r1.selection.status, Status::kOk);
  ASSERT_EQ(r2.selection.status, Status::kOk);
  EXPECT_EQ(r1.tracked, 0);  // frame 0 has no verdicts of its own
  ASSERT_EQ(static_cast<int>(r2.matches.x_a.size()), kPoints);
  EXPECT_EQ(r2.tracked, kPoints);
  // Kept in pair (0, 1), dropped in pair (1, 2): the moved points flip, the others do not.
  int moved_dropped = 0;
  for (std::size_t i = 0; i < r2.matches.index_b.size(); ++i)
    if (r2.matches.index_b[i] < kMoved) moved_dropped += !r2.selection.inlier_mask[i];
  EXPECT_EQ(moved_dropped, kMoved);
  EXPECT_EQ(r1.selection.counts.kept, kPoints);
  EXPECT_EQ(r2.selection.counts.kept, kPoints - kMoved);
  EXPECT_EQ(r2.flipped, kMoved);
  EXPECT_DOUBLE_EQ(sequence.stats().flicker(), static_cast<double>(kMoved) / kPoints);
}

// The motion-vector bound of a video pair (video_select_options(): 4.5 sigmas) against a pair's
// (3 sigmas), on keypoint noise with heavier tails than a Gaussian's: Laplace noise of 0.3 px
// standard deviation per coordinate, and a tenth of the points moved by 4 px in a random
// direction. The video bound drops at most a quarter as many rigid matches, and all the same every
// moved point that lies kVisibleOffsetPx (6.7 noise sigmas) or more off its true epipolar line (a
// move along the line is no epipolar offset).
constexpr double kLaplaceScalePx = 0.3 / M_SQRT2;  // standard deviation 0.3 px
constexpr double kMovedPx = 4.0;
constexpr double kVisibleOffsetPx = 2.0;  // Sampson distance to the true F
TEST(Sequence, TheVideoMotionVectorBoundDropsFewerRigidMatchesOnHeavyTailedNoise) {
  const Eigen::Matrix3d K = synthetic::default_K();
  std::mt19937_64 rng(11);
  constexpr int kPoints = 2000, kMoved = 200;
  const Cloud cloud = random_cloud(kPoints, rng, 5);
  std::exponential_distribution<double> magnitude(1.0 / kLaplaceScalePx);
  std::bernoulli_distribution sign(0.5);
  std::uniform_real_distribution<double> angle(0.0, 2.0 * M_PI);
  const auto laplace = [&] { return sign(rng) ? magnitude(rng) : -magnitude(rng); };
  std::vector<Eigen::Vector2d> noise0(kPoints), noise1(kPoints);
  for (int i = 0; i < kPoints; ++i) {
    noise0[static_cast<std::size_t>(i)] = Eigen::Vector2d(laplace(), laplace());
    noise1[static_cast<std::size_t>(i)] = Eigen::Vector2d(laplace(), laplace());
    if (i < kMoved) {
      const double a = angle(rng);
      noise1[static_cast<std::size_t>(i)] += kMovedPx * Eigen::Vector2d(std::cos(a), std::sin(a));
    }
  }
  const Pose p0 = camera(0, 0, 0), p1 = camera(0.3, 0.05, 1.0);
  const Pose truth = relative_pose(p0, p1);
  const Eigen::Matrix3d F = fundamental_from_essential(essential_from_pose(truth), K);
  const auto rejected = [&](double noise_k, int* rigid, int* moved, int* visible) {
    SequenceOptions options;
    options.matching.search_radius_px = 0.0;
    if (noise_k > 0) options.select.motion_vector.noise_k = noise_k;
    Sequence sequence(K, options);
    sequence.add(project(cloud.X, p0, cloud.descriptors, K, noise0));
    const FrameResult r = sequence.add(project(cloud.X, p1, cloud.descriptors, K, noise1));
    ASSERT_EQ(r.selection.status, Status::kOk);
    ASSERT_TRUE(r.motion_vector_tested);
    ASSERT_EQ(static_cast<int>(r.matches.x_a.size()), kPoints);
    *rigid = *moved = *visible = 0;
    for (std::size_t i = 0; i < r.matches.index_b.size(); ++i) {
      const bool dropped = !r.selection.inlier_mask[i];
      if (r.matches.index_b[i] >= kMoved) {
        *rigid += dropped;
      } else if (sampson_distance(F, r.matches.x_a[i], r.matches.x_b[i]) >= kVisibleOffsetPx) {
        ++*visible;
        *moved += dropped;
      }
    }
  };
  int video_rigid = 0, video_moved = 0, pair_rigid = 0, pair_moved = 0, visible = 0;
  rejected(0.0, &video_rigid, &video_moved, &visible);  // the Sequence's default
  rejected(Options().motion_vector.noise_k, &pair_rigid, &pair_moved, &visible);
  EXPECT_GT(visible, kMoved / 4);
  EXPECT_EQ(video_moved, visible);
  EXPECT_EQ(pair_moved, visible);
  // Over seeds 11-14 the pair bound drops 14-25 of the 1800 rigid matches, the video bound 0-3.
  EXPECT_GT(pair_rigid, 10);
  EXPECT_LE(4 * video_rigid, pair_rigid);
}

// Warm start: under constant velocity each pair starts from the previous pair's pose. With RANSAC
// allowed a single sample, pairs in which 70 % (frame 2) and 91 % (frames 3, 4: 70 % of the points
// are off in each frame) of the matches are wrong come out right all the same; a single sample is
// all inliers with probability 0.3^5 = 0.24 % and 0.09^5 = 6e-6.
TEST(Sequence, TheWarmStartCarriesThePoseThroughPairsOfMostlyWrongMatches) {
  const Eigen::Matrix3d K = synthetic::default_K();
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0), jump(30.0, 80.0);
  constexpr int kPoints = 400;
  const Cloud cloud = random_cloud(kPoints, rng, 9);
  const std::vector<Eigen::Vector3d>& X = cloud.X;
  const cv::Mat& desc = cloud.descriptors;
  SequenceOptions options;
  options.matching.search_radius_px = 0.0;
  options.select.epipolar.ransac.min_iterations = 1;
  options.select.epipolar.ransac.max_iterations = 1;
  // The pair's motion-vector bound: the tolerances below are those of a 3-sigma test. With the
  // video's 4.5 sigmas, more of the wrong matches land within the bound of their epipolar lines
  // by chance (frame 3: 14 of 371 kept), and frame 4's rotation is off by 0.24 degrees.
  options.select.motion_vector.noise_k = Options().motion_vector.noise_k;
  ASSERT_TRUE(options.warm_start);
  Sequence sequence(K, options);
  std::vector<Pose> poses;
  std::vector<char> wrong_before(kPoints, 0);
  for (int k = 0; k < 5; ++k) {
    poses.push_back(camera(0.3 * k, 0.05 * k, 1.0 * k));
    // Frames 0 and 1 are clean; from frame 2 on, 70 % of the points land 30-80 px off.
    std::vector<Eigen::Vector2d> offset(kPoints, Eigen::Vector2d::Zero());
    std::vector<char> wrong(kPoints, 0);
    if (k >= 2)
      for (int i = 0; i < kPoints; ++i)
        if (std::abs(u(rng)) < 0.7) {
          const double a = M_PI * u(rng);
          offset[static_cast<std::size_t>(i)] =
              jump(rng) * Eigen::Vector2d(std::cos(a), std::sin(a));
          wrong[static_cast<std::size_t>(i)] = 1;
        }
    const FrameResult r = sequence.add(project(X, poses.back(), desc, K, offset));
    const std::vector<char> wrong_reference = wrong_before;
    wrong_before = wrong;
    if (k == 0) continue;
    ASSERT_EQ(r.selection.status, Status::kOk) << "frame " << k;
    const Pose truth = relative_pose(poses[static_cast<std::size_t>(k - 1)], poses.back());
    EXPECT_LT(synthetic::rotation_error_deg(r.selection.R, truth.R), kMaxRotationErrorDeg)
        << "frame " << k;
    EXPECT_LT(synthetic::direction_error_deg(r.selection.t, truth.t), kMaxDirectionErrorDeg)
        << "frame " << k;
    int right = 0, right_kept = 0, wrong_kept = 0;
    for (std::size_t i = 0; i < r.matches.index_b.size(); ++i) {
      const bool bad = wrong_reference[static_cast<std::size_t>(r.matches.index_a[i])] != 0 ||
                       wrong[static_cast<std::size_t>(r.matches.index_b[i])] != 0;
      right += !bad;
      right_kept += !bad && r.selection.inlier_mask[i];
      wrong_kept += bad && r.selection.inlier_mask[i];
    }
    EXPECT_GE(right_kept, 0.97 * right) << "frame " << k;
    EXPECT_LE(wrong_kept, 0.02 * (static_cast<int>(r.matches.index_b.size()) - right))
        << "frame " << k;
  }
}

TEST(Sequence, WindowedMatchingFallsBackToAllFeaturesOnAFastMotion) {
  const SyntheticVideo video;
  Sequence sequence(video.K());
  sequence.add(video.render(camera(0, 0, 0)));
  // 0.4 units sideways move the surface 30-60 px, beyond the 16 px window.
  const FrameResult r = sequence.add(video.render(camera(0.4, 0, 0)));
  EXPECT_GT(r.matches.x_a.size(), 300u);
  EXPECT_EQ(r.selection.status, Status::kOk);
}

TEST(Sequence, FirstFrameHasNoReference) {
  const SyntheticVideo video;
  Sequence sequence(video.K());
  const FrameResult r = sequence.add(video.render(camera(0, 0, 0)));
  EXPECT_EQ(r.frame, 0);
  EXPECT_EQ(r.reference, -1);
  EXPECT_EQ(r.references_tried, 0);
  EXPECT_GT(r.num_keypoints, 1000);
  EXPECT_TRUE(r.matches.x_a.empty());
  EXPECT_EQ(sequence.stats().pairs, 0);
  EXPECT_TRUE(std::isnan(sequence.stats().flicker()));
}

TEST(Sequence, BadInputThrowsAndNamesTheProblem) {
  const Eigen::Matrix3d K = synthetic::default_K();
  Eigen::Matrix3d singular = K;
  singular(0, 0) = 0.0;
  EXPECT_THROW(Sequence s(singular), InvalidInput);
  SequenceOptions bad;
  bad.max_reference_age = 0;
  try {
    Sequence s(K, bad);
    ADD_FAILURE() << "no exception";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("max_reference_age"), std::string::npos) << e.what();
  }
  Sequence with_mask(K, SequenceOptions{}, cv::Mat(480, 640, CV_8U, cv::Scalar(255)));
  try {
    with_mask.add(cv::Mat(240, 320, CV_8U, cv::Scalar(0)));
    ADD_FAILURE() << "no exception";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("320x240"), std::string::npos) << e.what();
  }
  Sequence plain(K);
  EXPECT_THROW(plain.add(cv::Mat()), InvalidInput);
  EXPECT_EQ(plain.stats().frames, 0);  // a refused frame is not counted
}

TEST(Sequence, AFrameOfAnotherSizeThrowsNamingBothSizesAndChangesNothing) {
  const SyntheticVideo video;
  const cv::Mat first = video.render(camera(0, 0, 0));
  const cv::Mat second = video.render(camera(0.08, 0, 0));
  cv::Mat small;
  cv::resize(second, small, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
  Sequence sequence(video.K());
  sequence.add(first);
  try {
    sequence.add(small);
    ADD_FAILURE() << "no exception";
  } catch (const InvalidInput& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(std::to_string(small.cols) + "x" + std::to_string(small.rows)),
              std::string::npos)
        << what;
    EXPECT_NE(what.find(std::to_string(first.cols) + "x" + std::to_string(first.rows)),
              std::string::npos)
        << what;
  }
  // The caller's own features of another size are refused the same way.
  EXPECT_THROW(sequence.add(detect_orb(small, sequence.options().matching)), InvalidInput);
  EXPECT_EQ(sequence.stats().frames, 1);
  // The refused frames left no trace: the next frame of the right size pairs with the first.
  const FrameResult r = sequence.add(second);
  EXPECT_EQ(r.frame, 1);
  EXPECT_EQ(r.reference, 0);
  EXPECT_EQ(r.selection.status, Status::kOk);
  EXPECT_TRUE(r.motion_vector_tested);
}

}  // namespace
}  // namespace mvfilter
