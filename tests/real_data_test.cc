// mvfilter_match on the real surgical pairs in ../shared/data (third-party, read at run time,
// never committed). Each test skips when its data is absent.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <string>

#include "annotated_pair.h"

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
};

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
                          "' " + extra + " 2>&1";
  Outcome o;
  FILE* p = popen(cmd.c_str(), "r");
  char buf[4096];
  while (p && std::fgets(buf, sizeof buf, p)) o.output += buf;
  const int status = p ? pclose(p) : -1;
  o.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  if (o.exit_code == 0) {
    AnnotatedPair pair;
    std::ifstream csv(dir / "m.csv");
    parse_matches_csv(csv, "m.csv", &pair);
    o.matches = pair.x_a.size();
    std::ifstream in(dir / "m.json");
    const nlohmann::json j = nlohmann::json::parse(in);
    o.status = j.at("status").get<std::string>();
    o.kept = j.at("kept").get<int>();
    o.verdicts = j.at("outlier").size();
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

TEST(RealData, JhuSinusFramesWithTheirK) {
  const fs::path d = data_root() / "endo_sinus_jhu_seq1";
  if (!fs::exists(d / "frames" / "00004584.jpg")) GTEST_SKIP() << "no " << d;
  std::ifstream in(d / "camera_intrinsics_per_view");
  double fx, fy, cx, cy;
  ASSERT_TRUE(in >> fx >> fy >> cx >> cy);
  std::ostringstream K;
  K << fx << " 0 " << cx << " 0 " << fy << " " << cy << " 0 0 1";
  expect_sane(match(d / "frames" / "00004584.jpg", d / "frames" / "00004588.jpg", K.str(),
                    "--scale 0.5 --mask '" + (d / "undistorted_mask.png").string() + "'"),
              kMinKeptJhu);
}

}  // namespace
}  // namespace tools
}  // namespace mvfilter
