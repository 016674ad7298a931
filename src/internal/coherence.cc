#include "internal/coherence.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

#include "internal/block_grid.h"
#include "internal/scratch.h"

namespace mvfilter {
namespace internal {
Relabelled label_coherent_motion(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& F,
                                 const std::vector<double>& sampson_px, double sigma_px,
                                 const std::vector<double>& scales, std::vector<Verdict>* verdicts,
                                 std::vector<double>* offsets) {
  const std::size_t n = x_a.size();
  offsets->assign(n, std::numeric_limits<double>::quiet_NaN());
  if (n <= static_cast<std::size_t>(kCoherenceMinNeighbours) || !(sigma_px > 0.0) ||
      !std::isfinite(sigma_px))
    return {};
  ScratchVector<double> offset(n), sigma(n);
  for (std::size_t i = 0; i < n; ++i) {
    // The side of the epipolar line: the sign of x_b^T F x_a.
    const Eigen::Vector3d line = F * x_a[i].homogeneous();
    const double side = line.x() * x_b[i].x() + line.y() * x_b[i].y() + line.z();
    offset[i] = side < 0.0 ? -sampson_px[i] : sampson_px[i];
    sigma[i] = sigma_px * (scales.empty() ? 1.0 : scales[i]);
  }
  // Cells sized so that a 3 x 3 block holds kCoherenceNeighbours matches at the pair's mean
  // density.
  const double cell = block_cell_for(x_a, kCoherenceNeighbours);
  if (cell == 0.0) return {};  // coordinates too far apart to grid
  const BlockGrid grid(x_a, cell);
  // Relabelled only after every test, so that each match is judged on the first verdicts.
  ScratchVector<std::size_t> coherent;
  for (std::size_t i = 0; i < n; ++i) {
    const Verdict v = (*verdicts)[i];
    if (v != Verdict::kEpipolarOutlier && v != Verdict::kMotionVectorOutlier) continue;
    const double side = offset[i] > 0.0 ? 1.0 : -1.0;
    const double window = std::max(2.0 * sigma[i], kCoherenceAgreement * std::abs(offset[i]));
    int neighbours = 0, agreeing = 0;
    double sum = 0.0;
    grid.for_each_neighbour(static_cast<int>(i), [&](int j) {
      const std::size_t k = static_cast<std::size_t>(j);
      ++neighbours;
      const bool agrees = side * offset[k] > sigma[k] && std::abs(offset[k] - offset[i]) < window;
      agreeing += agrees;
      sum += agrees ? offset[k] : 0.0;
    });
    if (neighbours < kCoherenceMinNeighbours || 2 * agreeing < neighbours ||
        agreeing < kCoherenceMinNeighbours)
      continue;
    coherent.push_back(i);
    (*offsets)[i] = sum / agreeing;
  }
  Relabelled relabelled;
  for (std::size_t i : coherent) {
    ++((*verdicts)[i] == Verdict::kEpipolarOutlier ? relabelled.epipolar
                                                   : relabelled.motion_vector);
    (*verdicts)[i] = Verdict::kCoherentMotion;
  }
  return relabelled;
}

}  // namespace internal
}  // namespace mvfilter
