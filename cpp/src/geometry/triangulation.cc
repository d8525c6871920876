#include "motslam/geometry/triangulation.h"

#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
#include <limits>

namespace motslam {

std::optional<Eigen::Vector3d> triangulate_dlt(const SE3& T_c1w, const SE3& T_c2w,
                                               const Eigen::Vector2d& xn1,
                                               const Eigen::Vector2d& xn2) {
  Eigen::Matrix<double, 3, 4> P1, P2;
  P1 << T_c1w.rotation(), T_c1w.translation();
  P2 << T_c2w.rotation(), T_c2w.translation();
  Eigen::Matrix4d A;
  A.row(0) = xn1.x() * P1.row(2) - P1.row(0);
  A.row(1) = xn1.y() * P1.row(2) - P1.row(1);
  A.row(2) = xn2.x() * P2.row(2) - P2.row(0);
  A.row(3) = xn2.y() * P2.row(2) - P2.row(1);
  const Eigen::JacobiSVD<Eigen::Matrix4d> svd(A, Eigen::ComputeFullV);
  const Eigen::Vector4d X = svd.matrixV().col(3);
  if (!X.allFinite() || std::abs(X(3)) <= 1e-12 * X.norm()) return std::nullopt;
  const Eigen::Vector3d p = X.head<3>() / X(3);
  if (!p.allFinite()) return std::nullopt;
  return p;
}

double ray_parallax_cosine(const SE3& T_c1w, const SE3& T_c2w, const Eigen::Vector2d& xn1,
                           const Eigen::Vector2d& xn2) {
  const Eigen::Vector3d r1 = T_c1w.rotation().transpose() * xn1.homogeneous();
  const Eigen::Vector3d r2 = T_c2w.rotation().transpose() * xn2.homogeneous();
  return r1.dot(r2) / (r1.norm() * r2.norm());
}

double point_parallax_cosine(const Eigen::Vector3d& p_w, const Eigen::Vector3d& c1_w,
                             const Eigen::Vector3d& c2_w) {
  const Eigen::Vector3d a = p_w - c1_w, b = p_w - c2_w;
  const double na = a.norm(), nb = b.norm();
  if (na == 0.0 || nb == 0.0) return 1.0;
  return a.dot(b) / (na * nb);
}

double stereo_parallax_cosine(double baseline, double depth) {
  return std::cos(2.0 * std::atan2(0.5 * baseline, depth));
}

double reprojection_chi2(const PinholeCamera& camera, const SE3& T_cw, const Eigen::Vector3d& p_w,
                         const Eigen::Vector2d& uv, double sigma2) {
  const Eigen::Vector3d p_c = T_cw * p_w;
  if (!(p_c.z() > 0.0)) return std::numeric_limits<double>::infinity();
  return (camera.project(p_c) - uv).squaredNorm() / sigma2;
}

bool scale_consistent(double dist1, double dist2, double scale1, double scale2,
                      double ratio_factor) {
  if (!(dist1 > 0.0) || !(dist2 > 0.0)) return false;
  const double ratio_dist = dist2 / dist1;
  const double ratio_octave = scale1 / scale2;
  return !(ratio_dist * ratio_factor < ratio_octave || ratio_dist > ratio_octave * ratio_factor);
}

const char* to_string(PointCheck check) {
  switch (check) {
    case PointCheck::kOk:
      return "ok";
    case PointCheck::kLowParallax:
      return "low parallax";
    case PointCheck::kNotTriangulable:
      return "not triangulable";
    case PointCheck::kBehindCamera:
      return "behind camera";
    case PointCheck::kReprojection:
      return "reprojection error";
    case PointCheck::kScaleInconsistent:
      return "scale inconsistent";
  }
  return "unknown";
}

PointCheck check_new_point(const PinholeCamera& camera, const TriangulationView& view1,
                           const TriangulationView& view2, const TriangulationParams& params,
                           Eigen::Vector3d* p_w) {
  const Eigen::Vector2d xn1 = normalised_coordinates(camera, view1.uv);
  const Eigen::Vector2d xn2 = normalised_coordinates(camera, view2.uv);
  const double cos_rays = ray_parallax_cosine(view1.T_cw, view2.T_cw, xn1, xn2);
  const double cos_stereo = std::min(view1.cos_stereo, view2.cos_stereo);
  const bool parallax = cos_stereo <= 1.0 ? parallax_ok_with_depth(cos_rays, cos_stereo)
                                          : parallax_ok(cos_rays, params.max_parallax_cosine);
  if (!parallax) return PointCheck::kLowParallax;

  const std::optional<Eigen::Vector3d> p = triangulate_dlt(view1.T_cw, view2.T_cw, xn1, xn2);
  if (!p) return PointCheck::kNotTriangulable;
  if (!in_front(view1.T_cw, *p) || !in_front(view2.T_cw, *p)) return PointCheck::kBehindCamera;
  if (!reprojection_ok(camera, view1.T_cw, *p, view1.uv, view1.sigma2, params.chi2_threshold) ||
      !reprojection_ok(camera, view2.T_cw, *p, view2.uv, view2.sigma2, params.chi2_threshold)) {
    return PointCheck::kReprojection;
  }
  const Eigen::Vector3d c1 = view1.T_cw.inverse().translation();
  const Eigen::Vector3d c2 = view2.T_cw.inverse().translation();
  if (!scale_consistent((*p - c1).norm(), (*p - c2).norm(), view1.scale, view2.scale,
                        params.ratio_factor)) {
    return PointCheck::kScaleInconsistent;
  }
  if (p_w != nullptr) *p_w = *p;
  return PointCheck::kOk;
}

}  // namespace motslam
