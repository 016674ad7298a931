// mvfilter_render OUT_DIR [--pairs N] [--seed S] [--texture auto|procedural|IMAGE]
//                         [--deformation mixed|large|spread] [--images-for K] [--jpeg]
//                         [--specular L] [--sequence N]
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
#include "rendered_sequence.h"
#include "report.h"
#include "tissue.h"

namespace mvfilter {
namespace tools {
namespace {
namespace fs = std::filesystem;

constexpr int kWidth = 640, kHeight = 480;
// A match whose B point is farther than this from where its A point truly went is a mismatch.
constexpr double kMismatchPx = 4.0;
// A match moved by the deformation by at least this (in B, pixels) is non-rigid.
constexpr double kNonRigidPx = 1.0;

struct Deformation {  // a tangential Gaussian displacement field, in B only
  Vec2 centre, shift;
  double radius;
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
  s.tool_a = tool_from_border(rng, 40, 70);
  const double ta = range(0, 2 * M_PI);
  s.tool_b =
      s.tool_a.moved(range(-4, 4) * M_PI / 180.0, Vec2(std::cos(ta), std::sin(ta)) * range(8, 25));
  // The other cases replace the regions drawn above with their own, drawn from another stream,
  // so that every other draw of the scene (surface, motion, instrument, texture, noise) is the
  // mixed case's.
  if (deformation != DeformationCase::kMixed) special_deformation(deformation, seed, &s);
  return s;
}

cv::Mat render(const Scene& s, const cv::Mat& texture, bool image_b, std::mt19937_64& rng) {
  const Eigen::Matrix3d K_inv = s.K.inverse();
  const Eigen::Matrix3d Rt = s.b_from_a.R.transpose();
  const Vec3 centre = image_b ? Vec3(-Rt * s.t_metric) : Vec3::Zero();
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
          c = shade(s.surface, texture, p, m, centre);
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

// --sequence: the frames of a rendered video, its K and what mvfilter_evaluate --track needs to
// make the same scene again.
int render_sequence(const std::string& out_dir, std::uint64_t seed, int frames) {
  make_output_folder(out_dir, "OUT_DIR");
  const fs::path out(out_dir);
  fs::create_directories(out / "frames");
  const RenderedSequence s = make_rendered_sequence(seed, frames);
  for (int k = 0; k < frames; ++k) {
    char name[32];
    std::snprintf(name, sizeof name, "frame_%03d.png", k);
    write_image_atomic((out / "frames" / name).string(), ".png", render_frame(s, k));
  }
  write_file_atomic((out / "K.txt").string(), format_intrinsics(s.K));
  std::string poses = "# frame, then camera_from_world: R row-major (9 numbers) and t (3)\n";
  for (int k = 0; k < frames; ++k) {
    const Pose& p = s.camera_from_world[static_cast<std::size_t>(k)];
    char line[512];
    std::snprintf(line, sizeof line,
                  "%d %.12g %.12g %.12g %.12g %.12g %.12g %.12g %.12g %.12g %.12g %.12g %.12g\n", k,
                  p.R(0, 0), p.R(0, 1), p.R(0, 2), p.R(1, 0), p.R(1, 1), p.R(1, 2), p.R(2, 0),
                  p.R(2, 1), p.R(2, 2), p.t.x(), p.t.y(), p.t.z());
    poses += line;
  }
  write_file_atomic((out / "poses.txt").string(), poses);
  const Json j = {{"format", kRenderedSequenceFormat}, {"seed", seed}, {"frames", frames}};
  write_file_atomic((out / "sequence.json").string(), j.dump(2) + "\n");
  std::fprintf(stderr, "%s: %d frames, %zu deformation regions, seed %llu\n", out_dir.c_str(),
               frames, s.regions.size(), static_cast<unsigned long long>(seed));
  return kExitOk;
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
  int sequence_frames = 0;
  app.add_option("--sequence", sequence_frames,
                 "instead of pairs: one video of N frames (>= 2) with known truth, OUT_DIR/frames/ "
                 "frame_000.png ..., K.txt, poses.txt and sequence.json, for mvfilter_track and "
                 "mvfilter_evaluate --track (tools/rendered_sequence.h)")
      ->check(CLI::Range(2, 10000));
  parse(app, argc, argv);
  if (sequence_frames > 0) return render_sequence(out_dir, seed, sequence_frames);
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
