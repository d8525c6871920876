#pragma once

// Background reprojection residuals: a world point p_w seen at pixel z by a camera at T_cw,
//   e_bg = inv_sigma * (z - pi(K T_cw p_w)),
// with inv_sigma = 1 / sigma of the keypoint's pyramid level (sqrt of octave_inv_sigma2), so
// |e_bg|^2 is ORB-SLAM's chi-square e^T (I / sigma^2) e. A robust loss is the caller's choice,
// e.g. new ceres::HuberLoss(std::sqrt(kChi2TwoDof)). Conventions: cost_functions.h.

#include <ceres/ceres.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "motslam/geometry/camera.h"
#include "motslam/optimization/cost_functions.h"

namespace motslam {

/// e_bg over the blocks (T_cw: 7, p_w: 3) with analytic Jacobians.
class ReprojectionError final : public ceres::SizedCostFunction<2, 7, 3>, public TangentCostFunction {
 public:
  ReprojectionError(const PinholeCamera& camera, const Eigen::Vector2d& uv, double inv_sigma = 1.0)
      : camera_(camera), uv_(uv), inv_sigma_(inv_sigma) {}
  /// The cost function for a keypoint at pixel `uv` with weight `inv_sigma` (1/pixels).
  static ceres::CostFunction* Create(const PinholeCamera& camera, const Eigen::Vector2d& uv,
                                     double inv_sigma = 1.0) {
    return new ReprojectionError(camera, uv, inv_sigma);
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

/// e_bg over the block (T_cw: 7) alone, the world point held constant (tracking).
class PoseOnlyReprojectionError final : public ceres::SizedCostFunction<2, 7> {
 public:
  PoseOnlyReprojectionError(const PinholeCamera& camera, const Eigen::Vector2d& uv,
                            const Eigen::Vector3d& p_w, double inv_sigma = 1.0)
      : camera_(camera), uv_(uv), p_w_(p_w), inv_sigma_(inv_sigma) {}
  static ceres::CostFunction* Create(const PinholeCamera& camera, const Eigen::Vector2d& uv,
                                     const Eigen::Vector3d& p_w, double inv_sigma = 1.0) {
    return new PoseOnlyReprojectionError(camera, uv, p_w, inv_sigma);
  }
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  PinholeCamera camera_;
  Eigen::Vector2d uv_;
  Eigen::Vector3d p_w_;
  double inv_sigma_;
};

namespace detail {

/// Shared body of the automatically differentiated residuals: `pose` holds 7 ambient
/// parameters of T_ab, `p_b` a point in frame b; writes inv_sigma * (uv - pi(K T_ab p_b)).
template <typename T>
bool reproject(const PinholeCamera& cam, const Eigen::Vector2d& uv, double inv_sigma,
               const T* pose, const Eigen::Matrix<T, 3, 1>& p_b, T* residual) {
  const Eigen::Quaternion<T> q = Eigen::Map<const Eigen::Quaternion<T>>(pose).normalized();
  const Eigen::Matrix<T, 3, 1> p_a = q * p_b + Eigen::Map<const Eigen::Matrix<T, 3, 1>>(pose + 4);
  if (!(p_a.z() > T(kMinReprojectionDepth))) return false;
  const T u = T(cam.fx()) * p_a.x() / p_a.z() + T(cam.cx());
  const T v = T(cam.fy()) * p_a.y() / p_a.z() + T(cam.cy());
  residual[0] = T(inv_sigma) * (T(uv.x()) - u);
  residual[1] = T(inv_sigma) * (T(uv.y()) - v);
  return true;
}

}  // namespace detail

/// The same e_bg over (T_cw: 7, p_w: 3), differentiated by ceres::AutoDiffCostFunction: the
/// reference the analytic version is checked and timed against.
struct ReprojectionErrorAutoDiff {
  PinholeCamera camera;
  Eigen::Vector2d uv;
  double inv_sigma = 1.0;

  template <typename T>
  bool operator()(const T* T_cw, const T* p_w, T* residual) const {
    return detail::reproject(camera, uv, inv_sigma, T_cw,
                             Eigen::Matrix<T, 3, 1>(Eigen::Map<const Eigen::Matrix<T, 3, 1>>(p_w)),
                             residual);
  }
  static ceres::CostFunction* Create(const PinholeCamera& camera, const Eigen::Vector2d& uv,
                                     double inv_sigma = 1.0) {
    return new ceres::AutoDiffCostFunction<ReprojectionErrorAutoDiff, 2, 7, 3>(
        new ReprojectionErrorAutoDiff{camera, uv, inv_sigma});
  }
};

/// Pose-only e_bg over (T_cw: 7), differentiated by ceres::AutoDiffCostFunction.
struct PoseOnlyReprojectionErrorAutoDiff {
  PinholeCamera camera;
  Eigen::Vector2d uv;
  Eigen::Vector3d p_w;
  double inv_sigma = 1.0;

  template <typename T>
  bool operator()(const T* T_cw, T* residual) const {
    return detail::reproject(camera, uv, inv_sigma, T_cw, p_w.cast<T>().eval(), residual);
  }
  static ceres::CostFunction* Create(const PinholeCamera& camera, const Eigen::Vector2d& uv,
                                     const Eigen::Vector3d& p_w, double inv_sigma = 1.0) {
    return new ceres::AutoDiffCostFunction<PoseOnlyReprojectionErrorAutoDiff, 2, 7>(
        new PoseOnlyReprojectionErrorAutoDiff{camera, uv, p_w, inv_sigma});
  }
};

}  // namespace motslam
