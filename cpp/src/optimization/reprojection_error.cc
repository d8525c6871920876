#include "motslam/optimization/reprojection_error.h"

#include "motslam/optimization/se3_manifold.h"

namespace motslam {

bool ReprojectionError::Evaluate(double const* const* parameters, double* residuals,
                                 double** jacobians) const {
  return evaluate_through_tangent<2, 2>(*this, {true, false}, parameters, residuals, jacobians);
}

bool ReprojectionError::evaluate_tangent(double const* const* parameters, double* residuals,
                                         double** jacobians) const {
  const SE3 T_cw = SE3Manifold::from_params(parameters[0]);
  const Eigen::Map<const Eigen::Vector3d> p_w(parameters[1]);
  const Eigen::Vector3d p_c = T_cw * Eigen::Vector3d(p_w);
  const bool want = jacobians != nullptr && (jacobians[0] != nullptr || jacobians[1] != nullptr);
  Eigen::Matrix<double, 2, 3> J_pc;
  if (!detail::weighted_reprojection(camera_, uv_, inv_sigma_, p_c, residuals, want ? &J_pc : nullptr)) {
    return false;
  }
  if (!want) return true;
  const Eigen::Matrix<double, 2, 3> J_pw = J_pc * T_cw.rotation();  // d r / d p_w
  if (jacobians[0] != nullptr) {
    Eigen::Map<Eigen::Matrix<double, 2, 6, Eigen::RowMajor>> J_pose(jacobians[0]);
    J_pose = pose_tangent_jacobian<2>(J_pw, p_w);
  }
  if (jacobians[1] != nullptr) {
    Eigen::Map<Eigen::Matrix<double, 2, 3, Eigen::RowMajor>> J(jacobians[1]);
    J = J_pw;
  }
  return true;
}

bool PoseOnlyReprojectionError::Evaluate(double const* const* parameters, double* residuals,
                                         double** jacobians) const {
  const SE3 T_cw = SE3Manifold::from_params(parameters[0]);
  const Eigen::Vector3d p_c = T_cw * p_w_;
  const bool want = jacobians != nullptr && jacobians[0] != nullptr;
  Eigen::Matrix<double, 2, 3> J_pc;
  if (!detail::weighted_reprojection(camera_, uv_, inv_sigma_, p_c, residuals, want ? &J_pc : nullptr)) {
    return false;
  }
  if (want) {
    const Eigen::Matrix<double, 2, 3> J_pw = J_pc * T_cw.rotation();
    lift_pose_jacobian<2>(parameters[0], pose_tangent_jacobian<2>(J_pw, p_w_), jacobians[0]);
  }
  return true;
}

}  // namespace motslam
