#include "mvfilter/homography.h"

#include <Eigen/Dense>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include "internal/checks.h"
#include "internal/estimators.h"
#include "internal/geometry.h"
#include "internal/ransac_impl.h"
#include "internal/stages.h"

namespace mvfilter {
namespace {

// The two DLT rows of x_b x (H x_a) = 0 (HZ Eq. 4.1), H row-major.
void dlt_rows(const Point2& a, const Point2& b, Eigen::Matrix<double, 2, 9>* rows) {
  *rows << 0, 0, 0, -a.x(), -a.y(), -1, b.y() * a.x(), b.y() * a.y(), b.y(), a.x(), a.y(), 1, 0, 0,
      0, -b.x() * a.x(), -b.x() * a.y(), -b.x();
}

Eigen::Matrix3d from_row_major(const Eigen::Matrix<double, 9, 1>& h) {
  Eigen::Matrix3d H;
  H << h(0), h(1), h(2), h(3), h(4), h(5), h(6), h(7), h(8);
  return H;
}

}  // namespace

internal::HomographyEstimator::HomographyEstimator(const Points2& x_a, const Points2& x_b)
    : x_a_(x_a), x_b_(x_b) {
  valid_ = normalize_pairs(x_a, x_b, &T_a_, &T_b_, &n_a_, &n_b_);
}

void internal::HomographyEstimator::solve_minimal(const int* sample,
                                                  std::vector<Model>* models) const {
  // The 8x9 system with h_9 = 1: an 8x8 solve. In normalised coordinates h_9 = 0 would put the
  // image of A's centroid at infinity, which a homography between two views of a scene does not.
  Eigen::Matrix<double, 8, 8> A;
  Eigen::Matrix<double, 8, 1> rhs;
  Eigen::Matrix<double, 2, 9> rows;
  for (int k = 0; k < 4; ++k) {
    dlt_rows(n_a_[sample[k]], n_b_[sample[k]], &rows);
    A.middleRows<2>(2 * k) = rows.leftCols<8>();
    rhs.segment<2>(2 * k) = -rows.col(8);
  }
  Eigen::Matrix<double, 9, 1> h;
  h.head<8>() = A.partialPivLu().solve(rhs);
  h(8) = 1.0;
  const Eigen::Matrix3d H = T_b_.inverse() * from_row_major(h) * T_a_;
  if (!H.allFinite() || H.norm() == 0.0) return;
  models->push_back(H / H.norm());
}

bool internal::HomographyEstimator::refit(const std::vector<int>& inliers, Model* H) const {
  if (!valid_ || inliers.size() < 4) return false;
  // A^T A by rank-two updates of its lower triangle, which is all the eigensolver reads (a 9x2
  // by 2x9 product per point would go through Eigen's general matrix product).
  Eigen::Matrix<double, 9, 9> AtA = Eigen::Matrix<double, 9, 9>::Zero();
  Eigen::Matrix<double, 2, 9> rows;
  for (int i : inliers) {
    dlt_rows(n_a_[i], n_b_[i], &rows);
    for (int c = 0; c < 9; ++c)
      for (int r = c; r < 9; ++r) AtA(r, c) += rows(0, r) * rows(0, c) + rows(1, r) * rows(1, c);
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 9, 9>> eig(AtA);
  if (eig.info() != Eigen::Success) return false;
  const Eigen::Matrix3d refit = T_b_.inverse() * from_row_major(eig.eigenvectors().col(0)) * T_a_;
  if (!refit.allFinite() || refit.norm() == 0.0) return false;
  *H = refit / refit.norm();
  return true;
}

HomographyResult estimate_homography(const Points2& x_a, const Points2& x_b,
                                     const Eigen::Matrix3d& K, double max_error_px,
                                     const RansacOptions& options) {
  internal::check_matches(x_a, x_b);
  internal::check_intrinsics(K);
  std::string why;
  internal::check_options(options.validate(&why), why);
  internal::check_options(max_error_px > 0.0 && std::isfinite(max_error_px),
                          "homography threshold must be a finite number > 0");
  return internal::estimate_homography_core(x_a, x_b, K, max_error_px, options);
}

HomographyResult internal::estimate_homography_core(const Points2& x_a, const Points2& x_b,
                                                    const Eigen::Matrix3d& K, double max_error_px,
                                                    const RansacOptions& options) {
  HomographyResult r;
  r.inlier_mask.assign(x_a.size(), 0);
  if (x_a.size() < 4) {
    r.status = Status::kTooFewMatches;
    return r;
  }
  internal::HomographyEstimator est(x_a, x_b);
  if (!est.valid()) {
    r.status = Status::kDegenerate;
    return r;
  }
  Eigen::Matrix3d H;
  r.ransac = internal::ransac(est, max_error_px, options, &H, &r.inlier_mask);
  if (!r.ransac.success) return r;
  r.H = H;
  r.num_inliers = r.ransac.num_inliers;
  r.status = Status::kOk;
  // Closest rotation to K^-1 H K (scale-free: via the SVD, with det = +1).
  const Eigen::Matrix3d M = K.inverse() * H * K;
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d R = svd.matrixU() * svd.matrixV().transpose();
  if (R.determinant() < 0) R = -R;
  r.rotation = R;
  const Eigen::Matrix3d H_rot = K * R * K.inverse();
  const double tau_sq = max_error_px * max_error_px;
  for (std::size_t i = 0; i < x_a.size(); ++i)
    r.rotation_inliers +=
        r.inlier_mask[i] && est.squared_error(H_rot, static_cast<int>(i)) < tau_sq;
  return r;
}

std::vector<Pose> decompose_homography(const Eigen::Matrix3d& H, const Eigen::Matrix3d& K) {
  cv::Mat H_cv, K_cv;
  cv::eigen2cv(H, H_cv);
  cv::eigen2cv(K, K_cv);
  std::vector<cv::Mat> Rs, ts, ns;
  std::vector<Pose> poses;
  try {
    cv::decomposeHomographyMat(H_cv, K_cv, Rs, ts, ns);
  } catch (const cv::Exception&) {
    return poses;
  }
  for (std::size_t k = 0; k < Rs.size(); ++k) {
    Pose p;
    cv::cv2eigen(Rs[k], p.R);
    Eigen::Vector3d t;
    cv::cv2eigen(ts[k], t);
    // A translation below 1e-9 of the plane distance is pure rotation: no direction to keep.
    // A near-singular H decomposes into matrices that are no rotation (on a ScanNet pair, entries
    // of 1e18): no pose.
    if (!(t.norm() > 1e-9) || !internal::is_rotation(p.R)) continue;
    p.t = t.normalized();
    poses.push_back(p);
  }
  return poses;
}

}  // namespace mvfilter
