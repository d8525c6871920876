#pragma once

// Shared conventions of the motslam Ceres residuals (reprojection_error.h,
// object_reprojection_error.h, pose_prior.h).
//
// Pose parameter blocks are 7 doubles [qx, qy, qz, qw, tx, ty, tz] (SE3Manifold's ambient
// layout) and must be given SE3Manifold in the problem (right-multiplicative update
// T * exp(delta), delta = [v, omega]). Which transform a block holds is part of each residual's
// name: camera blocks hold T_cw (world -> camera, as ORB-SLAM optimises), object blocks hold
// T_wo (object -> world). Point blocks are 3 doubles in the frame their name says (p_w, p_o).
//
// Analytic cost functions return Jacobians with respect to the 7 ambient parameters, as Ceres
// requires; they are obtained exactly from the tangent Jacobian through lift_pose_jacobian (see
// there), so Ceres' product with SE3Manifold::PlusJacobian gives back the tangent Jacobian.

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "motslam/geometry/camera.h"
#include "motslam/geometry/chi_square.h"
#include "motslam/geometry/so3.h"

namespace motslam {

/// Points closer to the camera than this (z in metres, camera frame) make a reprojection
/// residual fail to evaluate (Ceres then rejects the step).
inline constexpr double kMinReprojectionDepth = 1e-6;

/// Writes the ambient Jacobian (Rows x 7, row-major, Ceres' layout) of a residual whose Jacobian
/// with respect to the SE3Manifold tangent [v, omega] at pose `x` (7 ambient doubles) is
/// `J_tangent` (Rows x 6).
///
/// The residuals read the quaternion normalised, so they are constant along the ambient
/// direction (q, 0); SE3Manifold's MinusJacobian M is zero along that direction and satisfies
/// M * PlusJacobian = I. Hence J_tangent * M is the exact ambient derivative, and Ceres'
/// J_ambient * PlusJacobian returns J_tangent. M = [[0, R^T], [2 (w I - hat(q_v)), -2 q_v, 0]].
template <int Rows>
void lift_pose_jacobian(const double* x, const Eigen::Matrix<double, Rows, 6>& J_tangent,
                        double* J_ambient) {
  const Eigen::Quaterniond q = Eigen::Map<const Eigen::Quaterniond>(x).normalized();
  Eigen::Map<Eigen::Matrix<double, Rows, 7, Eigen::RowMajor>> J(J_ambient);
  const Eigen::Matrix3d Jq_vec = 2.0 * (q.w() * Eigen::Matrix3d::Identity() - SO3::hat(q.vec()));
  const Eigen::Matrix<double, Rows, 3> J_omega = J_tangent.template rightCols<3>();
  J.template leftCols<3>() = J_omega * Jq_vec;
  J.col(3) = J_omega * (-2.0 * q.vec());
  J.template rightCols<3>() =
      J_tangent.template leftCols<3>() * q.toRotationMatrix().transpose();
}

/// The tangent Jacobian (Rows x 6) of a residual with respect to a pose T that maps a point p
/// of its source frame, given J_src, the residual's Jacobian with respect to p: a right
/// perturbation T exp([v, omega]) moves T p by R v - R hat(p) omega, so the Jacobian is
/// [J_src, -J_src hat(p)].
template <int Rows>
Eigen::Matrix<double, Rows, 6> pose_tangent_jacobian(const Eigen::Matrix<double, Rows, 3>& J_src,
                                                     const Eigen::Vector3d& p) {
  Eigen::Matrix<double, Rows, 6> J;
  J.template leftCols<3>() = J_src;
  J.template rightCols<3>() = -J_src * SO3::hat(p);
  return J;
}

/// A cost function that also gives its pose blocks' Jacobians in the SE3Manifold tangent. The
/// built-in bundle solver (bundle_problem.h) reads them, which spares the lift to the 7 ambient
/// parameters and Ceres' product that takes it back.
class TangentCostFunction {
 public:
  virtual ~TangentCostFunction() = default;
  /// As ceres::CostFunction::Evaluate, but the Jacobian of a pose block is rows x 6 (row-major)
  /// with respect to the tangent [v, omega]; a point block's is rows x 3, as Ceres'.
  virtual bool evaluate_tangent(double const* const* parameters, double* residuals,
                                double** jacobians) const = 0;
};

/// Ceres' Evaluate from evaluate_tangent: the pose blocks' Jacobians lifted to the ambient
/// parameters (lift_pose_jacobian). `is_pose` says which of the Blocks blocks are poses.
template <int Rows, int Blocks>
bool evaluate_through_tangent(const TangentCostFunction& cost, const bool (&is_pose)[Blocks],
                              double const* const* parameters, double* residuals,
                              double** jacobians) {
  if (jacobians == nullptr) return cost.evaluate_tangent(parameters, residuals, nullptr);
  double tangent[Blocks][Rows * 6];
  double* out[Blocks];
  for (int k = 0; k < Blocks; ++k) {
    out[k] = jacobians[k] == nullptr ? nullptr : is_pose[k] ? tangent[k] : jacobians[k];
  }
  if (!cost.evaluate_tangent(parameters, residuals, out)) return false;
  for (int k = 0; k < Blocks; ++k) {
    if (jacobians[k] == nullptr || !is_pose[k]) continue;
    const Eigen::Map<const Eigen::Matrix<double, Rows, 6, Eigen::RowMajor>> J(tangent[k]);
    lift_pose_jacobian<Rows>(parameters[k], J, jacobians[k]);
  }
  return true;
}

namespace detail {

/// Writes inv_sigma * (uv - project(p_c)) and, when J_pc is not null, its derivative with
/// respect to the camera-frame point p_c. Returns false (nothing written) unless
/// p_c.z() > kMinReprojectionDepth.
bool weighted_reprojection(const PinholeCamera& camera, const Eigen::Vector2d& uv,
                           double inv_sigma, const Eigen::Vector3d& p_c, double* residuals,
                           Eigen::Matrix<double, 2, 3>* J_pc);

}  // namespace detail

}  // namespace motslam
