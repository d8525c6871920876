#include "motslam/optimization/reprojection_error.h"

#include "motslam/optimization/se3_manifold.h"

namespace motslam {

namespace {

// d residual / d tangent of T_cw: J_pc [R, -R hat(p_w)].
Eigen::Matrix<double, 2, 6> pose_tangent_jacobian(const Eigen::Matrix<double, 2, 3>& J_pc,
                                                  const Eigen::Matrix3d& R,
                                                  const Eigen::Vector3d& p_w) {
  Eigen::Matrix<double, 2, 6> J;
  J.leftCols<3>() = J_pc * R;
  J.rightCols<3>() = -J.leftCols<3>() * SO3::hat(p_w);
  return J;
}

}  // namespace

bool ReprojectionError::Evaluate(double const* const* parameters, double* residuals,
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
  const Eigen::Matrix3d R = T_cw.rotation();
  if (jacobians[0] != nullptr) {
    lift_pose_jacobian<2>(parameters[0], pose_tangent_jacobian(J_pc, R, p_w), jacobians[0]);
  }
  if (jacobians[1] != nullptr) {
    Eigen::Map<Eigen::Matrix<double, 2, 3, Eigen::RowMajor>> J(jacobians[1]);
    J = J_pc * R;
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
    lift_pose_jacobian<2>(parameters[0], pose_tangent_jacobian(J_pc, T_cw.rotation(), p_w_),
                          jacobians[0]);
  }
  return true;
}

}  // namespace motslam
