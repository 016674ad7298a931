// mvfilter_match, select() and mvfilter_posed_pairs on the real data in ../shared/data
// (third-party, read at run time, never committed). Each test skips when its data is absent.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "annotated_pair.h"
#include "mvfilter/matching.h"
#include "mvfilter/select.h"

namespace mvfilter {
namespace tools {
namespace {
namespace fs = std::filesystem;

fs::path data_root() {
  const char* env = std::getenv("MVFILTER_DATA");
  return env ? fs::path(env) : fs::path(MVFILTER_SHARED_DATA);
}

struct Outcome {
  int exit_code = -1;
  std::string output, status;
  std::size_t matches = 0, verdicts = 0;
  int kept = 0;
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();  // b_from_a
};

// A command's exit code (-1 when it did not exit) and its output, stderr included.
struct ToolRun {
  int exit_code = -1;
  std::string output;
};
ToolRun run(const std::string& command) {
  ToolRun r;
  FILE* p = popen((command + " 2>&1").c_str(), "r");
  char buf[4096];
  while (p && std::fgets(buf, sizeof buf, p)) r.output += buf;
  const int status = p ? pclose(p) : -1;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

// Runs mvfilter_match on two images with K and reads back what it wrote.
Outcome match(const fs::path& a, const fs::path& b, const std::string& K_text,
              const std::string& extra = "") {
  const fs::path dir = fs::temp_directory_path() /
                       ("mvfilter_real_" + std::to_string(::getpid()) + "_" + a.stem().string());
  fs::create_directories(dir);
  std::ofstream(dir / "K.txt") << K_text;
  const std::string cmd = std::string(MVFILTER_MATCH) + " '" + a.string() + "' '" + b.string() +
                          "' --K '" + (dir / "K.txt").string() + "' --out '" +
                          (dir / "m.csv").string() + "' --json '" + (dir / "m.json").string() +
                          "' " + extra;
  Outcome o;
  const ToolRun r = run(cmd);
  o.output = r.output;
  o.exit_code = r.exit_code;
  if (o.exit_code == 0) {
    AnnotatedPair pair;
    std::ifstream csv(dir / "m.csv");
    parse_matches_csv(csv, "m.csv", &pair);
    o.matches = pair.x_a.size();
    std::ifstream in(dir / "m.json");
    const nlohmann::json j = nlohmann::json::parse(in);
    o.status = j.at("status").get<std::string>();
    o.kept = j.at("counts").at("kept").get<int>();
    o.verdicts = j.at("outlier").size();
    const std::vector<double> R = j.at("R").get<std::vector<double>>();  // row-major
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) o.R(r, c) = R[static_cast<std::size_t>(3 * r + c)];
  }
  fs::remove_all(dir);
  return o;
}

// No intrinsics ship with these pairs: a nominal pinhole with a 60 degree field of view.
std::string nominal_K(const fs::path& image) {
  const cv::Mat img = cv::imread(image.string(), cv::IMREAD_GRAYSCALE);
  const double f = 0.866 * img.cols;
  std::ostringstream k;
  k << f << " 0 " << img.cols / 2.0 << " 0 " << f << " " << img.rows / 2.0 << " 0 0 1";
  return k.str();
}

void expect_sane(const Outcome& o, int min_kept) {
  ASSERT_EQ(o.exit_code, 0) << o.output;
  EXPECT_EQ(o.status, "ok") << o.output;
  EXPECT_GE(o.kept, min_kept) << o.output;
  EXPECT_LE(static_cast<std::size_t>(o.kept), o.matches);
  EXPECT_EQ(o.verdicts, o.matches);  // one verdict per written match
}

// Sane means: a geometry, a verdict per match, and a kept set well above the 8 matches any
// geometry needs. The Hamlyn and liver pairs keep 100-300 matches; 30 leaves a wide margin.
constexpr int kMinKept = 30;
// The JHU sinus frames are blurred HD video of smooth mucosa: ORB finds few reliable matches
// (about 100 at half resolution, a quarter of them kept, measured), so only the minimum holds.
constexpr int kMinKeptJhu = 8;

TEST(RealData, EmdqHamlynAndLiverPairs) {
  const fs::path d = data_root() / "endo_emdq_pairs";
  if (!fs::exists(d / "HamlynData1.jpg")) GTEST_SKIP() << "no " << d;
  expect_sane(match(d / "HamlynData1.jpg", d / "HamlynData2.jpg", nominal_K(d / "HamlynData1.jpg")),
              kMinKept);
  expect_sane(match(d / "liver1.jpg", d / "liver2.jpg", nominal_K(d / "liver1.jpg")), kMinKept);
}

TEST(RealData, RvimConsecutiveLaparoscopyFrames) {
  const fs::path d = data_root() / "endo_laparoscopy_rvim" / "vid_0";
  if (!fs::exists(d / "frame_00.png")) GTEST_SKIP() << "no " << d;
  for (const char* pair : {"00", "05", "10"}) {
    const std::string next = std::to_string(std::stoi(pair) + 2);
    const fs::path a = d / ("frame_" + std::string(pair) + ".png");
    const fs::path b = d / ("frame_" + std::string(next.size() < 2 ? "0" : "") + next + ".png");
    const Outcome o = match(a, b, nominal_K(a));
    ASSERT_EQ(o.exit_code, 0) << o.output;
    // 320x240 frames a few frames apart can have too little motion, or parallax below the noise
    // (K R K^-1 explains the matches: pure rotation as far as two views can tell): a status.
    EXPECT_TRUE(o.status == "ok" || o.status == "no_motion" || o.status == "pure_rotation")
        << o.output;
    EXPECT_EQ(o.verdicts, o.matches);
  }
}

// The camera-to-world rotation of one frame in DERIVED_poses_T_world_from_cam.txt (index, fx,
// fy, cx, cy, then the 3x4 [R | t] row by row); false when the frame is not listed.
bool sfm_rotation(const fs::path& poses, int frame, Eigen::Matrix3d* R_wc) {
  std::ifstream in(poses);
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ss(line);
    int index;
    double intrinsics[4], v[12];
    if (!(ss >> index >> intrinsics[0] >> intrinsics[1] >> intrinsics[2] >> intrinsics[3]) ||
        index != frame)
      continue;
    for (double& x : v) ss >> x;
    *R_wc << v[0], v[1], v[2], v[4], v[5], v[6], v[8], v[9], v[10];
    return static_cast<bool>(ss);
  }
  return false;
}

// The sequence's K (camera_intrinsics_per_view: fx fy cx cy) for images resized by `scale`.
bool jhu_intrinsics(const fs::path& sequence, double scale, Eigen::Matrix3d* K) {
  std::ifstream in(sequence / "camera_intrinsics_per_view");
  double fx, fy, cx, cy;
  if (!(in >> fx >> fy >> cx >> cy)) return false;
  *K << fx * scale, 0, cx * scale, 0, fy * scale, cy * scale, 0, 0, 1;
  return true;
}

double rotation_angle_deg(const Eigen::Matrix3d& R) {
  return Eigen::AngleAxisd(R).angle() * 180.0 / M_PI;
}

// Rotation errors against the SfM reconstruction over sinus frame pairs eight frames apart
// (about 1.5 deg of rotation each, 27 pairs), with ORB at half resolution inside the field-of-view
// mask and select() in those pixels, as a user of the library runs it. The SfM poses are a
// reference, not ground truth, and blurred mucosa gives a few dozen good matches per pair, so the
// bound is on the median: clearly closer to the SfM rotation than no rotation at all (whose error
// is the SfM rotation itself).
constexpr double kMaxJhuMedianErrorShare = 0.75;
constexpr int kJhuGap = 8;
constexpr double kJhuScale = 0.5;

TEST(RealData, JhuSinusRotationsAgreeWithTheSfmPoses) {
  const fs::path d = data_root() / "endo_sinus_jhu_seq1";
  if (!fs::exists(d / "frames" / "00004584.jpg")) GTEST_SKIP() << "no " << d;
  Eigen::Matrix3d K;
  ASSERT_TRUE(jhu_intrinsics(d, kJhuScale, &K));
  cv::Mat mask = cv::imread((d / "undistorted_mask.png").string(), cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(mask.empty());
  cv::resize(mask, mask, cv::Size(), kJhuScale, kJhuScale, cv::INTER_AREA);
  cv::threshold(mask, mask, 127, 255, cv::THRESH_BINARY);
  cv::erode(mask, mask, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(31, 31)));
  const auto read = [&](const fs::path& path) {
    cv::Mat image = cv::imread(path.string(), cv::IMREAD_GRAYSCALE), half;
    cv::resize(image, half, cv::Size(), kJhuScale, kJhuScale, cv::INTER_AREA);
    return half;
  };
  const fs::path poses = d / "DERIVED_poses_T_world_from_cam.txt";
  std::vector<double> errors, sfm;
  for (int a = 4584; a < 5584; ++a) {  // every frame pair of the sequence with SfM poses
    const int b = a + kJhuGap;
    const fs::path image_a = d / "frames" / cv::format("%08d.jpg", a);
    const fs::path image_b = d / "frames" / cv::format("%08d.jpg", b);
    Eigen::Matrix3d R_a, R_b;
    if (!fs::exists(image_a) || !fs::exists(image_b) || !sfm_rotation(poses, a, &R_a) ||
        !sfm_rotation(poses, b, &R_b))
      continue;
    const MatchResult m = match_orb(read(image_a), read(image_b), {}, mask, mask);
    const Selection s = select(m.x_a, m.x_b, K, Options{}, m.priors());
    const Eigen::Matrix3d R_sfm = R_b.transpose() * R_a;  // b_from_a
    sfm.push_back(rotation_angle_deg(R_sfm));
    // A pure rotation comes with its rotation; any other status has none.
    errors.push_back(s.status == Status::kOk || s.status == Status::kPureRotation
                         ? rotation_angle_deg(s.R.transpose() * R_sfm)
                         : std::numeric_limits<double>::infinity());
  }
  ASSERT_GE(errors.size(), 8u) << "too few frame pairs with SfM poses";
  const auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  EXPECT_LT(median(errors), kMaxJhuMedianErrorShare * median(sfm))
      << "median SfM rotation " << median(sfm) << " deg over " << errors.size() << " pairs";
}

// mvfilter_match on one sinus pair at half resolution with the field-of-view mask: a geometry
// and a verdict per match.
TEST(RealData, JhuSinusFramesThroughTheMatchTool) {
  const fs::path d = data_root() / "endo_sinus_jhu_seq1";
  if (!fs::exists(d / "frames" / "00004584.jpg")) GTEST_SKIP() << "no " << d;
  Eigen::Matrix3d K_full;
  ASSERT_TRUE(jhu_intrinsics(d, 1.0, &K_full));
  std::ostringstream K;
  K << K_full.format(Eigen::IOFormat(Eigen::FullPrecision, Eigen::DontAlignCols, " ", " "));
  expect_sane(match(d / "frames" / "00004584.jpg", d / "frames" / "00004588.jpg", K.str(),
                    "--scale 0.5 --mask '" + (d / "undistorted_mask.png").string() + "'"),
              kMinKeptJhu);
}

// mvfilter_posed_pairs on the Middlebury temple ring: 13 pairs of neighbouring views, each with
// its exact, gantry-calibrated K. The views are near-affine, so the matches hardly tell the focal
// length; the default mode must keep the K it is given, and find a pose on every pair.
TEST(RealData, MiddleburyTempleRingKeepsItsExactK) {
  const fs::path d = data_root() / "middlebury_temple_sparse_ring";
  if (!fs::exists(d / "templeSR_par.txt")) GTEST_SKIP() << "no " << d;
  const ToolRun r = run(std::string(MVFILTER_POSED_PAIRS) + " '" + data_root().string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(
      r.output.find("Default mode: 0 of 13 pairs took an estimated focal length, 0 fell back"),
      std::string::npos)
      << r.output;
  // The default row's "no pose" column.
  const std::size_t row = r.output.find("| mvfilter default | 13 |");
  ASSERT_NE(row, std::string::npos) << r.output;
  std::istringstream cells(r.output.substr(row, r.output.find('\n', row) - row));
  std::string cell;
  std::vector<std::string> fields;
  while (std::getline(cells, cell, '|')) fields.push_back(cell);
  ASSERT_GE(fields.size(), 6u) << r.output;
  EXPECT_EQ(std::stoi(fields[5]), 0) << "pairs without a pose: " << r.output;
}

// Both sets of mvfilter_posed_pairs at RANSAC seeds 0-3: every pair gets a result and the tool
// exits 0. ScanNet's pairs hold few correct matches; at seed 3 one of them draws a near-singular
// homography, whose decompositions must not reach the motion-vector test as poses.
constexpr int kPosedPairsSeeds = 4;
TEST(RealData, PosedPairsRunAtEverySeed) {
  if (!fs::exists(data_root() / "scannet_superglue_pairs" / "scannet_sample_pairs_with_gt.txt"))
    GTEST_SKIP() << "no " << data_root() / "scannet_superglue_pairs";
  for (int seed = 0; seed < kPosedPairsSeeds; ++seed) {
    const ToolRun r = run(std::string(MVFILTER_POSED_PAIRS) + " '" + data_root().string() +
                          "' --seed " + std::to_string(seed));
    EXPECT_EQ(r.exit_code, 0) << "seed " << seed << ": " << r.output;
    EXPECT_NE(r.output.find("| mvfilter default | 15 |"), std::string::npos) << r.output;
  }
}

}  // namespace
}  // namespace tools
}  // namespace mvfilter
