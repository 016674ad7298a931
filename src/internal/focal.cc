#include "internal/focal.h"

#include <Eigen/LU>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <vector>

#include "internal/sampson.h"
#include "internal/sampson_fit.h"
#include "internal/stages.h"

namespace mvfilter {
namespace internal {
namespace {

constexpr int kGridSteps = 8;       // grid points on each side of the given focal length
constexpr int kGoldenSteps = 10;    // golden-section steps inside the best grid point's cell
constexpr int kMaxFitPoints = 300;  // inliers in each pose fit, evenly strided
constexpr int kFitIterations = 6;
// A rise of the data's negative log-likelihood that rules a focal length out: a likelihood-ratio
// bound at the 95 % level (chi-square with one degree of freedom, 3.84 / 2).
constexpr double kDataBound = 1.92;

struct ProfilePoint {
  double log_scale = 0;
  double cost = std::numeric_limits<double>::infinity();  // L, prior included; +inf: no pose
  double data = std::numeric_limits<double>::infinity();  // L without the prior
  Pose pose;
  Eigen::Matrix3d F = Eigen::Matrix3d::Zero();  // the pose's F in pixels
};

// L(s) of internal/focal.h for one pair.
class Profile {
 public:
  Profile(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& K,
          const EpipolarResult& uncalibrated, double sigma_px, double truncation_px,
          double prior_sd, const EssentialOptions& essential)
      : x_a_(x_a),
        x_b_(x_b),
        K_(K),
        uncalibrated_(uncalibrated),
        inv_two_var_(1.0 / (2.0 * sigma_px * sigma_px)),
        truncation_sq_(truncation_px * truncation_px),
        prior_sd_(prior_sd),
        essential_(essential) {
    std::vector<int> inliers;
    for (int i = 0; i < static_cast<int>(x_a.size()); ++i)
      if (uncalibrated.inlier_mask[i]) inliers.push_back(i);
    const std::size_t stride = inliers.size() / kMaxFitPoints + 1;
    fit_mask_.assign(x_a.size(), 0);
    for (std::size_t k = 0; k < inliers.size(); k += stride) {
      fit_index_.push_back(inliers[k]);
      fit_mask_[inliers[k]] = 1;
    }
  }

  int fit_points() const { return static_cast<int>(fit_index_.size()); }

  // L at ln s, with the pose of the lower-cost fit of two: one started from the decomposition of
  // K_s^T F K_s (unless `decompose` is false and there is a start), one from `start` when given
  // (a neighbouring point's pose). The decomposition alone often starts in another basin of the
  // Sampson cost than the one next door, or too far from either for kFitIterations steps: a
  // profile of such fits has steps of tens of units where the matches have none (on a shallow
  // scene with the exact K, L(1) lay about 60 above its neighbours).
  ProfilePoint at(double log_scale, const Pose* start, bool decompose = true) const {
    ProfilePoint p;
    p.log_scale = log_scale;
    const Eigen::Matrix3d K_s = scale_focal(K_, std::exp(log_scale));
    const Eigen::Matrix3d K_inv = K_s.inverse();
    SampsonFitOptions fit;
    fit.huber_delta_px = std::sqrt(truncation_sq_) / 3.0;
    fit.max_iterations = kFitIterations;
    double fit_cost = std::numeric_limits<double>::infinity();
    const auto fit_from = [&](const Pose& from) {
      const SampsonFitResult r =
          fit_sampson(x_a_, x_b_, fit_index_.data(), fit_points(), K_inv, from, fit);
      if (!(r.final_cost < fit_cost)) return;
      fit_cost = r.final_cost;
      p.pose = r.pose;
    };
    if (decompose || !start) {
      const EssentialResult decomposed =
          recover_pose_core(uncalibrated_.F, K_s, x_a_, x_b_, fit_mask_, essential_);
      if (decomposed.status == Status::kOk) fit_from(decomposed.b_from_a);
    }
    if (start) fit_from(*start);
    if (!std::isfinite(fit_cost)) return p;
    p.F = pixel_fundamental(p.pose, K_inv);
    double data = 0.0;
    for (std::size_t i = 0; i < x_a_.size(); ++i) data += truncated(p.F, i);
    p.data = data * inv_two_var_;
    p.cost = p.data + prior(log_scale);
    return p;
  }

  // The data part of L under the F fitted without K: 7 degrees of freedom, so no calibrated
  // model fits much better.
  double uncalibrated_data() const {
    double data = 0.0;
    for (std::size_t i = 0; i < x_a_.size(); ++i) {
      const double d = uncalibrated_.sampson_px[i];
      data += std::min(d * d, truncation_sq_);
    }
    return data * inv_two_var_;
  }

  // The prior's part of L.
  double prior(double log_scale) const {
    const double z = log_scale / prior_sd_;
    return 0.5 * z * z;
  }

  // The data part of L(given) - L(estimate) in each quadrant of image A, split at the medians of
  // the inliers' coordinates.
  std::array<double, 4> quadrant_evidence(const ProfilePoint& given,
                                          const ProfilePoint& estimate) const {
    std::vector<double> xs, ys;
    for (std::size_t i = 0; i < x_a_.size(); ++i) {
      if (!uncalibrated_.inlier_mask[i]) continue;
      xs.push_back(x_a_[i].x());
      ys.push_back(x_a_[i].y());
    }
    std::nth_element(xs.begin(), xs.begin() + xs.size() / 2, xs.end());
    std::nth_element(ys.begin(), ys.begin() + ys.size() / 2, ys.end());
    const double x_mid = xs[xs.size() / 2], y_mid = ys[ys.size() / 2];
    std::array<double, 4> evidence{{0.0, 0.0, 0.0, 0.0}};
    for (std::size_t i = 0; i < x_a_.size(); ++i) {
      const int quadrant = (x_a_[i].x() > x_mid) + 2 * (x_a_[i].y() > y_mid);
      evidence[quadrant] += (truncated(given.F, i) - truncated(estimate.F, i)) * inv_two_var_;
    }
    return evidence;
  }

 private:
  double truncated(const Eigen::Matrix3d& F, std::size_t i) const {
    return std::min(sampson_squared(F, x_a_[i], x_b_[i]), truncation_sq_);
  }

  const Points2& x_a_;
  const Points2& x_b_;
  const Eigen::Matrix3d& K_;
  const EpipolarResult& uncalibrated_;
  double inv_two_var_;
  double truncation_sq_;
  double prior_sd_;
  const EssentialOptions& essential_;
  std::vector<int> fit_index_;  // at most kMaxFitPoints of the F's inliers, for the pose fits
  Mask fit_mask_;               // the same as a mask, for the cheirality vote
};

// Where L first rises above `level`, walking from points[at] by `step` (+1 or -1) over points
// sorted by ln s, interpolated linearly between the last point below and the first above; false
// when it never does.
bool crossing(const std::vector<ProfilePoint>& points, int at, int step, double level,
              double* log_scale) {
  for (int k = at + step; k >= 0 && k < static_cast<int>(points.size()); k += step) {
    if (!(points[k].cost > level)) continue;
    const ProfilePoint& inside = points[k - step];
    const ProfilePoint& outside = points[k];
    const double w =
        std::isfinite(outside.cost) ? (level - inside.cost) / (outside.cost - inside.cost) : 0.0;
    *log_scale = inside.log_scale + w * (outside.log_scale - inside.log_scale);
    return true;
  }
  return false;
}

}  // namespace

Eigen::Matrix3d scale_focal(const Eigen::Matrix3d& K, double scale) {
  Eigen::Matrix3d K_s = K;
  K_s(0, 0) *= scale;
  K_s(1, 1) *= scale;
  K_s(0, 1) *= scale;  // the skew scales with the focal lengths
  return K_s;
}

FocalEstimate estimate_focal(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& K,
                             const EpipolarResult& uncalibrated, double sigma_px,
                             double truncation_px, const FocalOptions& options,
                             const EssentialOptions& essential, const Pose* given_pose,
                             Pose* pose) {
  FocalEstimate estimate;
  const Profile profile(x_a, x_b, K, uncalibrated, sigma_px, truncation_px, options.prior_sd,
                        essential);
  if (profile.fit_points() < 6) return estimate;  // five pose parameters and the focal length

  // The grid over ln s, index kGridSteps at the given focal length.
  const double step = std::log(options.search_factor) / kGridSteps;
  // The given focal length's point also starts from K's own model, and the others, walking out
  // from it, from their inner neighbour's pose.
  std::vector<ProfilePoint> points(2 * kGridSteps + 1);
  points[kGridSteps] = profile.at(0.0, given_pose);
  for (int side = -1; side <= 1; side += 2)
    for (int k = 1; k <= kGridSteps; ++k) {
      const ProfilePoint& inner = points[kGridSteps + side * (k - 1)];
      points[kGridSteps + side * k] =
          profile.at(side * k * step, std::isfinite(inner.cost) ? &inner.pose : nullptr);
    }
  const ProfilePoint given = points[kGridSteps];
  int best = 0;
  for (int k = 1; k < static_cast<int>(points.size()); ++k)
    if (points[k].cost < points[best].cost) best = k;
  if (!std::isfinite(points[best].cost)) return estimate;
  estimate.estimated = true;

  // Golden-section search between the best grid point's neighbours; at the edge of the range the
  // one-sd interval below is unbounded anyway.
  if (best > 0 && best < 2 * kGridSteps) {
    const Pose centre = points[best].pose;  // every point of the cell starts from it alone
    const auto evaluate = [&](double log_scale) {
      points.push_back(profile.at(log_scale, &centre, false));
      return points.back();
    };
    const double golden = 0.5 * (std::sqrt(5.0) - 1.0);
    double lo = points[best - 1].log_scale, hi = points[best + 1].log_scale;
    ProfilePoint c = evaluate(hi - golden * (hi - lo));
    ProfilePoint d = evaluate(lo + golden * (hi - lo));
    for (int k = 0; k < kGoldenSteps; ++k) {
      if (c.cost < d.cost) {
        hi = d.log_scale;
        d = c;
        c = evaluate(hi - golden * (hi - lo));
      } else {
        lo = c.log_scale;
        c = d;
        d = evaluate(lo + golden * (hi - lo));
      }
    }
  }
  std::sort(points.begin(), points.end(),
            [](const ProfilePoint& a, const ProfilePoint& b) { return a.log_scale < b.log_scale; });
  int at = 0;
  for (int k = 1; k < static_cast<int>(points.size()); ++k)
    if (points[k].cost < points[at].cost) at = k;
  const ProfilePoint& minimum = points[at];

  // The one-sd interval: where L stays within 1/2 of its minimum. The matches constrain the focal
  // length when their part of L rises by kDataBound above its least value within the range.
  double lo = 0.0, hi = 0.0;
  const double level = minimum.cost + 0.5;
  const bool bounded = crossing(points, at, -1, level, &lo) && crossing(points, at, +1, level, &hi);
  double least_data = minimum.data, most_data = minimum.data;
  for (const ProfilePoint& p : points) {
    if (!std::isfinite(p.data)) continue;  // no pose there: no evidence either way
    least_data = std::min(least_data, p.data);
    most_data = std::max(most_data, p.data);
  }
  estimate.observable = bounded && most_data - least_data > kDataBound;
  estimate.focal_px = K(0, 0) * std::exp(minimum.log_scale);
  estimate.sd_log = bounded ? 0.5 * (hi - lo) : std::numeric_limits<double>::infinity();
  estimate.evidence = given.cost - minimum.cost;
  // How much of the gap between K's model and the F without K the focal length closes.
  const std::array<double, 4> quadrants = profile.quadrant_evidence(given, minimum);
  estimate.least_quadrant_evidence = *std::min_element(quadrants.begin(), quadrants.end());
  const double gap = given.data - profile.uncalibrated_data();
  estimate.explained_share =
      gap > 0.0 ? estimate.evidence / gap : std::numeric_limits<double>::quiet_NaN();
  *pose = minimum.pose;
  return estimate;
}

}  // namespace internal
}  // namespace mvfilter
