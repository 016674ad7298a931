#include "synthetic.h"

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <random>

#include "mvfilter/epipolar.h"

namespace mvfilter {
namespace synthetic {

Eigen::Matrix3d default_K() {
  Eigen::Matrix3d K;
  K << 520.0, 0.0, 320.0, 0.0, 510.0, 240.0, 0.0, 0.0, 1.0;
  return K;
}

Eigen::Matrix3d rotation_from_axis_angle(const Eigen::Vector3d& axis_angle) {
  const double angle = axis_angle.norm();
  if (angle == 0.0) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, axis_angle / angle).toRotationMatrix();
}

Scene make_scene(const SceneOptions& o) {
  Scene s;
  s.K = focal_scaled(default_K(), o.focal_scale);
  s.b_from_a.R = rotation_from_axis_angle(o.rotation);
  s.b_from_a.t = o.translation;  // kept unnormalised to generate, normalised below
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, 1.0);
  const Eigen::Matrix3d K_inv = s.K.inverse();
  const Pose unit{s.b_from_a.R,
                  o.translation.norm() > 0 ? o.translation.normalized() : Eigen::Vector3d::Zero()};
  s.F = o.translation.norm() > 0 ? fundamental_from_essential(essential_from_pose(unit), s.K)
                                 : Eigen::Matrix3d::Zero();

  auto inside = [&](const Point2& p) {
    return p.x() >= 0 && p.x() < o.width && p.y() >= 0 && p.y() < o.height;
  };
  while (static_cast<int>(s.x_a.size()) < o.num_points) {
    const Point2 pa(u(rng) * o.width, u(rng) * o.height);
    const double depth = o.min_depth + u(rng) * (o.max_depth - o.min_depth);
    const Eigen::Vector3d X = depth * (K_inv * pa.homogeneous());
    const Eigen::Vector3d Xb = s.b_from_a.R * X + o.translation;
    if (Xb.z() <= 0.1) continue;
    const Point2 pb = (s.K * Xb).hnormalized();
    if (!inside(pb)) continue;
    s.X_a.push_back(X / std::max(o.translation.norm(), 1e-12));
    s.x_b_true.push_back(pb);
    s.x_a.push_back(pa + o.noise_px * Point2(noise(rng), noise(rng)));
    s.x_b.push_back(pb + o.noise_px * Point2(noise(rng), noise(rng)));
  }
  s.is_outlier.assign(s.x_a.size(), 0);
  const int num_outliers = static_cast<int>(std::lround(o.outlier_ratio * o.num_points));
  for (int k = 0; k < num_outliers; ++k) {
    const std::size_t i = static_cast<std::size_t>(k) * s.x_a.size() / num_outliers;
    Point2 pb;
    do {
      pb = Point2(u(rng) * o.width, u(rng) * o.height);
    } while (o.translation.norm() > 0 && sampson_distance(s.F, s.x_a[i], pb) < o.min_outlier_px);
    s.x_b[i] = pb;
    s.is_outlier[i] = 1;
  }
  s.kind.assign(s.x_a.size(), kRigid);
  for (std::size_t i = 0; i < s.x_a.size(); ++i)
    if (s.is_outlier[i]) s.kind[i] = kMismatch;
  // Non-rigid matches: a small displacement in a random direction, on matches not yet touched.
  const int num_nonrigid = static_cast<int>(std::lround(o.nonrigid_ratio * o.num_points));
  for (int k = 0, i = 0; k < num_nonrigid && i < static_cast<int>(s.x_a.size()); ++i) {
    if (s.is_outlier[i] || u(rng) > 2.0 * o.nonrigid_ratio) continue;
    const double angle = 2.0 * M_PI * u(rng);
    const double size = o.nonrigid_min_px + u(rng) * (o.nonrigid_max_px - o.nonrigid_min_px);
    s.x_b[i] += size * Point2(std::cos(angle), std::sin(angle));
    s.is_outlier[i] = 1;
    s.kind[i] = kNonRigid;
    ++k;
  }
  s.b_from_a = unit;
  return s;
}

// |R1 - R2|_F = 2 sqrt(2) sin(theta / 2): accurate near zero, where acos of the trace is not.
Eigen::Matrix3d focal_scaled(Eigen::Matrix3d K, double factor) {
  K(0, 0) *= factor;
  K(1, 1) *= factor;
  return K;
}

double rotation_error_deg(const Eigen::Matrix3d& R1, const Eigen::Matrix3d& R2) {
  const double s = std::min(1.0, (R1 - R2).norm() / (2.0 * std::sqrt(2.0)));
  return 2.0 * std::asin(s) * 180.0 / M_PI;
}

double direction_error_deg(const Eigen::Vector3d& t1, const Eigen::Vector3d& t2) {
  const Eigen::Vector3d a = t1.normalized(), b = t2.normalized();
  return std::atan2(a.cross(b).norm(), a.dot(b)) * 180.0 / M_PI;
}

}  // namespace synthetic
}  // namespace mvfilter
