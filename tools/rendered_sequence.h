// A rendered video with known truth, for scoring the sequence front end (mvfilter_render
// --sequence, mvfilter_evaluate --track).
//
// The tissue of tissue.h (world = the first camera's frame, the surface Z = h(X, Y)) is seen by a
// camera that drifts smoothly: its centre moves at a constant velocity plus a slow wobble, and it
// turns at a constant rate plus a wobble, so that neighbouring frames are 1.5-4 px apart at the
// surface's depth. The tissue moves tangentially, in surface coordinates (X, Y):
//
//   d_k(q) = sum_r a_r(k) s_r exp(-|q - c_r|^2 / rho_r^2)
//
// with one wide, slow breathing region (a_r = sin, a period of 40-80 frames), one to three small
// fast pulsations (periods of 6-15 frames) and one or two pushes that build up, hold and relax.
// The surface point q of frame k shows the material m = q - d_k(q); the material m sits in frame
// j at the q' with q' - d_j(q') = m. An instrument, drawn over the image as a 2D shaft from the
// border, swings and slides; it is 40-130 px wide, so that it sometimes holds a large share of
// the matches. Glints come with the light, which the camera carries.
//
// A match (x_a in frame a, x_b in frame b) is labelled from the truth:
//   tool      x_a lies on the instrument of frame a;
//   mismatch  x_a sees no surface, or x_b lies more than 4 px from where the material seen at x_a
//             sits in frame b, or that point is off frame b or under its instrument;
//   nonrigid  the material's position in frame b differs from the rigid surface point's by 1 px
//             or more;
//   rigid     otherwise;
// and carries its true epipolar offset: the distance of x_b from the epipolar line of x_a under
// the true F of the two frames.
#ifndef MVFILTER_TOOLS_RENDERED_SEQUENCE_H_
#define MVFILTER_TOOLS_RENDERED_SEQUENCE_H_

#include <Eigen/Core>
#include <cstdint>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "mvfilter/types.h"
#include "tissue.h"

namespace mvfilter {
namespace tools {

// A tangential displacement region with its own time profile.
struct DeformationRegion {
  enum class Profile { kBreathing, kPulse, kPush };
  Profile profile = Profile::kBreathing;
  Vec2 centre = Vec2::Zero();                   // surface X, Y
  Vec2 shift = Vec2::Zero();                    // the displacement at full amplitude, world units
  double radius = 1.0;                          // world units
  double period = 1.0;                          // frames (breathing, pulse)
  double phase = 0.0;                           // radians (breathing, pulse)
  int start = 0, rise = 1, hold = 0, fall = 1;  // frames (push)
  // a(k): sin(2 pi k / period + phase) for breathing and pulse; for a push 0 before `start`,
  // rising linearly to 1 over `rise` frames, 1 for `hold`, falling to 0 over `fall`.
  double amplitude(int frame) const;
};

struct RenderedSequence {
  static constexpr int kWidth = 640, kHeight = 480;
  std::uint64_t seed = 1;
  int frames = 0;
  Eigen::Matrix3d K;
  Surface surface;
  cv::Mat texture;
  std::vector<Pose> camera_from_world;  // per frame: x_camera = R X + t
  std::vector<DeformationRegion> regions;
  std::vector<Tool> tool;   // per frame
  double noise_grey = 2.0;  // sensor noise sigma, grey levels

  // The tissue's tangential displacement at surface point q in frame k.
  Vec2 displacement(int frame, const Vec2& q) const;
  // b_from_a between two frames (|t| not normalised).
  Pose relative_pose(int frame_a, int frame_b) const;
  // The true F of two frames: x_b^T F x_a = 0, unit Frobenius norm.
  Eigen::Matrix3d fundamental(int frame_a, int frame_b) const;
};

// sequence.json's "format": what mvfilter_render --sequence writes beside the frames.
inline constexpr const char* kRenderedSequenceFormat = "mvfilter rendered sequence 1";

// The scene of seed `seed` with `frames` frames (>= 2). The same seed and count give the same
// scene wherever it runs.
RenderedSequence make_rendered_sequence(std::uint64_t seed, int frames);

// Frame k, BGR, with its own sensor noise (drawn from the seed and k).
cv::Mat render_frame(const RenderedSequence& s, int frame);

struct MatchTruth {
  std::string kind;  // "rigid", "nonrigid", "tool" or "mismatch" (see the top of this file)
  double epi_offset_px = 0.0;
};
MatchTruth label_match(const RenderedSequence& s, int frame_a, int frame_b, const Point2& x_a,
                       const Point2& x_b);

}  // namespace tools
}  // namespace mvfilter

#endif  // MVFILTER_TOOLS_RENDERED_SEQUENCE_H_
