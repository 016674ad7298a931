// mvfilter_evaluate --track: mvfilter_track's verdicts on a rendered sequence (mvfilter_render
// --sequence) scored against the truth of rendered_sequence.h, beside two rows on the same
// matches:
//   limit   the true geometry of each pair the front end chose: a match is rejected when its
//           Sampson distance to the true F exceeds kLimitSampsonPx;
//   OpenCV  cv::findEssentialMat, USAC_MAGSAC at 1.5 px, with the sequence's K;
//   limit at the targets' FP rate  the true geometry again, with the one Sampson threshold over
//           all pairs that rejects kLimitFpRate of the rigid matches: what two views can separate
//           at that rate, at the references chosen.
// Positive = outlier (nonrigid, tool or mismatch); the FP rate is the share of rigid matches
// rejected.
#ifndef MVFILTER_TOOLS_TRACK_SCORING_H_
#define MVFILTER_TOOLS_TRACK_SCORING_H_

#include <string>

#include "report.h"

namespace mvfilter {
namespace tools {

inline constexpr double kLimitSampsonPx = 1.25;
inline constexpr double kLimitFpRate = 0.01;

// Reads SEQUENCE_DIR/sequence.json and the JSON Lines of `mvfilter_track SEQUENCE_DIR/frames
// --K SEQUENCE_DIR/K.txt --out TRACK --matches`, and prints the tables on stdout. Throws
// FormatError naming the file and line on input it cannot score (no sequence.json, a record
// without matches, a frame index outside the sequence). Returns the counts behind the tables:
// {"pairs": n, "limit_threshold_px": the 1 % row's threshold, "methods": [{"method", "total":
// {kind: n}, "rejected": {kind: n}, "frames", "captured", "offset_bins_px", "bin_total",
// "bin_rejected"}]}, for pooling over sequences.
//
// With `labels`, it also receives the truth of every scored match as CSV, one row per match of
// each record with a reference, in the track's order, under the header kLabelsHeader: the frame,
// its reference, the match's index in the record's `matches`, its kind, its true epipolar offset
// (px), its Sampson distance to the pair's true F (px), and 1 when the front end kept it (the rule
// of the tables: `kept`, or `undetermined` in a record whose `kept` count holds those), else 0.
inline constexpr const char* kLabelsHeader =
    "frame,reference,match,kind,epi_offset_px,true_sampson_px,kept";
Json score_track(const std::string& sequence_dir, const std::string& track_path,
                 std::string* labels = nullptr);

}  // namespace tools
}  // namespace mvfilter

#endif  // MVFILTER_TOOLS_TRACK_SCORING_H_
