// The rendered sequence's truth (tools/rendered_sequence.h); tools_test.cc runs it end to end
// (mvfilter_render --sequence, mvfilter_track --matches, mvfilter_evaluate --track).
#include "rendered_sequence.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <opencv2/imgproc.hpp>
#include <random>
#include <string>
#include <vector>

namespace mvfilter {
namespace tools {
namespace {

constexpr int kFrames = 12;
// The epipolar offset of a rigid point's exact projection, pixels: round-off.
constexpr double kExactPx = 1e-6;

// A pixel of frame a that sees the surface away from the instrument, and where its material sits
// in frame b (the labeller's own definition, recomputed here from the scene's parts).
bool truth_of(const RenderedSequence& s, int a, int b, const Point2& x_a, Point2* x_b,
              Point2* rigid) {
  if (s.tool[static_cast<std::size_t>(a)].contains(x_a)) return false;
  const Pose& cam_a = s.camera_from_world[static_cast<std::size_t>(a)];
  const Pose& cam_b = s.camera_from_world[static_cast<std::size_t>(b)];
  const Eigen::Matrix3d R_wc = cam_a.R.transpose();
  Vec3 p;
  if (!intersect(s.surface, -(R_wc * cam_a.t), R_wc * (s.K.inverse() * x_a.homogeneous()), &p))
    return false;
  const Vec2 m = p.head<2>() - s.displacement(a, p.head<2>());
  Vec2 q = m;
  for (int it = 0; it < 10; ++it) q = m + s.displacement(b, q);
  const Vec3 X(q.x(), q.y(), s.surface.h(q.x(), q.y()));
  *x_b = (s.K * (cam_b.R * X + cam_b.t)).hnormalized();
  *rigid = (s.K * (cam_b.R * p + cam_b.t)).hnormalized();
  return x_b->x() >= 0 && x_b->x() < RenderedSequence::kWidth && x_b->y() >= 0 &&
         x_b->y() < RenderedSequence::kHeight &&
         !s.tool[static_cast<std::size_t>(b)].contains(*x_b);
}

TEST(RenderedSequence, TheSameSeedGivesTheSameScene) {
  const RenderedSequence a = make_rendered_sequence(7, kFrames),
                         b = make_rendered_sequence(7, kFrames);
  ASSERT_EQ(a.camera_from_world.size(), static_cast<std::size_t>(kFrames));
  for (int k = 0; k < kFrames; ++k) {
    EXPECT_EQ(a.camera_from_world[k].R, b.camera_from_world[k].R);
    EXPECT_EQ(a.camera_from_world[k].t, b.camera_from_world[k].t);
  }
  const cv::Mat fa = render_frame(a, 3), fb = render_frame(b, 3);
  EXPECT_EQ(cv::norm(fa, fb, cv::NORM_INF), 0.0);
  // Another frame has its own noise and view.
  EXPECT_GT(cv::norm(fa, render_frame(a, 4), cv::NORM_L1), 0.0);
  // The camera moves between neighbouring frames, and the true F has the true epipolar geometry.
  const Pose p = a.relative_pose(0, 1);
  EXPECT_GT(p.t.norm(), 0.0);
  const Eigen::Matrix3d F = a.fundamental(0, 1);
  EXPECT_NEAR(F.norm(), 1.0, 1e-12);
}

TEST(RenderedSequence, APushBuildsUpHoldsAndRelaxes) {
  DeformationRegion push;
  push.profile = DeformationRegion::Profile::kPush;
  push.start = 10;
  push.rise = 4;
  push.hold = 3;
  push.fall = 5;
  EXPECT_EQ(push.amplitude(5), 0.0);
  EXPECT_EQ(push.amplitude(10), 0.0);
  EXPECT_DOUBLE_EQ(push.amplitude(12), 0.5);
  EXPECT_EQ(push.amplitude(14), 1.0);
  EXPECT_EQ(push.amplitude(17), 1.0);
  EXPECT_DOUBLE_EQ(push.amplitude(19), 1.0 - 2.0 / 5.0);
  EXPECT_EQ(push.amplitude(30), 0.0);
  DeformationRegion pulse;
  pulse.profile = DeformationRegion::Profile::kPulse;
  pulse.period = 8;
  pulse.phase = 0;
  EXPECT_NEAR(pulse.amplitude(2), 1.0, 1e-12);
  EXPECT_NEAR(pulse.amplitude(6), -1.0, 1e-12);
}

// The truth is what the renderer draws: without sensor noise, the material seen at a pixel of
// frame a has the same grey level where the truth puts it in frame b, up to the bilinear
// interpolation between pixels, and not 6 px away (seed 11, 12 frames: medians of 0.71 and 2.99
// grey levels; the tissue's texture is smooth).
constexpr double kMaxMedianGreyDifference = 1.5;
constexpr double kMinMedianGreyDifferenceOff = 2.0;

double grey_at(const cv::Mat& grey, const Point2& x) {
  cv::Mat patch;
  cv::getRectSubPix(grey, cv::Size(1, 1),
                    cv::Point2f(static_cast<float>(x.x()), static_cast<float>(x.y())), patch,
                    CV_32F);
  return patch.at<float>(0, 0);
}

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// Each label follows its definition: the truth itself is rigid or non-rigid (by how far the
// deformation moved it from the rigid point), 6 px off it is a mismatch, the instrument is a tool.
TEST(RenderedSequence, LabelsFollowTheTruth) {
  RenderedSequence s = make_rendered_sequence(11, kFrames);
  s.noise_grey = 0.0;
  std::vector<cv::Mat> grey(kFrames);
  for (int k = 0; k < kFrames; ++k) cv::cvtColor(render_frame(s, k), grey[k], cv::COLOR_BGR2GRAY);
  std::vector<double> on, off;
  std::mt19937_64 rng(3);
  std::uniform_int_distribution<int> ux(20, RenderedSequence::kWidth - 21),
      uy(20, RenderedSequence::kHeight - 21);
  int rigid = 0, nonrigid = 0, tools = 0;
  for (int trial = 0; trial < 4000; ++trial) {
    const int a = trial % (kFrames - 3), b = a + 1 + trial % 3;
    const Point2 x_a(ux(rng), uy(rng));
    Point2 x_b, at_rest;
    if (s.tool[static_cast<std::size_t>(a)].contains(x_a)) {
      EXPECT_EQ(label_match(s, a, b, x_a, x_a).kind, "tool");
      ++tools;
      continue;
    }
    if (!truth_of(s, a, b, x_a, &x_b, &at_rest)) continue;
    const MatchTruth t = label_match(s, a, b, x_a, x_b);
    const bool moved = (x_b - at_rest).norm() >= 1.0;
    EXPECT_EQ(t.kind, moved ? "nonrigid" : "rigid") << x_a.transpose() << " " << a << "->" << b;
    // The rigid point lies on its epipolar line; a rigid match within 1 px of it.
    EXPECT_LT(label_match(s, a, b, x_a, at_rest).epi_offset_px, kExactPx);
    if (!moved) EXPECT_LT(t.epi_offset_px, 1.0);
    rigid += !moved;
    nonrigid += moved;
    EXPECT_EQ(label_match(s, a, b, x_a, x_b + Point2(6.0, 0.0)).kind, "mismatch");
    const double seen = grey[a].at<uchar>(static_cast<int>(x_a.y()), static_cast<int>(x_a.x()));
    if (x_b.x() < 8 || x_b.x() > RenderedSequence::kWidth - 8) continue;
    on.push_back(std::abs(grey_at(grey[b], x_b) - seen));
    off.push_back(std::abs(grey_at(grey[b], x_b + Point2(6.0, 0.0)) - seen));
  }
  EXPECT_LT(median(on), kMaxMedianGreyDifference);
  EXPECT_GT(median(off), kMinMedianGreyDifferenceOff);
  EXPECT_GT(rigid, 1000);
  EXPECT_GT(nonrigid, 0);  // a push or pulse reaches 1 px somewhere
  EXPECT_GT(tools, 0);
}

}  // namespace
}  // namespace tools
}  // namespace mvfilter
