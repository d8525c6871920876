#include "motslam/optimization/object_reprojection_error.h"

#include "motslam/optimization/se3_manifold.h"

namespace motslam {

bool ObjectReprojectionError::Evaluate(double const* const* parameters, double* residuals,
                                       double** jacobians) const {
  return evaluate_through_tangent<2, 3>(*this, {true, true, false}, parameters, residuals,
                                        jacobians);
}

bool ObjectReprojectionError::evaluate_tangent(double const* const* parameters, double* residuals,
                                               double** jacobians) const {
  const SE3 T_cw = SE3Manifold::from_params(parameters[0]);
  const SE3 T_wo = SE3Manifold::from_params(parameters[1]);
  const Eigen::Vector3d p_o = Eigen::Map<const Eigen::Vector3d>(parameters[2]);
  const Eigen::Vector3d p_w = T_wo * p_o;
  const Eigen::Vector3d p_c = T_cw * p_w;
  const bool want = jacobians != nullptr &&
                    (jacobians[0] != nullptr || jacobians[1] != nullptr || jacobians[2] != nullptr);
  Eigen::Matrix<double, 2, 3> J_pc;
  if (!detail::weighted_reprojection(camera_, uv_, inv_sigma_, p_c, residuals,
                                     want ? &J_pc : nullptr)) {
    return false;
  }
  if (!want) return true;
  // p_c = R_cw (R_wo p_o + t_wo) + t_cw: T_cw moves p_w, T_wo moves p_o.
  const Eigen::Matrix<double, 2, 3> J_pw = J_pc * T_cw.rotation();  // d r / d p_w
  if (jacobians[0] != nullptr) {
    Eigen::Map<Eigen::Matrix<double, 2, 6, Eigen::RowMajor>> J_pose(jacobians[0]);
    J_pose = pose_tangent_jacobian<2>(J_pw, p_w);
  }
  const Eigen::Matrix<double, 2, 3> J_po = J_pw * T_wo.rotation();  // d r / d p_o
  if (jacobians[1] != nullptr) {
    Eigen::Map<Eigen::Matrix<double, 2, 6, Eigen::RowMajor>> J_pose(jacobians[1]);
    J_pose = pose_tangent_jacobian<2>(J_po, p_o);
  }
  if (jacobians[2] != nullptr) {
    Eigen::Map<Eigen::Matrix<double, 2, 3, Eigen::RowMajor>> J(jacobians[2]);
    J = J_po;
  }
  return true;
}

}  // namespace motslam
