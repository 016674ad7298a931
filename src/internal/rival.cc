#include "internal/rival.h"

#include <algorithm>

#include "internal/gates.h"
#include "internal/stages.h"

namespace mvfilter {
namespace internal {

std::optional<RivalGeometry> find_rival(const Points2& x_a, const Points2& x_b,
                                        const Eigen::Matrix3d& K, const Selection& s,
                                        const Options& options,
                                        const std::vector<double>& distances) {
  if (!(options.rival_share > 0.0)) return std::nullopt;
  std::vector<int> rejected;
  for (std::size_t i = 0; i < s.verdicts.size(); ++i)
    if (s.verdicts[i] == Verdict::kEpipolarOutlier) rejected.push_back(static_cast<int>(i));
  const double needed =
      std::max<double>(kMinRivalMatches, options.rival_share * s.counts.final_epipolar);
  if (static_cast<double>(rejected.size()) < needed) return std::nullopt;

  Points2 a, b;
  std::vector<double> d;
  a.reserve(rejected.size());
  b.reserve(rejected.size());
  for (int i : rejected) {
    a.push_back(x_a[static_cast<std::size_t>(i)]);
    b.push_back(x_b[static_cast<std::size_t>(i)]);
    if (!distances.empty()) d.push_back(distances[static_cast<std::size_t>(i)]);
  }
  Options gate = options;
  gate.epipolar.epsilon_px = s.epsilon_px;
  EpipolarOptions search = gate.epipolar;
  search.ransac.max_iterations = kRivalSamples;
  search.ransac.min_iterations = std::min(search.ransac.min_iterations, kRivalSamples);
  search.ransac.give_up_iterations = 0;
  search.ransac.final_refit = true;
  const EpipolarResult r = estimate_epipolar_core(a, b, &K, search, d);
  if (r.status != Status::kOk || r.num_inliers < needed ||
      !(r.num_inliers > chance_support(b, gate)))
    return std::nullopt;
  const EssentialResult pose = recover_pose_core(r.F, K, a, b, r.inlier_mask, options.essential);
  if (pose.status != Status::kOk) return std::nullopt;

  RivalGeometry rival;
  rival.support = r.num_inliers;
  rival.F = r.F;
  rival.R = pose.b_from_a.R;
  rival.t = pose.b_from_a.t;
  rival.inlier_mask.assign(x_a.size(), 0);
  for (std::size_t k = 0; k < rejected.size(); ++k)
    if (r.inlier_mask[k]) rival.inlier_mask[static_cast<std::size_t>(rejected[k])] = 1;
  return rival;
}

}  // namespace internal
}  // namespace mvfilter
