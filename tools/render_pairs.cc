// mvfilter_render OUT_DIR [--pairs N] [--seed S] [--texture auto|procedural|IMAGE]
//                         [--deformation mixed|large|spread] [--images-for K] [--jpeg]
//                         [--specular L]
//
// Renders annotated pairs with known truth: a textured, gently curved organ-like surface seen by
// two pinhole cameras (lateral, forward or mixed motion, 0.5-4 deg of rotation), non-rigid
// deformation (--deformation: "mixed", the default, one to three regions of 40-90 px moving 2-6
// px; "large", one region that moves a third to a half of the view; "spread", eight to fourteen
// small regions moving 1.5-3 px), an independently moving instrument in front of the surface,
// specular highlights, light falling off with depth, and sensor noise. Then ORB matching
// (mvfilter::match_orb) and labels from the truth: mismatch, nonrigid, tool or rigid, with each
// match's true epipolar offset. Output: one pair folder per pair in the annotated-pair format,
// plus pose.txt (the true b_from_a).
//
// Textures: "procedural" (the default) draws tissue-like texture from the seed, so a seed gives
// the same pairs wherever it runs. "auto" reads a real surgical frame from $MVFILTER_DATA
// (default ../shared/data) at run time and falls back to procedural when none is there. Never
// commit pairs made from third-party frames.
#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <string>
#include <vector>

#include "annotated_pair.h"
#include "cli.h"
#include "drawing.h"
#include "mvfilter/essential.h"
#include "mvfilter/matching.h"
#include "report.h"

namespace mvfilter {
namespace tools {
namespace {
namespace fs = std::filesystem;

constexpr int kWidth = 640, kHeight = 480;
// A match whose B point is farther than this from where its A point truly went is a mismatch.
constexpr double kMismatchPx = 4.0;
// A match moved by the deformation by at least this (in B, pixels) is non-rigid.
constexpr double kNonRigidPx = 1.0;

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;

struct Surface {  // Z = h(X, Y) in camera A's frame
  double z0, kappa, amp, w1, w2, p1, p2;
  double h(double x, double y) const {
    return z0 - kappa * (x * x + y * y) + amp * std::sin(w1 * x + p1) * std::cos(w2 * y + p2);
  }
  Vec2 grad(double x, double y) const {
    return Vec2(-2 * kappa * x + amp * w1 * std::cos(w1 * x + p1) * std::cos(w2 * y + p2),
                -2 * kappa * y - amp * w2 * std::sin(w1 * x + p1) * std::sin(w2 * y + p2));
  }
};

struct Deformation {  // a tangential Gaussian displacement field, in B only
  Vec2 centre, shift;
  double radius;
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

struct Scene {
  Eigen::Matrix3d K;
  Pose b_from_a;  // unit t after generation
  Vec3 t_metric;  // t before normalisation
  Surface surface;
  std::vector<Deformation> deformations;
  Tool tool_a, tool_b;
  std::string motion;
  double rotation_deg;
};

Vec2 deformation_at(const Scene& s, const Vec2& p) {
  Vec2 d = Vec2::Zero();
  for (const Deformation& k : s.deformations)
    d += k.shift * std::exp(-(p - k.centre).squaredNorm() / (k.radius * k.radius));
  return d;
}

// Ray origin + s dir against the surface; false when it misses.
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

// A real surgical frame from the shared data, read at run time; empty when none is available.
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

// What the deformation of a scene looks like (--deformation).
enum class DeformationCase {
  kMixed,   // one to three regions, 40-90 px wide, moving 2-6 px
  kLarge,   // one region whose displacement of >= 1 px covers a third to a half of the view
  kSpread,  // eight to fourteen regions, 15-35 px wide, moving 1.5-3 px
};

Vec2 project_b(const Scene& s, const Vec3& p_a) {
  return (s.K * (s.b_from_a.R * p_a + s.t_metric)).hnormalized();
}

// Where the material at surface point p (camera A's frame) sits when B is taken: the point q on
// the surface with q - d(q) = p in surface coordinates.
Vec3 deformed_point(const Scene& s, const Vec3& p) {
  const Vec2 m(p.x(), p.y());
  Vec2 q = m;
  for (int it = 0; it < 10; ++it) q = m + deformation_at(s, q);
  return Vec3(q.x(), q.y(), s.surface.h(q.x(), q.y()));
}

// The share of camera A's view of the surface (a 32 x 24 grid of pixels) whose projection in B
// the deformation moves by at least kNonRigidPx: the non-rigid share of the surface's matches.
double nonrigid_share(const Scene& s) {
  int seen = 0, moved = 0;
  const Eigen::Matrix3d K_inv = s.K.inverse();
  for (int gy = 0; gy < 24; ++gy)
    for (int gx = 0; gx < 32; ++gx) {
      Vec3 p;
      if (!intersect(s.surface, Vec3::Zero(),
                     K_inv * Vec3((gx + 0.5) * kWidth / 32.0, (gy + 0.5) * kHeight / 24.0, 1.0),
                     &p))
        continue;
      const Vec2 rigid = project_b(s, p), truth = project_b(s, deformed_point(s, p));
      if (!(truth.x() >= 0 && truth.x() < kWidth && truth.y() >= 0 && truth.y() < kHeight))
        continue;
      ++seen;
      moved += (truth - rigid).norm() >= kNonRigidPx;
    }
  return seen > 0 ? static_cast<double>(moved) / seen : 0.0;
}

// The regions of the large and spread cases, drawn from their own stream (`seed`), into s.
void special_deformation(DeformationCase kind, std::uint64_t seed, Scene* s) {
  std::mt19937_64 rng(seed ^ 0x9e3779b97f4a7c15ull);
  std::uniform_real_distribution<double> u(0, 1);
  auto range = [&](double a, double b) { return a + (b - a) * u(rng); };
  const double scale = s->surface.z0 / 520.0;  // world units per pixel at depth z0
  s->deformations.clear();
  if (kind == DeformationCase::kLarge) {
    // One region, its radius set by bisection so that it moves the drawn share of the view.
    const double a = range(0, 2 * M_PI), peak = range(2.0, 6.0), share = range(1.0 / 3.0, 0.5);
    s->deformations.push_back({Vec2(range(-80, 80) * scale, range(-60, 60) * scale),
                               Vec2(std::cos(a), std::sin(a)) * peak * scale, 0.0});
    double lo = 10.0, hi = 600.0;
    for (int it = 0; it < 30; ++it) {
      s->deformations[0].radius = 0.5 * (lo + hi) * scale;
      (nonrigid_share(*s) < share ? lo : hi) = 0.5 * (lo + hi);
    }
  } else if (kind == DeformationCase::kSpread) {
    const int count = 8 + static_cast<int>(u(rng) * 7);
    for (int k = 0; k < count; ++k) {
      const double a = range(0, 2 * M_PI);
      s->deformations.push_back({Vec2(range(-300, 300) * scale, range(-220, 220) * scale),
                                 Vec2(std::cos(a), std::sin(a)) * range(1.5, 3.0) * scale,
                                 range(15, 35) * scale});
    }
  }
}

Scene make_scene(std::mt19937_64& rng, int index, DeformationCase deformation, std::uint64_t seed) {
  std::uniform_real_distribution<double> u(0, 1);
  auto range = [&](double a, double b) { return a + (b - a) * u(rng); };
  Scene s;
  s.K << 520, 0, 320, 0, 520, 240, 0, 0, 1;
  s.surface = {range(8, 12),    range(0.004, 0.015), range(0.1, 0.3), range(0.3, 0.7),
               range(0.3, 0.7), range(0, 6.3),       range(0, 6.3)};
  // Motion: lateral, forward or mixed, cycled so that every dataset has all three.
  const char* kinds[] = {"lateral", "forward", "mixed"};
  s.motion = kinds[index % 3];
  const double baseline = range(0.35, 0.8);
  Vec3 dir;
  if (s.motion == std::string("lateral")) {
    const double a = range(0, 2 * M_PI);
    dir = Vec3(std::cos(a), std::sin(a), range(-0.05, 0.05));
  } else if (s.motion == std::string("forward")) {
    dir = Vec3(range(-0.15, 0.15), range(-0.15, 0.15), u(rng) < 0.5 ? 1.0 : -1.0);
  } else {
    const double a = range(0, 2 * M_PI);
    dir = Vec3(std::cos(a), std::sin(a), range(-1.0, 1.0));
  }
  s.t_metric = baseline * dir.normalized() * (s.motion == std::string("forward") ? 2.0 : 1.0);
  s.rotation_deg = range(0.5, 4.0);
  Vec3 axis(range(-1, 1), range(-1, 1), range(-0.3, 0.3));
  s.b_from_a.R =
      Eigen::AngleAxisd(s.rotation_deg * M_PI / 180.0, axis.normalized()).toRotationMatrix();
  s.b_from_a.t = s.t_metric.normalized();
  // Deformation regions, on the visible part of the surface (about +-0.6 z0 wide).
  const int regions = 1 + static_cast<int>(u(rng) * 3);
  for (int k = 0; k < regions; ++k) {
    const double scale = s.surface.z0 / 520.0;  // world units per pixel at depth z0
    const double a = range(0, 2 * M_PI), px = range(2.0, 6.0);
    s.deformations.push_back({Vec2(range(-250, 250) * scale, range(-180, 180) * scale),
                              Vec2(std::cos(a), std::sin(a)) * px * scale, range(40, 90) * scale});
  }
  // The instrument enters from a random border and moves independently between the frames.
  const int side = static_cast<int>(u(rng) * 4);
  Vec2 base, towards(320 + range(-120, 120), 240 + range(-90, 90));
  if (side == 0) base = Vec2(range(0, 640), -5);
  if (side == 1) base = Vec2(645, range(0, 480));
  if (side == 2) base = Vec2(range(0, 640), 485);
  if (side == 3) base = Vec2(-5, range(0, 480));
  s.tool_a = {base, (towards - base).normalized(), (towards - base).norm() * range(0.6, 1.0),
              range(40, 70)};
  const double ta = range(0, 2 * M_PI);
  s.tool_b =
      s.tool_a.moved(range(-4, 4) * M_PI / 180.0, Vec2(std::cos(ta), std::sin(ta)) * range(8, 25));
  // The other cases replace the regions drawn above with their own, drawn from another stream,
  // so that every other draw of the scene (surface, motion, instrument, texture, noise) is the
  // mixed case's.
  if (deformation != DeformationCase::kMixed) special_deformation(deformation, seed, &s);
  return s;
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

// Tool appearance in its own frame (along, across): brushed metal with rings and marks, so that
// it has ORB corners that move with it.
cv::Vec3f tool_colour(const Vec2& local, double width) {
  const double across = local.y() / (width / 2);
  const double metal = 150 + 80 * std::sqrt(std::max(0.0, 1 - across * across));
  double v = metal;
  if (std::fmod(local.x(), 60.0) < 8) v *= 0.35;                                // rings
  if (std::fmod(local.x() + 23, 47.0) < 5 && std::abs(across) < 0.5) v *= 0.5;  // marks
  return cv::Vec3f(static_cast<float>(v), static_cast<float>(v), static_cast<float>(v * 0.97));
}

cv::Mat render(const Scene& s, const cv::Mat& texture, bool image_b, std::mt19937_64& rng) {
  const Eigen::Matrix3d K_inv = s.K.inverse();
  const Eigen::Matrix3d Rt = s.b_from_a.R.transpose();
  const Vec3 centre = image_b ? Vec3(-Rt * s.t_metric) : Vec3::Zero();
  const double tex_scale = 1024.0 / (1.4 * s.surface.z0);  // texture pixels per world unit
  const Tool& tool = image_b ? s.tool_b : s.tool_a;
  std::normal_distribution<float> noise(0.0f, 2.0f);
  cv::Mat img(kHeight, kWidth, CV_8UC3);
  for (int y = 0; y < kHeight; ++y)
    for (int x = 0; x < kWidth; ++x) {
      cv::Vec3f c;
      Vec2 local;
      if (tool.contains(Vec2(x, y), &local)) {
        c = tool_colour(local, tool.width);
      } else {
        Vec3 ray = K_inv * Vec3(x, y, 1);
        if (image_b) ray = Rt * ray;
        Vec3 p;
        if (!intersect(s.surface, centre, ray, &p)) {
          c = cv::Vec3f(0, 0, 0);
        } else {
          Vec2 m(p.x(), p.y());
          if (image_b) m -= deformation_at(s, m);
          const cv::Vec3f albedo =
              sample(texture, m.x() * tex_scale + 512, m.y() * tex_scale + 512);
          const Vec2 g = s.surface.grad(p.x(), p.y());
          const Vec3 n = Vec3(g.x(), g.y(), -1).normalized();
          const Vec3 l = (centre - p).normalized();
          const double dist = (centre - p).norm();
          const double diffuse = std::max(0.0, n.dot(l));
          const double falloff = std::pow(s.surface.z0 * 0.9 / dist, 2);
          // Wet tissue: a sharp specular lobe, with the light at the camera.
          const double spec = std::pow(diffuse, 180) * 255;
          for (int k = 0; k < 3; ++k)
            c[k] = static_cast<float>(albedo[k] * (0.25 + 0.75 * diffuse) * falloff + spec);
        }
      }
      cv::Vec3b& out = img.at<cv::Vec3b>(y, x);
      for (int k = 0; k < 3; ++k) out[k] = cv::saturate_cast<uchar>(c[k] + noise(rng));
    }
  return img;
}

// Labels one match from the truth; returns the kind and fills the true epipolar offset.
std::string label(const Scene& s, const Eigen::Matrix3d& F, const Point2& xa, const Point2& xb,
                  double* epi_offset) {
  const Eigen::Vector3d l = F * xa.homogeneous();
  *epi_offset = std::abs(l.dot(xb.homogeneous())) / std::hypot(l.x(), l.y());
  if (s.tool_a.contains(xa)) return "tool";
  Vec3 p;
  if (!intersect(s.surface, Vec3::Zero(), s.K.inverse() * xa.homogeneous(), &p)) return "mismatch";
  const Vec2 truth = project_b(s, deformed_point(s, p)), rigid = project_b(s, p);
  const bool visible = truth.x() >= 0 && truth.x() < kWidth && truth.y() >= 0 &&
                       truth.y() < kHeight && !s.tool_b.contains(truth);
  if (!visible || (xb - truth).norm() > kMismatchPx) return "mismatch";
  if ((truth - rigid).norm() >= kNonRigidPx) return "nonrigid";
  return "rigid";
}

int run(int argc, char** argv) {
  CLI::App app(
      "Renders annotated pairs with known truth (organ-like surface, deformation, an instrument,\n"
      "highlights), matches them with ORB and labels every match from the truth.",
      "mvfilter_render");
  std::string out_dir, texture_mode = "procedural", deformation_name = "mixed";
  int pairs = 8, images_for = -1;
  std::uint64_t seed = 1;
  bool jpeg = false;
  app.add_option("OUT_DIR", out_dir, "the folder to write the pair folders into")->required();
  app.add_option("--pairs", pairs, "number of pairs")->capture_default_str();
  app.add_option("--seed", seed, "scene seed: the same seed gives the same pairs")
      ->capture_default_str();
  app.add_option("--texture", texture_mode,
                 "procedural (drawn from the seed), auto (a real frame from $MVFILTER_DATA or "
                 "../shared/data, else procedural), or an image file")
      ->capture_default_str();
  app.add_option("--deformation", deformation_name,
                 "mixed (one to three regions of 40-90 px moving 2-6 px), large (one region moving "
                 "a third to a half of the view) or spread (eight to fourteen regions of 15-35 px "
                 "moving 1.5-3 px)")
      ->check(CLI::IsMember({"mixed", "large", "spread"}))
      ->capture_default_str();
  app.add_option("--images-for", images_for, "write a.png/b.png for the first K pairs only")
      ->default_str("all");
  app.add_flag("--jpeg", jpeg, "write the images as JPEG (quality 90) instead of PNG");
  MatchingOptions matching;
  app.add_option("--specular", matching.specular_level,
                 "detect no keypoint within a few pixels of a pixel this bright or brighter (a "
                 "glint; grey levels, 0 = no such test)")
      ->check(CLI::Range(0, 255))
      ->capture_default_str();
  parse(app, argc, argv);
  if (images_for < 0) images_for = pairs;
  if (pairs < 1 || pairs > 10000) throw UsageError("--pairs must be in [1, 10000]");
  const DeformationCase deformation = deformation_name == "large"    ? DeformationCase::kLarge
                                      : deformation_name == "spread" ? DeformationCase::kSpread
                                                                     : DeformationCase::kMixed;
  const fs::path out(out_dir);
  make_output_folder(out_dir, "OUT_DIR");
  for (int i = 0; i < pairs; ++i) {
    const std::uint64_t pair_seed =
        static_cast<std::uint64_t>(seed) * 1000003ull + static_cast<std::uint64_t>(i);
    std::mt19937_64 rng(pair_seed);
    const Scene s = make_scene(rng, i, deformation, pair_seed);
    cv::Mat texture;
    std::string texture_name = "procedural";
    if (texture_mode == "auto") {
      texture = real_texture(rng);
      if (!texture.empty()) texture_name = "real frame";
    } else if (texture_mode != "procedural") {
      texture = cv::imread(texture_mode, cv::IMREAD_COLOR);
      if (texture.empty()) throw FormatError(texture_mode, 0, "cannot read texture image");
      cv::resize(texture, texture, cv::Size(1024, 1024), 0, 0, cv::INTER_CUBIC);
      texture_name = texture_mode;
    }
    if (texture.empty()) texture = procedural_texture(rng);
    const cv::Mat a = render(s, texture, false, rng), b = render(s, texture, true, rng);
    const MatchResult m = match_orb(a, b, matching);
    const Eigen::Matrix3d F = fundamental_from_essential(essential_from_pose(s.b_from_a), s.K);

    AnnotatedPair pair;
    pair.x_a = m.x_a;
    pair.x_b = m.x_b;
    pair.distance = m.distances;
    pair.noise_scale = m.noise_scales;
    int counts[4] = {0, 0, 0, 0};
    for (std::size_t k = 0; k < m.x_a.size(); ++k) {
      double offset;
      const std::string kind = label(s, F, m.x_a[k], m.x_b[k], &offset);
      pair.kind.push_back(kind);
      pair.outlier.push_back(kind == "rigid" ? 0 : 1);
      pair.epi_offset.push_back(offset);
      counts[kind == "rigid" ? 0 : kind == "mismatch" ? 1 : kind == "nonrigid" ? 2 : 3]++;
    }
    char name[32];
    std::snprintf(name, sizeof name, "pair_%03d", i);
    const fs::path dir = out / name;
    fs::create_directories(dir);
    write_file_atomic((dir / "K.txt").string(), format_intrinsics(s.K));
    write_file_atomic((dir / "matches.csv").string(), format_matches_csv(pair));
    char pose[512];
    const Eigen::Matrix3d& R = s.b_from_a.R;
    std::snprintf(pose, sizeof pose,
                  "%.12f %.12f %.12f\n%.12f %.12f %.12f\n%.12f %.12f %.12f\n%.12f %.12f %.12f\n",
                  R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0), R(2, 1), R(2, 2),
                  s.b_from_a.t.x(), s.b_from_a.t.y(), s.b_from_a.t.z());
    write_file_atomic((dir / "pose.txt").string(), pose);
    char info[256];
    std::snprintf(info, sizeof info,
                  "motion %s\nrotation_deg %.3f\nbaseline %.3f\ndepth %.2f\ndeformation %s\n"
                  "deformation_regions %zu\ntexture %s\n",
                  s.motion.c_str(), s.rotation_deg, s.t_metric.norm(), s.surface.z0,
                  deformation_name.c_str(), s.deformations.size(), texture_name.c_str());
    write_file_atomic((dir / "scene.txt").string(), info);
    if (i < images_for) {
      const std::string ext = jpeg ? ".jpg" : ".png";
      write_image_atomic((dir / ("a" + ext)).string(), ext, a);
      write_image_atomic((dir / ("b" + ext)).string(), ext, b);
    }
    std::fprintf(
        stderr, "%s: %s, %.1f deg, %zu matches: %d rigid, %d mismatch, %d nonrigid, %d tool (%s)\n",
        name, s.motion.c_str(), s.rotation_deg, m.x_a.size(), counts[0], counts[1], counts[2],
        counts[3], texture_name.c_str());
  }
  return kExitOk;
}

}  // namespace
}  // namespace tools
}  // namespace mvfilter

int main(int argc, char** argv) {
  return mvfilter::tools::run_tool("mvfilter_render", mvfilter::tools::run, argc, argv);
}
