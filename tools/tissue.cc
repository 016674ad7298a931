#include "tissue.h"

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

namespace mvfilter {
namespace tools {
namespace fs = std::filesystem;

bool intersect(const Surface& surf, const Vec3& origin, const Vec3& dir, Vec3* p) {
  double s = (surf.z0 - origin.z()) / dir.z();
  for (int it = 0; it < 20; ++it) {
    const Vec3 q = origin + s * dir;
    const double g = q.z() - surf.h(q.x(), q.y());
    const Vec2 gr = surf.grad(q.x(), q.y());
    const double dg = dir.z() - gr.x() * dir.x() - gr.y() * dir.y();
    if (std::abs(dg) < 1e-9) return false;
    const double step = g / dg;
    s -= step;
    if (std::abs(step) < 1e-10) break;
  }
  *p = origin + s * dir;
  return s > 0 && std::isfinite(s);
}

cv::Mat procedural_texture(std::mt19937_64& rng) {
  const int n = 1024;
  cv::Mat base(n, n, CV_32FC1);
  cv::Mat acc = cv::Mat::zeros(n, n, CV_32FC1);
  cv::RNG cvrng(static_cast<std::uint64_t>(rng()));
  // Multi-scale noise: tissue mottling.
  for (double sigma : {24.0, 9.0, 3.5, 1.2}) {
    cvrng.fill(base, cv::RNG::UNIFORM, -1.0, 1.0);
    cv::GaussianBlur(base, base, cv::Size(0, 0), sigma);
    double lo, hi;
    cv::minMaxLoc(base, &lo, &hi);
    acc += (base - lo) / (hi - lo + 1e-9) * (sigma > 5 ? 0.35 : 0.25);
  }
  cv::Mat img(n, n, CV_8UC3);
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      const float v = std::min(1.0f, acc.at<float>(y, x) * 0.9f);
      img.at<cv::Vec3b>(y, x) =
          cv::Vec3b(static_cast<uchar>(60 + 60 * v), static_cast<uchar>(50 + 80 * v),
                    static_cast<uchar>(150 + 100 * v));  // BGR: pink-red
    }
  // Vessels: dark red random walks of varying width.
  std::uniform_real_distribution<double> u(0, 1);
  for (int k = 0; k < 40; ++k) {
    cv::Point2d p(u(rng) * n, u(rng) * n);
    double heading = u(rng) * 2 * M_PI;
    const int width = 1 + static_cast<int>(u(rng) * 4);
    for (int step = 0; step < 60; ++step) {
      heading += (u(rng) - 0.5) * 0.6;
      const cv::Point2d q = p + cv::Point2d(std::cos(heading), std::sin(heading)) * 8.0;
      cv::line(img, p, q, cv::Scalar(40, 30, 110 + 40 * u(rng)), width, cv::LINE_AA);
      p = q;
    }
  }
  // Fat and connective-tissue blobs.
  for (int k = 0; k < 120; ++k)
    cv::circle(img, cv::Point(static_cast<int>(u(rng) * n), static_cast<int>(u(rng) * n)),
               2 + static_cast<int>(u(rng) * 9),
               cv::Scalar(90 + 60 * u(rng), 150 + 60 * u(rng), 210), cv::FILLED, cv::LINE_AA);
  cv::GaussianBlur(img, img, cv::Size(0, 0), 0.8);
  return img;
}

cv::Mat real_texture(std::mt19937_64& rng) {
  const char* env = std::getenv("MVFILTER_DATA");
  const fs::path root = env ? fs::path(env) : fs::path("../shared/data");
  std::vector<fs::path> frames;
  const fs::path rvim = root / "endo_laparoscopy_rvim" / "vid_0";
  const fs::path emdq = root / "endo_emdq_pairs";
  std::error_code ec;
  if (fs::is_directory(rvim, ec))
    for (const auto& e : fs::directory_iterator(rvim, ec)) frames.push_back(e.path());
  for (const char* f : {"HamlynData1.jpg", "liver1.jpg"})
    if (fs::is_regular_file(emdq / f, ec)) frames.push_back(emdq / f);
  std::sort(frames.begin(), frames.end());
  if (frames.empty()) return cv::Mat();
  const cv::Mat img = cv::imread(frames[rng() % frames.size()].string(), cv::IMREAD_COLOR);
  if (img.empty()) return img;
  cv::Mat big;
  cv::resize(img, big, cv::Size(1024, 1024), 0, 0, cv::INTER_CUBIC);
  return big;
}

cv::Vec3f sample(const cv::Mat& tex, double u, double v) {
  const double x = std::fmod(std::fmod(u, tex.cols) + tex.cols, tex.cols);
  const double y = std::fmod(std::fmod(v, tex.rows) + tex.rows, tex.rows);
  const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  const int x1 = (x0 + 1) % tex.cols, y1 = (y0 + 1) % tex.rows;
  const double fx = x - x0, fy = y - y0;
  cv::Vec3f out;
  for (int c = 0; c < 3; ++c)
    out[c] = static_cast<float>((1 - fx) * (1 - fy) * tex.at<cv::Vec3b>(y0, x0)[c] +
                                fx * (1 - fy) * tex.at<cv::Vec3b>(y0, x1)[c] +
                                (1 - fx) * fy * tex.at<cv::Vec3b>(y1, x0)[c] +
                                fx * fy * tex.at<cv::Vec3b>(y1, x1)[c]);
  return out;
}

cv::Vec3f tool_colour(const Vec2& local, double width) {
  const double across = local.y() / (width / 2);
  const double metal = 150 + 80 * std::sqrt(std::max(0.0, 1 - across * across));
  double v = metal;
  if (std::fmod(local.x(), 60.0) < 8) v *= 0.35;                                // rings
  if (std::fmod(local.x() + 23, 47.0) < 5 && std::abs(across) < 0.5) v *= 0.5;  // marks
  return cv::Vec3f(static_cast<float>(v), static_cast<float>(v), static_cast<float>(v * 0.97));
}

Tool tool_from_border(std::mt19937_64& rng, double min_width, double max_width) {
  std::uniform_real_distribution<double> u(0, 1);
  auto range = [&](double a, double b) { return a + (b - a) * u(rng); };
  const int side = static_cast<int>(u(rng) * 4);
  Vec2 base, towards(320 + range(-120, 120), 240 + range(-90, 90));
  if (side == 0) base = Vec2(range(0, 640), -5);
  if (side == 1) base = Vec2(645, range(0, 480));
  if (side == 2) base = Vec2(range(0, 640), 485);
  if (side == 3) base = Vec2(-5, range(0, 480));
  return {base, (towards - base).normalized(), (towards - base).norm() * range(0.6, 1.0),
          range(min_width, max_width)};
}

cv::Vec3f shade(const Surface& surface, const cv::Mat& texture, const Vec3& p, const Vec2& material,
                const Vec3& centre) {
  const double tex_scale = 1024.0 / (1.4 * surface.z0);  // texture pixels per world unit
  const cv::Vec3f albedo =
      sample(texture, material.x() * tex_scale + 512, material.y() * tex_scale + 512);
  const Vec2 g = surface.grad(p.x(), p.y());
  const Vec3 n = Vec3(g.x(), g.y(), -1).normalized();
  const Vec3 l = (centre - p).normalized();
  const double dist = (centre - p).norm();
  const double diffuse = std::max(0.0, n.dot(l));
  const double falloff = std::pow(surface.z0 * 0.9 / dist, 2);
  // Wet tissue: a sharp specular lobe, with the light at the camera.
  const double spec = std::pow(diffuse, 180) * 255;
  cv::Vec3f c;
  for (int k = 0; k < 3; ++k)
    c[k] = static_cast<float>(albedo[k] * (0.25 + 0.75 * diffuse) * falloff + spec);
  return c;
}

}  // namespace tools
}  // namespace mvfilter
