// What the tools write: the JSON schema shared by mvfilter_match, mvfilter_select and
// mvfilter_evaluate, mvfilter_track's records (docs/json.md), and the checks on output paths
// made before any work.
#ifndef MVFILTER_TOOLS_REPORT_H_
#define MVFILTER_TOOLS_REPORT_H_

#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <string>

#include "annotated_pair.h"
#include "mvfilter/select.h"
#include "mvfilter/sequence.h"

namespace mvfilter {
namespace tools {

// The version of the JSON layout; it changes when a field changes meaning or goes away.
constexpr int kJsonSchemaVersion = 2;

using Json = nlohmann::ordered_json;  // keeps the documented field order; NaN and inf -> null

// The head of every document: schema_version, tool, mode, seed, epsilon_px.
Json document_head(const std::string& tool, const std::string& mode, const Options& options);

// One pair's result: K, status, R, t, F, E, epipole, sigma_px, lambda, counts, time_ms, and per
// match `outlier` (0/1) and `verdict` (to_string(Verdict)).
// K_b (when not null): image B's intrinsics, written as "K_b" after "K".
Json selection_json(const Selection& s, const Eigen::Matrix3d& K,
                    const Eigen::Matrix3d* K_b = nullptr);

// The refined pose's sds for a summary line: "; rotation sd 0.108 deg, translation sd 0.98 deg",
// or "" without a covariance (RefineResult::has_covariance).
std::string pose_sd_text(const Selection& s);

// Stage times of one frame that FrameResult does not hold: mvfilter_track's reader thread reads
// and detects, and its main thread draws and writes.
struct FrameTimes {
  double read_ms = 0, detect_ms = 0, write_ms = 0;
};

// What an mvfilter_track record holds besides its fixed fields.
struct FrameJsonOptions {
  // For a frame with a reference: `matches`, [x_ref, y_ref, x, y] per match in the input
  // frame's pixels (the detection scale `scale` undone, to 0.01 px), and `verdict`, one
  // to_string(Verdict) per match in the same order.
  bool matches = false;
  double scale = 1.0;  // mvfilter_track's --scale
  // Every record: `specular_pixels`, the frame's saturated pixels (MatchingOptions::
  // specular_level, on with mvfilter_track --specular).
  bool specular = false;
};

// One mvfilter_track record (docs/json.md): frame, reference, and for a frame with a reference
// its selection's status, calibration, counts, R, t, sigma, gate, lambda, tracked and flipped
// (and with options.matches the matches and verdicts); then ms per stage.
Json frame_json(const FrameResult& r, const FrameTimes& times,
                const FrameJsonOptions& options = {});

// Writes the document pretty-printed through write_file_atomic.
void write_json_atomic(const std::string& path, const Json& document);

// The matches with their verdicts in the annotated-pair format (--out): outlier = rejected,
// kind = the verdict's name (a starting label for hand correction), and the priors.
AnnotatedPair verdicts_as_pair(const Points2& x_a, const Points2& x_b, const Selection& s,
                               const MatchPriors& priors);

// Throws FormatError (exit 2) unless a file can be created at `path`: its folder exists and is
// writable, and `path` is not a folder; or `path` is a device or pipe that can be written. `what`
// names the option, e.g. "--json".
void check_output_path(const std::string& path, const std::string& what);
// Creates the folder `path` (and its parents) for writing into, or throws FormatError naming
// `what` and the problem: a file where a folder must be, a folder that cannot be written.
void make_output_folder(const std::string& path, const std::string& what);

}  // namespace tools
}  // namespace mvfilter

#endif  // MVFILTER_TOOLS_REPORT_H_
