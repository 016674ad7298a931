#include "annotated_pair.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <map>
#include <sstream>
#include <string_view>
#include <system_error>

namespace mvfilter {
namespace tools {
namespace fs = std::filesystem;

namespace {

std::string location(const std::string& file, int line) {
  return line > 0 ? file + ":" + std::to_string(line) : file;
}

// The field without the spaces and tabs around it.
std::string_view trim(std::string_view s) {
  const auto b = s.find_first_not_of(" \t");
  if (b == std::string_view::npos) return {};
  const auto e = s.find_last_not_of(" \t");
  return s.substr(b, e - b + 1);
}

// The comma-separated fields of a line, trimmed, as views into the line: "a,,b" has three and
// "a," two. A line has at least one field.
void split_commas(std::string_view line, std::vector<std::string_view>* fields) {
  fields->clear();
  for (std::size_t start = 0;;) {
    const std::size_t comma = line.find(',', start);
    fields->push_back(trim(line.substr(
        start, comma == std::string_view::npos ? std::string_view::npos : comma - start)));
    if (comma == std::string_view::npos) return;
    start = comma + 1;
  }
}

// A finite decimal number, the whole field, as strtod reads it. Throws FormatError.
// std::from_chars reads the common case without strtod's locale and sign handling, which cost
// the parse more than all else; what it does not take whole (a leading '+', hexadecimal, a
// number out of range, zero, subnormal, not finite) goes to strtod, so that every field reads as
// strtod reads it.
double parse_number(std::string_view field, const std::string& what, const std::string& file,
                    int line) {
  if (field.empty()) throw FormatError(file, line, what + " is empty");
  double v = 0.0;
  const char* const end = field.data() + field.size();
  const std::from_chars_result fast = std::from_chars(field.data(), end, v);
  if (fast.ec == std::errc() && fast.ptr == end && std::isnormal(v)) return v;
  const std::string copy(field);  // strtod needs the terminating zero
  const char* begin = copy.c_str();
  char* stop = nullptr;
  errno = 0;
  v = std::strtod(begin, &stop);
  if (stop == begin || *stop != '\0')
    throw FormatError(file, line, what + " '" + copy + "' is not a number");
  if (!std::isfinite(v) || errno == ERANGE)
    throw FormatError(file, line, what + " '" + copy + "' is not a finite number");
  return v;
}

// Reads one line (without its end, CR stripped) of at most kMaxLineBytes. False at the end. The
// characters come from the stream's buffer directly: istream::get() builds a sentry for each.
bool read_line(std::istream& in, std::string* line, const std::string& file, int number) {
  line->clear();
  std::streambuf* buffer = in.rdbuf();
  if (!in || buffer == nullptr) return false;
  using Traits = std::streambuf::traits_type;
  bool any = false;
  for (Traits::int_type c = buffer->sbumpc(); !Traits::eq_int_type(c, Traits::eof());
       c = buffer->sbumpc()) {
    any = true;
    if (c == '\n') break;
    if (line->size() >= kMaxLineBytes)
      throw FormatError(file, number,
                        "line longer than " + std::to_string(kMaxLineBytes) + " bytes");
    line->push_back(Traits::to_char_type(c));
  }
  if (!any) in.setstate(std::ios::eofbit);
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
  std::vector<std::string_view> fields;
  split_commas(line, &fields);
  const std::vector<std::string> header(fields.begin(), fields.end());
  std::map<std::string, int> column;
  for (std::size_t i = 0; i < header.size(); ++i) column.emplace(header[i], static_cast<int>(i));
  for (const char* required : {"xa", "ya", "xb", "yb"})
    if (!column.count(required))
      throw FormatError(
          file, 1,
          std::string("header lacks the required column '") + required + "' (needs xa,ya,xb,yb)");
  auto col = [&](const char* name) { return column.count(name) ? column[name] : -1; };
  const int c_xa = col("xa"), c_ya = col("ya"), c_xb = col("xb"), c_yb = col("yb");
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
    split_commas(line, &fields);
    const std::vector<std::string_view>& f = fields;
    if (f.size() != header.size())
      throw FormatError(file, number,
                        "expected " + std::to_string(header.size()) + " fields, found " +
                            std::to_string(f.size()));
    auto num = [&](int c, const char* name) { return parse_number(f[c], name, file, number); };
    const double xa = num(c_xa, "xa"), ya = num(c_ya, "ya");
    const double xb = num(c_xb, "xb"), yb = num(c_yb, "yb");
    pair->x_a.emplace_back(xa, ya);
    pair->x_b.emplace_back(xb, yb);
    if (c_outlier >= 0) {
      const std::string_view label = f[c_outlier];
      if (label != "0" && label != "1")
        throw FormatError(file, number, "outlier label '" + std::string(label) + "' is not 0 or 1");
      pair->outlier.push_back(label == "1" ? 1 : 0);
    }
    if (c_kind >= 0) pair->kind.emplace_back(f[c_kind]);
    if (c_dist >= 0) pair->distance.push_back(num(c_dist, "distance"));
    if (c_epi >= 0) pair->epi_offset.push_back(num(c_epi, "epi_offset"));
    if (c_scale >= 0) {
      const double v = num(c_scale, "noise_scale");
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
