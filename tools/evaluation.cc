#include "evaluation.h"

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgcodecs.hpp>

#include "cli.h"
#include "gms.h"
#include "mvfilter/epipolar.h"

namespace mvfilter {
namespace tools {
namespace {

double ratio(long a, long b) {
  return b > 0 ? static_cast<double>(a) / b : std::numeric_limits<double>::quiet_NaN();
}

using Clock = std::chrono::steady_clock;

std::vector<cv::Point2d> to_cv(const Points2& p) {
  std::vector<cv::Point2d> out;
  out.reserve(p.size());
  for (const Point2& q : p) out.emplace_back(q.x(), q.y());
  return out;
}

// With K_b.txt: B's points seen through a camera with A's intrinsics, x -> K K_b^-1 x (the map
// select() makes for two cameras), so that one K serves both; M is that map.
struct OneCamera {
  Eigen::Matrix3d M = Eigen::Matrix3d::Identity();
  Points2 x_b;
};

OneCamera one_camera(const AnnotatedPair& pair) {
  OneCamera c;
  if (!pair.K_b) {
    c.x_b = pair.x_b;
    return c;
  }
  c.M = pair.K * pair.K_b->inverse();
  for (const Point2& x : pair.x_b)
    c.x_b.push_back(c.M.topLeftCorner<2, 2>() * x + c.M.topRightCorner<2, 1>());
  return c;
}

}  // namespace

double Confusion::fp_rate() const { return ratio(fp, fp + tn); }
double Confusion::precision() const { return ratio(tp, tp + fp); }
double Confusion::recall() const { return ratio(tp, tp + fn); }
double Confusion::miss_rate() const { return ratio(fn, tp + fn); }
void Confusion::add(const Confusion& o) {
  tp += o.tp;
  fp += o.fp;
  tn += o.tn;
  fn += o.fn;
}

Confusion confusion(const Mask& truth, const Mask& flagged) {
  Confusion c;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    const bool t = truth[i], f = i < flagged.size() && flagged[i];
    c.tp += t && f;
    c.fp += !t && f;
    c.tn += !t && !f;
    c.fn += t && !f;
  }
  return c;
}

double rotation_error_deg(const Eigen::Matrix3d& R1, const Eigen::Matrix3d& R2) {
  const double s = std::min(1.0, (R1 - R2).norm() / (2.0 * std::sqrt(2.0)));
  return 2.0 * std::asin(s) * 180.0 / M_PI;
}

MethodRun run_mvfilter(const AnnotatedPair& pair, const Options& options, const std::string& name,
                       Selection* selection) {
  MethodRun run;
  run.method = name;
  const Clock::time_point start = Clock::now();
  // The descriptor distances, when the file has them, rank the matches for PROSAC; the noise
  // scales, when it has them, set each match's noise.
  MatchPriors priors;
  priors.distances = pair.distance;
  priors.noise_scales = pair.noise_scale;
  const Selection s = pair.K_b ? select(pair.x_a, pair.x_b, pair.K, *pair.K_b, options, priors)
                               : select(pair.x_a, pair.x_b, pair.K, options, priors);
  run.ms = ms_since(start);
  run.status = to_string(s.status);
  run.flagged.resize(pair.x_a.size());
  if (options.label_coherent_motion) run.coherent.resize(pair.x_a.size());
  for (std::size_t i = 0; i < pair.x_a.size(); ++i) {
    run.flagged[i] = s.inlier_mask[i] ? 0 : 1;
    if (!run.coherent.empty()) run.coherent[i] = s.verdicts[i] == Verdict::kCoherentMotion;
  }
  run.has_pose = s.status == Status::kOk;
  run.R = s.R;
  run.t = s.t;
  run.has_F = s.status == Status::kOk;
  run.F = s.F;
  if (selection) *selection = s;
  return run;
}

MethodRun run_epipolar_stage(const AnnotatedPair& pair, const Options& options) {
  MethodRun run;
  run.method = "mvfilter epipolar stage";
  const OneCamera c = one_camera(pair);
  const Clock::time_point start = Clock::now();
  const EpipolarResult r =
      estimate_epipolar(pair.x_a, c.x_b, pair.K, options.epipolar, pair.distance);
  run.ms = ms_since(start);
  run.status = to_string(r.status);
  run.flagged.assign(pair.x_a.size(), 1);
  if (r.status == Status::kOk) {
    for (std::size_t i = 0; i < pair.x_a.size(); ++i) run.flagged[i] = r.inlier_mask[i] ? 0 : 1;
    run.has_F = true;
    run.F = c.M.transpose() * r.F;  // in B's own pixels
    run.F /= run.F.norm();
    const EssentialResult e = recover_pose(r.F, pair.K, pair.x_a, c.x_b, r.inlier_mask);
    run.has_pose = e.status == Status::kOk;
    run.R = e.b_from_a.R;
    run.t = e.b_from_a.t;
  }
  return run;
}

MethodRun run_opencv_fundamental(const AnnotatedPair& pair, int method, double epsilon_px,
                                 const std::string& name) {
  MethodRun run;
  run.method = name;
  run.flagged.assign(pair.x_a.size(), 1);
  if (pair.x_a.size() < 8) {
    run.status = "too_few_matches";
    return run;
  }
  const std::vector<cv::Point2d> a = to_cv(pair.x_a), b = to_cv(pair.x_b);
  cv::Mat mask;
  const Clock::time_point start = Clock::now();
  cv::Mat F;
  try {
    F = cv::findFundamentalMat(a, b, method, epsilon_px, 0.999, mask);
  } catch (const cv::Exception&) {
    F = cv::Mat();
  }
  run.ms = ms_since(start);
  if (F.empty() || F.rows != 3 || mask.empty()) {
    run.status = "estimation_failed";
    return run;
  }
  for (std::size_t i = 0; i < pair.x_a.size(); ++i)
    run.flagged[i] = mask.at<unsigned char>(static_cast<int>(i)) ? 0 : 1;
  cv::cv2eigen(cv::Mat(F.rowRange(0, 3)), run.F);
  run.has_F = true;
  // The pose in one camera (with K_b.txt, B's points mapped into A's: F' = M^-T F).
  const OneCamera c = one_camera(pair);
  cv::Mat K_cv, M_inv_t;
  cv::eigen2cv(pair.K, K_cv);
  cv::eigen2cv(Eigen::Matrix3d(c.M.inverse().transpose()), M_inv_t);
  const cv::Mat E = K_cv.t() * M_inv_t * F.rowRange(0, 3) * K_cv;
  const std::vector<cv::Point2d> b_in_a = to_cv(c.x_b);
  cv::Mat R, t, pose_mask = mask.clone();
  try {
    cv::recoverPose(E, a, b_in_a, K_cv, R, t, pose_mask);
    cv::cv2eigen(R, run.R);
    Eigen::Vector3d tt;
    cv::cv2eigen(t, tt);
    run.t = tt.normalized();
    run.has_pose = true;
  } catch (const cv::Exception&) {
    run.has_pose = false;
  }
  return run;
}

double annotated_sampson_px(const AnnotatedPair& pair, const MethodRun& run) {
  if (pair.gt_a.empty()) return std::numeric_limits<double>::quiet_NaN();
  if (!run.has_F) return std::numeric_limits<double>::infinity();
  double sum = 0.0;
  for (std::size_t i = 0; i < pair.gt_a.size(); ++i)
    sum += sampson_distance(run.F, pair.gt_a[i], pair.gt_b[i]);
  return sum / static_cast<double>(pair.gt_a.size());
}

int offset_bin(double offset_px) {
  int bin = 0;
  while (bin + 1 < kOffsetBins && offset_px >= kOffsetBinEdgesPx[bin + 1]) ++bin;
  return bin;
}

MethodRun run_gms(const AnnotatedPair& pair) {
  MethodRun run;
  run.method = "GMS";
  run.flagged.assign(pair.x_a.size(), 1);
  if (pair.x_a.empty()) {
    run.status = "too_few_matches";
    return run;
  }
  // The images' sizes, or the extent of the points without images.
  auto size_of = [](const std::string& path, const Points2& x) {
    const cv::Mat img = path.empty() ? cv::Mat() : cv::imread(path, cv::IMREAD_GRAYSCALE);
    if (!img.empty()) return img.size();
    cv::Size s(1, 1);
    for (const Point2& p : x) {
      s.width = std::max(s.width, static_cast<int>(p.x()) + 1);
      s.height = std::max(s.height, static_cast<int>(p.y()) + 1);
    }
    return s;
  };
  const cv::Size size_a = size_of(pair.image_a, pair.x_a), size_b = size_of(pair.image_b, pair.x_b);
  const Clock::time_point start = Clock::now();
  const Mask kept = gms_inliers(pair.x_a, pair.x_b, size_a, size_b);
  run.ms = ms_since(start);
  for (std::size_t i = 0; i < kept.size(); ++i) run.flagged[i] = kept[i] ? 0 : 1;
  return run;
}

void MethodSummary::add(const AnnotatedPair& pair, const MethodRun& run) {
  total_ms += run.ms;
  if (run.status != "ok") ++failures;
  if (!pair.gt_a.empty()) annotated_sampson_px.push_back(tools::annotated_sampson_px(pair, run));
  if (!run.coherent.empty())
    for (std::size_t i = 0; i < pair.x_a.size(); ++i) {
      if (!run.flagged[i]) continue;
      const auto count = [&](const std::string& kind) {
        std::pair<long, long>& c = coherent_per_kind[kind];
        ++c.first;
        c.second += run.coherent[i];
      };
      count("all");
      if (i < pair.kind.size()) count(pair.kind[i]);
    }
  if (pair.has_pose)
    rotation_errors_deg.push_back(run.has_pose ? rotation_error_deg(run.R, pair.b_from_a.R)
                                               : std::numeric_limits<double>::infinity());
  if (!pair.has_labels) return;
  const Confusion c = confusion(pair.outlier, run.flagged);
  total.add(c);
  per_pair.push_back(c);
  for (std::size_t i = 0; i < pair.kind.size(); ++i) {
    Confusion& k = per_kind[pair.kind[i]];
    const bool t = pair.outlier[i], f = run.flagged[i];
    k.tp += t && f;
    k.fp += !t && f;
    k.tn += !t && !f;
    k.fn += t && !f;
  }
  if (pair.epi_offset.size() == pair.x_a.size()) {
    for (std::size_t i = 0; i < pair.x_a.size(); ++i) {
      if (!pair.outlier[i]) continue;
      std::vector<Confusion>& bins = per_kind_offset[pair.kind[i]];
      bins.resize(kOffsetBins);
      Confusion& bin = bins[static_cast<std::size_t>(offset_bin(pair.epi_offset[i]))];
      bin.tp += run.flagged[i];
      bin.fn += !run.flagged[i];
    }
    for (std::size_t i = 0; i < pair.x_a.size(); ++i) {
      if (pair.outlier[i] && pair.epi_offset[i] < kDetectableOffsetPx) continue;
      const bool t = pair.outlier[i], f = run.flagged[i];
      detectable.tp += t && f;
      detectable.fp += !t && f;
      detectable.tn += !t && !f;
      detectable.fn += t && !f;
    }
  }
}

std::vector<MethodRun> two_view_limit(const std::vector<AnnotatedPair>& pairs, double max_fp_rate,
                                      const std::string& name, double* c_px) {
  auto ratio = [](const AnnotatedPair& p, std::size_t i) {
    return p.epi_offset[i] / (p.noise_scale.empty() ? 1.0 : p.noise_scale[i]);
  };
  std::vector<double> rigid;
  for (const AnnotatedPair& p : pairs) {
    if (!p.has_labels || p.epi_offset.size() != p.x_a.size()) return {};
    for (std::size_t i = 0; i < p.x_a.size(); ++i)
      if (!p.outlier[i]) rigid.push_back(ratio(p, i));
  }
  // Flagging r > c flags the rigid matches above c: at most floor(max_fp_rate * N) of them.
  std::sort(rigid.begin(), rigid.end());
  const std::size_t allowed =
      static_cast<std::size_t>(std::floor(max_fp_rate * static_cast<double>(rigid.size())));
  const double c =
      rigid.empty() ? 0.0 : rigid[rigid.size() - 1 - std::min(allowed, rigid.size() - 1)];
  if (c_px) *c_px = c;
  std::vector<MethodRun> runs;
  for (const AnnotatedPair& p : pairs) {
    MethodRun run;
    run.method = name;
    run.flagged.resize(p.x_a.size());
    for (std::size_t i = 0; i < p.x_a.size(); ++i) run.flagged[i] = ratio(p, i) > c ? 1 : 0;
    run.has_pose = p.has_pose;
    run.R = p.b_from_a.R;
    run.t = p.b_from_a.t;
    runs.push_back(std::move(run));
  }
  return runs;
}

double median(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

}  // namespace tools
}  // namespace mvfilter
