// The annotated-pair format (docs/annotated-pairs.md): reading, writing and listing.
#ifndef MVFILTER_TOOLS_ANNOTATED_PAIR_H_
#define MVFILTER_TOOLS_ANNOTATED_PAIR_H_

#include <Eigen/Core>
#include <istream>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "mvfilter/essential.h"
#include "mvfilter/types.h"

namespace mvfilter {
namespace tools {

// A bad input file. what() is "FILE:LINE: message" (or "FILE: message" without a line).
class FormatError : public std::runtime_error {
 public:
  FormatError(const std::string& file, int line, const std::string& message);
};

// The longest line matches.csv may have, in bytes: far beyond any real row, short enough that a
// binary file fed by mistake is refused at once.
constexpr std::size_t kMaxLineBytes = 4096;

struct AnnotatedPair {
  std::string name;  // the pair folder's name
  std::string dir;   // the pair folder's path
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  std::optional<Eigen::Matrix3d> K_b;  // K_b.txt (optional): image B's own intrinsics
  Points2 x_a, x_b;
  bool has_labels = false;          // the file has the outlier column
  Mask outlier;                     // 1 = outlier (the paper's "true"); empty without labels
  std::vector<std::string> kind;    // empty when the file has no kind column
  std::vector<double> distance;     // empty when the file has no distance column
  std::vector<double> epi_offset;   // empty when the file has no epi_offset column
  std::vector<double> noise_scale;  // empty when the file has no noise_scale column (values > 0)
  bool has_pose = false;            // pose.txt present: the true b_from_a
  Pose b_from_a;
  std::string image_a, image_b;  // paths of a.* and b.*, empty when absent
  // gt_matches.csv (optional): manually annotated correspondences, columns xa,ya,xb,yb.
  Points2 gt_a, gt_b;
};

// matches.csv from a stream; `file` names it in errors. Needs xa,ya,xb,yb; the outlier label and
// the other columns are optional. Throws FormatError.
void parse_matches_csv(std::istream& in, const std::string& file, AnnotatedPair* pair);

// K.txt: exactly 9 numbers, row-major, forming a valid intrinsic matrix. Throws FormatError.
Eigen::Matrix3d parse_intrinsics(std::istream& in, const std::string& file);
Eigen::Matrix3d read_intrinsics(const std::string& path);

// pose.txt: 12 numbers, R row-major then t (b_from_a). Throws FormatError.
Pose read_pose(const std::string& path);

// One pair folder: K.txt, matches.csv, optional pose.txt, gt_matches.csv, a.*, b.*. Throws
// FormatError on a missing or bad file.
AnnotatedPair read_pair(const std::string& dir);

// The pair folders of a dataset in name order; a folder that holds matches.csv is one pair, and
// so is the path of a matches.csv. Throws FormatError when there is no such folder or no pair.
std::vector<std::string> list_pairs(const std::string& dataset);

// Writes matches.csv (with the kind, distance, epi_offset and noise_scale columns when present).
std::string format_matches_csv(const AnnotatedPair& pair);
std::string format_intrinsics(const Eigen::Matrix3d& K);

// Writes `content` to `path` through a temporary file in the same folder and a rename, so that
// a failure leaves no partial file; a path that names a device or a pipe (/dev/stdout) is written
// in place. Throws std::runtime_error naming the path.
void write_file_atomic(const std::string& path, const std::string& content);

}  // namespace tools
}  // namespace mvfilter

#endif  // MVFILTER_TOOLS_ANNOTATED_PAIR_H_
