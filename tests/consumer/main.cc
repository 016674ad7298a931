// Runs select() on a tiny noise-free sideways-motion pair and checks that it finds the geometry.
#include <mvfilter/mvfilter.h>

#include <Eigen/Geometry>
#include <cstdio>

int main() {
  Eigen::Matrix3d K;
  K << 500, 0, 320, 0, 500, 240, 0, 0, 1;
  mvfilter::Points2 a, b;
  for (int i = 0; i < 60; ++i) {
    const double depth = 4.0 + (i % 7) * 0.5;
    const Eigen::Vector3d X(((i * 37) % 600 - 300) / 500.0 * depth,
                            ((i * 53) % 440 - 220) / 500.0 * depth, depth);
    const Eigen::Vector3d Xb = X + Eigen::Vector3d(0.2, 0.05, 0.0);
    a.push_back((K * X).hnormalized());
    b.push_back((K * Xb).hnormalized());
  }
  const mvfilter::Selection s = mvfilter::select(a, b, K);
  std::printf("status=%s kept=%d of %zu\n", mvfilter::to_string(s.status), s.counts.kept, a.size());
  return s.status == mvfilter::Status::kOk && s.counts.kept > 30 ? 0 : 1;
}
