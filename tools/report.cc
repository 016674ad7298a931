#include "report.h"

#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <vector>

#include "annotated_pair.h"

namespace mvfilter {
namespace tools {
namespace fs = std::filesystem;
namespace {

template <int Rows, int Cols>
std::vector<double> row_major(const Eigen::Matrix<double, Rows, Cols>& m) {
  std::vector<double> v;
  for (int r = 0; r < Rows; ++r)
    for (int c = 0; c < Cols; ++c) v.push_back(m(r, c));
  return v;
}

}  // namespace

Json document_head(const std::string& tool, const std::string& mode, const Options& options) {
  Json j;
  j["schema_version"] = kJsonSchemaVersion;
  j["tool"] = tool;
  j["mode"] = mode;
  j["seed"] = options.epipolar.ransac.seed;
  j["epsilon_px"] = options.epipolar.epsilon_px;
  j["focal_mode"] = to_string(options.focal.mode);
  return j;
}

namespace {

// Selection::rival: null, or its support and geometry.
Json rival_json(const Selection& s) {
  if (!s.rival) return nullptr;
  return {{"support", s.rival->support},
          {"R", row_major(s.rival->R)},
          {"t", row_major(s.rival->t)},
          {"F", row_major(s.rival->F)}};
}

// The focal-length estimate (Selection::focal), or null when none was made. Infinite or NaN
// numbers are written as null.
Json focal_json(const Selection& s) {
  const FocalEstimate& f = s.focal;
  if (!f.estimated) return nullptr;
  const auto number = [](double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); };
  return {{"used", f.used},
          {"observable", f.observable},
          {"focal_px", number(f.focal_px)},
          {"sd_log", number(f.sd_log)},
          {"evidence", number(f.evidence)},
          {"least_quadrant_evidence", number(f.least_quadrant_evidence)},
          {"explained_share", number(f.explained_share)}};
}

// The refined pose's sd (RefineResult's covariance), degrees; null without one.
Json sd_json(const Selection& s, double sd_deg) {
  return s.refine.has_covariance ? Json(sd_deg) : Json(nullptr);
}

}  // namespace

std::string pose_sd_text(const Selection& s) {
  if (!s.refine.has_covariance) return "";
  char text[96];
  std::snprintf(text, sizeof text, "; rotation sd %.3f deg, translation sd %.2f deg",
                s.refine.rotation_sd_deg, s.refine.translation_sd_deg);
  return text;
}

Json selection_json(const Selection& s, const Eigen::Matrix3d& K, const Eigen::Matrix3d* K_b) {
  Json j;
  j["K"] = row_major(K);
  if (K_b) j["K_b"] = row_major(*K_b);
  j["status"] = to_string(s.status);
  j["R"] = row_major(s.R);
  j["t"] = row_major(s.t);
  j["F"] = row_major(s.F);
  j["E"] = row_major(s.E);
  j["epipole"] = row_major(s.epipole);
  j["calibration"] = to_string(s.calibration);
  j["K_used"] = row_major(s.K);
  j["focal"] = focal_json(s);
  j["rotation_sd_deg"] = sd_json(s, s.refine.rotation_sd_deg);
  j["translation_sd_deg"] = sd_json(s, s.refine.translation_sd_deg);
  j["pose_covariance"] = s.refine.has_covariance
                             ? Json{{"rotation", row_major(s.refine.rotation_covariance)},
                                    {"translation", row_major(s.refine.translation_covariance)}}
                             : Json(nullptr);
  j["gate_px"] = s.epsilon_px;
  j["sigma_px"] = s.sigma_px;
  j["lambda"] = s.lambda;
  const StageCounts& c = s.counts;
  j["counts"] = {{"matches", c.matches},
                 {"epipolar_inliers", c.epipolar_inliers},
                 {"in_front", c.in_front},
                 {"kept", c.kept},
                 {"rejected_epipolar", c.rejected_epipolar},
                 {"rejected_motion_vector", c.rejected_motion_vector},
                 {"rejected_coherent", c.rejected_coherent},
                 {"rejected_depth", c.rejected_depth},
                 {"undetermined", c.undetermined}};
  j["ransac_iterations"] = s.ransac.iterations;
  j["rival"] = rival_json(s);
  j["time_ms"] = s.time_ms;
  std::vector<int> outlier;
  std::vector<std::string> verdict;
  outlier.reserve(s.inlier_mask.size());
  verdict.reserve(s.verdicts.size());
  for (std::uint8_t k : s.inlier_mask) outlier.push_back(k ? 0 : 1);
  for (Verdict v : s.verdicts) verdict.emplace_back(to_string(v));
  j["outlier"] = outlier;
  j["verdict"] = verdict;
  j["group_offset_px"] = s.group_offset_px;  // NaN, written as null, where not coherent_motion
  return j;
}

Json frame_json(const FrameResult& r, const FrameTimes& times, const FrameJsonOptions& options) {
  Json j;
  j["frame"] = r.frame;
  if (r.reference < 0) {
    j["reference"] = nullptr;
    j["keypoints"] = r.num_keypoints;
    if (options.specular) j["specular_pixels"] = r.specular_pixels;
  } else {
    const Selection& s = r.selection;
    j["reference"] = r.reference;
    j["references_tried"] = r.references_tried;
    j["status"] = to_string(s.status);
    j["calibration"] = to_string(s.calibration);
    j["focal"] = focal_json(s);
    j["motion_vector_test"] = r.motion_vector_tested;
    j["keypoints"] = r.num_keypoints;
    if (options.specular) j["specular_pixels"] = r.specular_pixels;
    j["N"] = s.counts.matches;
    j["kept"] = s.counts.kept;
    j["rejected"] = {{"epipolar", s.counts.rejected_epipolar},
                     {"motion_vector", s.counts.rejected_motion_vector},
                     {"coherent_motion", s.counts.rejected_coherent},
                     {"depth", s.counts.rejected_depth},
                     {"undetermined", s.counts.undetermined}};
    j["R"] = row_major(s.R);
    j["t"] = row_major(s.t);
    j["rotation_sd_deg"] = sd_json(s, s.refine.rotation_sd_deg);
    j["translation_sd_deg"] = sd_json(s, s.refine.translation_sd_deg);
    j["sigma_px"] = s.sigma_px;
    j["gate_px"] = s.epsilon_px;
    j["lambda"] = s.lambda;
    j["rival_support"] = s.rival ? Json(s.rival->support) : Json(nullptr);
    j["tracked"] = r.tracked;
    j["flipped"] = r.flipped;
    if (options.matches) {
      // Back to the input frame's pixel centres: x = (x_scaled + 0.5) / scale - 0.5.
      const auto input_px = [&options](double v) {
        return std::round(((v + 0.5) / options.scale - 0.5) * 100.0) / 100.0;
      };
      Json matches = Json::array(), verdicts = Json::array();
      const MatchResult& m = r.matches;
      for (std::size_t i = 0; i < m.x_a.size(); ++i) {
        matches.push_back({input_px(m.x_a[i].x()), input_px(m.x_a[i].y()), input_px(m.x_b[i].x()),
                           input_px(m.x_b[i].y())});
        verdicts.push_back(to_string(s.verdicts[i]));
      }
      j["matches"] = std::move(matches);
      j["verdict"] = std::move(verdicts);
    }
  }
  j["ms"] = {{"read", times.read_ms},
             {"detect", times.detect_ms},
             {"match", r.match_ms},
             {"select", r.select_ms},
             {"write", times.write_ms}};
  return j;
}

void write_json_atomic(const std::string& path, const Json& document) {
  write_file_atomic(path, document.dump(2) + "\n");
}

AnnotatedPair verdicts_as_pair(const Points2& x_a, const Points2& x_b, const Selection& s,
                               const MatchPriors& priors) {
  AnnotatedPair out;
  out.x_a = x_a;
  out.x_b = x_b;
  out.outlier.resize(x_a.size());
  out.kind.resize(x_a.size());
  for (std::size_t i = 0; i < x_a.size(); ++i) {
    out.outlier[i] = s.inlier_mask[i] ? 0 : 1;
    out.kind[i] = to_string(s.verdicts[i]);
  }
  out.distance = priors.distances;
  out.noise_scale = priors.noise_scales;
  return out;
}

void check_output_path(const std::string& path, const std::string& what) {
  const fs::path p(path);
  if (path.empty()) throw FormatError(what, 0, "empty path");
  std::error_code ec;
  if (fs::is_directory(p, ec)) throw FormatError(path, 0, what + ": is a folder, not a file");
  if (fs::exists(p, ec) && !fs::is_regular_file(p, ec)) {  // a device or pipe, written in place
    if (::access(p.c_str(), W_OK) != 0)
      throw FormatError(path, 0, what + ": cannot write: " + std::strerror(errno));
    return;
  }
  const fs::path dir = p.parent_path().empty() ? fs::path(".") : p.parent_path();
  if (!fs::exists(dir, ec))
    throw FormatError(path, 0, what + ": cannot write: folder " + dir.string() + " does not exist");
  if (!fs::is_directory(dir, ec))
    throw FormatError(path, 0, what + ": cannot write: " + dir.string() + " is not a folder");
  if (::access(dir.c_str(), W_OK | X_OK) != 0)
    throw FormatError(path, 0,
                      what + ": cannot write in " + dir.string() + ": " + std::strerror(errno));
  if (fs::exists(p, ec) && ::access(p.c_str(), W_OK) != 0)
    throw FormatError(path, 0, what + ": cannot write: " + std::strerror(errno));
}

void make_output_folder(const std::string& path, const std::string& what) {
  if (path.empty()) throw FormatError(what, 0, "empty path");
  std::error_code ec;
  // The nearest part of the path that exists must be a folder that can be written in.
  fs::path existing = fs::absolute(fs::path(path), ec);
  while (!existing.empty() && !fs::exists(existing, ec) && existing != existing.parent_path())
    existing = existing.parent_path();
  if (!fs::is_directory(existing, ec))
    throw FormatError(path, 0, what + ": " + existing.string() + " is a file, not a folder");
  if (::access(existing.c_str(), W_OK | X_OK) != 0)
    throw FormatError(
        path, 0, what + ": cannot write in " + existing.string() + ": " + std::strerror(errno));
  fs::create_directories(path, ec);
  if (ec) throw FormatError(path, 0, what + ": cannot create the folder: " + ec.message());
}

}  // namespace tools
}  // namespace mvfilter
