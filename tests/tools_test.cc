// The annotated-pair format and the command-line tools, run as a user would run them.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iterator>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <random>
#include <regex>
#include <sstream>
#include <string>

#include "annotated_pair.h"
#include "drawing.h"
#include "evaluation.h"
#include "frames.h"
#include "gms.h"
#include "luma_video.h"
#include "mvfilter/epipolar.h"
#include "mvfilter/essential.h"
#include "synthetic.h"
#include "video.h"

namespace mvfilter {
namespace tools {
namespace {
namespace fs = std::filesystem;

struct Ran {
  int exit_code;
  std::string output;  // stdout and stderr
};

Ran run(const std::string& command) {
  Ran r{-1, ""};
  FILE* p = popen((command + " 2>&1").c_str(), "r");
  if (!p) return r;
  char buf[4096];
  while (std::fgets(buf, sizeof buf, p)) r.output += buf;
  const int status = pclose(p);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

std::string q(const fs::path& p) { return "'" + p.string() + "'"; }

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

class ToolsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("mvfilter_tools_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  void write(const fs::path& p, const std::string& content) {
    fs::create_directories(p.parent_path());
    std::ofstream(p, std::ios::binary) << content;
  }
  // A pair with a known geometry: noise-free sideways motion plus two mismatches.
  fs::path make_pair(const std::string& name) {
    const fs::path d = dir_ / "data" / name;
    write(d / "K.txt", "500 0 320\n0 500 240\n0 0 1\n");
    std::ostringstream csv;
    csv << "xa,ya,xb,yb,outlier,kind,extra\n";
    for (int i = 0; i < 60; ++i) {
      const double depth = 4.0 + (i % 7) * 0.5;
      const double X = ((i * 37) % 600 - 300) / 500.0 * depth,
                   Y = ((i * 53) % 440 - 220) / 500.0 * depth;
      csv << 500 * X / depth + 320 << "," << 500 * Y / depth + 240 << ","
          << 500 * (X + 0.3) / depth + 320 << "," << 500 * (Y + 0.05) / depth + 240
          << ",0,rigid,x\n";
    }
    csv << "100,100,300,40,1,mismatch,y\n";
    csv << "500,400,120,90,1,mismatch,z\n";
    write(d / "matches.csv", csv.str());
    return d;
  }
  fs::path dir_;
};

TEST(AnnotatedPairFormat, RoundTrip) {
  AnnotatedPair p;
  p.x_a = {Point2(1.5, 2.25), Point2(100.125, 7)};
  p.x_b = {Point2(3, 4), Point2(5.5, 6.75)};
  p.outlier = {0, 1};
  p.kind = {"rigid", "tool"};
  p.distance = {12, 40};
  p.epi_offset = {0.25, 7.5};
  p.noise_scale = {1.0, 2.0736};
  std::istringstream in(format_matches_csv(p));
  AnnotatedPair back;
  parse_matches_csv(in, "mem", &back);
  EXPECT_EQ(back.x_a, p.x_a);
  EXPECT_EQ(back.x_b, p.x_b);
  EXPECT_EQ(back.outlier, p.outlier);
  EXPECT_EQ(back.kind, p.kind);
  EXPECT_EQ(back.distance, p.distance);
  EXPECT_EQ(back.epi_offset, p.epi_offset);
  EXPECT_EQ(back.noise_scale, p.noise_scale);
  Eigen::Matrix3d K;
  K << 500.5, 0, 320, 0, 501, 240, 0, 0, 1;
  std::istringstream k(format_intrinsics(K));
  EXPECT_EQ(parse_intrinsics(k, "K"), K);
}

TEST(AnnotatedPairFormat, AcceptsCrlfBomBlankLinesAndExtraColumns) {
  std::istringstream in(
      "\xEF\xBB\xBFnote,outlier,yb,xb,ya,xa\r\nhello,1,4,3,2,1\r\n\r\nbye,0,8,7,6,5\r\n");
  AnnotatedPair p;
  parse_matches_csv(in, "m.csv", &p);
  ASSERT_EQ(p.x_a.size(), 2u);
  EXPECT_EQ(p.x_a[0], Point2(1, 2));
  EXPECT_EQ(p.x_b[1], Point2(7, 8));
  EXPECT_EQ(p.outlier, (Mask{1, 0}));
  EXPECT_TRUE(p.kind.empty());
  std::istringstream header_only("xa,ya,xb,yb,outlier\n");
  parse_matches_csv(header_only, "m.csv", &p);
  EXPECT_TRUE(p.x_a.empty());
}

// Numbers read as strtod reads them: a leading '+', spaces around a field, exponents, hexadecimal
// and signed zeros.
TEST(AnnotatedPairFormat, ReadsNumbersAsStrtodDoes) {
  std::istringstream in("xa,ya,xb,yb\n+1.5, 2 ,0x1p3,-0\n1e2,.25,-3.,0.1\n");
  AnnotatedPair p;
  parse_matches_csv(in, "m.csv", &p);
  ASSERT_EQ(p.x_a.size(), 2u);
  EXPECT_EQ(p.x_a[0], Point2(1.5, 2));
  EXPECT_EQ(p.x_b[0].x(), 8.0);
  EXPECT_EQ(p.x_b[0].y(), 0.0);
  EXPECT_TRUE(std::signbit(p.x_b[0].y()));
  EXPECT_EQ(p.x_a[1], Point2(100, 0.25));
  EXPECT_EQ(p.x_b[1], Point2(-3, std::strtod("0.1", nullptr)));
}

void expect_format_error(const std::string& csv, const std::string& needle) {
  std::istringstream in(csv);
  AnnotatedPair p;
  try {
    parse_matches_csv(in, "m.csv", &p);
    ADD_FAILURE() << "accepted: " << csv.substr(0, 60);
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

TEST(AnnotatedPairFormat, RefusesBadFilesNamingTheLine) {
  expect_format_error("", "m.csv: empty file");
  expect_format_error("xa,ya,xb,outlier\n1,2,3,0\n",
                      "m.csv:1: header lacks the required column 'yb'");
  expect_format_error("xa,ya,xb,yb,outlier\n1,2,3,4,0\n1,2,x,4,0\n",
                      "m.csv:3: xb 'x' is not a number");
  expect_format_error("xa,ya,xb,yb,outlier\n1,nan,3,4,0\n", "m.csv:2: ya 'nan' is not a finite");
  expect_format_error("xa,ya,xb,yb,outlier\n1,2,inf,4,0\n", "m.csv:2: xb 'inf' is not a finite");
  expect_format_error("xa,ya,xb,yb,outlier\n1,2,1e999,4,0\n",
                      "m.csv:2: xb '1e999' is not a finite");
  expect_format_error("xa,ya,xb,yb,outlier\n1,2,3,+-4,0\n", "m.csv:2: yb '+-4' is not a number");
  expect_format_error("xa,ya,xb,yb,outlier\n1,2,3,4e,0\n", "m.csv:2: yb '4e' is not a number");
  expect_format_error("xa,ya,xb,yb,outlier\n1,2,3,4\n", "m.csv:2: expected 5 fields, found 4");
  expect_format_error("xa,ya,xb,yb,outlier\n1,2,3,4,0,9\n", "m.csv:2: expected 5 fields, found 6");
  expect_format_error("xa,ya,xb,yb,outlier\n1,2,3,4,2\n",
                      "m.csv:2: outlier label '2' is not 0 or 1");
  expect_format_error("xa,ya,xb,yb,outlier\n" + std::string(5000, '1') + "\n",
                      "m.csv:2: line longer");
  expect_format_error("xa,ya,xb,yb,outlier\n1,2,3,,0\n", "m.csv:2: yb is empty");
  expect_format_error("xa,ya,xb,yb,outlier,noise_scale\n1,2,3,4,0,1\n1,2,3,4,0,0\n",
                      "m.csv:3: noise_scale must be > 0");
  expect_format_error("xa,ya,xb,yb,outlier,noise_scale\n1,2,3,4,0,-2\n",
                      "m.csv:2: noise_scale must be > 0");
}

TEST(AnnotatedPairFormat, RefusesBadIntrinsics) {
  auto expect_bad = [](const std::string& text, const std::string& needle) {
    std::istringstream in(text);
    try {
      parse_intrinsics(in, "K.txt");
      ADD_FAILURE() << "accepted K: " << text;
    } catch (const FormatError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  expect_bad("500 0 320 0 500 240 0 0", "K.txt: expected 9 numbers");
  expect_bad("500 0 320 0 500 240 0 0 1 7", "more than 9");
  expect_bad("500 0 320 0 500 240 0 0 2", "not a valid intrinsic matrix");
  expect_bad("-500 0 320 0 500 240 0 0 1", "fx and fy must be > 0");
  expect_bad("500 0 320 0 nan 240 0 0 1", "not a finite number");
}

// The pose of a JSON record: R row-major, t. A record without a full pose fails the test and
// gives NaNs, which fail every bound after it.
Pose json_pose(const nlohmann::json& j) {
  const std::vector<double> R = j.at("R").get<std::vector<double>>();
  const std::vector<double> t = j.at("t").get<std::vector<double>>();
  Pose p;
  if (R.size() != 9 || t.size() != 3) {
    ADD_FAILURE() << "R has " << R.size() << " numbers and t " << t.size();
    p.R.setConstant(std::nan(""));
    p.t.setConstant(std::nan(""));
    return p;
  }
  p.R = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(R.data());
  p.t = Eigen::Vector3d(t[0], t[1], t[2]);
  return p;
}

// make_pair()'s matches are noise-free, written to 6 digits: the pose comes back to that.
constexpr double kNoiseFreeMaxDeg = 0.01;

TEST_F(ToolsTest, EvaluateWritesOneVerdictPerRowAndTheTable) {
  make_pair("p1");
  make_pair("p2");
  const fs::path json = dir_ / "out.json";
  const Ran r = run(std::string(MVFILTER_EVALUATE) + " " + q(dir_ / "data") + " --json " + q(json));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("| p1 "), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("OpenCV USAC_MAGSAC"), std::string::npos);
  EXPECT_NE(r.output.find("mismatch recall"), std::string::npos);
  std::ifstream in(json);
  const nlohmann::json j = nlohmann::json::parse(in);
  ASSERT_EQ(j.at("pairs").size(), 2u);
  for (const nlohmann::json& pair : j.at("pairs")) {
    const std::vector<int> outlier = pair.at("outlier").get<std::vector<int>>();
    ASSERT_EQ(outlier.size(), 62u);  // one per row of matches.csv
    // The two mismatches (last rows) are far off the epipolar lines: both flagged.
    EXPECT_EQ(outlier[60], 1);
    EXPECT_EQ(outlier[61], 1);
    // The shared schema per pair: the geometry and a verdict per match.
    EXPECT_EQ(pair.at("verdict").size(), 62u);
    EXPECT_EQ(pair.at("verdict")[60], "epipolar_outlier");
    EXPECT_EQ(pair.at("F").size(), 9u);
    EXPECT_EQ(pair.at("K").size(), 9u);
    // Noise-free rigid matches: none rejected, and the pose is the true one.
    EXPECT_EQ(pair.at("labels").at("tp"), 2);
    EXPECT_EQ(pair.at("labels").at("fp"), 0);
    EXPECT_EQ(pair.at("labels").at("tn"), 60);
    const Pose pose = json_pose(pair);
    EXPECT_LT(synthetic::rotation_error_deg(pose.R, Eigen::Matrix3d::Identity()), kNoiseFreeMaxDeg);
    EXPECT_LT(synthetic::direction_error_deg(pose.t, Eigen::Vector3d(0.3, 0.05, 0.0)),
              kNoiseFreeMaxDeg);
  }
  EXPECT_EQ(j.at("schema_version"), 2);
  EXPECT_EQ(j.at("tool"), "mvfilter_evaluate");
  // The default comparison: both modes, the epipolar stage and MAGSAC; FM_RANSAC on request.
  std::vector<std::string> methods;
  for (const nlohmann::json& m : j.at("summary").at("methods")) methods.push_back(m.at("method"));
  EXPECT_EQ(methods, (std::vector<std::string>{"mvfilter default", "mvfilter paper",
                                               "mvfilter epipolar stage", "OpenCV USAC_MAGSAC"}));
  EXPECT_EQ(r.output.find("FM_RANSAC"), std::string::npos);
  EXPECT_NE(r.output.find("[2/2] p2: ok"), std::string::npos) << r.output;  // progress
  const Ran all = run(std::string(MVFILTER_EVALUATE) + " " + q(dir_ / "data") +
                      " --quiet --compare fm_ransac,magsac");
  ASSERT_EQ(all.exit_code, 0) << all.output;
  EXPECT_NE(all.output.find("| OpenCV FM_RANSAC "), std::string::npos) << all.output;
  EXPECT_EQ(all.output.find("mvfilter paper"), std::string::npos) << all.output;
  EXPECT_EQ(all.output.find("[1/2]"), std::string::npos) << all.output;
  // Targets that are not met (these pairs have no non-rigid match to recall) give exit 3,
  // after the table and the JSON.
  const Ran targets = run(std::string(MVFILTER_EVALUATE) + " " + q(dir_ / "data") +
                          " --quiet --targets --json " + q(dir_ / "t.json"));
  EXPECT_EQ(targets.exit_code, 3) << targets.output;
  EXPECT_NE(targets.output.find("| non-rigid recall | nan |"), std::string::npos) << targets.output;
  EXPECT_TRUE(fs::exists(dir_ / "t.json"));
  const Ran bogus =
      run(std::string(MVFILTER_EVALUATE) + " " + q(dir_ / "data") + " --compare magsac,fast");
  EXPECT_EQ(bogus.exit_code, 2);
  EXPECT_NE(bogus.output.find("unknown method 'fast'"), std::string::npos) << bogus.output;
  // A pair's matches.csv names its pair.
  const Ran one =
      run(std::string(MVFILTER_EVALUATE) + " " + q(dir_ / "data" / "p1" / "matches.csv"));
  EXPECT_EQ(one.exit_code, 0) << one.output;
  EXPECT_NE(one.output.find("| p1 "), std::string::npos) << one.output;
}

TEST_F(ToolsTest, EvaluateReportsRecallByKindAndTrueOffset) {
  // The pair of make_pair with an epi_offset column: its two mismatches put in the 1-2 px and
  // the >= 5 px bins (the offsets are labels here; both are flagged either way).
  const fs::path d = make_pair("p1");
  std::ifstream in(d / "matches.csv");
  std::ostringstream csv;
  std::string line;
  std::getline(in, line);
  csv << line << ",epi_offset\n";
  int row = 0;
  while (std::getline(in, line))
    csv << line << "," << (row++ < 60 ? "0.1" : row == 61 ? "1.5" : "6") << "\n";
  in.close();
  write(d / "matches.csv", csv.str());
  const fs::path json = dir_ / "out.json";
  const Ran r = run(std::string(MVFILTER_EVALUATE) + " " + q(dir_ / "data") +
                    " --quiet --compare default,gms --json " + q(json));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("Recall by kind and true epipolar offset"), std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("| mvfilter default         | mismatch  |"), std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("| GMS "), std::string::npos) << r.output;
  std::ifstream json_in(json);
  const nlohmann::json j = nlohmann::json::parse(json_in);
  const nlohmann::json& m = j.at("summary").at("methods").at(0);
  ASSERT_EQ(m.at("method"), "mvfilter default");
  EXPECT_EQ(m.at("outliers_by_offset").at("mismatch"), (std::vector<int>{0, 1, 0, 0, 1}));
  const nlohmann::json& recall = m.at("recall_by_offset").at("mismatch");
  EXPECT_TRUE(recall[0].is_null());  // an empty bin
  EXPECT_EQ(recall[1], 1.0);
  EXPECT_EQ(recall[4], 1.0);
  EXPECT_FALSE(m.at("recall_by_offset").contains("rigid"));  // outlier kinds only
}

// 1500 matches under a smooth motion (the image moves 12 px right, 5 px down and turns by
// 2 deg) plus 500 matches between random points of a 640x480 pair: GMS keeps most of the
// coherent ones (measured 1361, 91 %: a cell's matches that cross into a second cell of B are
// dropped unless a shifted grid keeps them) and none of the scattered ones (measured 0).
constexpr double kMinCoherentKept = 0.85, kMaxScatteredKept = 0.02;

TEST(Gms, KeepsCoherentMotionAndRejectsScatteredMatches) {
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> ux(0, 640), uy(0, 480), noise(-0.5, 0.5);
  const double c = std::cos(2.0 * M_PI / 180), s = std::sin(2.0 * M_PI / 180);
  Points2 a, b;
  Mask coherent;
  for (int i = 0; i < 2000; ++i) {
    const Point2 p(ux(rng), uy(rng));
    a.push_back(p);
    if (i < 1500) {
      const Point2 q(c * (p.x() - 320) - s * (p.y() - 240) + 332,
                     s * (p.x() - 320) + c * (p.y() - 240) + 245);
      b.push_back(q + Point2(noise(rng), noise(rng)));
      coherent.push_back(1);
    } else {
      b.emplace_back(ux(rng), uy(rng));
      coherent.push_back(0);
    }
  }
  const Mask kept = gms_inliers(a, b, cv::Size(640, 480), cv::Size(640, 480));
  ASSERT_EQ(kept.size(), a.size());
  int kept_coherent = 0, kept_scattered = 0;
  for (std::size_t i = 0; i < kept.size(); ++i)
    (coherent[i] ? kept_coherent : kept_scattered) += kept[i];
  EXPECT_GE(kept_coherent, kMinCoherentKept * 1500);
  EXPECT_LE(kept_scattered, kMaxScatteredKept * 500);
  EXPECT_TRUE(gms_inliers({}, {}, cv::Size(640, 480), cv::Size(640, 480)).empty());
}

// Matches without labels, with annotated correspondences (gt_matches.csv): scored by the mean
// Sampson distance of the annotated ones under each method's F.
TEST_F(ToolsTest, EvaluateScoresUnlabelledPairsByAnnotatedCorrespondences) {
  synthetic::SceneOptions o;
  o.num_points = 300;
  o.noise_px = 0.5;
  o.outlier_ratio = 0.3;
  const synthetic::Scene scene = synthetic::make_scene(o);
  const fs::path d = dir_ / "data" / "unlabelled";
  std::ostringstream csv, gt, k;
  csv << std::setprecision(10) << "xa,ya,xb,yb\n";
  gt << std::setprecision(10) << "xa,ya,xb,yb\n";
  for (std::size_t i = 0; i < scene.x_a.size(); ++i) {
    csv << scene.x_a[i].x() << "," << scene.x_a[i].y() << "," << scene.x_b[i].x() << ","
        << scene.x_b[i].y() << "\n";
    if (!scene.is_outlier[i] && i % 25 == 0)  // a dozen noise-free annotated correspondences
      gt << scene.x_a[i].x() << "," << scene.x_a[i].y() << "," << scene.x_b_true[i].x() << ","
         << scene.x_b_true[i].y() << "\n";
  }
  write(d / "matches.csv", csv.str());
  write(d / "gt_matches.csv", gt.str());
  write(d / "K.txt", format_intrinsics(scene.K));
  const fs::path json = dir_ / "u.json";
  const Ran r = run(std::string(MVFILTER_EVALUATE) + " " + q(d) + " --json " + q(json));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("annot. median px"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("precision |"), std::string::npos) << r.output;  // no label columns
  std::ifstream in(json);
  const nlohmann::json j = nlohmann::json::parse(in);
  const nlohmann::json& pair = j.at("pairs").at(0);
  EXPECT_EQ(pair.at("status"), "ok");
  EXPECT_EQ(pair.at("F").size(), 9u);
  EXPECT_FALSE(pair.contains("labels"));
  // The scene's 0.5 px noise sits in the matches; the annotated points are noise-free, so the
  // estimated F keeps them well within a pixel.
  constexpr double kAnnotatedBoundPx = 1.0;
  EXPECT_LT(pair.at("annotated_sampson_px").get<double>(), kAnnotatedBoundPx);
  for (const nlohmann::json& m : j.at("summary").at("methods")) {
    EXPECT_LT(m.at("median_annotated_sampson_px").get<double>(), kAnnotatedBoundPx)
        << m.at("method");
    EXPECT_FALSE(m.contains("precision"));
  }
}

TEST_F(ToolsTest, EvaluateBadInputExitsTwoAndLeavesNoOutput) {
  const fs::path d = make_pair("p1");
  const fs::path json = dir_ / "out.json";
  auto expect_bad = [&](const std::string& needle) {
    const Ran r =
        run(std::string(MVFILTER_EVALUATE) + " " + q(dir_ / "data") + " --json " + q(json));
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_NE(r.output.find(needle), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(json));
  };
  write(d / "matches.csv", "xa,ya,xb,yb,outlier\n1,2,3,4,0\n1,2,3,4,7\n");
  expect_bad("matches.csv:3: outlier label '7'");
  // Every bad CSV case, through the tool: exit 2, file and line named, no output.
  const std::pair<std::string, std::string> bad_csv[] = {
      {"xa,ya,xb,outlier\n1,2,3,0\n", "matches.csv:1: header lacks the required column 'yb'"},
      {"xa,ya,xb,yb,outlier\n1,2,x,4,0\n", "matches.csv:2: xb 'x' is not a number"},
      {"xa,ya,xb,yb,outlier\n1,nan,3,4,0\n", "matches.csv:2: ya 'nan' is not a finite"},
      {"xa,ya,xb,yb,outlier\n1,2,inf,4,0\n", "matches.csv:2: xb 'inf' is not a finite"},
      {"xa,ya,xb,yb,outlier\n1,2,3,4\n", "matches.csv:2: expected 5 fields, found 4"},
      {"xa,ya,xb,yb,outlier\n" + std::string(5000, '1') + "\n", "matches.csv:2: line longer"},
  };
  for (const auto& [text, needle] : bad_csv) {
    write(d / "matches.csv", text);
    expect_bad(needle);
  }
  write(d / "matches.csv", "xa,ya,xb,yb,outlier\n1,2,3,4,0\n");
  write(d / "K.txt", "500 0 320 0 500 240 0 0 2");
  expect_bad("K.txt: not a valid intrinsic matrix");
  write(d / "K.txt", "500 0 320 0 500 240 0 0 1");

  write(d / "matches.csv", "");
  expect_bad("matches.csv: empty file");
  write(d / "matches.csv", "xa,ya,xb,yb,outlier\n");
  write(d / "K.txt", "1 2 3");
  expect_bad("K.txt: expected 9 numbers");
  const Ran missing = run(std::string(MVFILTER_EVALUATE) + " " + q(dir_ / "nowhere"));
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_NE(missing.output.find("nowhere: no such file or folder"), std::string::npos)
      << missing.output;
  const Ran usage = run(std::string(MVFILTER_EVALUATE) + " " + q(dir_ / "data") + " --mode fast");
  EXPECT_EQ(usage.exit_code, 2);
}

TEST_F(ToolsTest, EvaluateReportsTooFewMatchesAsAStatus) {
  write(dir_ / "data" / "tiny" / "K.txt", "500 0 320 0 500 240 0 0 1");
  write(dir_ / "data" / "tiny" / "matches.csv", "xa,ya,xb,yb,outlier\n1,2,3,4,0\n");
  const Ran r = run(std::string(MVFILTER_EVALUATE) + " " + q(dir_ / "data" / "tiny"));
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("too_few_matches"), std::string::npos) << r.output;
}

TEST_F(ToolsTest, MatchWritesAnnotatedMatchesJsonAndDrawings) {
  // A textured image and a copy shifted sideways: a pure-translation pair.
  cv::Mat a(480, 640, CV_8UC1);
  cv::RNG rng(7);
  rng.fill(a, cv::RNG::UNIFORM, 0, 255);
  cv::GaussianBlur(a, a, cv::Size(0, 0), 2.0);
  cv::Mat b;
  const cv::Mat M = (cv::Mat_<double>(2, 3) << 1, 0, 9, 0, 1, 2);
  cv::warpAffine(a, b, M, a.size());
  cv::imwrite((dir_ / "a.png").string(), a);
  cv::imwrite((dir_ / "b.png").string(), b);
  write(dir_ / "K.txt", "500 0 320 0 500 240 0 0 1");
  const fs::path csv = dir_ / "m.csv", json = dir_ / "m.json", png = dir_ / "m.png";
  const Ran r = run(std::string(MVFILTER_MATCH) + " " + q(dir_ / "a.png") + " " +
                    q(dir_ / "b.png") + " --K " + q(dir_ / "K.txt") + " --out " + q(csv) +
                    " --json " + q(json) + " --draw " + q(png));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  AnnotatedPair p;
  std::ifstream in(csv);
  parse_matches_csv(in, csv.string(), &p);
  EXPECT_GT(p.x_a.size(), 100u);
  EXPECT_EQ(p.distance.size(), p.x_a.size());
  EXPECT_EQ(p.noise_scale.size(), p.x_a.size());
  std::ifstream json_in(json);
  const nlohmann::json j = nlohmann::json::parse(json_in);
  EXPECT_EQ(j.at("outlier").size(), p.x_a.size());
  EXPECT_EQ(j.at("R").size(), 9u);  // row-major
  EXPECT_EQ(j.at("status"), "ok");

  EXPECT_FALSE(cv::imread(png.string()).empty());
  EXPECT_FALSE(cv::imread((dir_ / "m_cos_hist.png").string()).empty());
  // The shared schema.
  for (const char* field :
       {"schema_version", "tool", "mode", "seed", "K", "F", "E", "epipole", "sigma_px", "counts",
        "time_ms", "matching_ms", "verdict", "group_offset_px"})
    EXPECT_TRUE(j.contains(field)) << field;
  EXPECT_EQ(j.at("verdict").size(), p.x_a.size());
  EXPECT_EQ(j.at("group_offset_px").size(), p.x_a.size());
  EXPECT_EQ(j.at("tool"), "mvfilter_match");

  // A drawing's format follows its extension.
  const fs::path jpg = dir_ / "m.jpg";
  const Ran as_jpg = run(std::string(MVFILTER_MATCH) + " " + q(dir_ / "a.png") + " " +
                         q(dir_ / "b.png") + " --K " + q(dir_ / "K.txt") + " --draw " + q(jpg));
  ASSERT_EQ(as_jpg.exit_code, 0) << as_jpg.output;
  for (const fs::path& f : {jpg, dir_ / "m_cos_hist.jpg"}) {
    std::ifstream bytes(f, std::ios::binary);
    unsigned char magic[2] = {0, 0};
    bytes.read(reinterpret_cast<char*>(magic), 2);
    EXPECT_TRUE(magic[0] == 0xFF && magic[1] == 0xD8) << f;  // JPEG's start-of-image marker
  }

  // Identical images: no motion, judged against the identity: every match kept.
  const Ran same = run(std::string(MVFILTER_MATCH) + " " + q(dir_ / "a.png") + " " +
                       q(dir_ / "a.png") + " --K " + q(dir_ / "K.txt") + " --json " + q(json));
  ASSERT_EQ(same.exit_code, 0) << same.output;
  std::ifstream same_in(json);
  const nlohmann::json js = nlohmann::json::parse(same_in);
  EXPECT_EQ(js.at("status"), "no_motion");
  const std::size_t n = js.at("verdict").size();
  EXPECT_GT(n, 100u);
  EXPECT_EQ(js.at("counts").at("kept"), n);
  EXPECT_EQ(js.at("counts").at("undetermined"), 0);
  for (const nlohmann::json& v : js.at("verdict")) EXPECT_EQ(v, "kept");

  // Suspicious input gets a warning: images of two sizes, a principal point off the image.
  cv::Mat small;
  cv::resize(b, small, cv::Size(320, 240));
  cv::imwrite((dir_ / "small.png").string(), small);
  write(dir_ / "K_far.txt", "500 0 1320 0 500 240 0 0 1");
  const Ran warned = run(std::string(MVFILTER_MATCH) + " " + q(dir_ / "a.png") + " " +
                         q(dir_ / "small.png") + " --K " + q(dir_ / "K_far.txt"));
  EXPECT_EQ(warned.exit_code, 0) << warned.output;
  EXPECT_NE(warned.output.find("warning: A is 640x480, B is 320x240"), std::string::npos)
      << warned.output;
  EXPECT_NE(warned.output.find("warning: K's principal point (1320.0, 240.0) lies outside"),
            std::string::npos)
      << warned.output;
}

// Output paths are checked before any work: a missing folder, a folder for a file, a drawing
// extension that names no image format. Exit 2 with the reason, and no file written.
TEST_F(ToolsTest, MatchRefusesBadOutputPathsBeforeAnyWork) {
  cv::Mat a(240, 320, CV_8UC1, cv::Scalar(90));
  cv::imwrite((dir_ / "a.png").string(), a);
  write(dir_ / "K.txt", "500 0 160 0 500 120 0 0 1");
  fs::create_directories(dir_ / "folder");
  const std::pair<std::string, std::string> cases[] = {
      {" --out " + q(dir_ / "nodir" / "m.csv"), "does not exist"},
      {" --json " + q(dir_ / "folder"), "is a folder"},
      {" --draw " + q(dir_ / "m.txt"), "names no image format"},
      {" --draw " + q(dir_ / "m"), "names no image format"},
  };
  for (const auto& [args, needle] : cases) {
    const Ran r = run(std::string(MVFILTER_MATCH) + " " + q(dir_ / "a.png") + " " +
                      q(dir_ / "a.png") + " --K " + q(dir_ / "K.txt") + args);
    EXPECT_EQ(r.exit_code, 2) << args << ": " << r.output;
    EXPECT_NE(r.output.find(needle), std::string::npos) << r.output;
    EXPECT_EQ(r.output.find("keypoints"), std::string::npos) << "work was done: " << r.output;
  }
  EXPECT_FALSE(fs::exists(dir_ / "m.txt"));
  EXPECT_FALSE(fs::exists(dir_ / "nodir"));
}

// mvfilter_select on matches from elsewhere: a synthetic unlabelled CSV with known truth.
TEST_F(ToolsTest, SelectFlagsTheMismatchesOfAnUnlabelledCsv) {
  synthetic::SceneOptions o;
  o.num_points = 600;
  o.noise_px = 0.5;
  o.outlier_ratio = 0.3;
  o.seed = 11;
  const synthetic::Scene scene = synthetic::make_scene(o);
  std::ostringstream csv;
  csv << std::setprecision(10) << "xa,ya,xb,yb,distance\n";
  for (std::size_t i = 0; i < scene.x_a.size(); ++i)
    csv << scene.x_a[i].x() << "," << scene.x_a[i].y() << "," << scene.x_b[i].x() << ","
        << scene.x_b[i].y() << "," << 30 + i % 20 << "\n";
  write(dir_ / "m.csv", csv.str());
  write(dir_ / "K.txt", format_intrinsics(scene.K));
  const fs::path json = dir_ / "s.json", out = dir_ / "verdicts.csv";
  const Ran r = run(std::string(MVFILTER_SELECT) + " " + q(dir_ / "m.csv") + " --K " +
                    q(dir_ / "K.txt") + " --json " + q(json) + " --out " + q(out));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::ifstream in(json);
  const nlohmann::json j = nlohmann::json::parse(in);
  for (const char* field :
       {"schema_version", "tool", "mode", "seed", "K", "status", "R", "t", "F", "E", "epipole",
        "calibration", "gate_px", "sigma_px", "counts", "time_ms", "outlier", "verdict"})
    EXPECT_TRUE(j.contains(field)) << field;
  EXPECT_EQ(j.at("status"), "ok");
  // The summary line gives the pose's sds too, as the JSON has them.
  char sds[96];
  std::snprintf(sds, sizeof sds, "rotation sd %.3f deg, translation sd %.2f deg",
                j.at("rotation_sd_deg").get<double>(), j.at("translation_sd_deg").get<double>());
  EXPECT_NE(r.output.find(sds), std::string::npos) << r.output;
  // The pose's uncertainty: sds in degrees and both covariances, row-major.
  EXPECT_GT(j.at("rotation_sd_deg").get<double>(), 0.0);
  EXPECT_GT(j.at("translation_sd_deg").get<double>(), 0.0);
  EXPECT_EQ(j.at("pose_covariance").at("rotation").size(), 9u);
  EXPECT_EQ(j.at("pose_covariance").at("translation").size(), 9u);
  const std::vector<int> outlier = j.at("outlier").get<std::vector<int>>();
  ASSERT_EQ(outlier.size(), scene.x_a.size());
  int mismatches = 0, flagged_mismatches = 0, rigid = 0, flagged_rigid = 0;
  for (std::size_t i = 0; i < outlier.size(); ++i) {
    if (scene.is_outlier[i])
      ++mismatches, flagged_mismatches += outlier[i];
    else
      ++rigid, flagged_rigid += outlier[i];
  }
  constexpr double kMinMismatchesFlagged = 0.95, kMaxRigidFlagged = 0.03;
  EXPECT_GE(flagged_mismatches, kMinMismatchesFlagged * mismatches);
  EXPECT_LE(flagged_rigid, kMaxRigidFlagged * rigid);
  // --out: the annotated-pair format, outlier = the verdict, the distances passed through.
  AnnotatedPair written;
  std::ifstream out_in(out);
  parse_matches_csv(out_in, out.string(), &written);
  EXPECT_EQ(std::vector<int>(written.outlier.begin(), written.outlier.end()), outlier);
  EXPECT_EQ(written.distance.size(), scene.x_a.size());
  EXPECT_EQ(written.kind[0], j.at("verdict")[0]);
}

// A scene of 600 matches (0.5 px noise, 30 % mismatches) whose image B is seen through a camera
// of twice the focal length: K_b, and the matches as CSV in B's own pixels, with the outlier
// label when `labels`.
struct TwoCameraScene {
  synthetic::Scene scene;
  Eigen::Matrix3d K_b;
  std::string csv;
};

TwoCameraScene two_camera_scene(bool labels) {
  synthetic::SceneOptions o;
  o.num_points = 600;
  o.noise_px = 0.5;
  o.outlier_ratio = 0.3;
  o.seed = 12;
  TwoCameraScene t{synthetic::make_scene(o), Eigen::Matrix3d::Identity(), ""};
  t.K_b = synthetic::focal_scaled(t.scene.K, 2.0);
  const Eigen::Matrix3d M = t.K_b * t.scene.K.inverse();
  std::ostringstream csv;
  csv << std::setprecision(10) << (labels ? "xa,ya,xb,yb,outlier\n" : "xa,ya,xb,yb\n");
  for (std::size_t i = 0; i < t.scene.x_a.size(); ++i) {
    const Point2 b = (M * t.scene.x_b[i].homogeneous()).hnormalized();
    csv << t.scene.x_a[i].x() << "," << t.scene.x_a[i].y() << "," << b.x() << "," << b.y();
    if (labels) csv << "," << int(t.scene.is_outlier[i]);
    csv << "\n";
  }
  t.csv = csv.str();
  return t;
}

// The share of the rigid matches that a tool's JSON flags as outliers.
double rigid_flagged_share(const nlohmann::json& result, const synthetic::Scene& scene) {
  const std::vector<int> outlier = result.at("outlier").get<std::vector<int>>();
  int flagged_rigid = 0, rigid = 0;
  for (std::size_t i = 0; i < outlier.size(); ++i)
    if (!scene.is_outlier[i]) ++rigid, flagged_rigid += outlier[i];
  return static_cast<double>(flagged_rigid) / rigid;
}

// --K-b: B's points seen through another camera (twice the focal length), with its K given.
TEST_F(ToolsTest, SelectTakesImageBsOwnIntrinsics) {
  const TwoCameraScene t = two_camera_scene(false);
  const Eigen::Matrix3d& K_b = t.K_b;
  write(dir_ / "m.csv", t.csv);
  write(dir_ / "K.txt", format_intrinsics(t.scene.K));
  write(dir_ / "K_b.txt", format_intrinsics(K_b));
  const fs::path json = dir_ / "s.json";
  const std::string base = std::string(MVFILTER_SELECT) + " " + q(dir_ / "m.csv") + " --K " +
                           q(dir_ / "K.txt") + " --json " + q(json);
  const Ran two = run(base + " --K-b " + q(dir_ / "K_b.txt"));
  ASSERT_EQ(two.exit_code, 0) << two.output;
  nlohmann::json j = nlohmann::json::parse(std::ifstream(json));
  EXPECT_EQ(j.at("calibration"), "given");
  EXPECT_EQ(j.at("K_b").get<std::vector<double>>()[0], K_b(0, 0));
  constexpr double kMaxRigidFlagged = 0.03;
  EXPECT_LE(rigid_flagged_share(j, t.scene), kMaxRigidFlagged);
  // Without it, A's K does not fit B: the calibration check falls back to F.
  ASSERT_EQ(run(base).exit_code, 0);
  j = nlohmann::json::parse(std::ifstream(json));
  EXPECT_EQ(j.at("calibration"), "uncalibrated");
  EXPECT_FALSE(j.contains("K_b"));
  // A K_b that is no intrinsic matrix exits 2 and names the file.
  write(dir_ / "bad.txt", "1 0 0\n0 -1 0\n0 0 1\n");
  const Ran bad = run(base + " --K-b " + q(dir_ / "bad.txt"));
  EXPECT_EQ(bad.exit_code, 2) << bad.output;
  EXPECT_NE(bad.output.find("bad.txt"), std::string::npos) << bad.output;
}

// K_b.txt in a pair folder: B's points seen through another camera (twice the focal length).
// mvfilter_evaluate runs the two-camera select() and the compared methods with it; without the
// file, A's K does not fit B and the check falls back to F.
TEST_F(ToolsTest, EvaluateTakesImageBsOwnIntrinsicsFromThePairFolder) {
  const TwoCameraScene t = two_camera_scene(true);
  const Eigen::Matrix3d& K_b = t.K_b;
  const fs::path pair = dir_ / "two_cameras";
  fs::create_directories(pair);
  write(pair / "matches.csv", t.csv);
  write(pair / "K.txt", format_intrinsics(t.scene.K));
  write(pair / "K_b.txt", format_intrinsics(K_b));
  const fs::path json = dir_ / "e.json";
  const std::string base = std::string(MVFILTER_EVALUATE) + " " + q(pair) +
                           " --quiet --compare default,epipolar,magsac --json " + q(json);
  const Ran two = run(base);
  ASSERT_EQ(two.exit_code, 0) << two.output;
  nlohmann::json j = nlohmann::json::parse(std::ifstream(json));
  const nlohmann::json& p = j.at("pairs").at(0);
  EXPECT_EQ(p.at("calibration"), "given");
  EXPECT_EQ(p.at("K_b").get<std::vector<double>>()[0], K_b(0, 0));
  constexpr double kMaxRigidFlagged = 0.03;  // as with mvfilter_select --K-b
  EXPECT_LE(rigid_flagged_share(p, t.scene), kMaxRigidFlagged);
  // The epipolar stage sees B through K_b too: it keeps the rigid matches (the table's FP rate,
  // in percent, stays low).
  const std::regex epipolar_row(
      R"(\| mvfilter epipolar stage +\| +[0-9]+ \| +[0-9]+ \| +([0-9.]+) \|)");
  std::smatch m;
  ASSERT_TRUE(std::regex_search(two.output, m, epipolar_row)) << two.output;
  constexpr double kMaxEpipolarFpPercent = 3.0;
  EXPECT_LE(std::stod(m[1]), kMaxEpipolarFpPercent);
  fs::remove(pair / "K_b.txt");
  ASSERT_EQ(run(base).exit_code, 0);
  j = nlohmann::json::parse(std::ifstream(json));
  EXPECT_EQ(j.at("pairs").at(0).at("calibration"), "uncalibrated");
  EXPECT_FALSE(j.at("pairs").at(0).contains("K_b"));
}

// --focal: a K with half the true focal length. auto (the default) estimates it from the matches
// and writes what it used; given keeps K's; another word exits 2 naming the flag.
TEST_F(ToolsTest, SelectEstimatesAFocalLengthAndWritesIt) {
  synthetic::SceneOptions o;
  o.num_points = 500;
  o.noise_px = 0.5;
  o.outlier_ratio = 0.3;
  o.rotation = Eigen::Vector3d(0.05, -0.08, 0.03);
  o.seed = 1;
  const synthetic::Scene scene = synthetic::make_scene(o);
  const Eigen::Matrix3d K = synthetic::focal_scaled(scene.K, 0.5);
  std::ostringstream csv;
  csv << std::setprecision(10) << "xa,ya,xb,yb\n";
  for (std::size_t i = 0; i < scene.x_a.size(); ++i)
    csv << scene.x_a[i].x() << "," << scene.x_a[i].y() << "," << scene.x_b[i].x() << ","
        << scene.x_b[i].y() << "\n";
  write(dir_ / "m.csv", csv.str());
  write(dir_ / "K.txt", format_intrinsics(K));
  const fs::path json = dir_ / "s.json";
  const std::string base = std::string(MVFILTER_SELECT) + " " + q(dir_ / "m.csv") + " --K " +
                           q(dir_ / "K.txt") + " --json " + q(json);
  ASSERT_EQ(run(base).exit_code, 0);
  nlohmann::json j = nlohmann::json::parse(std::ifstream(json));
  EXPECT_EQ(j.at("focal_mode"), "auto");
  EXPECT_EQ(j.at("calibration"), "estimated");
  const nlohmann::json& focal = j.at("focal");
  EXPECT_EQ(focal.at("used"), true);
  EXPECT_EQ(focal.at("observable"), true);
  const double f = focal.at("focal_px").get<double>();
  constexpr double kMaxFocalError = 0.03;  // as in focal_test.cc, on the same scene
  EXPECT_LT(std::abs(std::log(f / scene.K(0, 0))), kMaxFocalError);
  EXPECT_GT(focal.at("sd_log").get<double>(), 0.0);
  EXPECT_EQ(j.at("K_used").get<std::vector<double>>()[0], f);
  EXPECT_EQ(j.at("K").get<std::vector<double>>()[0], K(0, 0));  // the given K, as given

  ASSERT_EQ(run(base + " --focal given").exit_code, 0);
  j = nlohmann::json::parse(std::ifstream(json));
  EXPECT_EQ(j.at("focal_mode"), "given");
  EXPECT_NE(j.at("calibration"), "estimated");
  EXPECT_TRUE(j.at("focal").is_null());
  EXPECT_EQ(j.at("K_used").get<std::vector<double>>()[0], K(0, 0));

  const Ran bad = run(base + " --focal maybe");
  EXPECT_EQ(bad.exit_code, 2) << bad.output;
  EXPECT_NE(bad.output.find("--focal"), std::string::npos) << bad.output;
}

TEST_F(ToolsTest, SelectBadCsvExitsTwoNamingTheLineAndWritesNothing) {
  write(dir_ / "K.txt", "500 0 320 0 500 240 0 0 1");
  const fs::path json = dir_ / "s.json", out = dir_ / "v.csv";
  const std::pair<std::string, std::string> cases[] = {
      {"xa,ya,xb\n1,2,3\n", "m.csv:1: header lacks the required column 'yb'"},
      {"xa,ya,xb,yb\n1,2,3,4\n5,6,seven,8\n", "m.csv:3: xb 'seven' is not a number"},
      {"xa,ya,xb,yb,noise_scale\n1,2,3,4,0\n", "m.csv:2: noise_scale must be > 0"},
      {"xa,ya,xb,yb\n1,2,3\n", "m.csv:2: expected 4 fields, found 3"},
  };
  for (const auto& [text, needle] : cases) {
    write(dir_ / "m.csv", text);
    const Ran r = run(std::string(MVFILTER_SELECT) + " " + q(dir_ / "m.csv") + " --K " +
                      q(dir_ / "K.txt") + " --json " + q(json) + " --out " + q(out));
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_NE(r.output.find(needle), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(json));
    EXPECT_FALSE(fs::exists(out));
  }
  const Ran missing =
      run(std::string(MVFILTER_SELECT) + " " + q(dir_ / "none.csv") + " --K " + q(dir_ / "K.txt"));
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_NE(missing.output.find("none.csv: cannot open"), std::string::npos) << missing.output;
  const Ran help = run(std::string(MVFILTER_SELECT) + " --help");
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_NE(help.output.find("Exit codes: 0 done, 2 bad input"), std::string::npos);
}

// The drawings: rejections lie on top of kept matches, the flow view draws on B alone, and the
// label colouring counts TN, TP, FN and FP.
TEST(Drawing, RejectionsOnTopFlowViewAndLabelClasses) {
  const cv::Mat a(200, 300, CV_8UC3, cv::Scalar(0, 0, 0)), b = a.clone();
  // Two matches along the same segment, one kept and one rejected by the epipolar test.
  const Points2 x_a = {Point2(50, 100), Point2(50, 100)}, x_b = {Point2(60, 100), Point2(60, 100)};
  const Colouring c = by_verdict({Verdict::kKept, Verdict::kEpipolarOutlier}, Mask{1, 0});
  const cv::Mat flow = draw_matches(a, b, x_a, x_b, c, "t", DrawView::kFlow);
  EXPECT_EQ(flow.cols, 640);  // B's width, widened to the legend's minimum
  const cv::Vec3b on_vector = flow.at<cv::Vec3b>(100, 55);
  EXPECT_GT(on_vector[2], 200);  // red, the epipolar colour (BGR), drawn after the green
  EXPECT_LT(on_vector[1], 100);
  const cv::Mat wide_a(200, 700, CV_8UC3, cv::Scalar(0, 0, 0)), wide_b = wide_a.clone();
  EXPECT_EQ(draw_matches(wide_a, wide_b, x_a, x_b, c, "t", DrawView::kSideBySide).cols, 1400);
  // A 10 px motion on a 700 x 200 image is small: auto picks the flow view.
  EXPECT_EQ(draw_matches(wide_a, wide_b, x_a, x_b, c, "t", DrawView::kAuto).cols, 700);

  const Colouring l = by_label(Mask{0, 1, 1, 0}, Mask{0, 1, 0, 1});
  EXPECT_EQ(l.class_of, (std::vector<int>{0, 1, 2, 3}));
  EXPECT_EQ(l.classes[3].name, "FP rigid rejected");
  EXPECT_THROW(parse_draw_view("zigzag"), std::exception);
}

// The histogram fits the data near a noise-calibrated lambda instead of spanning 0-1, and keeps
// lambda inside the range.
TEST(Drawing, CosHistogramRangeFitsTheDataAndLambda) {
  std::vector<double> cos(1000);
  for (std::size_t i = 0; i < cos.size(); ++i) cos[i] = 0.999 + 0.001 * (i % 10) / 10.0;
  cos[0] = 0.2;  // a stray motion-vector outlier falls in the first bin, not into the range
  cos.push_back(std::nan(""));
  const HistogramRange tight = cos_histogram_range(cos, 0.998);
  EXPECT_LT(tight.lo, 0.998);  // lambda is inside
  EXPECT_GE(tight.lo, 0.98);   // and the range is not 0-1
  EXPECT_LE((1.0 - tight.lo) / tight.tick, 6.0 + 1e-9);
  // Without lambda the range follows the data's 2nd percentile.
  const HistogramRange spread = cos_histogram_range({0.1, 0.5, 0.9, 0.95}, 0.0);
  EXPECT_LE(spread.lo, 0.1);
  const cv::Mat image = draw_cos_histogram(cos, {}, 0.998, "pair_7");
  EXPECT_FALSE(image.empty());
  // Per-match thresholds: a band spans them, tinted where the single-lambda picture is white.
  const std::vector<double> lambda_i(cos.size(), 0.9985);
  std::vector<double> varying = lambda_i;
  for (std::size_t i = 0; i < varying.size(); ++i) varying[i] = 0.9982 + 0.0006 * (i % 7) / 6.0;
  const cv::Mat same = draw_cos_histogram(cos, {}, 0.9985, "pair_7", lambda_i);
  const cv::Mat banded = draw_cos_histogram(cos, {}, 0.9985, "pair_7", varying);
  const auto tinted = [](const cv::Mat& m) {
    int n = 0;
    for (int r = 0; r < m.rows; ++r)
      for (int c = 0; c < m.cols; ++c) n += m.at<cv::Vec3b>(r, c) == cv::Vec3b(200, 200, 255);
    return n;
  };
  EXPECT_EQ(tinted(image), 0);
  EXPECT_EQ(tinted(same), 0);  // equal thresholds: one lambda, no band
  EXPECT_GT(tinted(banded), 1000);
}

TEST_F(ToolsTest, MatchBadImagesExitTwoBlankImagesGiveAStatus) {
  write(dir_ / "K.txt", "500 0 320 0 500 240 0 0 1");
  write(dir_ / "empty.png", "");
  write(dir_ / "junk.png", "this is not a PNG file at all");
  cv::imwrite((dir_ / "blank.png").string(), cv::Mat(240, 320, CV_8UC1, cv::Scalar(90)));
  const fs::path out = dir_ / "out.csv";
  for (const char* bad : {"empty.png", "junk.png", "missing.png"}) {
    const Ran r = run(std::string(MVFILTER_MATCH) + " " + q(dir_ / bad) + " " +
                      q(dir_ / "blank.png") + " --K " + q(dir_ / "K.txt") + " --out " + q(out));
    EXPECT_EQ(r.exit_code, 2) << bad << ": " << r.output;
    EXPECT_NE(r.output.find(bad), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(out));
  }
  const Ran blank = run(std::string(MVFILTER_MATCH) + " " + q(dir_ / "blank.png") + " " +
                        q(dir_ / "blank.png") + " --K " + q(dir_ / "K.txt") + " --out " + q(out));
  EXPECT_EQ(blank.exit_code, 0) << blank.output;
  EXPECT_NE(blank.output.find("too_few_matches"), std::string::npos) << blank.output;
  // Tiny images (1 x 1, 4 x 4), also scaled down to nothing: no features, a status, exit 0.
  cv::imwrite((dir_ / "one.png").string(), cv::Mat(1, 1, CV_8UC1, cv::Scalar(3)));
  cv::Mat tiny(4, 4, CV_8UC1, cv::Scalar(30));
  tiny.at<unsigned char>(1, 1) = 200;
  cv::imwrite((dir_ / "tiny.png").string(), tiny);
  for (const char* scale : {"", " --scale 0.1", " --scale 0.5"}) {
    const Ran r =
        run(std::string(MVFILTER_MATCH) + " " + q(dir_ / "one.png") + " " + q(dir_ / "tiny.png") +
            " --K " + q(dir_ / "K.txt") + " --out " + q(out) + scale);
    EXPECT_EQ(r.exit_code, 0) << scale << ": " << r.output;
    EXPECT_NE(r.output.find("too_few_matches"), std::string::npos) << r.output;
  }
  // A folder where an image should be.
  fs::create_directories(dir_ / "folder.png");
  fs::remove(out);
  const Ran folder = run(std::string(MVFILTER_MATCH) + " " + q(dir_ / "folder.png") + " " +
                         q(dir_ / "blank.png") + " --K " + q(dir_ / "K.txt") + " --out " + q(out));
  EXPECT_EQ(folder.exit_code, 2) << folder.output;
  EXPECT_NE(folder.output.find("is a folder"), std::string::npos) << folder.output;
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(ToolsTest, RendererWritesPairsThatEvaluate) {
  const fs::path out = dir_ / "rendered";
  const Ran r =
      run(std::string(MVFILTER_RENDER) + " " + q(out) + " --pairs 2 --seed 3 --texture procedural");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* name : {"pair_000", "pair_001"}) {
    const AnnotatedPair p = read_pair((out / name).string());
    EXPECT_GT(p.x_a.size(), 150u);
    EXPECT_TRUE(p.has_pose);
    EXPECT_EQ(p.kind.size(), p.x_a.size());
    EXPECT_EQ(p.epi_offset.size(), p.x_a.size());
    ASSERT_EQ(p.noise_scale.size(), p.x_a.size());
    for (double v : p.noise_scale) EXPECT_GE(v, 1.0);  // level 0 is 1; coarser levels more
    int rigid = 0, far = 0;
    for (std::size_t i = 0; i < p.x_a.size(); ++i) {
      rigid += p.kind[i] == "rigid";
      far += p.kind[i] == "rigid" && p.epi_offset[i] > 3.0;  // rigid matches obey the true F
    }
    EXPECT_GT(rigid, p.x_a.size() / 2) << name;
    EXPECT_LT(far, rigid / 50 + 1) << name;
    EXPECT_FALSE(p.image_a.empty());
  }
}

// An OUT_DIR that cannot be a folder is bad input: exit 2 naming it, before any pair.
TEST_F(ToolsTest, RendererRefusesAnOutputFolderThatCannotBeWithExitTwo) {
  write(dir_ / "a_file", "not a folder");
  for (const fs::path& out : {dir_ / "a_file", dir_ / "a_file" / "below"}) {
    const Ran r = run(std::string(MVFILTER_RENDER) + " " + q(out) + " --pairs 1");
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_NE(r.output.find("OUT_DIR: " + (dir_ / "a_file").string() + " is a file, not a folder"),
              std::string::npos)
        << r.output;
  }
  EXPECT_EQ(read_text(dir_ / "a_file"), "not a folder");
}

// An internal error exits 1, distinct from bad input's 2: a write that fails after the checks
// (/dev/full accepts the open and fails the write). A device is written in place, never replaced
// by a renamed file, and /dev/stdout takes the document too.
TEST_F(ToolsTest, AWriteThatFailsAfterTheChecksExitsOneAndDevicesStayDevices) {
  make_pair("p1");
  if (!fs::is_character_file("/dev/full")) GTEST_SKIP() << "no /dev/full";
  const std::string select = std::string(MVFILTER_SELECT) + " " +
                             q(dir_ / "data" / "p1" / "matches.csv") + " --K " +
                             q(dir_ / "data" / "p1" / "K.txt");
  const Ran full = run(select + " --json /dev/full");
  EXPECT_EQ(full.exit_code, 1) << full.output;
  EXPECT_NE(full.output.find("/dev/full: cannot write"), std::string::npos) << full.output;
  EXPECT_TRUE(fs::is_character_file("/dev/full"));
  const Ran out = run(select + " --json /dev/stdout");
  EXPECT_EQ(out.exit_code, 0) << out.output;
  EXPECT_NE(out.output.find("\"tool\": \"mvfilter_select\""), std::string::npos) << out.output;
}

// The renderer's deformation cases on the pairs of seed 3: "large" moves a share of the matches
// that a coherent region holding a third to a half of the view gives (measured 0.30 and 0.23),
// "spread" many small regions that move a few (0.08 and 0.11); "mixed" is the default's output
// byte for byte.
constexpr double kLargeMinNonRigidShare = 0.2;
constexpr double kSpreadMaxNonRigidShare = 0.15;
constexpr std::size_t kSpreadMinRegions = 8;

TEST_F(ToolsTest, RendererDrawsEachDeformationCase) {
  auto render = [&](const std::string& flag) {
    const fs::path out = dir_ / ("rendered" + flag);
    const Ran r = run(std::string(MVFILTER_RENDER) + " " + q(out) +
                      " --pairs 2 --seed 3 --texture procedural --images-for 0" + flag);
    EXPECT_EQ(r.exit_code, 0) << r.output;
    return out;
  };
  auto nonrigid_share = [](const AnnotatedPair& p) {
    std::size_t n = 0;
    for (const std::string& k : p.kind) n += k == "nonrigid";
    return static_cast<double>(n) / static_cast<double>(p.kind.size());
  };
  auto regions = [](const fs::path& pair) {
    std::ifstream in(pair / "scene.txt");
    std::string key;
    std::size_t value = 0;
    while (in >> key)
      if (key == "deformation_regions") in >> value;
    return value;
  };
  const fs::path plain = render(""), mixed = render(" --deformation mixed");
  const fs::path large = render(" --deformation large"), spread = render(" --deformation spread");
  for (const char* name : {"pair_000", "pair_001"}) {
    EXPECT_EQ(read_text(plain / name / "matches.csv"), read_text(mixed / name / "matches.csv"));
    const AnnotatedPair l = read_pair((large / name).string());
    EXPECT_EQ(regions(large / name), 1u) << name;
    EXPECT_GE(nonrigid_share(l), kLargeMinNonRigidShare) << name;
    const AnnotatedPair s = read_pair((spread / name).string());
    EXPECT_GE(regions(spread / name), kSpreadMinRegions) << name;
    EXPECT_LE(nonrigid_share(s), kSpreadMaxNonRigidShare) << name;
    EXPECT_GT(nonrigid_share(s), 0.0) << name;
  }
  const Ran bad = run(std::string(MVFILTER_RENDER) + " " + q(dir_ / "bad") + " --deformation huge");
  EXPECT_EQ(bad.exit_code, 2) << bad.output;
  EXPECT_NE(bad.output.find("--deformation"), std::string::npos) << bad.output;
}

// Pairs with known offsets: 200 rigid matches at offsets 0.01 .. 2.00 px (noise scale 1), and
// outliers at 1.5 px (scale 1), 3 px (scale 1) and 3 px at noise scale 2 (1.5 in units of s).
TEST(TwoViewLimit, TakesTheSmallestThresholdWithinTheFpRate) {
  std::vector<AnnotatedPair> pairs(2);
  for (int p = 0; p < 2; ++p) {
    AnnotatedPair& pair = pairs[static_cast<std::size_t>(p)];
    pair.has_labels = true;
    auto add = [&](double offset, double scale, bool outlier) {
      pair.x_a.emplace_back(0, 0);
      pair.x_b.emplace_back(0, 0);
      pair.outlier.push_back(outlier ? 1 : 0);
      pair.kind.push_back(outlier ? "mismatch" : "rigid");
      pair.epi_offset.push_back(offset);
      pair.noise_scale.push_back(scale);
    };
    for (int i = 1; i <= 100; ++i) add((2 * i - 1 + p) / 100.0, 1.0, false);
    add(1.5, 1.0, true);
    add(3.0, 1.0, true);
    add(3.0, 2.0, true);
    pair.has_pose = true;
  }
  // 1 % of 200 rigid matches: 2 may be flagged, so c is the third largest rigid offset, 1.98 px.
  double c = 0;
  const std::vector<MethodRun> runs = two_view_limit(pairs, 0.01, "limit", &c);
  ASSERT_EQ(runs.size(), 2u);
  EXPECT_DOUBLE_EQ(c, 1.98);
  long fp = 0, tp = 0;
  for (std::size_t p = 0; p < 2; ++p) {
    const Confusion k = confusion(pairs[p].outlier, runs[p].flagged);
    fp += k.fp;
    tp += k.tp;
    EXPECT_EQ(runs[p].flagged[100], 0);  // 1.5 px is within c
    EXPECT_EQ(runs[p].flagged[101], 1);  // 3 px at scale 1 is beyond
    EXPECT_EQ(runs[p].flagged[102], 0);  // 3 px at scale 2 is 1.5 in units of s: within
    EXPECT_TRUE(runs[p].has_pose);
  }
  EXPECT_EQ(fp, 2);
  EXPECT_EQ(tp, 2);
  // Without labels, or without the offsets, there is no limit to compute.
  pairs[0].has_labels = false;
  EXPECT_TRUE(two_view_limit(pairs, 0.01, "limit").empty());
  pairs[0].has_labels = true;
  pairs[1].epi_offset.clear();
  EXPECT_TRUE(two_view_limit(pairs, 0.01, "limit").empty());
}

// ---- mvfilter_track ----------------------------------------------------------------------------

Pose sideways(double tx, double pitch_deg) {
  Pose p;
  p.R = Eigen::AngleAxisd(pitch_deg * M_PI / 180.0, Eigen::Vector3d::UnitX()).toRotationMatrix();
  p.t = p.R * Eigen::Vector3d(-tx, 0.0, 0.0);
  return p;
}

// The synthetic video's camera turns by this much a frame, about its x axis.
constexpr double kVideoTurnDeg = 0.5;

// `n` frames of the synthetic video, the camera moving sideways, and their K.
std::vector<cv::Mat> render_video(int n, const fs::path& k_path) {
  const synthetic::SyntheticVideo video;
  std::vector<cv::Mat> frames;
  for (int k = 0; k < n; ++k) frames.push_back(video.render(sideways(0.05 * k, kVideoTurnDeg * k)));
  std::ofstream k_file(k_path);
  k_file << std::setprecision(17) << video.K()(0, 0) << " 0 " << video.K()(0, 2) << "\n0 "
         << video.K()(1, 1) << " " << video.K()(1, 2) << "\n0 0 1\n";
  return frames;
}

// `n` frames of render_video() as PNGs named PREFIX0.png, PREFIX1.png, ... in dir/frames, and
// their K in dir/K.txt. Returns the folder.
fs::path write_video_frames(const fs::path& dir, int n, const std::string& prefix) {
  const fs::path frames = dir / "frames";
  fs::create_directories(frames);
  const std::vector<cv::Mat> video = render_video(n, dir / "K.txt");
  for (std::size_t k = 0; k < video.size(); ++k)
    cv::imwrite((frames / (prefix + std::to_string(k) + ".png")).string(), video[k]);
  return frames;
}

// The true pose between frames `a` and `b` of render_video().
Pose render_video_pose(int a, int b) {
  return synthetic::relative_pose(sideways(0.05 * a, kVideoTurnDeg * a),
                                  sideways(0.05 * b, kVideoTurnDeg * b));
}

// The track test's five pairs come within 0.01-0.07 degrees of the truth and 0.7-4.6 degrees in
// direction (measured); the identity pose is kVideoTurnDeg off, and has no direction.
constexpr double kVideoMaxRotationErrorDeg = 0.15;
constexpr double kVideoMaxDirectionErrorDeg = 8.0;

std::vector<nlohmann::json> read_lines(const fs::path& p) {
  std::vector<nlohmann::json> lines;
  std::ifstream in(p);
  std::string line;
  while (std::getline(in, line)) lines.push_back(nlohmann::json::parse(line));
  return lines;
}

// Two rendered frames with a known pose: the tool keeps the matches that lie on their true
// epipolar lines, drops those far off them, and finds the pose.
constexpr double kRigidWithinPx = 1.0;     // true Sampson distance of a rigid match
constexpr double kMismatchBeyondPx = 5.0;  // true Sampson distance of a clear mismatch
constexpr double kMinRigidKept = 0.97;
constexpr double kMinMismatchRejected = 0.9;

TEST_F(ToolsTest, MatchKeepsTheRigidMatchesOfARenderedPairAndFindsItsPose) {
  const std::vector<cv::Mat> video = render_video(3, dir_ / "K.txt");
  cv::imwrite((dir_ / "a.png").string(), video[0]);
  cv::imwrite((dir_ / "b.png").string(), video[2]);
  const fs::path csv = dir_ / "m.csv", json = dir_ / "m.json";
  const Ran r =
      run(std::string(MVFILTER_MATCH) + " " + q(dir_ / "a.png") + " " + q(dir_ / "b.png") +
          " --K " + q(dir_ / "K.txt") + " --out " + q(csv) + " --json " + q(json));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  AnnotatedPair p;
  std::ifstream in(csv);
  parse_matches_csv(in, csv.string(), &p);
  std::ifstream json_in(json);
  const nlohmann::json j = nlohmann::json::parse(json_in);
  ASSERT_EQ(j.at("status"), "ok");
  const std::vector<int> outlier = j.at("outlier").get<std::vector<int>>();
  ASSERT_EQ(outlier.size(), p.x_a.size());
  ASSERT_GT(p.x_a.size(), 300u);

  const synthetic::SyntheticVideo renderer;
  const Pose truth = render_video_pose(0, 2);
  const Eigen::Matrix3d F = fundamental_from_essential(essential_from_pose(truth), renderer.K());
  int rigid = 0, rigid_kept = 0, far = 0, far_rejected = 0;
  for (std::size_t i = 0; i < p.x_a.size(); ++i) {
    const double d = sampson_distance(F, p.x_a[i], p.x_b[i]);
    if (d < kRigidWithinPx) {
      ++rigid;
      rigid_kept += outlier[i] == 0;
    } else if (d > kMismatchBeyondPx) {
      ++far;
      far_rejected += outlier[i] == 1;
    }
  }
  ASSERT_GT(rigid, 300);
  EXPECT_GE(rigid_kept, kMinRigidKept * rigid) << rigid_kept << " of " << rigid;
  EXPECT_EQ(j.at("counts").at("kept").get<int>(),
            static_cast<int>(std::count(outlier.begin(), outlier.end(), 0)));
  ASSERT_GE(far, 3);  // ORB's own mismatches: 4 in this pair
  EXPECT_GE(far_rejected, kMinMismatchRejected * far) << far_rejected << " of " << far;
  const Pose estimate = json_pose(j);
  EXPECT_LT(synthetic::rotation_error_deg(estimate.R, truth.R), kVideoMaxRotationErrorDeg);
  EXPECT_LT(synthetic::direction_error_deg(estimate.t, truth.t), kVideoMaxDirectionErrorDeg);
}

TEST_F(ToolsTest, TrackWritesARecordPerFrameAndAVideo) {
  const fs::path frames = write_video_frames(dir_, 6, "frame_");
  const Ran r = run(std::string(MVFILTER_TRACK) + " " + q(frames) + " --K " + q(dir_ / "K.txt") +
                    " --out " + q(dir_ / "f.jsonl") + " --video " + q(dir_ / "v.avi"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("6 frames (0 skipped), 5 pairs, 5 with the motion-vector test"),
            std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("flicker"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("6/6 frames"), std::string::npos) << r.output;  // the progress line

  const std::vector<nlohmann::json> lines = read_lines(dir_ / "f.jsonl");
  ASSERT_EQ(lines.size(), 6u);
  EXPECT_TRUE(lines[0]["reference"].is_null());
  EXPECT_GT(lines[0]["keypoints"].get<int>(), 1000);
  for (int k = 1; k < 6; ++k) {
    const nlohmann::json& j = lines[static_cast<std::size_t>(k)];
    EXPECT_EQ(j["frame"], k);
    // A reference within the window (--max-age 8), chosen for its baseline.
    const int reference = j["reference"];
    EXPECT_GE(reference, 0);
    EXPECT_LT(reference, k);
    EXPECT_EQ(j["status"], "ok");
    EXPECT_EQ(j["calibration"], "given");
    EXPECT_EQ(j["motion_vector_test"], true);
    const int n = j["N"], kept = j["kept"];
    EXPECT_GT(n, 500);
    // Undetermined matches are kept by default: they are among `kept`.
    EXPECT_EQ(kept + j["rejected"]["epipolar"].get<int>() +
                  j["rejected"]["motion_vector"].get<int>() +
                  j["rejected"]["coherent_motion"].get<int>() + j["rejected"]["depth"].get<int>(),
              n);
    EXPECT_LE(j["rejected"]["undetermined"].get<int>(), kept);
    EXPECT_GT(kept, 0.9 * n);  // a rigid scene
    const Pose estimate = json_pose(j), truth = render_video_pose(reference, k);
    EXPECT_LT(synthetic::rotation_error_deg(estimate.R, truth.R), kVideoMaxRotationErrorDeg) << k;
    EXPECT_LT(synthetic::direction_error_deg(estimate.t, truth.t), kVideoMaxDirectionErrorDeg) << k;
    EXPECT_EQ(j["R"].size(), 9u);
    EXPECT_EQ(j["t"].size(), 3u);
    EXPECT_GT(j["sigma_px"].get<double>(), 0.0);
    EXPECT_GT(j["rotation_sd_deg"].get<double>(), 0.0);
    EXPECT_GT(j["translation_sd_deg"].get<double>(), 0.0);
    for (const char* stage : {"read", "detect", "match", "select", "write"})
      EXPECT_TRUE(j["ms"].contains(stage)) << stage;
    // Tracked: matched again after a verdict in the reference's own pair.
    if (reference >= 1) EXPECT_GT(j["tracked"].get<int>(), 300);
  }

  cv::VideoCapture written((dir_ / "v.avi").string());
  ASSERT_TRUE(written.isOpened());
  EXPECT_EQ(static_cast<int>(written.get(cv::CAP_PROP_FRAME_COUNT)), 6);
  cv::Mat first;
  ASSERT_TRUE(written.read(first));
  EXPECT_EQ(first.cols, 640);  // the frame, with the legend below it
  EXPECT_GT(first.rows, 480);
}

// --matches: each pair's matches in the input frame's pixels (--scale undone) with their
// verdicts. At half scale the rigid scene's kept matches lie on the true full-size epipolar
// lines to within the keypoint noise of the half-size detection, but for the ORB mismatches on
// the random texture that the motion-vector test lets through (frames 1-3: 98.6, 93.7 and 95.1 %
// of the kept matches on the lines; 98.6, 95.3 and 96.1 % with the pair's --noise-k 3).
constexpr double kHalfScaleRigidWithinPx = 2.0;  // true Sampson distance at full size
constexpr double kMinKeptOnTrueLines = 0.92;
TEST_F(ToolsTest, TrackWritesEachPairsMatchesAndVerdictsInTheInputsPixels) {
  const fs::path frames = write_video_frames(dir_, 4, "frame_");
  const std::string head = std::string(MVFILTER_TRACK) + " " + q(frames) + " --K " +
                           q(dir_ / "K.txt") + " --scale 0.5 --quiet --out ";
  Ran r = run(head + q(dir_ / "m.jsonl") + " --matches");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::vector<nlohmann::json> lines = read_lines(dir_ / "m.jsonl");
  ASSERT_EQ(lines.size(), 4u);
  EXPECT_FALSE(lines[0].contains("matches"));  // no reference, no matches
  const synthetic::SyntheticVideo renderer;
  for (int k = 1; k < 4; ++k) {
    const nlohmann::json& j = lines[static_cast<std::size_t>(k)];
    const std::size_t n = j.at("N").get<std::size_t>();
    ASSERT_GT(n, 200u);
    ASSERT_EQ(j.at("matches").size(), n);
    ASSERT_EQ(j.at("verdict").size(), n);
    const Eigen::Matrix3d F = fundamental_from_essential(
        essential_from_pose(render_video_pose(j.at("reference").get<int>(), k)), renderer.K());
    int kept_verdicts = 0, undetermined = 0, on_lines = 0;
    double max_x = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      const std::vector<double> m = j.at("matches")[i].get<std::vector<double>>();
      ASSERT_EQ(m.size(), 4u);
      for (int c = 0; c < 4; ++c) {
        EXPECT_GE(m[c], -0.5);
        EXPECT_LT(m[c], c % 2 == 0 ? 640.0 : 480.0);
      }
      max_x = std::max({max_x, m[0], m[2]});
      const std::string v = j.at("verdict")[i];
      undetermined += v == "undetermined";
      if (v != "kept") continue;
      ++kept_verdicts;
      on_lines +=
          sampson_distance(F, Point2(m[0], m[1]), Point2(m[2], m[3])) < kHalfScaleRigidWithinPx;
    }
    EXPECT_GT(max_x, 400.0);  // full-size pixels, not the half-size detection's
    // Undetermined matches are kept by default, so they are among `kept`.
    EXPECT_EQ(j.at("kept").get<int>(), kept_verdicts + undetermined);
    EXPECT_EQ(j.at("rejected").at("undetermined").get<int>(), undetermined);
    EXPECT_GE(on_lines, kMinKeptOnTrueLines * kept_verdicts) << "frame " << k;
  }
  // Without --matches the records hold no matches; --matches without --out is a usage error.
  r = run(head + q(dir_ / "plain.jsonl"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_FALSE(read_lines(dir_ / "plain.jsonl")[1].contains("matches"));
  r = run(std::string(MVFILTER_TRACK) + " " + q(frames) + " --K " + q(dir_ / "K.txt") +
          " --matches --quiet");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("--matches needs --out"), std::string::npos) << r.output;
}

// A rendered video with known truth, tracked and scored (tools/track_scoring.h).
TEST_F(ToolsTest, RenderTrackAndScoreASequence) {
  const fs::path& dir = dir_;
  const std::string seq = (dir / "seq").string(), track = (dir / "track.jsonl").string();
  Ran r = run(std::string(MVFILTER_RENDER) + " " + seq + " --sequence 6 --seed 5");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* f : {"K.txt", "sequence.json", "frames/frame_000.png", "frames/frame_005.png"})
    EXPECT_TRUE(fs::exists(fs::path(seq) / f)) << f;
  r = run(std::string(MVFILTER_TRACK) + " " + seq + "/frames --K " + seq + "/K.txt --out " + track +
          " --matches --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = run(std::string(MVFILTER_EVALUATE) + " " + seq + " --track " + track);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("5 pairs scored"), std::string::npos) << r.output;
  for (const char* row : {"| mvfilter_track |", "| true geometry at its references |",
                          "| OpenCV 5-point E, USAC_MAGSAC 1.5 px |",
                          "| true geometry at its references, 1 % FP rate |"})
    EXPECT_NE(r.output.find(row), std::string::npos) << row << "\n" << r.output;
  // The row at the targets' FP rate rejects 1 % of the rigid matches, to within one match: its
  // threshold is the rigid distances' 99th percentile over all pairs.
  const std::string counts = (dir / "counts.json").string();
  ASSERT_EQ(
      run(std::string(MVFILTER_EVALUATE) + " " + seq + " --track " + track + " --json " + counts)
          .exit_code,
      0);
  const nlohmann::json scores = nlohmann::json::parse(std::ifstream(counts));
  EXPECT_GT(scores.at("limit_threshold_px").get<double>(), 0.0);
  const nlohmann::json& at_rate = scores.at("methods").at(3);
  EXPECT_EQ(at_rate.at("method"), "true geometry at its references, 1 % FP rate");
  const long rigid_scored = at_rate.at("total").at("rigid").get<long>();
  const long rigid_rejected = at_rate.at("rejected").at("rigid").get<long>();
  EXPECT_LE(rigid_rejected, rigid_scored / 100);
  EXPECT_GE(rigid_rejected, rigid_scored / 100 - 1);
  // The sum of a count over the records that hold it (those with a reference).
  const auto total = [](const std::string& path, const nlohmann::json::json_pointer& key) {
    long n = 0;
    for (const nlohmann::json& j : read_lines(path))
      if (j.contains(key)) n += j.at(key).get<long>();
    return n;
  };
  // The scored matches are the track's: the counts add up to the matches of its records.
  const long matches = total(track, nlohmann::json::json_pointer("/N"));
  long rigid, nonrigid, tool, mismatch;
  ASSERT_EQ(std::sscanf(r.output.c_str(),
                        "5 pairs scored: %ld rigid, %ld nonrigid, %ld tool, %ld mismatch", &rigid,
                        &nonrigid, &tool, &mismatch),
            4)
      << r.output;
  EXPECT_EQ(rigid + nonrigid + tool + mismatch, matches);
  EXPECT_GT(rigid, nonrigid + tool + mismatch);

  // --labels writes one row per scored match, whose kinds and verdicts add up to the tables'
  // counts, in the track's order.
  const std::string labels = (dir / "labels.csv").string();
  ASSERT_EQ(
      run(std::string(MVFILTER_EVALUATE) + " " + seq + " --track " + track + " --labels " + labels)
          .exit_code,
      0);
  std::ifstream label_lines(labels);
  std::string header;
  ASSERT_TRUE(std::getline(label_lines, header));
  EXPECT_EQ(header, "frame,reference,match,kind,epi_offset_px,true_sampson_px,kept");
  std::map<std::string, long> labelled, rejected_labelled;
  long rows = 0, previous_frame = -1, next_match = 0;
  double rigid_sampson = 0.0, tool_sampson = 0.0, tool_offset = 0.0;
  for (std::string line; std::getline(label_lines, line); ++rows) {
    int frame, reference, match, kept;
    double offset, sampson;
    char kind[16];
    ASSERT_EQ(std::sscanf(line.c_str(), "%d,%d,%d,%15[a-z],%lf,%lf,%d", &frame, &reference, &match,
                          kind, &offset, &sampson, &kept),
              7)
        << line;
    if (frame != previous_frame) next_match = 0;
    EXPECT_EQ(match, next_match++) << line;  // every match of a record, in order
    EXPECT_LT(reference, frame) << line;
    EXPECT_GE(sampson, 0.0) << line;
    previous_frame = frame;
    ++labelled[kind];
    rejected_labelled[kind] += kept == 0;
    if (std::string(kind) == "rigid") rigid_sampson += sampson;
    if (std::string(kind) == "tool") tool_sampson += sampson, tool_offset += offset;
  }
  EXPECT_EQ(rows, matches);
  EXPECT_EQ(labelled["rigid"], rigid);
  EXPECT_EQ(labelled["nonrigid"], nonrigid);
  EXPECT_EQ(labelled["tool"], tool);
  EXPECT_EQ(labelled["mismatch"], mismatch);
  const nlohmann::json& ours = scores.at("methods").at(0);
  ASSERT_EQ(ours.at("method"), "mvfilter_track");
  for (const char* kind : {"rigid", "nonrigid", "tool", "mismatch"})
    EXPECT_EQ(rejected_labelled[kind], ours.at("rejected").at(kind).get<long>()) << kind;
  // The instrument moves off the rigid scene's epipolar lines: it has offsets, and lies farther
  // from the true geometry than the rigid matches on average.
  ASSERT_GT(labelled["tool"], 0);
  EXPECT_GT(tool_offset, 0.0);
  EXPECT_GT(tool_sampson / labelled["tool"], rigid_sampson / labelled["rigid"]);
  r = run(std::string(MVFILTER_EVALUATE) + " " + seq + " --labels " + labels);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("--labels needs --track"), std::string::npos) << r.output;

  // --noise-k reaches the motion-vector test: the pair's 3 sigmas reject more than the video's
  // default 4.5.
  const std::string pair_bound = (dir / "pair_bound.jsonl").string();
  ASSERT_EQ(run(std::string(MVFILTER_TRACK) + " " + seq + "/frames --K " + seq + "/K.txt --out " +
                pair_bound + " --quiet --noise-k 3")
                .exit_code,
            0);
  const nlohmann::json::json_pointer motion_vector("/rejected/motion_vector");
  EXPECT_GT(total(pair_bound, motion_vector), total(track, motion_vector));

  // --final-epsilon reaches the gate after RANSAC: every pair with a geometry reports one at
  // least that wide.
  const std::string wide_gate = (dir / "wide_gate.jsonl").string();
  ASSERT_EQ(run(std::string(MVFILTER_TRACK) + " " + seq + "/frames --K " + seq + "/K.txt --out " +
                wide_gate + " --quiet --final-epsilon 3 --noise-share 1")
                .exit_code,
            0);
  int gated = 0;
  std::ifstream wide_lines(wide_gate);
  for (std::string line; std::getline(wide_lines, line);) {
    const nlohmann::json j = nlohmann::json::parse(line);
    if (!j.contains("status") || j.at("status") != "ok") continue;
    ++gated;
    EXPECT_GE(j.at("gate_px").get<double>(), 3.0) << line;
  }
  EXPECT_GT(gated, 0);

  // Input it cannot score is named, with exit 2.
  r = run(std::string(MVFILTER_EVALUATE) + " " + dir.string() + " --track " + track);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("sequence.json"), std::string::npos) << r.output;
  const std::string plain = (dir / "plain.jsonl").string();
  ASSERT_EQ(run(std::string(MVFILTER_TRACK) + " " + seq + "/frames --K " + seq + "/K.txt --out " +
                plain + " --quiet")
                .exit_code,
            0);
  r = run(std::string(MVFILTER_EVALUATE) + " " + seq + " --track " + plain);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("--matches"), std::string::npos) << r.output;
}

TEST_F(ToolsTest, TrackSkipsACorruptFrameAndReportsIt) {
  const fs::path frames = write_video_frames(dir_, 4, "f");
  write(frames / "f2.png", "\x89PNG\r\n\x1a\n this frame was cut short");
  write(frames / "notes.txt", "not a frame");
  const Ran r = run(std::string(MVFILTER_TRACK) + " " + q(frames) + " --K " + q(dir_ / "K.txt") +
                    " --out " + q(dir_ / "f.jsonl") + " --quiet --parallax 0");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("skipped: f2.png cannot be decoded"), std::string::npos) << r.output;
  const std::vector<nlohmann::json> lines = read_lines(dir_ / "f.jsonl");
  ASSERT_EQ(lines.size(), 4u);
  EXPECT_EQ(lines[2]["frame"], 2);
  EXPECT_TRUE(lines[2].contains("skipped"));
  EXPECT_EQ(lines[3]["frame"], 3);
  EXPECT_EQ(lines[3]["reference"], 1);  // the frame before the corrupt one
}

TEST_F(ToolsTest, TrackTruncatedVideoExitsTwoNamingTheFileAndTheFrame) {
  const std::vector<cv::Mat> video = render_video(8, dir_ / "K.txt");
  const fs::path avi = dir_ / "clip.avi";
  {
    cv::VideoWriter writer(avi.string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 25.0,
                           video[0].size(), false);
    ASSERT_TRUE(writer.isOpened());
    for (const cv::Mat& f : video) writer.write(f);
  }
  // The whole clip first: every frame read.
  Ran r =
      run(std::string(MVFILTER_TRACK) + " " + q(avi) + " --K " + q(dir_ / "K.txt") + " --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("8 frames (0 skipped), 7 pairs"), std::string::npos) << r.output;

  // Cut at 60 %: the frames before the cut come out as records, then exit 2.
  std::ifstream in(avi, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const fs::path cut = dir_ / "cut.avi";
  write(cut, bytes.substr(0, bytes.size() * 6 / 10));
  r = run(std::string(MVFILTER_TRACK) + " " + q(cut) + " --K " + q(dir_ / "K.txt") + " --out " +
          q(dir_ / "f.jsonl") + " --quiet");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  const std::size_t at = r.output.find("cut.avi: truncated: frame ");
  ASSERT_NE(at, std::string::npos) << r.output;
  const int frame =
      std::stoi(r.output.substr(at + std::string("cut.avi: truncated: frame ").size()));
  EXPECT_GT(frame, 0);
  EXPECT_LT(frame, 8);
  EXPECT_EQ(read_lines(dir_ / "f.jsonl").size(), static_cast<std::size_t>(frame));
}

// An MP4 whose index (moov) comes before its media data (mdat), as a recording made for
// streaming has it: cut short, it still opens, and its decoder runs out of data part way. The
// writer puts moov last, so the top-level boxes are reordered here and the chunk offsets (stco)
// moved by the index's size.
std::string index_first(const std::string& mp4) {
  const auto u32 = [&](const std::string& b, std::size_t at) {
    return static_cast<std::uint32_t>(
        static_cast<unsigned char>(b[at]) << 24 | static_cast<unsigned char>(b[at + 1]) << 16 |
        static_cast<unsigned char>(b[at + 2]) << 8 | static_cast<unsigned char>(b[at + 3]));
  };
  std::string head, moov, rest;
  for (std::size_t at = 0; at + 8 <= mp4.size();) {
    const std::size_t size = u32(mp4, at);
    if (size < 8 || at + size > mp4.size()) break;
    const std::string type = mp4.substr(at + 4, 4);
    const std::string box = mp4.substr(at, size);
    (type == "moov" ? moov : type == "ftyp" ? head : rest) += box;
    at += size;
  }
  EXPECT_FALSE(moov.empty());
  const std::size_t stco = moov.find("stco");
  EXPECT_NE(stco, std::string::npos);
  const std::uint32_t entries = u32(moov, stco + 8);
  for (std::uint32_t k = 0; k < entries; ++k) {
    const std::size_t at = stco + 12 + 4 * k;
    const std::uint32_t moved = u32(moov, at) + static_cast<std::uint32_t>(moov.size());
    for (int b = 0; b < 4; ++b) moov[at + b] = static_cast<char>(moved >> (24 - 8 * b) & 0xff);
  }
  return head + moov + rest;
}

// Writes `frames` (all grey or all BGR) to `path` through FFmpeg at 25 fps; false when there is
// no encoder for `fourcc`.
bool write_video(const fs::path& path, int fourcc, const std::vector<cv::Mat>& frames) {
  cv::VideoWriter writer(path.string(), cv::CAP_FFMPEG, fourcc, 25.0, frames[0].size(),
                         frames[0].channels() == 3);
  if (!writer.isOpened()) return false;
  for (const cv::Mat& f : frames) writer.write(f);
  return true;
}

// 30 frames of render_video() as a streamable H.264 MP4 (index first), written whole to
// dir/whole.mp4 and cut at 60 % to dir/cut.mp4; false when there is no H.264 encoder.
bool write_whole_and_cut_mp4(const fs::path& dir) {
  const fs::path mp4 = dir / "clip.mp4";
  if (!write_video(mp4, cv::VideoWriter::fourcc('a', 'v', 'c', '1'),
                   render_video(30, dir / "K.txt")))
    return false;
  std::ifstream in(mp4, std::ios::binary);
  const std::string streamable = index_first(
      std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>()));
  std::ofstream(dir / "whole.mp4", std::ios::binary) << streamable;
  std::ofstream(dir / "cut.mp4", std::ios::binary)
      << streamable.substr(0, streamable.size() * 6 / 10);
  return true;
}

TEST_F(ToolsTest, TrackCutOffMp4ExitsTwoWithNoRecordPastTheLastDecodedFrame) {
  ASSERT_TRUE(write_whole_and_cut_mp4(dir_)) << "no H.264 encoder";
  const fs::path whole = dir_ / "whole.mp4", cut = dir_ / "cut.mp4";
  // How many frames OpenCV itself decodes from the cut file.
  int decodable = 0;
  {
    cv::VideoCapture capture(cut.string(), cv::CAP_FFMPEG);
    ASSERT_TRUE(capture.isOpened());
    ASSERT_EQ(static_cast<int>(capture.get(cv::CAP_PROP_FRAME_COUNT)), 30);
    for (cv::Mat f; capture.read(f) && !f.empty();) ++decodable;
  }
  ASSERT_GT(decodable, 2);
  ASSERT_LT(decodable, 30);

  Ran r =
      run(std::string(MVFILTER_TRACK) + " " + q(whole) + " --K " + q(dir_ / "K.txt") + " --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("30 frames (0 skipped), 29 pairs"), std::string::npos) << r.output;

  r = run(std::string(MVFILTER_TRACK) + " " + q(cut) + " --K " + q(dir_ / "K.txt") + " --out " +
          q(dir_ / "f.jsonl") + " --quiet");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  // The tool reads grey frames from FFmpeg's decoder itself (luma_video.h), which gives out the
  // frames it still holds when the data ends; OpenCV's reader stops at the packet the decoder
  // rejects. So it decodes at least OpenCV's frames (LumaVideo.ACutOffVideoGivesOnlyWholeFrames
  // checks that they are the whole file's).
  const std::string lead = "cut.mp4: truncated: frame ";
  const std::size_t at = r.output.find(lead);
  ASSERT_NE(at, std::string::npos) << r.output;
  const int decoded = std::stoi(r.output.substr(at + lead.size()));
  EXPECT_GE(decoded, decodable);
  EXPECT_LT(decoded, 30);
  const std::string said = lead + std::to_string(decoded) +
                           " of the 30 its container announces cannot be decoded; the last frame "
                           "decoded is " +
                           std::to_string(decoded - 1);
  EXPECT_NE(r.output.find(said), std::string::npos) << r.output;
  // FFmpeg's complaints come as the one summary, not line by line.
  std::size_t lines = 0;
  for (char c : r.output) lines += c == '\n';
  EXPECT_LE(lines, 1u) << r.output;
  EXPECT_EQ(r.output.find("Invalid NAL"), r.output.rfind("Invalid NAL")) << r.output;
  const std::vector<nlohmann::json> records = read_lines(dir_ / "f.jsonl");
  ASSERT_EQ(records.size(), static_cast<std::size_t>(decoded));
  for (std::size_t k = 0; k < records.size(); ++k) EXPECT_EQ(records[k]["frame"], k);
}

// A colour video with no saturated colour: each channel an affine function of the rendered grey.
std::vector<cv::Mat> colour_video(int n, const fs::path& k_path) {
  std::vector<cv::Mat> frames;
  for (const cv::Mat& g : render_video(n, k_path)) {
    std::vector<cv::Mat> channels(3);
    g.convertTo(channels[0], CV_8U, 0.85, 10.0);
    g.convertTo(channels[1], CV_8U, 0.9, 5.0);
    g.convertTo(channels[2], CV_8U, 0.8, 20.0);
    cv::Mat bgr;
    cv::merge(channels, bgr);
    frames.push_back(bgr);
  }
  return frames;
}

// LumaVideo's grey levels y against cvtColor's g on OpenCV's BGR frames, as the least-squares
// line g = a y + b: the same contrast to within 2 % (libswscale's fixed-point conversion rounds
// differently, most for full-range MJPEG; a luma plane left at video range would give a = 255 /
// 219 = 1.16), an offset of a level or two, which ORB does not see (its tests compare grey levels
// with each other), and little scatter.
constexpr double kGreyScaleTolerance = 0.02;
constexpr double kGreyOffsetTolerance = 2.5;   // grey levels
constexpr double kGreyScatterTolerance = 1.0;  // grey levels, RMS about the line

TEST_F(ToolsTest, LumaVideoGivesOpenCvsGreyFrames) {
  const std::vector<cv::Mat> video = colour_video(12, dir_ / "K.txt");
  for (const auto& [name, fourcc] :
       {std::pair<std::string, int>{"clip.mp4", cv::VideoWriter::fourcc('a', 'v', 'c', '1')},
        std::pair<std::string, int>{"clip.avi", cv::VideoWriter::fourcc('M', 'J', 'P', 'G')}}) {
    SCOPED_TRACE(name);
    const fs::path path = dir_ / name;
    ASSERT_TRUE(write_video(path, fourcc, video)) << "no encoder";
    const std::unique_ptr<LumaVideo> luma = LumaVideo::open(path.string(), 2);
    ASSERT_NE(luma, nullptr);
    EXPECT_EQ(luma->count(), 12);
    EXPECT_DOUBLE_EQ(luma->fps(), 25.0);
    cv::VideoCapture capture(path.string(), cv::CAP_FFMPEG);
    cv::Mat grey, colour, bgr, reference;
    int frames = 0;
    while (luma->next(&grey, &colour)) {
      ASSERT_TRUE(capture.read(bgr));
      EXPECT_EQ(cv::norm(colour, bgr, cv::NORM_INF), 0.0) << "frame " << frames;  // OpenCV's BGR
      cv::cvtColor(bgr, reference, cv::COLOR_BGR2GRAY);
      ASSERT_EQ(grey.type(), CV_8UC1);
      ASSERT_EQ(grey.size(), reference.size());
      double sy = 0, sg = 0, syy = 0, syg = 0;
      const double n = static_cast<double>(grey.total());
      for (int r = 0; r < grey.rows; ++r)
        for (int c = 0; c < grey.cols; ++c) {
          const double y = grey.at<unsigned char>(r, c), g = reference.at<unsigned char>(r, c);
          sy += y, sg += g, syy += y * y, syg += y * g;
        }
      const double a = (n * syg - sy * sg) / (n * syy - sy * sy), b = (sg - a * sy) / n;
      double squares = 0;
      for (int r = 0; r < grey.rows; ++r)
        for (int c = 0; c < grey.cols; ++c) {
          const double e =
              reference.at<unsigned char>(r, c) - (a * grey.at<unsigned char>(r, c) + b);
          squares += e * e;
        }
      EXPECT_NEAR(a, 1.0, kGreyScaleTolerance) << "frame " << frames;
      EXPECT_LE(std::abs(b), kGreyOffsetTolerance) << "frame " << frames;
      EXPECT_LE(std::sqrt(squares / n), kGreyScatterTolerance) << "frame " << frames;
      ++frames;
    }
    EXPECT_EQ(frames, 12);
    EXPECT_FALSE(capture.read(bgr));
  }
}

// The verdicts do not depend on --video: the luma reader draws on libswscale's BGR copy, and a
// stream it declines (PNG in AVI) is read through OpenCV, whose buffer the drawing must not share
// with the next frame (the ThreadSanitizer run of this test would see it written while drawn).
TEST_F(ToolsTest, TrackGivesTheSameVerdictsWithAndWithoutVideo) {
  const std::vector<cv::Mat> video = colour_video(6, dir_ / "K.txt");
  for (const auto& [name, fourcc] :
       {std::pair<std::string, int>{"clip.mp4", cv::VideoWriter::fourcc('a', 'v', 'c', '1')},
        std::pair<std::string, int>{"rgb.avi", cv::VideoWriter::fourcc('M', 'P', 'N', 'G')}}) {
    SCOPED_TRACE(name);
    const fs::path path = dir_ / name;
    ASSERT_TRUE(write_video(path, fourcc, video)) << "no encoder";
    const std::string command = std::string(MVFILTER_TRACK) + " " + q(path) + " --K " +
                                q(dir_ / "K.txt") + " --quiet --out ";
    Ran r = run(command + q(dir_ / "plain.jsonl"));
    ASSERT_EQ(r.exit_code, 0) << r.output;
    r = run(command + q(dir_ / "drawn.jsonl") + " --video " + q(dir_ / "drawn.avi"));
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const std::vector<nlohmann::json> plain = read_lines(dir_ / "plain.jsonl");
    const std::vector<nlohmann::json> drawn = read_lines(dir_ / "drawn.jsonl");
    ASSERT_EQ(plain.size(), 6u);
    ASSERT_EQ(drawn.size(), 6u);
    for (std::size_t k = 1; k < plain.size(); ++k) {
      EXPECT_EQ(plain[k]["kept"], drawn[k]["kept"]) << k;
      EXPECT_EQ(plain[k]["R"], drawn[k]["R"]) << k;
    }
    cv::VideoCapture written((dir_ / "drawn.avi").string(), cv::CAP_FFMPEG);
    int frames = 0;
    for (cv::Mat f; written.read(f) && !f.empty();) ++frames;
    EXPECT_EQ(frames, 6);
  }
}

TEST_F(ToolsTest, LumaVideoDeclinesAStreamWithoutALumaPlane) {
  // PNG frames in an AVI are RGB: OpenCV decodes those, and so does a grey FrameReader.
  const std::vector<cv::Mat> video = colour_video(3, dir_ / "K.txt");
  const fs::path path = dir_ / "rgb.avi";
  ASSERT_TRUE(write_video(path, cv::VideoWriter::fourcc('M', 'P', 'N', 'G'), video))
      << "no PNG encoder";
  EXPECT_EQ(LumaVideo::open(path.string(), 2), nullptr);
  FrameReader reader(path.string(), /*grey=*/true);
  EXPECT_TRUE(reader.is_video());
  cv::Mat frame;
  std::string why;
  for (int k = 0; k < 3; ++k) {
    ASSERT_EQ(reader.next(&frame, &why), FrameReader::Outcome::kFrame) << why;
    EXPECT_EQ(frame.channels(), 3);  // OpenCV's BGR
  }
  EXPECT_EQ(reader.next(&frame, &why), FrameReader::Outcome::kEnd);
}

TEST_F(ToolsTest, LumaVideoACutOffVideoGivesOnlyWholeFrames) {
  ASSERT_TRUE(write_whole_and_cut_mp4(dir_)) << "no H.264 encoder";
  const fs::path whole = dir_ / "whole.mp4", cut = dir_ / "cut.mp4";
  const std::unique_ptr<LumaVideo> from_whole = LumaVideo::open(whole.string(), 2);
  const std::unique_ptr<LumaVideo> from_cut = LumaVideo::open(cut.string(), 2);
  ASSERT_NE(from_whole, nullptr);
  ASSERT_NE(from_cut, nullptr);
  EXPECT_EQ(from_cut->count(), 30);  // as the container announces
  cv::Mat a, b;
  int frames = 0;
  while (from_cut->next(&b)) {
    ASSERT_TRUE(from_whole->next(&a)) << "frame " << frames;
    EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0) << "frame " << frames;  // decoded alike
    ++frames;
  }
  EXPECT_GT(frames, 2);
  EXPECT_LT(frames, 30);
}

TEST_F(ToolsTest, TrackRefusesBadInputWithExitTwoNamingIt) {
  const fs::path frames = dir_ / "frames";
  fs::create_directories(frames);
  const std::vector<cv::Mat> video = render_video(2, dir_ / "K.txt");
  cv::imwrite((frames / "a.png").string(), video[0]);
  cv::imwrite((frames / "b.png").string(), video[1]);
  const std::string head = std::string(MVFILTER_TRACK) + " ";
  const std::string k = " --K " + q(dir_ / "K.txt");
  struct Case {
    std::string args, expected;
  };
  write(dir_ / "garbage.mp4", "not a video at all");
  cv::imwrite((dir_ / "small_mask.png").string(), cv::Mat(10, 10, CV_8U, cv::Scalar(255)));
  const std::vector<Case> cases = {
      {q(dir_ / "missing.mp4") + k, "missing.mp4: no such file or folder"},
      {q(dir_ / "garbage.mp4") + k, "garbage.mp4: cannot open the video at frame 0"},
      {q(frames) + k + " --video " + q(dir_ / "out.gif"), "the extension names no video format"},
      {q(frames) + k + " --out " + q(dir_ / "no" / "such" / "f.jsonl"), "--out"},
      {q(frames) + k + " --mask " + q(dir_ / "small_mask.png"), "the mask is 10x10"},
      {q(frames) + k + " --max-age 0", "--max-age"},
      {q(frames) + k + " --fast 0", "--fast"},
      {q(frames) + k + " --noise-k 0", "--noise-k"},
      {q(frames) + k + " --noise-share 2", "--noise-share"},
      {q(frames) + k + " --final-epsilon 0", "--final-epsilon"},
      {q(frames) + k + " --mode paper --noise-k 4", "--noise-k sets the noise-calibrated"},
      {q(frames) + k + " --lambda 0.9 --noise-k 4", "--noise-k sets the noise-calibrated"},
      {q(frames) + k + " --mode paper --rotation-uncertainty on",
       "--rotation-uncertainty sets the noise-calibrated"},
      {q(frames) + k + " --rotation-uncertainty maybe", "--rotation-uncertainty"},
  };
  for (const Case& c : cases) {
    const Ran r = run(head + c.args + " --quiet");
    EXPECT_EQ(r.exit_code, 2) << c.args << "\n" << r.output;
    EXPECT_NE(r.output.find(c.expected), std::string::npos) << c.args << "\n" << r.output;
  }
  fs::create_directories(dir_ / "no_images");
  write(dir_ / "no_images" / "readme.txt", "x");
  const Ran r = run(head + q(dir_ / "no_images") + k);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("the folder holds no image"), std::string::npos) << r.output;
}

TEST_F(ToolsTest, JhuRotationRefusesBadInputWithExitTwoNamingIt) {
  const std::string head = std::string(MVFILTER_JHU_ROTATION) + " ";
  struct Case {
    std::string args, expected;
  };
  const std::vector<Case> cases = {
      {q(dir_), "holds no JHU sequence with poses"},  // a folder without the sequences
      {"--scale 2", "--scale"},
      {"--gaps 2,0", "--gaps"},
      {"--no-such-flag", "--no-such-flag"},
  };
  for (const Case& c : cases) {
    const Ran r = run(head + c.args);
    EXPECT_EQ(r.exit_code, 2) << c.args << "\n" << r.output;
    EXPECT_NE(r.output.find(c.expected), std::string::npos) << c.args << "\n" << r.output;
  }
  const Ran help = run(head + "--help");
  EXPECT_EQ(help.exit_code, 0) << help.output;
  EXPECT_NE(help.output.find("DATA_DIR"), std::string::npos) << help.output;
}

// mvfilter_select reads a CSV and writes text, so OpenCV's image codecs are not among the
// libraries it needs: Debian's build of them loads over a hundred more (GDAL, GDCM, ...) at
// start-up. A tool that reads images does need them, which shows that the check can see them.
TEST_F(ToolsTest, SelectNeedsNoImageCodecs) {
  const Ran select = run("readelf -d " + q(MVFILTER_SELECT));
  ASSERT_EQ(select.exit_code, 0) << select.output;
  EXPECT_NE(select.output.find("libopencv_core"), std::string::npos) << select.output;
  EXPECT_EQ(select.output.find("libopencv_imgcodecs"), std::string::npos) << select.output;
  const Ran match = run("readelf -d " + q(MVFILTER_MATCH));
  ASSERT_EQ(match.exit_code, 0) << match.output;
  EXPECT_NE(match.output.find("libopencv_imgcodecs"), std::string::npos) << match.output;
}

// --fast is the FAST threshold of every frame's detection: a higher one keeps fewer corners of
// the rendered texture (at 10 the frame has the 2000 it asks for).
TEST_F(ToolsTest, TrackFastSetsTheDetectorsThreshold) {
  const fs::path frames = write_video_frames(dir_, 2, "f");
  int keypoints[2] = {0, 0};
  const char* thresholds[2] = {"10", "40"};
  for (int run_index = 0; run_index < 2; ++run_index) {
    const fs::path out = dir_ / ("fast_" + std::string(thresholds[run_index]) + ".jsonl");
    const Ran r = run(std::string(MVFILTER_TRACK) + " " + q(frames) + " --K " + q(dir_ / "K.txt") +
                      " --fast " + thresholds[run_index] + " --quiet --out " + q(out));
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const std::vector<nlohmann::json> lines = read_lines(out);
    ASSERT_EQ(lines.size(), 2u);
    keypoints[run_index] = lines[0].at("keypoints").get<int>();
  }
  EXPECT_EQ(keypoints[0], 2000);
  EXPECT_GT(keypoints[1], 0);
  EXPECT_LT(keypoints[1], keypoints[0] / 2);
}

TEST_F(ToolsTest, TrackDetectOnlyReportsTheDetectionFrameRate) {
  const fs::path frames = write_video_frames(dir_, 3, "f");
  const Ran r = run(std::string(MVFILTER_TRACK) + " " + q(frames) + " --K " + q(dir_ / "K.txt") +
                    " --detect-only --quiet --scale 0.5");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("3 frames read, scaled and detected in"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace tools
}  // namespace mvfilter
