#pragma once

// Foreground (object) reprojection residual: a point p_o fixed in an object's frame, the object
// at T_wo, seen at pixel z by a camera at T_cw,
//   e_fg = inv_sigma * (z - pi(K T_cw T_wo p_o)).
// Weighting and robust loss as for e_bg (reprojection_error.h); conventions: cost_functions.h.

#include <ceres/ceres.h>

#include <Eigen/Core>

#include "motslam/geometry/camera.h"
#include "motslam/optimization/cost_functions.h"
#include "motslam/optimization/reprojection_error.h"

namespace motslam {

/// e_fg over the blocks (T_cw: 7, T_wo: 7, p_o: 3) with analytic Jacobians.
class ObjectReprojectionError final : public ceres::SizedCostFunction<2, 7, 7, 3>, public TangentCostFunction {
 public:
  ObjectReprojectionError(const PinholeCamera& camera, const Eigen::Vector2d& uv,
                          double inv_sigma = 1.0)
      : camera_(camera), uv_(uv), inv_sigma_(inv_sigma) {}
  static ceres::CostFunction* Create(const PinholeCamera& camera, const Eigen::Vector2d& uv,
                                     double inv_sigma = 1.0) {
    return new ObjectReprojectionError(camera, uv, inv_sigma);
  }
  /// Fails (returns false) when the point is not in front of the camera.
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;
  bool evaluate_tangent(double const* const* parameters, double* residuals,
                        double** jacobians) const override;

 private:
  PinholeCamera camera_;
  Eigen::Vector2d uv_;
  double inv_sigma_;
};

/// The same e_fg differentiated by ceres::AutoDiffCostFunction (reference for the tests).
struct ObjectReprojectionErrorAutoDiff {
  PinholeCamera camera;
  Eigen::Vector2d uv;
  double inv_sigma = 1.0;

  template <typename T>
  bool operator()(const T* T_cw, const T* T_wo, const T* p_o, T* residual) const {
    const Eigen::Quaternion<T> q_wo = Eigen::Map<const Eigen::Quaternion<T>>(T_wo).normalized();
    const Eigen::Matrix<T, 3, 1> p_w = q_wo * Eigen::Map<const Eigen::Matrix<T, 3, 1>>(p_o) +
                                       Eigen::Map<const Eigen::Matrix<T, 3, 1>>(T_wo + 4);
    return detail::reproject(camera, uv, inv_sigma, T_cw, p_w, residual);
  }
  static ceres::CostFunction* Create(const PinholeCamera& camera, const Eigen::Vector2d& uv,
                                     double inv_sigma = 1.0) {
    return new ceres::AutoDiffCostFunction<ObjectReprojectionErrorAutoDiff, 2, 7, 7, 3>(
        new ObjectReprojectionErrorAutoDiff{camera, uv, inv_sigma});
  }
};

}  // namespace motslam
