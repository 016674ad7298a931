#include "rendered_sequence.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <random>

#include "mvfilter/essential.h"

namespace mvfilter {
namespace tools {
namespace {

constexpr double kMismatchPx = 4.0;  // x_b farther than this from the truth: a mismatch
constexpr double kNonRigidPx = 1.0;  // the deformation moves the point in B by this: non-rigid
constexpr double kFocalPx = 520.0;

Eigen::Matrix3d rotation(const Vec3& axis_angle) {
  const double angle = axis_angle.norm();
  if (angle == 0.0) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, axis_angle / angle).toRotationMatrix();
}

// The camera centre and its world_from_camera rotation in frame k.
struct CameraPath {
  Vec3 velocity, wobble;  // world units per frame; wobble amplitudes (x, y)
  double wobble_period[2], wobble_phase[2];
  Vec3 turn;  // axis-angle per frame
  Vec3 sway;  // axis-angle amplitude of the rotation's wobble
  double sway_period, sway_phase;

  Vec3 centre(int k) const {
    return velocity * k +
           Vec3(wobble.x() * std::sin(2 * M_PI * k / wobble_period[0] + wobble_phase[0]),
                wobble.y() * std::sin(2 * M_PI * k / wobble_period[1] + wobble_phase[1]), 0.0) -
           Vec3(wobble.x() * std::sin(wobble_phase[0]), wobble.y() * std::sin(wobble_phase[1]), 0);
  }
  Eigen::Matrix3d world_from_camera(int k) const {
    const double s = std::sin(2 * M_PI * k / sway_period + sway_phase) - std::sin(sway_phase);
    return rotation(turn * k + sway * s);
  }
};

Vec2 project(const Eigen::Matrix3d& K, const Pose& camera_from_world, const Vec3& X, double* z) {
  const Vec3 x = camera_from_world.R * X + camera_from_world.t;
  *z = x.z();
  return (K * x).hnormalized();
}

}  // namespace

double DeformationRegion::amplitude(int frame) const {
  if (profile != Profile::kPush) return std::sin(2 * M_PI * frame / period + phase);
  const int k = frame - start;
  if (k <= 0) return 0.0;
  if (k < rise) return static_cast<double>(k) / rise;
  if (k <= rise + hold) return 1.0;
  if (k < rise + hold + fall) return 1.0 - static_cast<double>(k - rise - hold) / fall;
  return 0.0;
}

Vec2 RenderedSequence::displacement(int frame, const Vec2& q) const {
  Vec2 d = Vec2::Zero();
  for (const DeformationRegion& r : regions)
    d += r.amplitude(frame) * r.shift *
         std::exp(-(q - r.centre).squaredNorm() / (r.radius * r.radius));
  return d;
}

Pose RenderedSequence::relative_pose(int frame_a, int frame_b) const {
  const Pose& a = camera_from_world[static_cast<std::size_t>(frame_a)];
  const Pose& b = camera_from_world[static_cast<std::size_t>(frame_b)];
  Pose p;
  p.R = b.R * a.R.transpose();
  p.t = b.t - p.R * a.t;
  return p;
}

Eigen::Matrix3d RenderedSequence::fundamental(int frame_a, int frame_b) const {
  Pose p = relative_pose(frame_a, frame_b);
  p.t.normalize();
  const Eigen::Matrix3d K_inv = K.inverse();
  Eigen::Matrix3d F = K_inv.transpose() * essential_from_pose(p) * K_inv;
  return F / F.norm();
}

RenderedSequence make_rendered_sequence(std::uint64_t seed, int frames) {
  std::mt19937_64 rng(seed * 0x9e3779b97f4a7c15ull + 0x5eed5eedull);
  std::uniform_real_distribution<double> u(0, 1);
  auto range = [&](double a, double b) { return a + (b - a) * u(rng); };
  RenderedSequence s;
  s.seed = seed;
  s.frames = frames;
  s.K << kFocalPx, 0, 320, 0, kFocalPx, 240, 0, 0, 1;
  s.surface = {range(8, 12),    range(0.004, 0.015), range(0.1, 0.3), range(0.3, 0.7),
               range(0.3, 0.7), range(0, 6.3),       range(0, 6.3)};
  const double px = s.surface.z0 / kFocalPx;  // world units per pixel at the surface's depth

  // The camera: a drift of 1.5-4 px a frame, mostly sideways, a wobble of up to 30 % of it, and a
  // turn of 0.05-0.25 degrees a frame with a wobble of its own.
  CameraPath path;
  const double heading = range(0, 2 * M_PI);
  path.velocity = Vec3(std::cos(heading), std::sin(heading), range(-0.3, 0.3)).normalized() *
                  range(1.5, 4.0) * px;
  for (int i = 0; i < 2; ++i) {
    path.wobble_period[i] = range(30, 90);
    path.wobble_phase[i] = range(0, 2 * M_PI);
  }
  const double speed = path.velocity.norm();
  path.wobble = Vec3(0.3 * speed * path.wobble_period[0] / (2 * M_PI) * range(0, 1),
                     0.3 * speed * path.wobble_period[1] / (2 * M_PI) * range(0, 1), 0.0);
  const Vec3 turn_axis = Vec3(range(-1, 1), range(-1, 1), range(-0.3, 0.3)).normalized();
  path.turn = turn_axis * range(0.05, 0.25) * M_PI / 180.0;
  path.sway = Vec3(range(-1, 1), range(-1, 1), range(-0.3, 0.3)).normalized() * 0.1 * M_PI / 180;
  path.sway_period = range(20, 60);
  path.sway_phase = range(0, 2 * M_PI);
  for (int k = 0; k < frames; ++k) {
    const Eigen::Matrix3d R_wc = path.world_from_camera(k);
    Pose p;
    p.R = R_wc.transpose();
    p.t = -(p.R * path.centre(k));
    s.camera_from_world.push_back(p);
  }

  // The tissue's motion, around where the camera looks halfway through.
  const Vec2 middle = path.centre(frames / 2).head<2>();
  auto place = [&](double spread_px) {
    return Vec2(middle.x() + range(-spread_px, spread_px) * px,
                middle.y() + range(-0.75 * spread_px, 0.75 * spread_px) * px);
  };
  auto direction = [&]() {
    const double a = range(0, 2 * M_PI);
    return Vec2(std::cos(a), std::sin(a));
  };
  using Profile = DeformationRegion::Profile;
  DeformationRegion breathing;
  breathing.profile = Profile::kBreathing;
  breathing.centre = place(150);
  breathing.shift = direction() * range(2, 5) * px;
  breathing.radius = range(150, 250) * px;
  breathing.period = range(40, 80);
  breathing.phase = range(0, 2 * M_PI);
  s.regions.push_back(breathing);
  const int pulses = 1 + static_cast<int>(u(rng) * 3);
  for (int i = 0; i < pulses; ++i) {
    DeformationRegion r;
    r.profile = Profile::kPulse;
    r.centre = place(250);
    r.shift = direction() * range(1, 3) * px;
    r.radius = range(25, 60) * px;
    r.period = range(6, 15);
    r.phase = range(0, 2 * M_PI);
    s.regions.push_back(r);
  }
  const int pushes = 1 + static_cast<int>(u(rng) * 2);
  for (int i = 0; i < pushes; ++i) {
    DeformationRegion r;
    r.profile = Profile::kPush;
    r.centre = place(220);
    r.shift = direction() * range(3, 8) * px;
    r.radius = range(40, 90) * px;
    r.start = static_cast<int>(range(0, std::max(1, frames - 20)));
    r.rise = static_cast<int>(range(5, 15));
    r.hold = static_cast<int>(range(0, 10));
    r.fall = static_cast<int>(range(8, 20));
    s.regions.push_back(r);
  }

  // The instrument: a shaft from a border towards the middle, 40-130 px wide, swinging by 4-12
  // degrees and sliding by 10-40 px along its axis.
  const Tool rest = tool_from_border(rng, 40, 130);
  const double swing = range(4, 12) * M_PI / 180, swing_period = range(20, 50),
               swing_phase = range(0, 2 * M_PI);
  const double slide = range(10, 40), slide_period = range(25, 60),
               slide_phase = range(0, 2 * M_PI);
  for (int k = 0; k < frames; ++k)
    s.tool.push_back(
        rest.moved(swing * std::sin(2 * M_PI * k / swing_period + swing_phase),
                   rest.dir * slide * std::sin(2 * M_PI * k / slide_period + slide_phase)));
  s.texture = procedural_texture(rng);
  return s;
}

cv::Mat render_frame(const RenderedSequence& s, int frame) {
  const Pose& cam = s.camera_from_world[static_cast<std::size_t>(frame)];
  const Eigen::Matrix3d R_wc = cam.R.transpose();
  const Vec3 centre = -(R_wc * cam.t);
  const Eigen::Matrix3d K_inv = s.K.inverse();
  const Tool& tool = s.tool[static_cast<std::size_t>(frame)];
  std::mt19937_64 rng(s.seed * 1000003ull + static_cast<std::uint64_t>(frame) * 7919ull + 17ull);
  std::normal_distribution<float> noise(0.0f, static_cast<float>(s.noise_grey));
  cv::Mat img(RenderedSequence::kHeight, RenderedSequence::kWidth, CV_8UC3);
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      cv::Vec3f c(0, 0, 0);
      Vec2 local;
      Vec3 p;
      if (tool.contains(Vec2(x, y), &local)) {
        c = tool_colour(local, tool.width);
      } else if (intersect(s.surface, centre, R_wc * (K_inv * Vec3(x, y, 1)), &p)) {
        const Vec2 q = p.head<2>();
        c = shade(s.surface, s.texture, p, q - s.displacement(frame, q), centre);
      }
      cv::Vec3b& out = img.at<cv::Vec3b>(y, x);
      for (int k = 0; k < 3; ++k) out[k] = cv::saturate_cast<uchar>(c[k] + noise(rng));
    }
  return img;
}

MatchTruth label_match(const RenderedSequence& s, int frame_a, int frame_b, const Point2& x_a,
                       const Point2& x_b) {
  MatchTruth truth;
  const Eigen::Matrix3d F = s.fundamental(frame_a, frame_b);
  const Eigen::Vector3d l = F * x_a.homogeneous();
  truth.epi_offset_px = std::abs(l.dot(x_b.homogeneous())) / std::hypot(l.x(), l.y());
  if (s.tool[static_cast<std::size_t>(frame_a)].contains(x_a)) {
    truth.kind = "tool";
    return truth;
  }
  const Pose& cam_a = s.camera_from_world[static_cast<std::size_t>(frame_a)];
  const Pose& cam_b = s.camera_from_world[static_cast<std::size_t>(frame_b)];
  const Eigen::Matrix3d R_wc = cam_a.R.transpose();
  Vec3 p;
  truth.kind = "mismatch";
  if (!intersect(s.surface, -(R_wc * cam_a.t), R_wc * (s.K.inverse() * x_a.homogeneous()), &p))
    return truth;
  // The material seen at x_a, and where it sits in frame b.
  const Vec2 m = p.head<2>() - s.displacement(frame_a, p.head<2>());
  Vec2 q = m;
  for (int it = 0; it < 10; ++it) q = m + s.displacement(frame_b, q);
  double z_true, z_rigid;
  const Vec2 in_b = project(s.K, cam_b, Vec3(q.x(), q.y(), s.surface.h(q.x(), q.y())), &z_true);
  const Vec2 rigid = project(s.K, cam_b, p, &z_rigid);
  const bool visible = z_true > 0 && in_b.x() >= 0 && in_b.x() < RenderedSequence::kWidth &&
                       in_b.y() >= 0 && in_b.y() < RenderedSequence::kHeight &&
                       !s.tool[static_cast<std::size_t>(frame_b)].contains(in_b);
  if (!visible || (x_b - in_b).norm() > kMismatchPx) return truth;
  truth.kind = (in_b - rigid).norm() >= kNonRigidPx ? "nonrigid" : "rigid";
  return truth;
}

}  // namespace tools
}  // namespace mvfilter
