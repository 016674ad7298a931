#include "mvfilter/refine.h"

#include <ceres/ceres.h>

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

#include "internal/checks.h"
#include "internal/geometry.h"
#include "internal/sampson.h"
#include "internal/sampson_fit.h"
#include "internal/scratch.h"
#include "internal/stages.h"

namespace mvfilter {
namespace {

struct Intrinsics {
  double fx, fy, s, cx, cy;
};

template <typename T>
void project(const Intrinsics& k, const T* p, T* uv) {
  const T x = p[0] / p[2];
  const T y = p[1] / p[2];
  uv[0] = T(k.fx) * x + T(k.s) * y + T(k.cx);
  uv[1] = T(k.fy) * y + T(k.cy);
}

// Points are parametrised by inverse depth in camera A: p = (u, v, rho) with X_a = (u, v, 1) / rho.
// Points near infinity (rho -> 0) stay well conditioned, which a Euclidean X_a is not.

// Reprojection into camera A (identity pose): K (u, v, 1).
struct ReprojectionA {
  ReprojectionA(const Intrinsics& k, const Point2& x) : k(k), u(x.x()), v(x.y()) {}
  template <typename T>
  bool operator()(const T* p, T* residual) const {
    const T ray[3] = {p[0], p[1], T(1)};
    T uv[2];
    project(k, ray, uv);
    residual[0] = uv[0] - T(u);
    residual[1] = uv[1] - T(v);
    return true;
  }
  Intrinsics k;
  double u, v;
};

// Reprojection into camera B: rho X_b = R (u, v, 1) + rho t, R from an Eigen-ordered quaternion
// (x, y, z, w). Scaling by rho does not change the projection.
struct ReprojectionB {
  ReprojectionB(const Intrinsics& k, const Point2& x) : k(k), u(x.x()), v(x.y()) {}
  template <typename T>
  bool operator()(const T* q, const T* t, const T* p, T* residual) const {
    const Eigen::Map<const Eigen::Quaternion<T>> rotation(q);
    const Eigen::Matrix<T, 3, 1> ray(p[0], p[1], T(1));
    const Eigen::Matrix<T, 3, 1> x =
        rotation * ray + p[2] * Eigen::Map<const Eigen::Matrix<T, 3, 1>>(t);
    T uv[2];
    project(k, x.data(), uv);
    residual[0] = uv[0] - T(u);
    residual[1] = uv[1] - T(v);
    return true;
  }
  Intrinsics k;
  double u, v;
};

Point2 project_a(const Intrinsics& k, const Eigen::Vector3d& p) {
  const double ray[3] = {p.x(), p.y(), 1.0};
  double uv[2];
  project(k, ray, uv);
  return Point2(uv[0], uv[1]);
}

Point2 project_b(const Intrinsics& k, const Eigen::Quaterniond& q, const Eigen::Vector3d& t,
                 const Eigen::Vector3d& p) {
  const Eigen::Vector3d x = q * Eigen::Vector3d(p.x(), p.y(), 1.0) + p.z() * t;
  double uv[2];
  project(k, x.data(), uv);
  return Point2(uv[0], uv[1]);
}

// Ceres' Huber rho(s) for a squared residual s, halved as in Ceres' cost: 1/2 rho(s).
double huber_cost(double s, double delta) {
  const double rho = s <= delta * delta ? s : 2.0 * delta * std::sqrt(s) - delta * delta;
  return 0.5 * rho;
}

// RefineResult's covariance at result->b_from_a over the matches `index` (see refine.h).
void pose_covariance(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& K_inv,
                     const internal::ScratchVector<int>& index, const RefineOptions& options,
                     RefineResult* result) {
  const int n = static_cast<int>(index.size());
  if (n <= 5) return;
  double squares = 0.0;
  const Eigen::Matrix<double, 5, 5> H = internal::sampson_information(
      x_a, x_b, index.data(), n, K_inv, result->b_from_a, options.huber_delta_px, &squares);
  const Eigen::LDLT<Eigen::Matrix<double, 5, 5>> ldlt(H);
  if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) return;
  const Eigen::Matrix<double, 5, 5> C =
      (squares / (n - 5)) * ldlt.solve(Eigen::Matrix<double, 5, 5>::Identity());
  if (!C.allFinite() || !(C.diagonal().minCoeff() > 0.0)) return;
  const Eigen::Matrix<double, 3, 2> B = internal::tangent_basis(result->b_from_a.t.normalized());
  result->rotation_covariance = C.topLeftCorner<3, 3>();
  result->translation_covariance = B * C.bottomRightCorner<2, 2>() * B.transpose();
  const auto largest_sd_deg = [](const Eigen::Matrix3d& M) {
    const double l = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(M, Eigen::EigenvaluesOnly)
                         .eigenvalues()
                         .maxCoeff();
    return std::sqrt(std::max(l, 0.0)) * 180.0 / M_PI;
  };
  result->rotation_sd_deg = largest_sd_deg(result->rotation_covariance);
  result->translation_sd_deg = largest_sd_deg(result->translation_covariance);
  result->has_covariance = true;
}

// The default method: Huber-robust Sampson distances on the essential manifold, two rounds with
// the rejection of ORB-SLAM's scheme in between. result->b_from_a holds the start on entry.
void refine_sampson(const Points2& x_a, const Points2& x_b, const Eigen::Matrix3d& K_inv,
                    const internal::ScratchVector<std::size_t>& chosen,
                    const RefineOptions& options, bool with_covariance, RefineResult* result) {
  internal::ScratchVector<int> index(chosen.begin(), chosen.end());
  internal::SampsonFitOptions fit;
  fit.huber_delta_px = options.huber_delta_px;
  fit.max_iterations = options.max_iterations;
  fit.function_tolerance = options.function_tolerance;
  const Pose start = result->b_from_a;
  internal::SampsonFitResult r = internal::fit_sampson(
      x_a, x_b, index.data(), static_cast<int>(index.size()), K_inv, start, fit);
  int iterations = r.iterations;
  if (options.rejection_px > 0.0) {
    const Eigen::Matrix3d F = internal::pixel_fundamental(r.pose, K_inv);
    const double limit_sq = options.rejection_px * options.rejection_px;
    internal::ScratchVector<int> kept;
    kept.reserve(index.size());
    for (int i : index)
      if (internal::sampson_squared(F, x_a[i], x_b[i]) <= limit_sq) kept.push_back(i);
    // Something to drop and enough left to hold the pose: solve again on the rest, from the start
    // pose so that the two rounds' costs compare.
    if (kept.size() < index.size() && kept.size() >= 5) {
      index.swap(kept);
      r = internal::fit_sampson(x_a, x_b, index.data(), static_cast<int>(index.size()), K_inv,
                                r.pose, fit);
      iterations += r.iterations;
      r.initial_cost = internal::sampson_cost(
          x_a, x_b, index.data(), static_cast<int>(index.size()), K_inv, start, fit.huber_delta_px);
    }
  }
  result->iterations = iterations;
  result->num_rejected = result->num_points - static_cast<int>(index.size());
  result->num_points = static_cast<int>(index.size());
  result->initial_cost = r.initial_cost;
  result->final_cost = std::min(r.final_cost, r.initial_cost);
  result->success = r.pose.R.allFinite() && r.pose.t.allFinite() && r.final_cost <= r.initial_cost;
  if (result->success) {
    result->b_from_a = r.pose;
    if (with_covariance) pose_covariance(x_a, x_b, K_inv, index, options, result);
  }
}

}  // namespace

bool RefineOptions::validate(std::string* why) const {
  auto fail = [why](const char* msg) {
    if (why) *why = msg;
    return false;
  };
  if (!(huber_delta_px > 0.0) || !std::isfinite(huber_delta_px))
    return fail("refine.huber_delta_px must be a finite number > 0");
  if (max_iterations < 1) return fail("refine.max_iterations must be >= 1");
  if (!(function_tolerance > 0.0)) return fail("refine.function_tolerance must be > 0");
  if (max_points < 0) return fail("refine.max_points must be >= 0 (0 = all)");
  if (!(rejection_px >= 0.0) || !std::isfinite(rejection_px))
    return fail("refine.rejection_px must be a finite number >= 0 (0 = off)");
  return true;
}

RefineResult refine_pose(const Points2& x_a, const Points2& x_b, const Mask& use,
                         const Eigen::Matrix3d& K, const Pose& initial,
                         const RefineOptions& options) {
  internal::check_matches(x_a, x_b);
  internal::check_intrinsics(K);
  if (use.size() != x_a.size())
    throw InvalidInput("refine_pose: mask size differs from the number of matches");
  std::string why;
  internal::check_options(options.validate(&why), why);
  return internal::refine_pose_core(x_a, x_b, use, K, initial, options);
}

RefineResult internal::refine_pose_core(const Points2& x_a, const Points2& x_b, const Mask& use,
                                        const Eigen::Matrix3d& K, const Pose& initial,
                                        const RefineOptions& options, bool with_covariance) {
  RefineResult result;
  result.b_from_a = initial;
  const Intrinsics k{K(0, 0), K(1, 1), K(0, 1), K(0, 2), K(1, 2)};
  const Eigen::Matrix3d K_inv = K.inverse();

  internal::ScratchVector<std::size_t> candidates;
  candidates.reserve(use.size());
  for (std::size_t i = 0; i < use.size(); ++i)
    if (use[i]) candidates.push_back(i);
  const std::size_t stride =
      options.max_points > 0 && candidates.size() > static_cast<std::size_t>(options.max_points)
          ? (candidates.size() + options.max_points - 1) / options.max_points
          : 1;

  // Triangulate the chosen matches; points behind a camera carry no usable depth.
  internal::ScratchVector<Eigen::Vector3d> points;  // (u, v, rho) per point
  internal::ScratchVector<std::size_t> index;
  points.reserve(candidates.size() / stride + 1);
  index.reserve(points.capacity());
  const internal::MidpointTriangulator triangulate(initial);
  for (std::size_t k_i = 0; k_i < candidates.size(); k_i += stride) {
    const std::size_t i = candidates[k_i];
    Eigen::Vector3d X;
    double za, zb;
    if (triangulate(K_inv * x_a[i].homogeneous(), K_inv * x_b[i].homogeneous(), &X, &za, &zb) &&
        za > 0.0 && zb > 0.0) {
      points.emplace_back(X.x() / X.z(), X.y() / X.z(), 1.0 / X.z());
      index.push_back(i);
    }
  }
  result.num_points = static_cast<int>(points.size());
  // Five pose parameters need at least five points; fewer leave the pose as it is.
  if (points.size() < 5 || !options.enabled) return result;

  if (options.method == RefineMethod::kSampson) {
    refine_sampson(x_a, x_b, K_inv, index, options, with_covariance, &result);
    return result;
  }

  Eigen::Quaterniond q(initial.R);
  q.normalize();
  Eigen::Vector3d t = initial.t.normalized();
  const bool pose_only = options.method == RefineMethod::kPoseOnly;
  const internal::ScratchVector<Eigen::Vector3d> initial_points = points;
  std::vector<std::uint8_t> active(points.size(), 1);

  // Round 1 over all points; then, as ORB-SLAM does, drop the points whose reprojection error
  // exceeds rejection_px and solve again: Huber bounds an outlier's pull, but does not remove it.
  bool usable = true;
  for (int round = 0; round < 2; ++round) {
    ceres::Problem::Options problem_options;
    problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    ceres::Problem problem(problem_options);
    ceres::HuberLoss huber(options.huber_delta_px);
    for (std::size_t j = 0; j < points.size(); ++j) {
      if (!active[j]) continue;
      const std::size_t i = index[j];
      // Pose-only (Eq. 5) reprojects the fixed points into image B alone.
      if (!pose_only)
        problem.AddResidualBlock(
            new ceres::AutoDiffCostFunction<ReprojectionA, 2, 3>(new ReprojectionA(k, x_a[i])),
            &huber, points[j].data());
      problem.AddResidualBlock(
          new ceres::AutoDiffCostFunction<ReprojectionB, 2, 4, 3, 3>(new ReprojectionB(k, x_b[i])),
          &huber, q.coeffs().data(), t.data(), points[j].data());
      if (pose_only) problem.SetParameterBlockConstant(points[j].data());
    }
    problem.SetManifold(q.coeffs().data(), new ceres::EigenQuaternionManifold);
    problem.SetManifold(t.data(), new ceres::SphereManifold<3>);

    ceres::Solver::Options solver;
    solver.linear_solver_type = pose_only ? ceres::DENSE_QR : ceres::DENSE_SCHUR;
    solver.max_num_iterations = options.max_iterations;
    solver.function_tolerance = options.function_tolerance;
    solver.num_threads = 1;
    solver.logging_type = ceres::SILENT;
    solver.minimizer_progress_to_stdout = false;
    ceres::Solver::Summary summary;
    ceres::Solve(solver, &problem, &summary);
    result.iterations += static_cast<int>(summary.iterations.size());
    usable = usable && summary.IsSolutionUsable() && q.coeffs().allFinite() && t.allFinite();
    if (!usable || options.rejection_px <= 0.0 || round == 1) break;

    int rejected = 0, remaining = 0;
    for (std::size_t j = 0; j < points.size(); ++j) {
      if (!active[j]) continue;
      const double err = std::max((x_a[index[j]] - project_a(k, points[j])).norm(),
                                  (x_b[index[j]] - project_b(k, q, t, points[j])).norm());
      if (err > options.rejection_px) {
        active[j] = 0;
        ++rejected;
      } else {
        ++remaining;
      }
    }
    // Nothing to drop, or too little left to hold the pose: keep round 1.
    if (rejected == 0 || remaining < 5) break;
  }

  // Costs on the final point set, at the start and at the solution, so that they compare.
  const Eigen::Quaterniond q0 = Eigen::Quaterniond(initial.R).normalized();
  const Eigen::Vector3d t0 = initial.t.normalized();
  result.num_points = 0;
  for (std::size_t j = 0; j < points.size(); ++j) {
    if (!active[j]) continue;
    ++result.num_points;
    const std::size_t i = index[j];
    const double before_a =
        pose_only ? 0.0 : (x_a[i] - project_a(k, initial_points[j])).squaredNorm();
    const double after_a = pose_only ? 0.0 : (x_a[i] - project_a(k, points[j])).squaredNorm();
    result.initial_cost +=
        huber_cost(before_a, options.huber_delta_px) +
        huber_cost((x_b[i] - project_b(k, q0, t0, initial_points[j])).squaredNorm(),
                   options.huber_delta_px);
    result.final_cost +=
        huber_cost(after_a, options.huber_delta_px) +
        huber_cost((x_b[i] - project_b(k, q, t, points[j])).squaredNorm(), options.huber_delta_px);
  }
  result.num_rejected = static_cast<int>(points.size()) - result.num_points;
  if (usable && result.final_cost <= result.initial_cost) {
    result.b_from_a.R = q.normalized().toRotationMatrix();
    result.b_from_a.t = t.normalized();
    result.success = true;
  } else {
    result.final_cost = result.initial_cost;
  }
  return result;
}

}  // namespace mvfilter
