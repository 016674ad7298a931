// Conventions used everywhere in mvfilter, stated once.
//
//  * Pixels. x_a, x_b are pixel coordinates in image A and image B, origin at the centre of the
//    top-left pixel, x to the right, y down. Thresholds are given in pixels.
//  * n_a, n_b are normalised camera coordinates, n = K^-1 [x; 1].
//  * Epipolar constraint (paper Eq. 1): x_b^T F x_a = 0, with F = K^-T E K^-1 and E = [t]x R.
//  * Poses are b_from_a: a point X_a in camera A's frame is X_b = R X_a + t in camera B's frame.
//    Two-view translation has no scale; t is returned with |t| = 1.
//  * The epipole in image B is e = K t (homogeneous; e_z = t_z = 0 means it is at infinity).
#ifndef MVFILTER_TYPES_H_
#define MVFILTER_TYPES_H_

#include <Eigen/Core>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace mvfilter {

using Point2 = Eigen::Vector2d;
using Points2 = std::vector<Point2>;

// Per-match keep/drop flag: 1 = keep. std::uint8_t, never std::vector<bool>.
using Mask = std::vector<std::uint8_t>;

// Outcome of a stage or of select(). These are data outcomes, never exceptions.
enum class Status {
  kOk = 0,            // A geometry was found.
  kTooFewMatches,     // Fewer matches than the minimal solver needs (8 for F).
  kDegenerate,        // The points do not span the image (identical or collinear points).
  kNoMotion,          // x_a == x_b for (almost) every match: the pair has no epipolar geometry.
                      // R = I, t = 0, and the matches are judged against the identity (see
                      // DegeneracyOptions::model_selection).
  kEstimationFailed,  // RANSAC found no model with enough support, or no pose passed cheirality.
  kPureRotation,      // The matches fit x_b ~ K R K^-1 x_a: no translation, no epipole. R is
                      // returned, t = 0, and matches are judged by homography transfer.
  kNoStructure,       // Random matches (a camera cut, smoke, a wrong pair): no model beat chance
                      // and the matches show no local structure, no more pairs of them close
                      // together in both images than a random pairing gives. Judged from 250
                      // matches on (EpipolarOptions::structureless_give_up_iterations); below
                      // that, random matches give kEstimationFailed.
};

const char* to_string(Status status);

// Which camera model the returned geometry uses.
enum class Calibration {
  kGiven = 0,     // the caller's K: F = K^-T [t]x R K^-1, all stages ran
  kUncalibrated,  // K does not fit the matches (a nominal or wrong K): F is fitted without K,
                  // the matches are judged by the epipolar test alone, and R, t are only the
                  // decomposition of K^T F K
  kEstimated,     // K with a focal length estimated from the matches (Selection::K,
                  // Selection::focal): F = K^-T [t]x R K^-1 with that K, all stages ran
};

const char* to_string(Calibration calibration);

// Why a match was kept or dropped.
enum class Verdict : std::uint8_t {
  kKept = 0,             // Passed the epipolar and the motion-vector test.
  kEpipolarOutlier,      // Sampson distance to F above epsilon (paper Eq. 1).
  kMotionVectorOutlier,  // |cos alpha| below lambda (paper Eq. 3).
  kUndetermined,         // Motion vector too short, or x_b on the epipole: no direction to test.
  // Rejected by the epipolar or the motion-vector test as part of a spatially coherent group that
  // moves off the rigid geometry (deforming tissue, a moving instrument): its neighbours' offsets
  // from their epipolar lines agree with its own (Options::label_coherent_motion).
  kCoherentMotion,
  // Passed the epipolar and the motion-vector test, but its depth along the epipolar line
  // disagrees with its neighbours' (Options::depth_outlier_sigmas): a wrong match slid along
  // the line.
  kDepthOutlier,
};

const char* to_string(Verdict verdict);

// Thrown at the public boundary when a caller breaks a contract (sizes differ, a coordinate is not
// finite, K is not an intrinsic matrix, options are invalid). The message names the problem.
// Relative pose b_from_a: X_b = R X_a + t, |t| = 1.
struct Pose {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
};

class InvalidInput : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

}  // namespace mvfilter

#endif  // MVFILTER_TYPES_H_
