#include "track_scoring.h"

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <vector>

#include "annotated_pair.h"
#include "mvfilter/epipolar.h"
#include "rendered_sequence.h"
#include "report.h"

namespace mvfilter {
namespace tools {
namespace {

namespace fs = std::filesystem;

// The bins of the true epipolar offset in which outlier recall is reported, pixels.
constexpr std::array<double, 4> kOffsetBinsPx = {0.0, 1.0, 2.0, 4.0};
constexpr double kOpenCvThresholdPx = 1.5;

enum Kind { kRigid, kNonRigid, kTool, kMismatch, kKinds };
const char* const kKindNames[kKinds] = {"rigid", "nonrigid", "tool", "mismatch"};

Kind kind_of(const std::string& name) {
  for (int k = 0; k < kKinds; ++k)
    if (name == kKindNames[k]) return static_cast<Kind>(k);
  return kMismatch;
}

struct Tally {
  long total[kKinds] = {}, rejected[kKinds] = {};
  long bin_total[kOffsetBinsPx.size()] = {}, bin_rejected[kOffsetBinsPx.size()] = {};
  int frames = 0, captured = 0;  // frames scored; of those, more than half of the rigid rejected

  void add(Kind kind, double offset, bool rejected_match) {
    ++total[kind];
    rejected[kind] += rejected_match;
    if (kind == kRigid) return;
    std::size_t bin = 0;
    while (bin + 1 < kOffsetBinsPx.size() && offset >= kOffsetBinsPx[bin + 1]) ++bin;
    ++bin_total[bin];
    bin_rejected[bin] += rejected_match;
  }
};

// A match of a scored pair, for the row whose threshold is known only once all pairs are read.
struct ScoredMatch {
  int pair = 0;  // the pair's index among the scored ones
  Kind kind = kRigid;
  double offset_px = 0, true_sampson_px = 0;
};

// The least Sampson distance under the true geometry that rejects at most `rate` of the rigid
// matches: the rigid distances' ceil((1 - rate) n)-th smallest (a match is rejected when it lies
// farther). 0 without rigid matches.
double threshold_at_rate(const std::vector<ScoredMatch>& matches, double rate) {
  std::vector<double> rigid;
  for (const ScoredMatch& m : matches)
    if (m.kind == kRigid) rigid.push_back(m.true_sampson_px);
  if (rigid.empty()) return 0.0;
  const std::size_t n = rigid.size();
  const auto k = static_cast<std::size_t>(std::ceil((1.0 - rate) * static_cast<double>(n)));
  const std::size_t at = std::min(n - 1, k == 0 ? 0 : k - 1);
  std::nth_element(rigid.begin(), rigid.begin() + static_cast<std::ptrdiff_t>(at), rigid.end());
  return rigid[at];
}

std::string ratio(long a, long b) {
  if (b == 0) return "-";
  char s[32];
  std::snprintf(s, sizeof s, "%.3f", static_cast<double>(a) / static_cast<double>(b));
  return s;
}

}  // namespace

Json score_track(const std::string& sequence_dir, const std::string& track_path,
                 std::string* labels) {
  const fs::path info_path = fs::path(sequence_dir) / "sequence.json";
  std::ifstream info_in(info_path);
  if (!info_in)
    throw FormatError(info_path.string(), 0,
                      "cannot open: --track needs a folder that mvfilter_render --sequence wrote");
  Json info;
  try {
    info = Json::parse(info_in);
  } catch (const std::exception& e) {
    throw FormatError(info_path.string(), 0, std::string("not JSON: ") + e.what());
  }
  if (info.value("format", std::string()) != kRenderedSequenceFormat || !info.contains("seed") ||
      !info.contains("frames"))
    throw FormatError(info_path.string(), 0,
                      std::string("not a rendered sequence's description (\"format\": \"") +
                          kRenderedSequenceFormat + "\", seed, frames)");
  const RenderedSequence scene =
      make_rendered_sequence(info.at("seed").get<std::uint64_t>(), info.at("frames").get<int>());
  cv::Mat K_cv;
  cv::eigen2cv(scene.K, K_cv);

  std::ifstream in(track_path);
  if (!in) throw FormatError(track_path, 0, "cannot open");
  if (labels) *labels = std::string(kLabelsHeader) + "\n";
  Tally front_end, limit, opencv, limit_at_rate;
  std::vector<ScoredMatch> scored;  // every match, for limit_at_rate
  std::string line;
  int line_number = 0;
  while (std::getline(in, line)) {
    ++line_number;
    if (line.empty()) continue;
    Json r;
    try {
      r = Json::parse(line);
    } catch (const std::exception& e) {
      throw FormatError(track_path, line_number, std::string("not JSON: ") + e.what());
    }
    if (r.contains("skipped") || !r.contains("reference") || r.at("reference").is_null()) continue;
    if (!r.contains("matches") || !r.contains("verdict"))
      throw FormatError(track_path, line_number,
                        "a record without matches: run mvfilter_track with --matches");
    const int frame = r.at("frame").get<int>(), reference = r.at("reference").get<int>();
    if (frame < 0 || frame >= scene.frames || reference < 0 || reference >= scene.frames)
      throw FormatError(track_path, line_number,
                        "frame " + std::to_string(frame) + " or reference " +
                            std::to_string(reference) + " is not a frame of the sequence (" +
                            std::to_string(scene.frames) + " frames)");
    const Json& matches = r.at("matches");
    const Json& verdicts = r.at("verdict");
    if (matches.size() != verdicts.size())
      throw FormatError(track_path, line_number, "matches and verdict differ in length");
    // The record's "kept" counts the undetermined matches when they are kept.
    long kept_named = 0, undetermined = 0;
    for (const Json& v : verdicts) {
      kept_named += v == "kept";
      undetermined += v == "undetermined";
    }
    const bool keep_undetermined = r.value("kept", -1L) == kept_named + undetermined;
    Points2 x_a, x_b;
    std::vector<cv::Point2d> pa, pb;
    for (const Json& m : matches) {
      x_a.emplace_back(m.at(0).get<double>(), m.at(1).get<double>());
      x_b.emplace_back(m.at(2).get<double>(), m.at(3).get<double>());
      pa.emplace_back(x_a.back().x(), x_a.back().y());
      pb.emplace_back(x_b.back().x(), x_b.back().y());
    }
    cv::Mat cv_mask;
    if (pa.size() >= 5)
      cv::findEssentialMat(pa, pb, K_cv, cv::USAC_MAGSAC, 0.999, kOpenCvThresholdPx, cv_mask);
    const Eigen::Matrix3d F = scene.fundamental(reference, frame);
    long rigid = 0, rejected_rigid[3] = {};
    for (std::size_t i = 0; i < x_a.size(); ++i) {
      const MatchTruth truth = label_match(scene, reference, frame, x_a[i], x_b[i]);
      const Kind kind = kind_of(truth.kind);
      const bool ours =
          !(verdicts[i] == "kept" || (keep_undetermined && verdicts[i] == "undetermined"));
      const double true_sampson_px = sampson_distance(F, x_a[i], x_b[i]);
      const bool ideal = true_sampson_px > kLimitSampsonPx;
      scored.push_back({front_end.frames, kind, truth.epi_offset_px, true_sampson_px});
      if (labels) {
        char row[160];  // %.6g keeps any double within 13 characters
        std::snprintf(row, sizeof row, "%d,%d,%zu,%s,%.6g,%.6g,%d\n", frame, reference, i,
                      kKindNames[kind], truth.epi_offset_px, true_sampson_px, ours ? 0 : 1);
        *labels += row;
      }
      const bool theirs = !cv_mask.empty() && cv_mask.at<uchar>(static_cast<int>(i)) == 0;
      front_end.add(kind, truth.epi_offset_px, ours);
      limit.add(kind, truth.epi_offset_px, ideal);
      opencv.add(kind, truth.epi_offset_px, theirs);
      if (kind == kRigid) {
        ++rigid;
        rejected_rigid[0] += ours;
        rejected_rigid[1] += ideal;
        rejected_rigid[2] += theirs;
      }
    }
    Tally* tallies[3] = {&front_end, &limit, &opencv};
    for (int t = 0; t < 3; ++t) {
      ++tallies[t]->frames;
      tallies[t]->captured += rigid > 0 && 2 * rejected_rigid[t] > rigid;
    }
  }
  if (front_end.frames == 0)
    throw FormatError(track_path, 0, "no record with a reference: nothing to score");
  // The true geometry's row at the FP rate of the targets: one threshold over all of the pairs.
  const double limit_threshold_px = threshold_at_rate(scored, kLimitFpRate);
  {
    std::vector<long> rigid(static_cast<std::size_t>(front_end.frames), 0);
    std::vector<long> rejected_rigid(rigid.size(), 0);
    for (const ScoredMatch& m : scored) {
      const bool rejected = m.true_sampson_px > limit_threshold_px;
      limit_at_rate.add(m.kind, m.offset_px, rejected);
      if (m.kind != kRigid) continue;
      ++rigid[static_cast<std::size_t>(m.pair)];
      rejected_rigid[static_cast<std::size_t>(m.pair)] += rejected;
    }
    limit_at_rate.frames = front_end.frames;
    for (std::size_t k = 0; k < rigid.size(); ++k)
      limit_at_rate.captured += rigid[k] > 0 && 2 * rejected_rigid[k] > rigid[k];
  }

  constexpr int kRows = 4;
  const char* names[kRows] = {"mvfilter_track", "true geometry at its references",
                              "OpenCV 5-point E, USAC_MAGSAC 1.5 px",
                              "true geometry at its references, 1 % FP rate"};
  const Tally* tallies[kRows] = {&front_end, &limit, &opencv, &limit_at_rate};
  std::printf("%d pairs scored: %ld rigid, %ld nonrigid, %ld tool, %ld mismatch matches\n\n",
              front_end.frames, front_end.total[kRigid], front_end.total[kNonRigid],
              front_end.total[kTool], front_end.total[kMismatch]);
  std::printf(
      "| method | precision | FP rate | nonrigid recall | tool recall | mismatch recall | frames "
      "with over half of the rigid rejected |\n|---|---|---|---|---|---|---|\n");
  for (int t = 0; t < kRows; ++t) {
    const Tally& y = *tallies[t];
    const long tp = y.rejected[kNonRigid] + y.rejected[kTool] + y.rejected[kMismatch];
    std::printf("| %s | %s | %s | %s | %s | %s | %d of %d |\n", names[t],
                ratio(tp, tp + y.rejected[kRigid]).c_str(),
                ratio(y.rejected[kRigid], y.total[kRigid]).c_str(),
                ratio(y.rejected[kNonRigid], y.total[kNonRigid]).c_str(),
                ratio(y.rejected[kTool], y.total[kTool]).c_str(),
                ratio(y.rejected[kMismatch], y.total[kMismatch]).c_str(), y.captured, y.frames);
  }
  std::printf("\nOutlier recall by true epipolar offset:\n\n| method |");
  for (std::size_t b = 0; b < kOffsetBinsPx.size(); ++b) {
    if (b + 1 < kOffsetBinsPx.size())
      std::printf(" %g-%g px |", kOffsetBinsPx[b], kOffsetBinsPx[b + 1]);
    else
      std::printf(" >= %g px |", kOffsetBinsPx[b]);
  }
  std::printf("\n|---|");
  for (std::size_t b = 0; b < kOffsetBinsPx.size(); ++b) std::printf("---|");
  std::printf("\n");
  for (int t = 0; t < kRows; ++t) {
    std::printf("| %s |", names[t]);
    for (std::size_t b = 0; b < kOffsetBinsPx.size(); ++b)
      std::printf(" %s (%ld) |",
                  ratio(tallies[t]->bin_rejected[b], tallies[t]->bin_total[b]).c_str(),
                  tallies[t]->bin_total[b]);
    std::printf("\n");
  }
  std::printf(
      "\nThe 1 %% FP rate row rejects a match farther than %.3f px (Sampson) from the true "
      "geometry of its pair: the distance that rejects 1 %% of the rigid matches of all pairs.\n",
      limit_threshold_px);
  Json out = {{"pairs", front_end.frames},
              {"limit_threshold_px", limit_threshold_px},
              {"methods", Json::array()}};
  for (int t = 0; t < kRows; ++t) {
    const Tally& y = *tallies[t];
    Json total, rejected;
    for (int k = 0; k < kKinds; ++k) {
      total[kKindNames[k]] = y.total[k];
      rejected[kKindNames[k]] = y.rejected[k];
    }
    out["methods"].push_back({{"method", names[t]},
                              {"total", total},
                              {"rejected", rejected},
                              {"frames", y.frames},
                              {"captured", y.captured},
                              {"offset_bins_px", kOffsetBinsPx},
                              {"bin_total", y.bin_total},
                              {"bin_rejected", y.bin_rejected}});
  }
  return out;
}

}  // namespace tools
}  // namespace mvfilter
