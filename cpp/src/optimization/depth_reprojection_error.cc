#include "motslam/optimization/depth_reprojection_error.h"

#include "motslam/optimization/se3_manifold.h"

namespace motslam {

bool DepthReprojectionError::Evaluate(double const* const* parameters, double* residuals,
                                      double** jacobians) const {
  return evaluate_through_tangent<3, 2>(*this, {true, false}, parameters, residuals, jacobians);
}

bool DepthReprojectionError::evaluate_tangent(double const* const* parameters, double* residuals,
                                              double** jacobians) const {
  const SE3 T_cw = SE3Manifold::from_params(parameters[0]);
  const Eigen::Map<const Eigen::Vector3d> p_w(parameters[1]);
  const Eigen::Vector3d p_c = T_cw * Eigen::Vector3d(p_w);
  const bool want = jacobians != nullptr && (jacobians[0] != nullptr || jacobians[1] != nullptr);
  Eigen::Matrix<double, 2, 3> J_uv;
  if (!detail::weighted_reprojection(camera_, uv_, inv_sigma_, p_c, residuals,
                                     want ? &J_uv : nullptr)) {
    return false;
  }
  // u_r' = u' - bf / z', and residuals[0] = inv_sigma (u - u').
  const double iz = 1.0 / p_c.z();
  residuals[2] = residuals[0] + inv_sigma_ * (ur_ - uv_.x() + bf_ * iz);
  if (!want) return true;
  Eigen::Matrix<double, 3, 3> J_pc;
  J_pc.topRows<2>() = J_uv;
  J_pc.row(2) = J_uv.row(0);
  J_pc(2, 2) -= inv_sigma_ * bf_ * iz * iz;
  const Eigen::Matrix3d J_pw = J_pc * T_cw.rotation();  // d r / d p_w
  if (jacobians[0] != nullptr) {
    Eigen::Map<Eigen::Matrix<double, 3, 6, Eigen::RowMajor>> J_pose(jacobians[0]);
    J_pose = pose_tangent_jacobian<3>(J_pw, p_w);
  }
  if (jacobians[1] != nullptr) {
    Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> J(jacobians[1]);
    J = J_pw;
  }
  return true;
}

}  // namespace motslam
