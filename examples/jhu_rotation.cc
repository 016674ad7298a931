// mvfilter_jhu_rotation [DATA_DIR] [--scale S] [--gaps 2,4,8] [--seed N]
//
// Rotation error against the SfM poses of the JHU sinus sequences in ../shared/data (read at
// run time; third-party data, never committed), for mvfilter (default and paper mode) and
// OpenCV findEssentialMat (RANSAC, 1 px, 0.999) + recoverPose, on the same ORB matches. The SfM
// poses are a reference, not ground truth. --seed sets the RANSAC seed of both mvfilter modes
// (default 0), to see how much of a difference between two runs is the random sampling. The last
// two columns hold the default mode's rotation sd (RefineResult::rotation_sd_deg) and its error
// measured in that sd: how far the covariance under the keypoint noise is from the real error.
#include <mvfilter/mvfilter.h>

#include <CLI/CLI.hpp>
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

struct Frame {
  int index;
  Eigen::Matrix3d R_wc;  // camera-to-world
  Eigen::Vector3d t_wc;
};

double rotation_error_deg(const Eigen::Matrix3d& A, const Eigen::Matrix3d& B) {
  const double s = std::min(1.0, (A - B).norm() / (2.0 * std::sqrt(2.0)));
  return 2.0 * std::asin(s) * 180.0 / M_PI;
}

double median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  std::string root = "../shared/data";
  double scale = 0.5;
  std::vector<int> gaps = {2, 4, 8};
  std::uint64_t seed = 0;  // RANSAC seed of both mvfilter modes
  CLI::App app(
      "Rotation error against the SfM poses of the JHU sinus sequences "
      "(DATA_DIR/endo_sinus_jhu_seq1\n"
      "and _seq2) for mvfilter's default and paper modes and OpenCV findEssentialMat + "
      "recoverPose,\n"
      "on the same ORB matches. Exit codes: 0 done, 2 bad argument or no sequence with poses.",
      "mvfilter_jhu_rotation");
  app.add_option("DATA_DIR", root, "the folder holding the sequences")->capture_default_str();
  app.add_option("--scale", scale, "detect and match on the frames resized by S in (0, 1]")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  app.add_option("--gaps", gaps, "frame gaps of the pairs, comma-separated")
      ->delimiter(',')
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--seed", seed, "RANSAC seed of both mvfilter modes")->capture_default_str();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;  // --help: 0; a bad argument: 2
  }
  if (!(scale > 0)) {
    std::fprintf(stderr, "mvfilter_jhu_rotation: --scale must be in (0, 1]\n");
    return 2;
  }
  const char* kSequences[] = {"endo_sinus_jhu_seq1", "endo_sinus_jhu_seq2"};
  const auto has_poses = [&](const char* seq) {
    return fs::is_regular_file(fs::path(root) / seq / "DERIVED_poses_T_world_from_cam.txt");
  };
  if (std::none_of(std::begin(kSequences), std::end(kSequences), has_poses)) {
    std::fprintf(stderr, "mvfilter_jhu_rotation: %s holds no JHU sequence with poses\n",
                 root.c_str());
    return 2;
  }
  std::printf(
      "| sequence | gap | pairs | SfM rot deg (median) | mvfilter default | of which pure rotation "
      "| mvfilter paper | OpenCV findEssentialMat | default: rotation sd (median) | default: error "
      "/ sd (median) |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|\n");
  for (const char* seq : kSequences) {
    const fs::path d = fs::path(root) / seq;
    std::ifstream poses(d / "DERIVED_poses_T_world_from_cam.txt");
    if (!poses) {
      std::fprintf(stderr, "skipping %s: no poses\n", d.c_str());
      continue;
    }
    std::map<int, Frame> frames;
    Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
    std::string line;
    while (std::getline(poses, line)) {
      std::istringstream ss(line);
      Frame f;
      double fx, fy, cx, cy, v[12];
      if (!(ss >> f.index >> fx >> fy >> cx >> cy)) continue;
      for (double& x : v) ss >> x;
      f.R_wc << v[0], v[1], v[2], v[4], v[5], v[6], v[8], v[9], v[10];
      f.t_wc << v[3], v[7], v[11];
      K << fx * scale, 0, cx * scale, 0, fy * scale, cy * scale, 0, 0, 1;
      if (fs::exists(d / "frames" / cv::format("%08d.jpg", f.index))) frames[f.index] = f;
    }
    cv::Mat mask = cv::imread((d / "undistorted_mask.png").string(), cv::IMREAD_GRAYSCALE);
    if (!mask.empty()) {
      cv::resize(mask, mask, cv::Size(), scale, scale, cv::INTER_AREA);
      cv::threshold(mask, mask, 127, 255, cv::THRESH_BINARY);
      cv::erode(mask, mask, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(31, 31)));
    }
    std::vector<int> ids;
    for (const auto& kv : frames) ids.push_back(kv.first);
    cv::Mat K_cv;
    cv::eigen2cv(K, K_cv);
    for (int gap : gaps) {
      std::vector<double> sfm, e_default, e_paper, e_cv;
      std::vector<double> sd_default, error_in_sds;  // pairs with a rotation covariance
      int pure_rotation = 0;                         // default-mode pairs reported as pure rotation
      for (std::size_t i = 0; i + 1 < ids.size(); ++i) {
        // Consecutive frame numbers only: seq2 also holds frames at stride 25.
        const int a_id = ids[i], b_id = a_id + gap;
        if (!frames.count(b_id)) continue;
        const Frame& fa = frames[a_id];
        const Frame& fb = frames[b_id];
        const Eigen::Matrix3d R_ba = fb.R_wc.transpose() * fa.R_wc;  // b_from_a
        cv::Mat a = cv::imread((d / "frames" / cv::format("%08d.jpg", a_id)).string(),
                               cv::IMREAD_GRAYSCALE);
        cv::Mat b = cv::imread((d / "frames" / cv::format("%08d.jpg", b_id)).string(),
                               cv::IMREAD_GRAYSCALE);
        cv::resize(a, a, cv::Size(), scale, scale, cv::INTER_AREA);
        cv::resize(b, b, cv::Size(), scale, scale, cv::INTER_AREA);
        const mvfilter::MatchResult m = mvfilter::match_orb(a, b, {}, mask, mask);
        sfm.push_back(rotation_error_deg(R_ba, Eigen::Matrix3d::Identity()));
        // The default mode as the tools call it: PROSAC by descriptor distance, and each match's
        // noise from its keypoints' pyramid levels.
        const mvfilter::MatchPriors priors = m.priors();
        mvfilter::Options default_mode, paper_mode = mvfilter::Options::paper();
        default_mode.epipolar.ransac.seed = paper_mode.epipolar.ransac.seed = seed;
        const mvfilter::Selection sd = mvfilter::select(m.x_a, m.x_b, K, default_mode, priors);
        const mvfilter::Selection sp = mvfilter::select(m.x_a, m.x_b, K, paper_mode);
        // A pure-rotation status comes with its rotation (t = 0): it counts like a pose. Any
        // other status has no rotation and counts as an infinite error.
        auto error = [&](const mvfilter::Selection& s) {
          return s.status == mvfilter::Status::kOk || s.status == mvfilter::Status::kPureRotation
                     ? rotation_error_deg(s.R, R_ba)
                     : INFINITY;
        };
        e_default.push_back(error(sd));
        if (sd.refine.has_covariance) {
          sd_default.push_back(sd.refine.rotation_sd_deg);
          error_in_sds.push_back(e_default.back() / sd.refine.rotation_sd_deg);
        }
        e_paper.push_back(error(sp));
        pure_rotation += sd.status == mvfilter::Status::kPureRotation;
        double cv_err = INFINITY;
        if (m.x_a.size() >= 5) {
          std::vector<cv::Point2d> pa, pb;
          for (std::size_t k = 0; k < m.x_a.size(); ++k) {
            pa.emplace_back(m.x_a[k].x(), m.x_a[k].y());
            pb.emplace_back(m.x_b[k].x(), m.x_b[k].y());
          }
          cv::Mat inl;
          const cv::Mat E = cv::findEssentialMat(pa, pb, K_cv, cv::RANSAC, 0.999, 1.0, inl);
          if (E.rows == 3) {
            cv::Mat R, t;
            cv::recoverPose(E, pa, pb, K_cv, R, t, inl);
            Eigen::Matrix3d R_e;
            cv::cv2eigen(R, R_e);
            cv_err = rotation_error_deg(R_e, R_ba);
          }
        }
        e_cv.push_back(cv_err);
      }
      if (sfm.empty()) continue;
      std::printf("| %s | %d | %zu | %.2f | %.2f | %d | %.2f | %.2f | %.2f | %.1f |\n", seq, gap,
                  sfm.size(), median(sfm), median(e_default), pure_rotation, median(e_paper),
                  median(e_cv), median(sd_default), median(error_in_sds));
    }
  }
  std::printf(
      "\nMedian rotation error in degrees against the SfM poses; scale %.2f; ORB with the "
      "field-of-view mask.\nRotation sd: the default mode's (RefineResult::rotation_sd_deg), "
      "over its pairs with one; error / sd: the error in those sds.\n",
      scale);
  return 0;
}
