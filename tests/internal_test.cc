// The library's private numerical kernels against reference implementations.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <random>
#include <vector>

#include "internal/calibration.h"
#include "internal/coherence.h"
#include "internal/depth_consistency.h"
#include "internal/estimators.h"
#include "internal/geometry.h"
#include "internal/motion_consistency.h"
#include "internal/ransac_impl.h"
#include "internal/real_eigenvalues.h"
#include "internal/reference_age.h"
#include "internal/sampson.h"
#include "internal/sampson_fit.h"
#include "internal/stages.h"
#include "internal/statistics.h"
#include "internal/sturm.h"
#include "mvfilter/epipolar.h"
#include "mvfilter/essential.h"
#include "mvfilter/rotation_compensation.h"
#include "mvfilter/select.h"
#include "mvfilter/solvers.h"
#include "synthetic.h"

namespace mvfilter {
namespace {

using namespace internal;  // the RANSAC loop, estimators and kernels under test

// Eigen's EigenSolver calls an eigenvalue real below this relative imaginary part.
constexpr double kRealTolerance = 1e-8;
// Our eigenvalues agree with Eigen's to this relative error; measured worst 1.6e-12 over 20000
// random matrices (the test's own 2000: 3.3e-13).
constexpr double kEigenvalueRelError = 1e-10;

TEST(RealEigenvalues, AgreeWithEigenOnRandomMatrices) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int compared = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    Eigen::Matrix<double, 10, 10> A;
    for (int i = 0; i < 100; ++i) A.data()[i] = u(rng) * (trial % 3 == 0 ? 1e3 : 1.0);
    const Eigen::EigenSolver<Eigen::Matrix<double, 10, 10>> reference(A, false);
    std::vector<double> expected;
    for (int i = 0; i < 10; ++i) {
      const std::complex<double> l = reference.eigenvalues()(i);
      if (std::abs(l.imag()) <= kRealTolerance * (1.0 + std::abs(l.real())))
        expected.push_back(l.real());
    }
    double roots[10];
    const int n = internal::real_eigenvalues(A, roots);
    ASSERT_EQ(n, static_cast<int>(expected.size())) << "trial " << trial;
    std::vector<double> got(roots, roots + n);
    std::sort(got.begin(), got.end());
    std::sort(expected.begin(), expected.end());
    for (int k = 0; k < n; ++k) {
      EXPECT_NEAR(got[k], expected[k], kEigenvalueRelError * (1.0 + std::abs(expected[k])))
          << "trial " << trial;
      ++compared;
    }
  }
  EXPECT_GT(compared, 2000);  // random 10x10s have several real eigenvalues each
}

// Sturm roots of a polynomial built from known roots. Ten roots in [-1, 1] make an ill-conditioned
// polynomial: rounding its coefficients alone moves the roots by up to about 5e-8 of their scale
// (measured worst on the cases below: 4.8e-8), so the test asks for a small backward error,
// |p(r)| against sum |c_i r^i| (measured worst 5.2e-16), and for the known roots within a looser
// bound.
constexpr double kSturmBackwardError = 1e-14;
constexpr double kSturmForwardError = 1e-6;  // of the roots' scale

// c = prod (x - r_k) times prod (x^2 - 2 a x + a^2 + b^2) for the complex pairs a +- i b.
std::vector<double> polynomial_from_roots(const std::vector<double>& real,
                                          const std::vector<std::pair<double, double>>& pairs) {
  std::vector<double> c = {1.0};
  const auto times = [&c](const std::vector<double>& f) {  // c *= f (ascending coefficients)
    std::vector<double> out(c.size() + f.size() - 1, 0.0);
    for (std::size_t i = 0; i < c.size(); ++i)
      for (std::size_t j = 0; j < f.size(); ++j) out[i + j] += c[i] * f[j];
    c = out;
  };
  for (double r : real) times({-r, 1.0});
  for (const auto& [a, b] : pairs) times({a * a + b * b, -2.0 * a, 1.0});
  return c;
}

TEST(SturmRoots, FindEveryRealRootAndNoComplexOne) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 3000; ++trial) {
    const double scale = trial % 3 == 0 ? 1e3 : (trial % 3 == 1 ? 1e-2 : 1.0);
    const int num_pairs = trial % 6;  // 0 .. 5 complex pairs, the rest real
    std::vector<double> real;
    std::vector<std::pair<double, double>> pairs;
    for (int k = 0; k < num_pairs; ++k)
      pairs.emplace_back(scale * u(rng), scale * (0.05 + u(rng) * u(rng)));
    while (static_cast<int>(real.size() + 2 * pairs.size()) < 10) {
      const double r = scale * u(rng);
      bool apart = true;  // distinct roots, at least 1e-2 of the scale apart
      for (double q : real) apart = apart && std::abs(q - r) > 1e-2 * scale;
      if (apart) real.push_back(r);
    }
    std::sort(real.begin(), real.end());
    const std::vector<double> c = polynomial_from_roots(real, pairs);
    double roots[10];
    const int n = internal::real_roots(c.data(), 10, roots);
    ASSERT_EQ(n, static_cast<int>(real.size())) << "trial " << trial;
    for (int k = 0; k < n; ++k) {
      double value = 0.0, magnitude = 0.0;
      for (int i = 10; i >= 0; --i) {
        value = value * roots[k] + c[static_cast<std::size_t>(i)];
        magnitude = magnitude * std::abs(roots[k]) + std::abs(c[static_cast<std::size_t>(i)]);
      }
      EXPECT_LE(std::abs(value), kSturmBackwardError * magnitude) << "trial " << trial;
      EXPECT_NEAR(roots[k], real[static_cast<std::size_t>(k)], kSturmForwardError * scale)
          << "trial " << trial;
    }
  }
}

// A root of odd multiplicity m, where p changes sign, comes out once, moved by about eps^(1/m) as
// the coefficients round. (One of even multiplicity, where p only touches zero, can be missed:
// rounding breaks the chain at p's gcd with p'. The five-point solver meets one only on a
// degenerate sample.)
TEST(SturmRoots, OddMultipleRootsComeOutOnceAndBadInputGivesNone) {
  // (x - 1)^3 (x + 2) (x - 0.5) (x^2 + 1): distinct real roots -2, 0.5, 1.
  const std::vector<double> c = polynomial_from_roots({1, 1, 1, -2, 0.5}, {{0.0, 1.0}});
  double roots[10];
  const int n = internal::real_roots(c.data(), 7, roots);
  ASSERT_EQ(n, 3);
  EXPECT_NEAR(roots[0], -2.0, 1e-9);
  EXPECT_NEAR(roots[1], 0.5, 1e-9);
  EXPECT_NEAR(roots[2], 1.0, 1e-4);
  const double line[2] = {-3.0, 2.0};  // 2x - 3
  ASSERT_EQ(internal::real_roots(line, 1, roots), 1);
  EXPECT_DOUBLE_EQ(roots[0], 1.5);
  const double monomial[4] = {0.0, 0.0, 0.0, 5.0};  // 5 x^3
  ASSERT_EQ(internal::real_roots(monomial, 3, roots), 1);
  EXPECT_EQ(roots[0], 0.0);
  const double no_lead[3] = {1.0, 2.0, 0.0};
  EXPECT_EQ(internal::real_roots(no_lead, 2, roots), 0);
  const double not_finite[3] = {1.0, std::nan(""), 1.0};
  EXPECT_EQ(internal::real_roots(not_finite, 2, roots), 0);
  EXPECT_EQ(internal::real_roots(line, 11, roots), 0);  // beyond kMaxSturmDegree
}

// Coordinates whose spread overflows a double give no grid and no label, and no undefined
// conversion (the sanitizer build checks that).
TEST(CoherentMotion, CoordinatesTooFarApartGiveNoLabel) {
  Points2 a, b;
  for (int i = 0; i < 20; ++i) {
    const double x = (i % 2 ? 1.0 : -1.0) * 1e308;
    a.emplace_back(x, i);
    b.emplace_back(x, i + 5.0);
  }
  const Eigen::Matrix3d F = (Eigen::Matrix3d() << 0, 0, 0, 0, 0, -1, 0, 1, 0).finished();
  std::vector<double> sampson(a.size(), 5.0);
  std::vector<Verdict> verdicts(a.size(), Verdict::kEpipolarOutlier);
  std::vector<double> offsets;
  const internal::Relabelled moved =
      internal::label_coherent_motion(a, b, F, sampson, 0.5, {}, &verdicts, &offsets);
  EXPECT_EQ(moved.epipolar + moved.motion_vector, 0);
  EXPECT_EQ(offsets.size(), a.size());
  for (Verdict v : verdicts) EXPECT_EQ(v, Verdict::kEpipolarOutlier);
}

TEST(RealEigenvalues, HessenbergFormIsSimilar) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::Matrix<double, 10, 10> A;
  for (int i = 0; i < 100; ++i) A.data()[i] = u(rng);
  Eigen::Matrix<double, 10, 10> H = A;
  internal::to_hessenberg(&H);
  for (int r = 2; r < 10; ++r)
    for (int c = 0; c < r - 1; ++c) EXPECT_EQ(H(r, c), 0.0);
  EXPECT_NEAR(H.trace(), A.trace(), 1e-12);
  EXPECT_NEAR(H.determinant(), A.determinant(), 1e-9 * std::abs(A.determinant()));
}

// On noise-free matches the Sampson fit moves a perturbed pose back to the truth.
constexpr double kFitRotationDeg = 1e-6;

// The branch-free quickselect returns exactly std::nth_element's value, on random arrays with and
// without ties (values drawn from 3 levels up to continuous), every size to 200 and every k.
TEST(KthSmallest, AgreesWithNthElement) {
  std::mt19937 rng(3);
  for (int levels : {3, 50, 0}) {
    std::uniform_int_distribution<int> level(0, std::max(levels - 1, 0));
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (std::size_t n = 1; n <= 200; ++n) {
      std::vector<double> v(n);
      for (double& x : v) x = levels > 0 ? level(rng) : u(rng);
      for (std::size_t k = 0; k < n; ++k) {
        std::vector<double> a = v, b = v;
        std::nth_element(b.begin(), b.begin() + static_cast<std::ptrdiff_t>(k), b.end());
        ASSERT_EQ(internal::kth_smallest(a.data(), n, k), b[k]) << "n " << n << " k " << k;
        std::sort(a.begin(), a.end());  // a is a permutation of v
        std::sort(b.begin(), b.end());
        ASSERT_EQ(a, b);
      }
    }
  }
  std::vector<double> big(5001);
  for (std::size_t i = 0; i < big.size(); ++i) big[i] = static_cast<double>((i * 7919) % 5001);
  EXPECT_EQ(internal::median_in_place(&big, -1.0), 2500.0);
  std::vector<double> none;
  EXPECT_EQ(internal::median_in_place(&none, -1.0), -1.0);
}

TEST(SampsonFit, ConvergesToTheTruePoseWithoutNoise) {
  synthetic::SceneOptions o;
  o.num_points = 200;
  const synthetic::Scene s = synthetic::make_scene(o);
  std::vector<int> index(200);
  for (int i = 0; i < 200; ++i) index[i] = i;
  Pose start = s.b_from_a;
  start.R = start.R * synthetic::rotation_from_axis_angle(Eigen::Vector3d(0.01, -0.01, 0.005));
  start.t = (start.t + Eigen::Vector3d(0.05, 0.02, -0.03)).normalized();
  internal::SampsonFitOptions fit;
  fit.max_iterations = 20;
  fit.function_tolerance = 1e-14;
  const internal::SampsonFitResult r =
      internal::fit_sampson(s.x_a, s.x_b, index.data(), 200, s.K.inverse(), start, fit);
  EXPECT_TRUE(r.improved);
  EXPECT_LT(r.final_cost, 1e-12 * r.initial_cost);
  EXPECT_LT(synthetic::rotation_error_deg(r.pose.R, s.b_from_a.R), kFitRotationDeg);
  EXPECT_LT(synthetic::direction_error_deg(r.pose.t, s.b_from_a.t), kFitRotationDeg);
}

// The two-lane Sampson kernel (two matches per SIMD instruction) must give each match exactly the
// one-match value, in either lane, also where the gradient vanishes (0 when the numerator does
// too, +inf otherwise): exact equality, no tolerance.
TEST(SampsonLanes, PairsAgreeBitForBitWithOneMatchAtATime) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> px(0.0, 640.0);
  Eigen::Matrix3d F;
  for (int i = 0; i < 9; ++i) F.data()[i] = std::uniform_real_distribution<double>(-1, 1)(rng);
  F /= F.norm();
  Eigen::Matrix3d only_f22 = Eigen::Matrix3d::Zero();  // no gradient, numerator 1
  only_f22(2, 2) = 1.0;
  const Eigen::Matrix3d zero = Eigen::Matrix3d::Zero();  // no gradient, numerator 0
  for (const Eigen::Matrix3d& model : {F, only_f22, zero}) {
    for (int trial = 0; trial < 200; ++trial) {
      const Point2 a0(px(rng), px(rng)), b0(px(rng), px(rng));
      const Point2 a1(px(rng), px(rng)), b1(px(rng), px(rng));
      double r2[2];
      internal::sampson_squared(model, internal::MatchLanes(a0, b0, a1, b1), r2);
      EXPECT_EQ(r2[0], internal::sampson_squared(model, a0, b0));
      EXPECT_EQ(r2[1], internal::sampson_squared(model, a1, b1));
    }
  }
  double r2[2];
  internal::sampson_squared(only_f22, internal::MatchLanes({1, 2}, {3, 4}, {5, 6}, {7, 8}), r2);
  EXPECT_EQ(r2[0], std::numeric_limits<double>::infinity());
  internal::sampson_squared(zero, internal::MatchLanes({1, 2}, {3, 4}, {5, 6}, {7, 8}), r2);
  EXPECT_EQ(r2[1], 0.0);
  for (const std::size_t n : {std::size_t{1}, std::size_t{6}, std::size_t{7}}) {  // odd and even
    Points2 x_a, x_b;
    for (std::size_t i = 0; i < n; ++i) {
      x_a.emplace_back(px(rng), px(rng));
      x_b.emplace_back(px(rng), px(rng));
    }
    std::vector<double> d(n + 1, -1.0);  // one past the end: must stay untouched
    internal::sampson_distances(F, x_a, x_b, d.data());
    for (std::size_t i = 0; i < n; ++i) EXPECT_EQ(d[i], sampson_distance(F, x_a[i], x_b[i]));
    EXPECT_EQ(d[n], -1.0);
  }
}

// The Sampson fit takes its matches two at a time; its costs must still be the plain sequential
// sums, for odd and even counts, plain and Huber: sampson_cost (the cost pass) and the start's
// cost out of the first Jacobian pass both equal a one-match-at-a-time sum here, exactly.
TEST(SampsonFit, CostsAreSequentialSumsForOddAndEvenCounts) {
  synthetic::SceneOptions o;
  o.num_points = 41;
  const synthetic::Scene s = synthetic::make_scene(o);
  const Eigen::Matrix3d K_inv = s.K.inverse();
  Pose start = s.b_from_a;  // off the truth, so that residuals straddle the Huber scale
  start.R = start.R * synthetic::rotation_from_axis_angle(Eigen::Vector3d(0.004, -0.003, 0.002));
  start.t.normalize();  // as the fit takes it
  const Eigen::Matrix3d F = internal::pixel_fundamental(start, K_inv);
  std::vector<int> index(41);
  for (int i = 0; i < 41; ++i) index[i] = (i * 17) % 41;  // not in data order
  for (const double delta : {0.0, 0.5}) {
    for (const int count : {40, 41}) {
      double expected = 0.0;
      for (int k = 0; k < count; ++k) {
        const double r2 = internal::sampson_squared(F, s.x_a[index[k]], s.x_b[index[k]]);
        expected += delta <= 0.0 || r2 <= delta * delta
                        ? 0.5 * r2
                        : delta * std::sqrt(r2) - 0.5 * delta * delta;
      }
      EXPECT_EQ(internal::sampson_cost(s.x_a, s.x_b, index.data(), count, K_inv, start, delta),
                expected);
      internal::SampsonFitOptions fit;
      fit.huber_delta_px = delta;
      fit.max_iterations = 1;
      EXPECT_EQ(
          internal::fit_sampson(s.x_a, s.x_b, index.data(), count, K_inv, start, fit).initial_cost,
          expected);
    }
  }
}

// RANSAC scores in pairs through the estimator's squared_errors; the costs and inlier lists must
// be exactly those of one squared_error call per datum, for odd and even sizes, in index order and
// over a given list.
TEST(RansacScoring, PairedScoringEqualsOneDatumAtATime) {
  synthetic::SceneOptions o;
  o.num_points = 301;
  o.outlier_ratio = 0.3;
  const synthetic::Scene s = synthetic::make_scene(o);
  const EssentialEstimator est(s.x_a, s.x_b, s.K);
  const Eigen::Matrix3d F = fundamental_from_essential(essential_from_pose(s.b_from_a), s.K);
  const double tau_sq = 1.0;
  for (const int size : {300, 301}) {
    std::vector<int> among;
    for (int k = 0; k < size; ++k) among.push_back((k * 7) % 301);
    double expected_cost = 0.0;
    std::vector<int> expected_inliers;
    for (const int i : among) {
      const double r2 = est.squared_error(F, i);
      expected_cost += std::min(r2, tau_sq);
      if (r2 < tau_sq) expected_inliers.push_back(i);
    }
    std::vector<int> inliers;
    EXPECT_EQ(internal::score_and_collect(est, F, tau_sq, RansacScoring::kMsac, &inliers, &among),
              expected_cost);
    EXPECT_EQ(inliers, expected_inliers);
  }
  double expected_cost = 0.0;
  int expected_count = 0;
  for (int i = 0; i < 301; ++i) {
    const double r2 = est.squared_error(F, i);
    expected_cost += std::min(r2, tau_sq);
    expected_count += r2 < tau_sq;
  }
  int count = 0;
  EXPECT_EQ(internal::score_model(est, F, tau_sq, RansacScoring::kMsac,
                                  std::numeric_limits<double>::infinity(), &count),
            expected_cost);
  EXPECT_EQ(count, expected_count);
  EXPECT_GT(expected_count, 150);  // the true model: most of the 70 % inliers
}

// The oriented epipolar constraint: the true E (rays) and F (pixels) of a rigid scene keep every
// point in front, so the signs agree; a point moved along its epipolar line to the far side of
// the epipole still fits E exactly but would be behind a camera, and the test says so.
TEST(OrientedEpipolar, AcceptsTheTrueGeometryAndRejectsAPointBehindACamera) {
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    synthetic::SceneOptions o;
    o.num_points = 5;
    o.seed = seed;
    const synthetic::Scene s = synthetic::make_scene(o);
    const Eigen::Matrix3d K_inv = s.K.inverse();
    const Eigen::Matrix3d E = essential_from_pose(s.b_from_a);
    Eigen::Vector3d a[5], b[5], pa[5], pb[5];
    for (int k = 0; k < 5; ++k) {
      pa[k] = s.x_a[k].homogeneous();
      pb[k] = s.x_b[k].homogeneous();
      a[k] = K_inv * pa[k];
      b[k] = K_inv * pb[k];
    }
    EXPECT_TRUE(internal::oriented_epipolar_consistent(E, a, b, 5)) << "seed " << seed;
    EXPECT_TRUE(internal::oriented_epipolar_consistent(-E, a, b, 5)) << "seed " << seed;
    EXPECT_TRUE(internal::oriented_epipolar_consistent(s.F, pa, pb, 5)) << "seed " << seed;
    // Point 2's ray in B reflected through the epipole t: b' = 2 t / t_z - b stays on the line.
    const Eigen::Vector3d e = s.b_from_a.t / s.b_from_a.t.z();
    b[2] = 2.0 * e - b[2];
    pb[2] = s.K * b[2];
    EXPECT_NEAR(b[2].dot(E * a[2]), 0.0, 1e-12) << "seed " << seed;
    EXPECT_FALSE(internal::oriented_epipolar_consistent(E, a, b, 5)) << "seed " << seed;
    EXPECT_FALSE(internal::oriented_epipolar_consistent(s.F, pa, pb, 5)) << "seed " << seed;
  }
}

// The survivors alone (select()'s first pass) are the full test's keep mask, on a scene with
// mismatches, non-rigid matches and noise under the true pose, for the calibrated policy (which
// skips the angles) and for one that needs them.
TEST(MotionVectorCore, SurvivorsAreTheFullTestsKeepMask) {
  synthetic::SceneOptions so;
  so.num_points = 800;
  so.noise_px = 0.5;
  so.outlier_ratio = 0.2;
  so.nonrigid_ratio = 0.2;
  so.seed = 21;
  const synthetic::Scene scene = synthetic::make_scene(so);
  const CompensationResult compensated = compensate_rotation(scene.x_a, scene.K, scene.b_from_a.R);
  const Eigen::Vector3d e = scene.K * scene.b_from_a.t;
  Mask candidates(scene.x_a.size(), 1);
  for (std::size_t i = 0; i < candidates.size(); i += 7) candidates[i] = 0;  // an epipolar gate
  for (const LambdaPolicy policy : {LambdaPolicy::kNoiseCalibrated, LambdaPolicy::kPairMean}) {
    MotionVectorOptions o;
    o.lambda_policy = policy;
    MotionVectorResult full, lean;
    internal::motion_vector_core(compensated, scene.x_b, e, candidates, o, 0.5, {}, false, &full);
    internal::motion_vector_core(compensated, scene.x_b, e, candidates, o, 0.5, {}, true, &lean);
    EXPECT_EQ(lean.keep, full.keep);
    EXPECT_EQ(lean.verdicts, full.verdicts);
    EXPECT_EQ(lean.num_kept, full.num_kept);
    EXPECT_GT(full.num_rejected, 100);  // the outliers are there to be found
    EXPECT_GT(full.num_kept, 300);      // and so are the rigid matches
  }
}

// The compensated point's covariance from the rotation's (RotationUncertainty): against the
// Jacobian of x_a'(w) = pi(K R exp([w]x) K^-1 x_a) by central differences, mapped through a
// covariance C of w in camera A's frame, at points across the image of a K with skew.
constexpr double kDifferenceStep = 1e-6;             // radians
constexpr double kMoveCovarianceRelativeTol = 1e-6;  // of V's largest entry
TEST(MotionVectorCore, TheRotationsUncertaintyMovesTheCompensatedPointAsItsJacobianSays) {
  Eigen::Matrix3d K;
  K << 700.0, 1.5, 330.0, 0.0, 690.0, 250.0, 0.0, 0.0, 1.0;
  const Eigen::Matrix3d R = synthetic::rotation_from_axis_angle(Eigen::Vector3d(0.05, -0.2, 0.1));
  Eigen::Matrix3d L;
  L << 2e-3, 0.0, 0.0, 5e-4, 1e-3, 0.0, -3e-4, 2e-4, 3e-3;
  const Eigen::Matrix3d C = L * L.transpose();
  RotationUncertainty rotation;
  rotation.K = K;
  rotation.covariance_b = R * C * R.transpose();
  const auto compensated = [&](const Point2& x_a, const Eigen::Vector3d& w) {
    const Eigen::Vector3d X =
        K * R * synthetic::rotation_from_axis_angle(w) * K.inverse() * x_a.homogeneous();
    return Point2(X.x() / X.z(), X.y() / X.z());
  };
  for (const Point2& x_a : {Point2(10, 20), Point2(320, 240), Point2(630, 470), Point2(50, 400)}) {
    Eigen::Matrix<double, 2, 3> D;
    for (int k = 0; k < 3; ++k) {
      Eigen::Vector3d h = Eigen::Vector3d::Zero();
      h(k) = kDifferenceStep;
      D.col(k) = (compensated(x_a, h) - compensated(x_a, -h)) / (2.0 * kDifferenceStep);
    }
    const Eigen::Matrix2d expected = D * C * D.transpose();
    const Eigen::Matrix2d V =
        rotation_move_covariance(rotation, compensated(x_a, Eigen::Vector3d::Zero()));
    EXPECT_LE((V - expected).cwiseAbs().maxCoeff(),
              kMoveCovarianceRelativeTol * expected.cwiseAbs().maxCoeff())
        << "at " << x_a.transpose() << "\n"
        << V << "\n"
        << expected;
  }
}

// Matches of points in front of both cameras of `pose`, drawn from [-2, 2]^2 x [z_min, z_max] in
// camera A's frame (the draws behind camera B are discarded); false when too few fall in front.
bool add_matches(const Pose& pose, const Eigen::Matrix3d& K, int count, double z_min, double z_max,
                 std::mt19937_64* rng, Points2* x_a, Points2* x_b) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int tries = 0; count > 0 && tries < 1000000; ++tries) {
    const Eigen::Vector3d X(4.0 * u(*rng) - 2.0, 4.0 * u(*rng) - 2.0,
                            z_min + (z_max - z_min) * u(*rng));
    const Eigen::Vector3d Y = pose.R * X + pose.t;
    if (!(Y.z() > 0.05)) continue;
    x_a->push_back((K * X).hnormalized());
    x_b->push_back((K * Y).hnormalized());
    --count;
  }
  return count == 0;
}

// The cheirality vote counted independently: every inlier triangulated under each of the four
// candidates, in front of both cameras within max_depth.
std::array<int, 4> full_vote(const Eigen::Matrix3d& E, const Eigen::Matrix3d& K, const Points2& x_a,
                             const Points2& x_b, const Mask& inliers, double max_depth) {
  const std::array<Pose, 4> candidates = decompose_essential(E);
  std::array<int, 4> votes{{0, 0, 0, 0}};
  for (std::size_t i = 0; i < x_a.size(); ++i) {
    if (!inliers[i]) continue;
    const Eigen::Vector3d n_a = K.inverse() * x_a[i].homogeneous();
    const Eigen::Vector3d n_b = K.inverse() * x_b[i].homogeneous();
    for (int c = 0; c < 4; ++c) {
      Eigen::Vector3d X;
      double za, zb;
      if (triangulate_midpoint(candidates[c], n_a, n_b, &X, &za, &zb) &&
          X.squaredNorm() < max_depth * max_depth && za > 0.0 && zb > 0.0)
        ++votes[c];
    }
  }
  return votes;
}

// The vote decided early (the leading rotation counted alone once the other cannot catch up)
// picks the winner of the full vote with its full count, on a clean scene and on one whose
// first inliers favour the twisted pair (so that both rotations must be counted in full).
TEST(RecoverPoseCore, EarlyDecisionAgreesWithTheFullVote) {
  Eigen::Matrix3d K;
  K << 500, 0, 320, 0, 500, 240, 0, 0, 1;
  const Pose truth{Eigen::AngleAxisd(0.1, Eigen::Vector3d(0.2, 1.0, 0.1).normalized()).matrix(),
                   Eigen::Vector3d(0.8, 0.1, 0.2).normalized()};
  // The twisted pair of the truth (rotated by pi about the baseline): the same E up to sign.
  const Pose twisted{Eigen::AngleAxisd(M_PI, truth.t).matrix() * truth.R, truth.t};
  const Eigen::Matrix3d F = fundamental_from_essential(essential_from_pose(truth), K);
  std::mt19937_64 rng(5);
  for (const int twisted_first : {0, 200}) {
    Points2 x_a, x_b;
    // The twisted pair's points lie close to camera A (it turns camera B around).
    ASSERT_TRUE(add_matches(twisted, K, twisted_first, 0.05, 1.0, &rng, &x_a, &x_b));
    ASSERT_TRUE(add_matches(truth, K, 800, 4.0, 8.0, &rng, &x_a, &x_b));
    Mask inliers(x_a.size(), 1);
    for (std::size_t i = 3; i < inliers.size(); i += 11) inliers[i] = 0;
    const EssentialOptions options;
    const EssentialResult r = internal::recover_pose_core(F, K, x_a, x_b, inliers, options);
    ASSERT_EQ(r.status, Status::kOk);
    EXPECT_LT((r.b_from_a.R - truth.R).norm(), 1e-9);
    const std::array<int, 4> votes = full_vote(r.E, K, x_a, x_b, inliers, options.max_depth);
    const int best = static_cast<int>(std::max_element(votes.begin(), votes.end()) - votes.begin());
    const std::array<Pose, 4> candidates = decompose_essential(r.E);
    EXPECT_EQ(r.b_from_a.R, candidates[best].R);
    EXPECT_EQ(r.b_from_a.t, candidates[best].t);
    EXPECT_EQ(r.num_in_front, votes[best]);
    int in_front = 0;
    for (std::uint8_t f : r.in_front) in_front += f;
    EXPECT_EQ(in_front, votes[best]);
    const int losing = best / 2 == 0 ? 1 : 0;  // the other rotation's two candidates
    const int lost = std::max(votes[2 * losing], votes[2 * losing + 1]);
    if (twisted_first == 0) {
      EXPECT_EQ(lost, 0);  // no point of the scene is in front of the twisted pair
    } else {
      EXPECT_GE(lost, 150);  // the twisted matches vote for it: counted in full
      EXPECT_EQ(std::max(r.votes[2 * losing], r.votes[2 * losing + 1]), lost);
    }
  }
}

// The motion-consistency ranking puts the rigid matches first: at 70 % mismatches and 250
// matches, the top of the ranking as long as half of the inliers holds mostly inliers (measured
// over seeds 1-20: mean 0.91, worst 0.87), against 0.3 for a random order; random matches have
// no such top.
constexpr double kMinTopInlierShare = 0.8;

TEST(MotionConsistency, RankingPutsTheRigidMatchesFirst) {
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    synthetic::SceneOptions o;
    o.num_points = 250;
    o.noise_px = 0.5;
    o.outlier_ratio = 0.7;
    o.seed = seed;
    const synthetic::Scene scene = synthetic::make_scene(o);
    const std::vector<int> order = rank_by_motion_consistency(scene.x_a, scene.x_b, seed);
    ASSERT_EQ(order.size(), scene.x_a.size());
    std::vector<int> sorted = order;
    std::sort(sorted.begin(), sorted.end());
    for (std::size_t k = 0; k < sorted.size(); ++k) ASSERT_EQ(sorted[k], static_cast<int>(k));
    int inliers = 0;
    for (std::uint8_t outlier : scene.is_outlier) inliers += !outlier;
    const int top = inliers / 2;
    int good = 0;
    for (int k = 0; k < top; ++k) good += !scene.is_outlier[static_cast<std::size_t>(order[k])];
    EXPECT_GE(static_cast<double>(good) / top, kMinTopInlierShare) << "seed " << seed;
  }
  EXPECT_TRUE(rank_by_motion_consistency({}, {}, 0).empty());
  const std::vector<int> one = rank_by_motion_consistency({Point2(1, 2)}, {Point2(3, 4)}, 0);
  EXPECT_EQ(one, std::vector<int>{0});
}

// Random pairings have no local structure, whether the keypoints spread evenly or cluster (half
// of them around 20 centres, as on textured regions): none of 20 pairings per size reaches the
// epipolar stage's bar of 3 standard deviations (a throwaway simulation of 400 per size measured
// a variance of 0.74-1.17 times the mean, below kStructureDispersion). A rigid scene with 70 %
// mismatches has it, also when the views are rotated by 90 degrees about the optical axis.
constexpr double kTestStructureSigmas = 3.0;

Points2 random_points(int n, bool clustered, std::mt19937_64* rng) {
  std::uniform_real_distribution<double> ux(0.0, 640.0), uy(0.0, 480.0);
  std::normal_distribution<double> spread(0.0, 30.0);
  Points2 centres(20);
  for (Point2& c : centres) c = Point2(ux(*rng), uy(*rng));
  Points2 p(static_cast<std::size_t>(n));
  for (std::size_t i = 0; i < p.size(); ++i)
    p[i] = clustered && i % 2 == 0
               ? centres[i / 2 % centres.size()] + Point2(spread(*rng), spread(*rng))
               : Point2(ux(*rng), uy(*rng));
  return p;
}

TEST(MotionConsistency, RandomMatchesHaveNoLocalStructure) {
  std::mt19937_64 rng(7);
  for (int n : {100, 250, 1000, 2000})
    for (bool clustered : {false, true})
      for (int trial = 0; trial < 20; ++trial) {
        const Points2 a = random_points(n, clustered, &rng);
        Points2 b = random_points(n, clustered, &rng);
        std::shuffle(b.begin(), b.end(), rng);  // a random pairing of the two images' points
        const LocalStructure s = local_structure(a, b);
        EXPECT_GT(s.chance_mean, 0.0);
        EXPECT_FALSE(has_local_structure(a, b, kTestStructureSigmas))
            << n << " matches, clustered " << clustered << ", trial " << trial << ": "
            << s.pairs_close_in_both << " pairs against a chance mean of " << s.chance_mean;
      }
  for (double roll : {0.01, 1.57})
    for (std::uint64_t seed = 1; seed <= 10; ++seed) {
      synthetic::SceneOptions o;
      o.num_points = 250;
      o.noise_px = 0.5;
      o.outlier_ratio = 0.7;
      o.rotation = Eigen::Vector3d(0.02, -0.03, roll);
      o.seed = seed;
      const synthetic::Scene scene = synthetic::make_scene(o);
      EXPECT_TRUE(has_local_structure(scene.x_a, scene.x_b, kTestStructureSigmas))
          << "roll " << roll << ", seed " << seed;
    }
  EXPECT_FALSE(has_local_structure({}, {}, kTestStructureSigmas));
  EXPECT_FALSE(has_local_structure({Point2(1, 2)}, {Point2(3, 4)}, kTestStructureSigmas));
}

// Coordinates beyond float's range (finite doubles, which the input checks accept): the grid
// stores floats, so it declines them rather than lose a match's count of itself. The ranking is
// then a permutation in random order and the pair has no local structure.
TEST(MotionConsistency, CoordinatesBeyondFloatGiveNoGrid) {
  std::mt19937_64 rng(3);
  Points2 a = random_points(300, false, &rng), b = random_points(300, false, &rng);
  a[7] = Point2(1e39, -2e39);
  b[9] = Point2(0.0, 5e300);
  const std::vector<int> order = rank_by_motion_consistency(a, b, 1);
  std::vector<int> sorted = order;
  std::sort(sorted.begin(), sorted.end());
  ASSERT_EQ(sorted.size(), a.size());
  for (std::size_t k = 0; k < sorted.size(); ++k) EXPECT_EQ(sorted[k], static_cast<int>(k));
  EXPECT_EQ(local_structure(a, b).chance_mean, 0.0);
  EXPECT_FALSE(has_local_structure(a, b, kTestStructureSigmas));
}

// The calibration check at 70 % mismatches among 250 matches. An F holding 4/3 of the calibrated
// model's inliers would take about 10,000 eight-point samples to rule out on all matches, so the
// check searches the near set (the matches near the calibrated model) instead. With the true K
// it keeps K on every seed, in few samples where the near-miss band has filled by chance; with a
// focal length half the true one it finds the F that K cannot give on every seed (a search on
// all matches, capped at 10,000 samples, missed it on 11 of these 20).
constexpr int kMaxCheckSamples = 1000;
constexpr int kCheckSeeds = 40;
TEST(CalibrationCheck, ManyMismatchesAreCheckedOnTheNearSet) {
  const EpipolarOptions options = Options{}.epipolar;
  const double share = Options{}.calibrated_share;
  int checked = 0;
  for (std::uint64_t seed = 1; seed <= kCheckSeeds; ++seed) {
    for (double focal : {1.0, 0.5}) {
      if (focal != 1.0 && seed > kCheckSeeds / 2) continue;
      synthetic::SceneOptions o;
      o.num_points = 250;
      o.noise_px = 0.5;
      o.outlier_ratio = 0.7;
      o.rotation = Eigen::Vector3d(0.05, -0.08, 0.03);
      o.seed = seed;
      const synthetic::Scene scene = synthetic::make_scene(o);
      Eigen::Matrix3d K = scene.K;
      K(0, 0) *= focal;
      K(1, 1) *= focal;
      const EpipolarResult calibrated =
          estimate_epipolar_core(scene.x_a, scene.x_b, &K, options, {});
      ASSERT_EQ(calibrated.status, Status::kOk) << "seed " << seed;
      CalibrationCheck check;
      check_calibration(scene.x_a, scene.x_b, calibrated, options, {}, share, false, &check);
      EXPECT_EQ(check.k_fits, focal == 1.0) << "seed " << seed << ", focal x" << focal;
      EXPECT_LE(check.uncalibrated.ransac.iterations, kMaxCheckSamples) << "seed " << seed;
      checked += focal == 1.0 && check.uncalibrated.ransac.iterations > 0;
    }
  }
  EXPECT_GE(checked, 2);  // seeds whose near-miss band fills by chance, so the search runs
}

// The reference age for a baseline (internal/reference_age.h), on a camera whose matches move by
// `rate` pixels a frame: m(a) = rate * a.
struct MotionProbe {
  explicit MotionProbe(double r, int usable = 1 << 20) : rate(r), usable_up_to(usable) {}
  double rate;
  int usable_up_to;  // older pairs have no matches
  std::vector<int> asked;
  ReferenceProbe operator()(int age) {
    asked.push_back(age);
    return ReferenceProbe{age <= usable_up_to, rate * age};
  }
};

TEST(ReferenceAge, SettlesOnTheYoungestAgeWithTheParallaxMovingAnOctaveAFrame) {
  constexpr double kParallaxPx = 16.0, kStillPx = 0.5;
  for (double rate : {1.0, 3.0, 5.0, 9.0, 20.0}) {
    int youngest = 1;  // the youngest power of two within 8 that reaches the parallax, else 8
    while (youngest < 8 && rate * youngest < kParallaxPx) youngest *= 2;
    int age = 1, steps = 0;
    for (int frame = 0; frame < 6; ++frame) {
      MotionProbe probe(rate);
      const int next =
          internal::choose_reference_age(age, 8, kParallaxPx, kStillPx, std::ref(probe));
      EXPECT_LE(probe.asked.size(), 2u);                               // at most two pairs matched
      EXPECT_TRUE(next == age || next == 2 * age || 2 * next == age);  // one octave a frame
      steps += next != age;
      age = next;
    }
    EXPECT_EQ(age, youngest) << "rate " << rate;
    EXPECT_LE(steps, 3);
    // From an older age, it comes down again.
    int from_old = 8;
    for (int frame = 0; frame < 4; ++frame) {
      MotionProbe probe(rate);
      from_old =
          internal::choose_reference_age(from_old, 8, kParallaxPx, kStillPx, std::ref(probe));
    }
    EXPECT_EQ(from_old, youngest) << "rate " << rate;
  }
}

TEST(ReferenceAge, AStillCameraTheBoundAndUnusablePairs) {
  constexpr double kParallaxPx = 16.0, kStillPx = 0.5;
  MotionProbe still(0.01);
  EXPECT_EQ(internal::choose_reference_age(8, 8, kParallaxPx, kStillPx, std::ref(still)), 1);
  MotionProbe slow(1.0);
  EXPECT_EQ(internal::choose_reference_age(4, 4, kParallaxPx, kStillPx, std::ref(slow)), 4);
  EXPECT_EQ(internal::choose_reference_age(9, 2, kParallaxPx, kStillPx, std::ref(slow)), 2);
  EXPECT_EQ(internal::choose_reference_age(0, 8, kParallaxPx, kStillPx, std::ref(slow)), 2);
  // The next octave has no matches: stay; the current one has none: step down.
  MotionProbe short_tracks(1.0, 2);
  EXPECT_EQ(internal::choose_reference_age(2, 8, kParallaxPx, kStillPx, std::ref(short_tracks)), 2);
  EXPECT_EQ(internal::choose_reference_age(4, 8, kParallaxPx, kStillPx, std::ref(short_tracks)), 2);
}

// The inverse depth of a point seen under a unit baseline is one over its depth in camera A, and
// the pixels per unit of inverse depth are the derivative of x_b along its epipolar line.
constexpr double kInverseDepthRelTol = 1e-9;
constexpr double kPxPerRhoRelTol = 1e-5;  // against a central difference
TEST(DepthConsistency, InverseDepthIsOneOverTheDepthUnderAUnitBaseline) {
  const Eigen::Matrix3d K = synthetic::default_K();
  Pose p;
  p.R = synthetic::rotation_from_axis_angle(Eigen::Vector3d(0.03, -0.02, 0.01));
  p.t = Eigen::Vector3d(0.5, -0.2, 0.3).normalized();
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0), depth(2.0, 20.0);
  for (int k = 0; k < 50; ++k) {
    const double z = depth(rng);
    const Eigen::Vector3d X(0.5 * z * u(rng), 0.4 * z * u(rng), z);
    const Point2 a = (K * X).hnormalized(), b = (K * (p.R * X + p.t)).hnormalized();
    double rho = 0.0, along = 0.0;
    ASSERT_TRUE(inverse_depth(a, b, K, p, &rho, &along));
    EXPECT_NEAR(rho, 1.0 / z, kInverseDepthRelTol / z) << k;
    const Eigen::Vector3d ray = K.inverse() * a.homogeneous();
    const auto at = [&](double r) { return (K * (p.R * ray + r * p.t)).hnormalized(); };
    const double h = 1e-6;
    const double numeric = ((at(rho + h) - at(rho - h)) / (2.0 * h)).norm();
    EXPECT_NEAR(along, numeric, kPxPerRhoRelTol * numeric) << k;
  }
  // x_b on the epipole: no depth to read.
  double rho = 0.0, along = 0.0;
  EXPECT_FALSE(inverse_depth(Point2(100, 100), (K * p.t).hnormalized(), K, p, &rho, &along));
}

// The neighbourhood statistics of the depth test, computed once per grid cell, are those of each
// point's own neighbours: the upper median and MAD-sigma of the values of the other points in
// its 3 x 3 cells, exactly (the same elements are chosen). Values are drawn from a few levels so
// that ties occur, and points cluster so that cells hold one to dozens of points.
TEST(DepthConsistency, NeighbourStatisticsPerCellEqualThoseOfEachPointsNeighbours) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int trial = 0; trial < 40; ++trial) {
    const std::size_t count = 20 + static_cast<std::size_t>(trial) * 25;
    Points2 points;
    std::vector<double> values;
    for (std::size_t i = 0; i < count; ++i) {
      const double spread = trial % 2 == 0 ? 640.0 : 80.0 + 560.0 * (i % 3 == 0);
      points.emplace_back(spread * u(rng), 0.75 * spread * u(rng));
      values.push_back(trial % 3 == 0 ? std::floor(8.0 * u(rng)) : u(rng));
    }
    const BlockGrid grid(points, block_cell_for(points, 8 + trial % 4 * 8));
    std::vector<double> median(count), spread(count);
    neighbour_statistics(grid, values.data(), count, kDepthMinNeighbours, median.data(),
                         spread.data());
    int judged = 0;
    for (std::size_t i = 0; i < count; ++i) {
      std::vector<double> near;
      grid.for_each_neighbour(static_cast<int>(i),
                              [&](int k) { near.push_back(values[static_cast<std::size_t>(k)]); });
      if (near.size() < static_cast<std::size_t>(kDepthMinNeighbours)) {
        EXPECT_TRUE(std::isnan(median[i]) && std::isnan(spread[i])) << trial << " " << i;
        continue;
      }
      std::sort(near.begin(), near.end());
      const double m = near[near.size() / 2];
      for (double& v : near) v = std::abs(v - m);
      std::sort(near.begin(), near.end());
      EXPECT_EQ(median[i], m) << trial << " " << i;
      EXPECT_EQ(spread[i], 1.4826 * near[near.size() / 2]) << trial << " " << i;
      ++judged;
    }
    EXPECT_GT(judged, 0) << trial;
  }
}

}  // namespace
}  // namespace mvfilter
