// Contract checks shared by the public entry points. Each throws InvalidInput naming the problem.
#ifndef MVFILTER_INTERNAL_CHECKS_H_
#define MVFILTER_INTERNAL_CHECKS_H_

#include <Eigen/Core>
#include <string>
#include <vector>

#include "mvfilter/types.h"

namespace mvfilter {
namespace internal {

// Same size, every coordinate finite.
void check_matches(const Points2& x_a, const Points2& x_b);
// Per-match noise scales: empty, or `n` finite values > 0. `who` names the caller in the error.
void check_noise_scales(const std::vector<double>& scales, std::size_t n, const char* who);
// Match i's noise scale: scales[i], or 1 when no scales are given.
inline double noise_scale(const std::vector<double>& scales, std::size_t i) {
  return scales.empty() ? 1.0 : scales[i];
}

// Descriptor distances: empty, or `n` finite values. `who` names the caller in the error.
void check_distances(const std::vector<double>& distances, std::size_t n, const char* who);

// A prior pose: R a rotation (orthonormal within 1e-6, determinant +1), t finite and non-zero.
void check_pose(const Pose& pose, const char* who);

// Finite entries, fx > 0, fy > 0, last row (0, 0, 1).
void check_intrinsics(const Eigen::Matrix3d& K, const char* name = "K");

// Throws InvalidInput("invalid options: <why>") when `ok` is false.
void check_options(bool ok, const std::string& why);

}  // namespace internal
}  // namespace mvfilter

#endif  // MVFILTER_INTERNAL_CHECKS_H_
