// The rendered tissue shared by the pair renderer (mvfilter_render) and the sequence renderer:
// a gently curved, textured surface Z = h(X, Y), lit by a light at the camera (a diffuse term, a
// sharp specular lobe and a fall-off with the square of the distance), and an instrument drawn as
// a 2D shaft over the image.
#ifndef MVFILTER_TOOLS_TISSUE_H_
#define MVFILTER_TOOLS_TISSUE_H_

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <opencv2/core.hpp>
#include <random>

namespace mvfilter {
namespace tools {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;

struct Surface {  // Z = h(X, Y) in the first camera's frame
  double z0, kappa, amp, w1, w2, p1, p2;
  double h(double x, double y) const {
    return z0 - kappa * (x * x + y * y) + amp * std::sin(w1 * x + p1) * std::cos(w2 * y + p2);
  }
  Vec2 grad(double x, double y) const {
    return Vec2(-2 * kappa * x + amp * w1 * std::cos(w1 * x + p1) * std::cos(w2 * y + p2),
                -2 * kappa * y - amp * w2 * std::sin(w1 * x + p1) * std::sin(w2 * y + p2));
  }
};

struct Tool {      // a shaft entering from the border, drawn in 2D in each image
  Vec2 base, dir;  // base point and unit axis (towards the tip)
  double length, width;
  bool contains(const Vec2& x, Vec2* local = nullptr) const {
    const Vec2 d = x - base;
    const double along = d.dot(dir), across = d.x() * -dir.y() + d.y() * dir.x();
    if (local) *local = Vec2(along, across);
    return along >= 0 && along <= length && std::abs(across) <= width / 2;
  }
  Tool moved(double angle, const Vec2& shift) const {
    const Eigen::Rotation2Dd r(angle);
    Tool t = *this;
    t.base = base + shift;
    t.dir = r * dir;
    return t;
  }
};

// A shaft entering the 640x480 image from a random border towards the middle, as long as 0.6-1.0
// of that way and min_width-max_width px wide, drawn from rng.
Tool tool_from_border(std::mt19937_64& rng, double min_width, double max_width);

// Ray origin + s dir against the surface; false when it misses.
bool intersect(const Surface& surf, const Vec3& origin, const Vec3& dir, Vec3* p);

// Tissue-like texture drawn from rng (1024 x 1024, BGR).
cv::Mat procedural_texture(std::mt19937_64& rng);

// A real surgical frame from the shared data ($MVFILTER_DATA, default ../shared/data), read at
// run time and resized to 1024 x 1024; empty when none is available.
cv::Mat real_texture(std::mt19937_64& rng);

// Bilinear texture lookup, wrapping around.
cv::Vec3f sample(const cv::Mat& tex, double u, double v);

// Tool appearance in its own frame (along, across): brushed metal with rings and marks, so that
// it has ORB corners that move with it.
cv::Vec3f tool_colour(const Vec2& local, double width);

// The colour of surface point p showing the texture's material point `material` (surface X, Y),
// seen from a camera at `centre` that carries the light.
cv::Vec3f shade(const Surface& surface, const cv::Mat& texture, const Vec3& p, const Vec2& material,
                const Vec3& centre);

}  // namespace tools
}  // namespace mvfilter

#endif  // MVFILTER_TOOLS_TISSUE_H_
