// The C++ select() on an input that a Python test wrote, for the bit-for-bit comparison with the
// binding. Input (raw float64, native order): N, mode (0 default, 1 paper), has_distances,
// has_noise_scales, K (9, row-major), x_a (N x 2), x_b (N x 2), then the distances and noise
// scales when present. Output (raw float64): status, sigma_px, lambda, F (9), E (9), R (9),
// t (3), epipole (3), then per match: inlier_mask, verdict, sampson_px, abs_cos_alpha.
#include <cstdio>
#include <vector>

#include "mvfilter/select.h"

namespace {

bool read(std::FILE* f, double* out, std::size_t n) { return std::fread(out, 8, n, f) == n; }

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: select_reference IN OUT\n");
    return 2;
  }
  std::FILE* in = std::fopen(argv[1], "rb");
  if (!in) return 2;
  double head[4], k[9];
  if (!read(in, head, 4) || !read(in, k, 9)) return 2;
  const std::size_t n = static_cast<std::size_t>(head[0]);
  std::vector<double> a(2 * n), b(2 * n);
  if (!read(in, a.data(), 2 * n) || !read(in, b.data(), 2 * n)) return 2;
  mvfilter::MatchPriors priors;
  if (head[2] != 0) {
    priors.distances.resize(n);
    if (!read(in, priors.distances.data(), n)) return 2;
  }
  if (head[3] != 0) {
    priors.noise_scales.resize(n);
    if (!read(in, priors.noise_scales.data(), n)) return 2;
  }
  std::fclose(in);
  mvfilter::Points2 x_a(n), x_b(n);
  for (std::size_t i = 0; i < n; ++i) {
    x_a[i] = mvfilter::Point2(a[2 * i], a[2 * i + 1]);
    x_b[i] = mvfilter::Point2(b[2 * i], b[2 * i + 1]);
  }
  Eigen::Matrix3d K;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) K(r, c) = k[3 * r + c];
  const mvfilter::Options options = head[1] != 0 ? mvfilter::Options::paper() : mvfilter::Options{};
  const mvfilter::Selection s = mvfilter::select(x_a, x_b, K, options, priors);

  std::vector<double> out = {static_cast<double>(s.status), s.sigma_px, s.lambda};
  for (const Eigen::Matrix3d* m : {&s.F, &s.E, &s.R})
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) out.push_back((*m)(r, c));
  for (int r = 0; r < 3; ++r) out.push_back(s.t(r));
  for (int r = 0; r < 3; ++r) out.push_back(s.epipole(r));
  for (std::size_t i = 0; i < n; ++i) out.push_back(s.inlier_mask[i]);
  for (std::size_t i = 0; i < n; ++i) out.push_back(static_cast<double>(s.verdicts[i]));
  for (std::size_t i = 0; i < n; ++i) out.push_back(s.sampson_px[i]);
  for (std::size_t i = 0; i < n; ++i) out.push_back(s.abs_cos_alpha[i]);
  std::FILE* f = std::fopen(argv[2], "wb");
  if (!f || std::fwrite(out.data(), 8, out.size(), f) != out.size()) return 2;
  return std::fclose(f) == 0 ? 0 : 2;
}
