#include "annotated_pair.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <map>
#include <sstream>

namespace mvfilter {
namespace tools {
namespace fs = std::filesystem;

namespace {

std::string location(const std::string& file, int line) {
  return line > 0 ? file + ":" + std::to_string(line) : file;
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t");
  return s.substr(b, e - b + 1);
}

std::vector<std::string> split_commas(const std::string& line) {
  std::vector<std::string> fields;
  std::string field;
  std::istringstream ss(line);
  while (std::getline(ss, field, ',')) fields.push_back(trim(field));
  if (!line.empty() && line.back() == ',') fields.emplace_back();
  return fields;
}

// A finite decimal number, the whole field. Throws FormatError.
double parse_number(const std::string& field, const std::string& what, const std::string& file,
                    int line) {
  if (field.empty()) throw FormatError(file, line, what + " is empty");
  const char* begin = field.c_str();
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(begin, &end);
  if (end == begin || *end != '\0')
    throw FormatError(file, line, what + " '" + field + "' is not a number");
  if (!std::isfinite(v) || errno == ERANGE)
    throw FormatError(file, line, what + " '" + field + "' is not a finite number");
  return v;
}

// Reads one line (without its end, CR stripped) of at most kMaxLineBytes. False at the end.
bool read_line(std::istream& in, std::string* line, const std::string& file, int number) {
  line->clear();
  char c;
  bool any = false;
  while (in.get(c)) {
    any = true;
    if (c == '\n') break;
    if (line->size() >= kMaxLineBytes)
      throw FormatError(file, number,
                        "line longer than " + std::to_string(kMaxLineBytes) + " bytes");
    line->push_back(c);
  }
  if (!line->empty() && line->back() == '\r') line->pop_back();
  return any;
}

}  // namespace

FormatError::FormatError(const std::string& file, int line, const std::string& message)
    : std::runtime_error(location(file, line) + ": " + message) {}

void parse_matches_csv(std::istream& in, const std::string& file, AnnotatedPair* pair) {
  std::string line;
  int number = 1;
  if (!read_line(in, &line, file, number)) throw FormatError(file, 0, "empty file, no header");
  if (line.compare(0, 3, "\xEF\xBB\xBF") == 0) line.erase(0, 3);  // UTF-8 BOM
  const std::vector<std::string> header = split_commas(line);
  std::map<std::string, int> column;
  for (std::size_t i = 0; i < header.size(); ++i) column.emplace(header[i], static_cast<int>(i));
  for (const char* required : {"xa", "ya", "xb", "yb"})
    if (!column.count(required))
      throw FormatError(
          file, 1,
          std::string("header lacks the required column '") + required + "' (needs xa,ya,xb,yb)");
  auto col = [&](const char* name) { return column.count(name) ? column[name] : -1; };
  const int c_outlier = col("outlier");
  const int c_kind = col("kind"), c_dist = col("distance"), c_epi = col("epi_offset");
  pair->has_labels = c_outlier >= 0;
  const int c_scale = col("noise_scale");
  pair->x_a.clear();
  pair->x_b.clear();
  pair->outlier.clear();
  pair->kind.clear();
  pair->distance.clear();
  pair->epi_offset.clear();
  pair->noise_scale.clear();
  while (read_line(in, &line, file, ++number)) {
    if (trim(line).empty()) continue;
    const std::vector<std::string> f = split_commas(line);
    if (f.size() != header.size())
      throw FormatError(file, number,
                        "expected " + std::to_string(header.size()) + " fields, found " +
                            std::to_string(f.size()));
    auto num = [&](const char* name) { return parse_number(f[column[name]], name, file, number); };
    pair->x_a.emplace_back(num("xa"), num("ya"));
    pair->x_b.emplace_back(num("xb"), num("yb"));
    if (c_outlier >= 0) {
      const std::string& label = f[c_outlier];
      if (label != "0" && label != "1")
        throw FormatError(file, number, "outlier label '" + label + "' is not 0 or 1");
      pair->outlier.push_back(label == "1" ? 1 : 0);
    }
    if (c_kind >= 0) pair->kind.push_back(f[c_kind]);
    if (c_dist >= 0) pair->distance.push_back(parse_number(f[c_dist], "distance", file, number));
    if (c_epi >= 0) pair->epi_offset.push_back(parse_number(f[c_epi], "epi_offset", file, number));
    if (c_scale >= 0) {
      const double v = parse_number(f[c_scale], "noise_scale", file, number);
      if (!(v > 0.0)) throw FormatError(file, number, "noise_scale must be > 0");
      pair->noise_scale.push_back(v);
    }
  }
}

Eigen::Matrix3d parse_intrinsics(std::istream& in, const std::string& file) {
  std::vector<double> v;
  std::string token;
  while (in >> token) {
    if (v.size() >= 9) throw FormatError(file, 0, "more than 9 numbers (K is 3x3)");
    if (token.size() > 64) throw FormatError(file, 0, "a token longer than 64 bytes");
    v.push_back(parse_number(token, "K entry", file, 0));
  }
  if (v.size() != 9)
    throw FormatError(file, 0,
                      "expected 9 numbers (K row-major), found " + std::to_string(v.size()));
  Eigen::Matrix3d K;
  K << v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8];
  if (!(K(0, 0) > 0) || !(K(1, 1) > 0))
    throw FormatError(file, 0, "not a valid intrinsic matrix: fx and fy must be > 0");
  if (K(1, 0) != 0 || K(2, 0) != 0 || K(2, 1) != 0 || K(2, 2) != 1)
    throw FormatError(file, 0,
                      "not a valid intrinsic matrix: expected rows (fx s cx) (0 fy cy) (0 0 1)");
  return K;
}

Eigen::Matrix3d read_intrinsics(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw FormatError(path, 0, "cannot open");
  return parse_intrinsics(in, path);
}

Pose read_pose(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw FormatError(path, 0, "cannot open");
  std::vector<double> v;
  std::string token;
  while (in >> token && v.size() <= 12) v.push_back(parse_number(token, "pose entry", path, 0));
  if (v.size() != 12) throw FormatError(path, 0, "expected 12 numbers (R row-major, then t)");
  Pose p;
  p.R << v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8];
  p.t << v[9], v[10], v[11];
  if (!(p.R.transpose() * p.R).isIdentity(1e-6) || p.t.norm() == 0)
    throw FormatError(path, 0, "R is not a rotation or t is zero");
  p.t.normalize();
  return p;
}

namespace {
std::string find_image(const fs::path& dir, const std::string& stem) {
  for (const char* ext : {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".ppm", ".pgm"}) {
    const fs::path p = dir / (stem + ext);
    if (fs::is_regular_file(p)) return p.string();
  }
  return "";
}
}  // namespace

AnnotatedPair read_pair(const std::string& dir) {
  const fs::path d(dir);
  AnnotatedPair pair;
  pair.dir = dir;
  pair.name = d.filename().empty() ? d.parent_path().filename().string() : d.filename().string();
  const fs::path csv = d / "matches.csv", k = d / "K.txt";
  if (!fs::is_regular_file(k)) throw FormatError(k.string(), 0, "missing");
  pair.K = read_intrinsics(k.string());
  const fs::path k_b = d / "K_b.txt";
  if (fs::is_regular_file(k_b)) pair.K_b = read_intrinsics(k_b.string());
  std::ifstream in(csv, std::ios::binary);
  if (!in) throw FormatError(csv.string(), 0, "missing or unreadable");
  parse_matches_csv(in, csv.string(), &pair);
  const fs::path gt = d / "gt_matches.csv";
  if (fs::is_regular_file(gt)) {
    std::ifstream gin(gt, std::ios::binary);
    AnnotatedPair annotated;
    parse_matches_csv(gin, gt.string(), &annotated);
    pair.gt_a = std::move(annotated.x_a);
    pair.gt_b = std::move(annotated.x_b);
  }
  const fs::path pose = d / "pose.txt";
  if (fs::is_regular_file(pose)) {
    pair.b_from_a = read_pose(pose.string());
    pair.has_pose = true;
  }
  pair.image_a = find_image(d, "a");
  pair.image_b = find_image(d, "b");
  return pair;
}

std::vector<std::string> list_pairs(const std::string& dataset) {
  fs::path root(dataset);
  if (fs::is_regular_file(root)) {
    if (root.filename() != "matches.csv")
      throw FormatError(dataset, 0,
                        "is a file: give a pair folder, a dataset folder, or a pair's "
                        "matches.csv");
    root = root.parent_path().empty() ? fs::path(".") : root.parent_path();
  }
  if (!fs::exists(root)) throw FormatError(dataset, 0, "no such file or folder");
  if (!fs::is_directory(root)) throw FormatError(dataset, 0, "not a folder");
  if (fs::is_regular_file(root / "matches.csv")) return {root.string()};
  std::vector<std::string> pairs;
  for (const auto& entry : fs::directory_iterator(root))
    if (entry.is_directory() && fs::is_regular_file(entry.path() / "matches.csv"))
      pairs.push_back(entry.path().string());
  std::sort(pairs.begin(), pairs.end());
  if (pairs.empty()) throw FormatError(dataset, 0, "holds no pair folder with a matches.csv");
  return pairs;
}

std::string format_matches_csv(const AnnotatedPair& pair) {
  std::ostringstream out;
  out << std::setprecision(10);
  out << "xa,ya,xb,yb,outlier";
  const bool kind = pair.kind.size() == pair.x_a.size() && !pair.x_a.empty();
  const bool dist = pair.distance.size() == pair.x_a.size() && !pair.x_a.empty();
  const bool epi = pair.epi_offset.size() == pair.x_a.size() && !pair.x_a.empty();
  const bool scale = pair.noise_scale.size() == pair.x_a.size() && !pair.x_a.empty();
  if (kind) out << ",kind";
  if (dist) out << ",distance";
  if (epi) out << ",epi_offset";
  if (scale) out << ",noise_scale";
  out << "\n";
  for (std::size_t i = 0; i < pair.x_a.size(); ++i) {
    out << pair.x_a[i].x() << "," << pair.x_a[i].y() << "," << pair.x_b[i].x() << ","
        << pair.x_b[i].y() << "," << (i < pair.outlier.size() ? int(pair.outlier[i]) : 0);
    if (kind) out << "," << pair.kind[i];
    if (dist) out << "," << pair.distance[i];
    if (epi) out << "," << pair.epi_offset[i];
    if (scale) out << "," << pair.noise_scale[i];
    out << "\n";
  }
  return out.str();
}

std::string format_intrinsics(const Eigen::Matrix3d& K) {
  std::ostringstream out;
  out << std::setprecision(12);
  for (int r = 0; r < 3; ++r) out << K(r, 0) << " " << K(r, 1) << " " << K(r, 2) << "\n";
  return out.str();
}

namespace {

// Writes `content` into `file` and closes it; empty on success, otherwise why it failed.
std::string write_all(const fs::path& file, const std::string& content) {
  errno = 0;
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  if (!out) return errno ? std::strerror(errno) : "cannot create the file";
  out.write(content.data(), static_cast<std::streamsize>(content.size()));
  out.close();
  if (!out) return errno ? std::strerror(errno) : "write failed";
  return std::string();
}

}  // namespace

void write_file_atomic(const std::string& path, const std::string& content) {
  const fs::path target(path);
  // A rename would put a regular file where a device or pipe is (--json /dev/stdout): those are
  // written in place.
  std::error_code status_ec;
  const fs::file_status status = fs::status(target, status_ec);
  if (!status_ec && fs::exists(status) && !fs::is_regular_file(status) &&
      !fs::is_directory(status)) {
    const std::string why = write_all(target, content);
    if (!why.empty()) throw std::runtime_error(path + ": cannot write: " + why);
    return;
  }
  const fs::path tmp = target.parent_path() / ("." + target.filename().string() + ".tmp");
  std::error_code ec;
  const std::string why = write_all(tmp, content);
  if (!why.empty()) {
    fs::remove(tmp, ec);
    throw std::runtime_error(path + ": cannot write: " + why);
  }
  fs::rename(tmp, target, ec);
  if (ec) {
    const std::string reason = ec.message();
    fs::remove(tmp, ec);
    throw std::runtime_error(path + ": cannot move the temporary file into place: " + reason);
  }
}

}  // namespace tools
}  // namespace mvfilter
