// mvfilter_posed_pairs [DATA_DIR] [--max-angle DEG] [--seed N]
//
// Pose error and verdicts against known poses (read at run time from DATA_DIR; third-party data,
// never committed), in two sets:
//  - the Middlebury temple sparse ring (middlebury_temple_sparse_ring: 16 views of a plaster
//    model taken from a calibrated gantry, with K, R and t per view): every pair of views whose
//    relative rotation is at most --max-angle degrees;
//  - ScanNet's SuperGlue sample pairs (scannet_superglue_pairs: 15 indoor pairs with K per image
//    and the relative pose from the sensor's trajectory).
// Each pair is matched with ORB at full size. The scenes are static, so a match is labelled rigid
// when it lies within kRigidPx (Sampson) of the true F and a mismatch otherwise. mvfilter's default
// mode (with the matches' priors, as the tools call it), its paper mode and OpenCV findEssentialMat
// (USAC_MAGSAC, 1.5 px, 0.999) + recoverPose judge the same matches, each with the true K. Printed
// per pair: the rotation and translation-direction errors, and the default mode's calibration (a K
// that is exact should stay `given`); then per method the medians over pairs (a pair without a pose
// counts as an infinite error), the pairs without a pose, and the precision and recall of the kept
// matches against the labels, pooled over pairs.
#include <mvfilter/mvfilter.h>

#include <CLI/CLI.hpp>
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

constexpr double kRigidPx = 2.0;  // a match within this of the true F is rigid
constexpr double kOpenCvThresholdPx = 1.5;
constexpr double kInf = std::numeric_limits<double>::infinity();

// A pair with its true relative pose: X_b = R X_a + t.
struct PosedPair {
  std::string name;
  fs::path image_a, image_b;
  Eigen::Matrix3d K_a, K_b, R;
  Eigen::Vector3d t;
};

double angle_deg(double cos_angle) {
  return std::acos(std::clamp(cos_angle, -1.0, 1.0)) * 180.0 / M_PI;
}

// The angle of A B^T, from |A - B|_F = 2 sqrt(2) sin(angle / 2): accurate near zero, where the
// arccosine of the trace is not.
double rotation_error_deg(const Eigen::Matrix3d& A, const Eigen::Matrix3d& B) {
  const double s = std::min(1.0, (A - B).norm() / (2.0 * std::sqrt(2.0)));
  return 2.0 * std::asin(s) * 180.0 / M_PI;
}

double direction_error_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  if (!(a.norm() > 0.0) || !(b.norm() > 0.0)) return kInf;
  return angle_deg(a.normalized().dot(b.normalized()));
}

double median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// One method's outcome on one pair.
struct Outcome {
  double rotation_deg = kInf, translation_deg = kInf;
  std::vector<std::uint8_t> kept;
};

// One method's totals over the pairs.
struct Totals {
  const char* name;
  std::vector<double> rotation, translation;
  int failed = 0;
  long long kept = 0, kept_rigid = 0, rigid = 0;
  void add(const Outcome& o, const std::vector<std::uint8_t>& is_rigid) {
    rotation.push_back(o.rotation_deg);
    translation.push_back(o.translation_deg);
    failed += !std::isfinite(o.rotation_deg);
    for (std::size_t i = 0; i < is_rigid.size(); ++i) {
      const bool k = i < o.kept.size() && o.kept[i];
      kept += k;
      kept_rigid += k && is_rigid[i];
      rigid += is_rigid[i];
    }
  }
};

Outcome from_selection(const mvfilter::Selection& s, const Eigen::Matrix3d& R,
                       const Eigen::Vector3d& t) {
  Outcome o;
  o.kept.assign(s.inlier_mask.begin(), s.inlier_mask.end());
  if (s.status == mvfilter::Status::kOk) {
    o.rotation_deg = rotation_error_deg(s.R, R);
    o.translation_deg = direction_error_deg(s.t, t);
  } else if (s.status == mvfilter::Status::kPureRotation) {
    o.rotation_deg = rotation_error_deg(s.R, R);  // a rotation without a translation
  }
  return o;
}

// OpenCV's five-point RANSAC and pose on the same matches, in normalised coordinates (the two
// images may have different intrinsics), with the threshold in A's pixels.
Outcome opencv_essential(const mvfilter::MatchResult& m, const Eigen::Matrix3d& K_a,
                         const Eigen::Matrix3d& K_b, const Eigen::Matrix3d& R,
                         const Eigen::Vector3d& t) {
  Outcome o;
  o.kept.assign(m.x_a.size(), 0);
  if (m.x_a.size() < 5) return o;
  std::vector<cv::Point2d> na, nb;
  for (std::size_t i = 0; i < m.x_a.size(); ++i) {
    const Eigen::Vector3d a = K_a.inverse() * m.x_a[i].homogeneous();
    const Eigen::Vector3d b = K_b.inverse() * m.x_b[i].homogeneous();
    na.emplace_back(a.x() / a.z(), a.y() / a.z());
    nb.emplace_back(b.x() / b.z(), b.y() / b.z());
  }
  const cv::Mat I = cv::Mat::eye(3, 3, CV_64F);
  cv::Mat mask;
  const cv::Mat E =
      cv::findEssentialMat(na, nb, I, cv::USAC_MAGSAC, 0.999, kOpenCvThresholdPx / K_a(0, 0), mask);
  if (E.rows != 3 || E.cols != 3) return o;
  cv::Mat R_cv, t_cv;
  cv::recoverPose(E, na, nb, I, R_cv, t_cv, mask);
  for (int i = 0; i < mask.rows; ++i) o.kept[i] = mask.at<std::uint8_t>(i) != 0;
  Eigen::Matrix3d R_e;
  Eigen::Vector3d t_e;
  cv::cv2eigen(R_cv, R_e);
  cv::cv2eigen(t_cv, t_e);
  o.rotation_deg = rotation_error_deg(R_e, R);
  o.translation_deg = direction_error_deg(t_e, t);
  return o;
}

double rotation_angle_deg(const Eigen::Matrix3d& R) {
  return rotation_error_deg(R, Eigen::Matrix3d::Identity());
}

// The temple ring's pairs at most max_angle apart; false when its parameter file is unreadable.
// Each line of templeSR_par.txt: the image, K, R and t (row-major), with X_cam = R X_world + t.
bool temple_pairs(const fs::path& dir, double max_angle, std::vector<PosedPair>* pairs) {
  struct View {
    std::string image;
    Eigen::Matrix3d K, R;
    Eigen::Vector3d t;
  };
  std::ifstream in(dir / "templeSR_par.txt");
  int count = 0;
  if (!(in >> count)) return false;
  std::vector<View> views;
  for (int k = 0; k < count; ++k) {
    View v;
    double x[21];
    if (!(in >> v.image)) return false;
    for (double& value : x)
      if (!(in >> value)) return false;
    v.K = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(x);
    v.R = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(x + 9);
    v.t = Eigen::Map<const Eigen::Vector3d>(x + 18);
    views.push_back(v);
  }
  for (std::size_t i = 0; i < views.size(); ++i)
    for (std::size_t j = i + 1; j < views.size(); ++j) {
      const View &a = views[i], &b = views[j];
      PosedPair p;
      p.R = b.R * a.R.transpose();
      p.t = b.t - p.R * a.t;
      // Two views from one gantry position (templeSR0001 and 0011) have no baseline.
      if (rotation_angle_deg(p.R) > max_angle || !(p.t.norm() > 1e-9)) continue;
      p.name = a.image.substr(0, a.image.find('.')) + "-" + b.image.substr(0, b.image.find('.'));
      p.image_a = dir / a.image;
      p.image_b = dir / b.image;
      p.K_a = a.K;
      p.K_b = b.K;
      pairs->push_back(p);
    }
  return true;
}

// ScanNet's pairs; false when the pair file is unreadable. Each line: the two images, their EXIF
// rotations (0 here), K_0 and K_1 and the 4x4 T_0to1 (row-major), with X_1 = R X_0 + t.
bool scannet_pairs(const fs::path& dir, std::vector<PosedPair>* pairs) {
  std::ifstream in(dir / "scannet_sample_pairs_with_gt.txt");
  if (!in) return false;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ss(line);
    std::string a, b;
    int rotation_a = 0, rotation_b = 0;
    double x[34];
    if (!(ss >> a >> b >> rotation_a >> rotation_b)) continue;
    bool complete = true;
    for (double& value : x) complete = complete && static_cast<bool>(ss >> value);
    if (!complete || rotation_a != 0 || rotation_b != 0) return false;
    PosedPair p;
    p.name = a.substr(0, a.find('_', a.find('_') + 1));  // sceneNNNN_NN
    p.image_a = dir / "images" / a;
    p.image_b = dir / "images" / b;
    p.K_a = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(x);
    p.K_b = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(x + 9);
    const Eigen::Map<const Eigen::Matrix<double, 4, 4, Eigen::RowMajor>> T(x + 18);
    p.R = T.topLeftCorner<3, 3>();
    p.t = T.topRightCorner<3, 1>();
    pairs->push_back(p);
  }
  return !pairs->empty();
}

}  // namespace

int main(int argc, char** argv) {
  std::string root = "../shared/data";
  double max_angle = 35.0;
  std::uint64_t seed = 0;
  CLI::App app(
      "Pose error and verdicts against known poses, for mvfilter's default and paper modes and "
      "OpenCV\nfindEssentialMat + recoverPose on the same ORB matches: the Middlebury temple "
      "ring's pairs of\nviews at most --max-angle apart (DATA_DIR/middlebury_temple_sparse_ring) "
      "and ScanNet's sample\npairs (DATA_DIR/scannet_superglue_pairs). Exit codes: 0 done, 2 bad "
      "argument or no data.",
      "mvfilter_posed_pairs");
  app.add_option("DATA_DIR", root, "the folder holding the two sets")->capture_default_str();
  app.add_option("--max-angle", max_angle,
                 "the temple ring's largest relative rotation of a pair, degrees (neighbouring "
                 "views are 23-31 degrees apart)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--seed", seed, "RANSAC seed of both mvfilter modes")->capture_default_str();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;  // --help: 0; a bad argument: 2
  }
  struct Set {
    const char* name;
    std::vector<PosedPair> pairs;
  };
  std::vector<Set> sets;
  {
    Set temple{"Middlebury temple ring", {}}, scannet{"ScanNet sample pairs", {}};
    if (temple_pairs(fs::path(root) / "middlebury_temple_sparse_ring", max_angle, &temple.pairs))
      sets.push_back(temple);
    if (scannet_pairs(fs::path(root) / "scannet_superglue_pairs", &scannet.pairs))
      sets.push_back(scannet);
  }
  if (sets.empty()) {
    std::fprintf(stderr,
                 "mvfilter_posed_pairs: %s holds neither middlebury_temple_sparse_ring nor "
                 "scannet_superglue_pairs\n",
                 root.c_str());
    return 2;
  }
  for (const Set& set : sets) {
    if (set.pairs.empty()) {
      std::printf("%s: no pair within %.1f degrees (--max-angle)\n\n", set.name, max_angle);
      continue;
    }
    Totals totals[3] = {{"mvfilter default"}, {"mvfilter paper"}, {"OpenCV findEssentialMat"}};
    int estimated_focal = 0, uncalibrated = 0;
    std::printf(
        "%s\n\n| pair | rotation deg | matches | rigid | default: rot / t error deg | "
        "calibration | paper: rot / t error deg | OpenCV: rot / t error deg |\n",
        set.name);
    std::printf("|---|---|---|---|---|---|---|---|\n");
    for (const PosedPair& p : set.pairs) {
      const cv::Mat a = cv::imread(p.image_a.string(), cv::IMREAD_GRAYSCALE);
      const cv::Mat b = cv::imread(p.image_b.string(), cv::IMREAD_GRAYSCALE);
      for (const auto& [image, path] : {std::pair{&a, &p.image_a}, std::pair{&b, &p.image_b}})
        if (image->empty()) {
          std::fprintf(stderr, "mvfilter_posed_pairs: %s: cannot read the image\n",
                       path->string().c_str());
          return 2;
        }
      const mvfilter::MatchResult m = mvfilter::match_orb(a, b);
      const Eigen::Matrix3d F =
          p.K_b.inverse().transpose() * mvfilter::essential_from_pose({p.R, p.t}) * p.K_a.inverse();
      std::vector<std::uint8_t> rigid(m.x_a.size());
      for (std::size_t k = 0; k < m.x_a.size(); ++k)
        rigid[k] = mvfilter::sampson_distance(F, m.x_a[k], m.x_b[k]) < kRigidPx;

      mvfilter::Options default_mode, paper_mode = mvfilter::Options::paper();
      default_mode.epipolar.ransac.seed = paper_mode.epipolar.ransac.seed = seed;
      Outcome o[3];
      mvfilter::Calibration calibration = mvfilter::Calibration::kGiven;
      if (m.x_a.size() >= 8) {
        const mvfilter::Selection d =
            mvfilter::select(m.x_a, m.x_b, p.K_a, p.K_b, default_mode, m.priors());
        o[0] = from_selection(d, p.R, p.t);
        calibration = d.calibration;
        o[1] = from_selection(mvfilter::select(m.x_a, m.x_b, p.K_a, p.K_b, paper_mode), p.R, p.t);
      }
      o[2] = opencv_essential(m, p.K_a, p.K_b, p.R, p.t);
      estimated_focal += calibration == mvfilter::Calibration::kEstimated;
      uncalibrated += calibration == mvfilter::Calibration::kUncalibrated;
      for (int k = 0; k < 3; ++k) totals[k].add(o[k], rigid);
      const long long num_rigid = std::count(rigid.begin(), rigid.end(), 1);
      std::printf("| %s | %.1f | %zu | %lld | %.2f / %.2f | %s | %.2f / %.2f | %.2f / %.2f |\n",
                  p.name.c_str(), rotation_angle_deg(p.R), m.x_a.size(), num_rigid,
                  o[0].rotation_deg, o[0].translation_deg, mvfilter::to_string(calibration),
                  o[1].rotation_deg, o[1].translation_deg, o[2].rotation_deg, o[2].translation_deg);
    }
    const int pairs = static_cast<int>(set.pairs.size());
    std::printf(
        "\n| method | pairs | median rotation error deg | median translation error deg | no "
        "pose | precision | recall |\n");
    std::printf("|---|---|---|---|---|---|---|\n");
    for (const Totals& m : totals)
      std::printf("| %s | %d | %.2f | %.2f | %d | %.3f | %.3f |\n", m.name, pairs,
                  median(m.rotation), median(m.translation), m.failed,
                  m.kept > 0 ? static_cast<double>(m.kept_rigid) / m.kept : 0.0,
                  m.rigid > 0 ? static_cast<double>(m.kept_rigid) / m.rigid : 0.0);
    std::printf(
        "\nDefault mode: %d of %d pairs took an estimated focal length, %d fell back to the F "
        "without K.\n\n",
        estimated_focal, pairs, uncalibrated);
  }
  std::printf(
      "ORB at full size; the true K for every method; a match is rigid within %.1f px "
      "(Sampson) of the true F.\nPrecision and recall: the kept matches against the labels, "
      "pooled over pairs; OpenCV keeps its\nRANSAC inliers in front of both cameras (%.1f px). "
      "A pair without a pose counts as an infinite error.\n",
      kRigidPx, kOpenCvThresholdPx);
  return 0;
}
