#include "internal/checks.h"

#include <Eigen/LU>
#include <cmath>
#include <sstream>

#include "internal/geometry.h"

namespace mvfilter {
namespace internal {

void check_matches(const Points2& x_a, const Points2& x_b) {
  if (x_a.size() != x_b.size()) {
    std::ostringstream msg;
    msg << "point lists differ in size: " << x_a.size() << " points in A, " << x_b.size()
        << " in B";
    throw InvalidInput(msg.str());
  }
  // One pass that the compiler vectorises: 0 * v is 0 for every finite v and NaN otherwise, so the
  // sum is 0 exactly when all coordinates are finite. Only then is the culprit searched for.
  double probe = 0.0;
  for (std::size_t i = 0; i < x_a.size(); ++i)
    probe += 0.0 * (x_a[i].x() + x_a[i].y() + x_b[i].x() + x_b[i].y());
  if (probe == 0.0) return;
  for (std::size_t i = 0; i < x_a.size(); ++i) {
    if (!x_a[i].allFinite() || !x_b[i].allFinite()) {
      std::ostringstream msg;
      msg << "match " << i << " has a non-finite coordinate: (" << x_a[i].x() << ", " << x_a[i].y()
          << ") -> (" << x_b[i].x() << ", " << x_b[i].y() << ")";
      throw InvalidInput(msg.str());
    }
  }
}

void check_noise_scales(const std::vector<double>& scales, std::size_t n, const char* who) {
  if (scales.empty()) return;
  if (scales.size() != n)
    throw InvalidInput(std::string(who) + ": " + std::to_string(scales.size()) +
                       " noise scales for " + std::to_string(n) + " matches");
  for (std::size_t i = 0; i < n; ++i)
    if (!(scales[i] > 0.0) || !std::isfinite(scales[i])) {
      std::ostringstream msg;
      msg << who << ": noise scale " << i << " is " << scales[i]
          << "; it must be a finite number > 0";
      throw InvalidInput(msg.str());
    }
}

void check_distances(const std::vector<double>& distances, std::size_t n, const char* who) {
  if (distances.empty()) return;
  if (distances.size() != n)
    throw InvalidInput(std::string(who) + ": " + std::to_string(distances.size()) +
                       " distances for " + std::to_string(n) + " matches");
  for (std::size_t i = 0; i < n; ++i)
    if (!std::isfinite(distances[i]))
      throw InvalidInput(std::string(who) + ": distance " + std::to_string(i) + " is not finite");
}

void check_pose(const Pose& pose, const char* who) {
  const std::string prefix = std::string(who) + ": the prior pose ";
  if (!pose.R.allFinite() || !pose.t.allFinite())
    throw InvalidInput(prefix + "has a non-finite entry");
  if (!is_rotation(pose.R)) throw InvalidInput(prefix + "has an R that is not a rotation");
  if (!(pose.t.norm() > 0.0)) throw InvalidInput(prefix + "has t = 0");
}

void check_intrinsics(const Eigen::Matrix3d& K, const char* name) {
  std::ostringstream msg;
  if (!K.allFinite()) {
    msg << name << " is not a valid intrinsic matrix: it has a non-finite entry";
  } else if (!(K(0, 0) > 0.0) || !(K(1, 1) > 0.0)) {
    msg << name << " is not a valid intrinsic matrix: fx = " << K(0, 0) << " and fy = " << K(1, 1)
        << " must both be > 0";
  } else if (K(2, 0) != 0.0 || K(2, 1) != 0.0 || K(2, 2) != 1.0) {
    msg << name << " is not a valid intrinsic matrix: its last row is (" << K(2, 0) << ", "
        << K(2, 1) << ", " << K(2, 2) << "), not (0, 0, 1)";
  } else if (K(1, 0) != 0.0) {
    msg << name << " is not a valid intrinsic matrix: " << name << "(1,0) = " << K(1, 0)
        << " must be 0";
  } else {
    return;
  }
  throw InvalidInput(msg.str());
}

void check_options(bool ok, const std::string& why) {
  if (!ok) throw InvalidInput("invalid options: " + why);
}

}  // namespace internal
}  // namespace mvfilter
