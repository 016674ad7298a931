// What the fuzz targets do with one input, shared with the corpus replay test so that every
// crash input found by libFuzzer stays a normal regression test.
#ifndef MVFILTER_TESTS_FUZZ_FUZZ_INPUTS_H_
#define MVFILTER_TESTS_FUZZ_FUZZ_INPUTS_H_

#include <Eigen/Geometry>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <sstream>
#include <string>
#include <vector>

#include "annotated_pair.h"
#include "mvfilter/select.h"

namespace mvfilter {
namespace fuzz {

// The annotated-pair parser: the input up to the first NUL is matches.csv, the rest K.txt.
// Bad input must end in FormatError, never in a crash or another exception.
inline void parse_input(const std::uint8_t* data, std::size_t size) {
  const std::string all(reinterpret_cast<const char*>(data), size);
  const std::size_t split = all.find('\0');
  std::istringstream csv(all.substr(0, split));
  std::istringstream k(split == std::string::npos ? std::string() : all.substr(split + 1));
  tools::AnnotatedPair pair;
  try {
    tools::parse_matches_csv(csv, "fuzz.csv", &pair);
    // Labels are optional: the outlier column is absent (no labels) or has a value per match.
    if (pair.x_a.size() != pair.x_b.size() ||
        pair.outlier.size() != (pair.has_labels ? pair.x_a.size() : 0))
      __builtin_trap();
  } catch (const tools::FormatError&) {
  }
  try {
    tools::parse_intrinsics(k, "fuzz.K");
  } catch (const tools::FormatError&) {
  }
}

// select() on arbitrary floats: the input is read as doubles, 4 per match; K is fixed. Only
// InvalidInput (non-finite coordinates, a broken prior pose) may be thrown. The input size picks
// the mode; for one size class the default mode also gets per-match noise scales in [1, 5)
// derived from the coordinates, for another a prior pose made from the first match's numbers.
inline void select_input(const std::uint8_t* data, std::size_t size) {
  const std::size_t n = size / (4 * sizeof(double));
  if (n > 4096) return;  // bounded work per input
  Points2 a(n), b(n);
  for (std::size_t i = 0; i < n; ++i) {
    double v[4];
    std::memcpy(v, data + i * sizeof v, sizeof v);
    a[i] = Point2(v[0], v[1]);
    b[i] = Point2(v[2], v[3]);
  }
  Eigen::Matrix3d K;
  K << 500, 0, 320, 0, 500, 240, 0, 0, 1;
  MatchPriors priors;
  if (size % 4 == 2)
    for (std::size_t i = 0; i < n; ++i)
      priors.noise_scales.push_back(1.0 + std::fabs(std::fmod(a[i].x() + b[i].y(), 4.0)));
  if (size % 4 == 0 && n > 0) {
    const Eigen::Vector3d w(std::fmod(a[0].x(), 3.0), std::fmod(a[0].y(), 3.0), 0.5);
    Pose prior;
    prior.R = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
    prior.t = Eigen::Vector3d(b[0].x(), b[0].y(), 1.0);
    priors.pose = prior;
  }
  Options options = (size % 2) ? Options::paper() : Options{};
  if (size % 3 == 0) options.rival_share = 0.6;  // the rival search, on every third length
  try {
    const Selection s = select(a, b, K, options, priors);
    if (s.inlier_mask.size() != n) __builtin_trap();
    if (s.rival && s.rival->inlier_mask.size() != n) __builtin_trap();
  } catch (const InvalidInput&) {
  }
}

}  // namespace fuzz
}  // namespace mvfilter

#endif  // MVFILTER_TESTS_FUZZ_FUZZ_INPUTS_H_
