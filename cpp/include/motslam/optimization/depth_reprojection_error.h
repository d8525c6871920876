#pragma once

// ORB-SLAM's stereo / RGB-D residual: a keypoint at (u, v) with measured depth d is treated as a
// rectified stereo observation (u, v, u_r) with u_r = u - bf / d for a virtual baseline b, so
//   e = inv_sigma * ([u, v, u - bf / d] - [u', v', u' - bf / z']),  (u', v') = pi(K T_cw p_w),
// z' the point's depth in the camera. The third component keeps the depth measurement in the
// bundle adjustment (monocular residuals alone let the scale of new points drift). Its
// chi-square threshold is kChi2ThreeDof (chi_square.h).

#include <ceres/ceres.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "motslam/geometry/camera.h"
#include "motslam/geometry/chi_square.h"
#include "motslam/optimization/cost_functions.h"

namespace motslam {

/// e over (T_cw: 7, p_w: 3) with analytic Jacobians.
class DepthReprojectionError final : public ceres::SizedCostFunction<3, 7, 3>, public TangentCostFunction {
 public:
  DepthReprojectionError(const PinholeCamera& camera, const Eigen::Vector2d& uv, double depth,
                         double bf, double inv_sigma = 1.0)
      : camera_(camera), uv_(uv), ur_(uv.x() - bf / depth), bf_(bf), inv_sigma_(inv_sigma) {}
  /// The cost function for a keypoint at pixel `uv` with measured depth `depth` (m, > 0),
  /// `bf` = fx * virtual baseline and weight `inv_sigma` (1/pixels).
  static ceres::CostFunction* Create(const PinholeCamera& camera, const Eigen::Vector2d& uv,
                                     double depth, double bf, double inv_sigma = 1.0) {
    return new DepthReprojectionError(camera, uv, depth, bf, inv_sigma);
  }
  /// Fails (returns false) when the point is not in front of the camera.
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;
  bool evaluate_tangent(double const* const* parameters, double* residuals,
                        double** jacobians) const override;

 private:
  PinholeCamera camera_;
  Eigen::Vector2d uv_;
  double ur_;  ///< the virtual right image's u: u - bf / depth
  double bf_;
  double inv_sigma_;
};

/// The same e, differentiated by ceres::AutoDiffCostFunction: the reference the analytic
/// version is checked and timed against.
struct DepthReprojectionErrorAutoDiff {
  PinholeCamera camera;
  Eigen::Vector2d uv;
  double depth;
  double bf;
  double inv_sigma = 1.0;

  template <typename T>
  bool operator()(const T* T_cw, const T* p_w, T* residual) const {
    const Eigen::Quaternion<T> q = Eigen::Map<const Eigen::Quaternion<T>>(T_cw).normalized();
    const Eigen::Matrix<T, 3, 1> p_c =
        q * Eigen::Map<const Eigen::Matrix<T, 3, 1>>(p_w) +
        Eigen::Map<const Eigen::Matrix<T, 3, 1>>(T_cw + 4);
    if (!(p_c.z() > T(kMinReprojectionDepth))) return false;
    const T inv_z = T(1.0) / p_c.z();
    const T u = T(camera.fx()) * p_c.x() * inv_z + T(camera.cx());
    const T v = T(camera.fy()) * p_c.y() * inv_z + T(camera.cy());
    const T ur = u - T(bf) * inv_z;
    residual[0] = T(inv_sigma) * (T(uv.x()) - u);
    residual[1] = T(inv_sigma) * (T(uv.y()) - v);
    residual[2] = T(inv_sigma) * (T(uv.x() - bf / depth) - ur);
    return true;
  }

  static ceres::CostFunction* Create(const PinholeCamera& camera, const Eigen::Vector2d& uv,
                                     double depth, double bf, double inv_sigma = 1.0) {
    return new ceres::AutoDiffCostFunction<DepthReprojectionErrorAutoDiff, 3, 7, 3>(
        new DepthReprojectionErrorAutoDiff{camera, uv, depth, bf, inv_sigma});
  }
};

}  // namespace motslam
