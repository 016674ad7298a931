// Scoring of outlier flags against labels (the paper's Table 1, positive = outlier), and the
// methods compared in mvfilter_evaluate: mvfilter's modes, its epipolar stage alone, and OpenCV.
#ifndef MVFILTER_TOOLS_EVALUATION_H_
#define MVFILTER_TOOLS_EVALUATION_H_

#include <map>
#include <string>
#include <vector>

#include "annotated_pair.h"
#include "mvfilter/select.h"

namespace mvfilter {
namespace tools {

struct Confusion {
  long tp = 0, fp = 0, tn = 0, fn = 0;
  double fp_rate() const;    // FP / (FP + TN)
  double precision() const;  // TP / (TP + FP)
  double recall() const;     // TP / (TP + FN)
  double miss_rate() const;  // FN / (TP + FN)
  void add(const Confusion& other);
};

// truth[i] = 1 for a labelled outlier, flagged[i] = 1 for a match the method rejected.
Confusion confusion(const Mask& truth, const Mask& flagged);

struct MethodRun {
  std::string method;
  std::string status = "ok";  // "ok" or why no geometry came out
  Mask flagged;               // 1 = rejected (called an outlier)
  Mask coherent;              // mvfilter: 1 = Verdict::kCoherentMotion; empty for other methods
  bool has_pose = false;      // R, t estimated
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  bool has_F = false;  // F estimated
  Eigen::Matrix3d F = Eigen::Matrix3d::Zero();
  double ms = 0;  // wall time of the method on this pair
};

// The methods, all at the same Sampson / pixel threshold epsilon_px.
// *selection (optional) receives the full result, for drawings.
MethodRun run_mvfilter(const AnnotatedPair& pair, const Options& options, const std::string& name,
                       Selection* selection = nullptr);
MethodRun run_epipolar_stage(const AnnotatedPair& pair, const Options& options);
// method: cv::FM_RANSAC or cv::USAC_MAGSAC; pose from E = K^T F K and cv::recoverPose.
MethodRun run_opencv_fundamental(const AnnotatedPair& pair, int method, double epsilon_px,
                                 const std::string& name);

// GMS (grid-based motion statistics, gms.h): a match is kept when enough matches around it move
// to the same place in the other image. A spatial-coherence filter with no geometry: no F, no
// pose. The image sizes come from the pair's images when it has them, else from the points.
MethodRun run_gms(const AnnotatedPair& pair);

double rotation_error_deg(const Eigen::Matrix3d& R1, const Eigen::Matrix3d& R2);

// The mean Sampson distance, pixels, of the pair's annotated correspondences (gt_a, gt_b) under
// the run's F; NaN when the pair has none, infinity when the run has no F.
double annotated_sampson_px(const AnnotatedPair& pair, const MethodRun& run);

// Per-method totals over a dataset.
struct MethodSummary {
  std::string method;
  Confusion total;  // micro-averaged over all labelled matches
  std::vector<Confusion> per_pair;
  std::map<std::string, Confusion> per_kind;  // recall per kind (kind "rigid": FP rate)
  Confusion detectable;                       // outliers with epi_offset >= 2 px, and all inliers
  // Per outlier kind, per bin of the true epipolar offset (kOffsetBinEdgesPx), with epi_offset.
  std::map<std::string, std::vector<Confusion>> per_kind_offset;
  std::vector<double> rotation_errors_deg;
  std::vector<double> annotated_sampson_px;  // per pair with annotated correspondences
  // Rejections and those labelled Verdict::kCoherentMotion, per true kind (labelled pairs) and
  // over all pairs (kind "all"): {rejected, labelled}. Empty for methods without the label.
  std::map<std::string, std::pair<long, long>> coherent_per_kind;
  int failures = 0;  // pairs without a geometry
  double total_ms = 0;
  void add(const AnnotatedPair& pair, const MethodRun& run);
};

// Outliers whose true epipolar offset is at least this are "detectable" by any two-view test.
constexpr double kDetectableOffsetPx = 2.0;

// The bins of the true epipolar offset for recall by offset: [0, 1), [1, 2), [2, 3), [3, 5),
// [5, inf) pixels.
constexpr double kOffsetBinEdgesPx[] = {0.0, 1.0, 2.0, 3.0, 5.0};
constexpr int kOffsetBins = 5;
int offset_bin(double offset_px);

// The two-view limit: a reference that knows the true geometry and flags match i when its true
// epipolar offset (the epi_offset column) exceeds c s_i (s_i its noise_scale, 1 without the
// column), with the smallest c that keeps the FP rate over all rigid matches of all `pairs` at
// most `max_fp_rate`. A two-view test only estimates what this one is given, so at that FP rate
// it sees no more of the outliers, in particular none of a deformation's component along the
// epipolar line. One run per pair, each with the true pose; empty when some pair has no labels
// or no epi_offset column. *c_px (optional) receives c.
std::vector<MethodRun> two_view_limit(const std::vector<AnnotatedPair>& pairs, double max_fp_rate,
                                      const std::string& name, double* c_px = nullptr);

double median(std::vector<double> v);

}  // namespace tools
}  // namespace mvfilter

#endif  // MVFILTER_TOOLS_EVALUATION_H_
