#pragma once

// Priors on SE3 pose blocks (the optional ablations of the object bundle adjustment):
//   SE3PriorError:         r = S log(T_meas^-1 T)                               (6)
//   ConstantVelocityError: r = S log((T_k^-1 T_k1)^-1 (T_k1^-1 T_k2))            (6)
// with S a 6x6 square-root information matrix in the tangent order [v, omega] of SE3::log.
// Used on object poses the blocks hold T_wo (object -> world); then T_k^-1 T_k1 is the object's
// motion over one step in its own frame and the velocity prior asks for equal consecutive
// motions. Conventions of the blocks: cost_functions.h. Analytic Jacobians.

#include <ceres/ceres.h>

#include <Eigen/Core>

#include "motslam/geometry/se3.h"

namespace motslam {

using Matrix6d = Eigen::Matrix<double, 6, 6>;

/// Inverse of the right Jacobian of SE(3) at xi = [v, omega] (|omega| < 2 pi):
/// log(exp(xi) exp(d)) = xi + J_r^-1(xi) d + O(|d|^2).
Matrix6d se3_right_jacobian_inverse(const SE3::Tangent& xi);

/// Diagonal square-root information for independent errors of sigma_translation (metres, on v)
/// and sigma_rotation (radians, on omega); throws std::invalid_argument unless both are > 0.
Matrix6d pose_sqrt_information(double sigma_translation, double sigma_rotation);

/// r = S log(T_meas^-1 T) over one pose block (7) holding T (e.g. T_wo).
class SE3PriorError final : public ceres::SizedCostFunction<6, 7> {
 public:
  SE3PriorError(const SE3& T_meas, const Matrix6d& sqrt_information)
      : T_meas_inv_(T_meas.inverse()), sqrt_information_(sqrt_information) {}
  static ceres::CostFunction* Create(const SE3& T_meas, const Matrix6d& sqrt_information) {
    return new SE3PriorError(T_meas, sqrt_information);
  }
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  SE3 T_meas_inv_;
  Matrix6d sqrt_information_;
};

/// r = S log((T_k^-1 T_k1)^-1 (T_k1^-1 T_k2)) over three consecutive pose blocks (7, 7, 7)
/// holding T_k, T_k1, T_k2 (e.g. an object's T_wo at keyframes k, k+1, k+2). Zero when the
/// motion from k1 to k2 repeats the motion from k to k1.
class ConstantVelocityError final : public ceres::SizedCostFunction<6, 7, 7, 7> {
 public:
  explicit ConstantVelocityError(const Matrix6d& sqrt_information)
      : sqrt_information_(sqrt_information) {}
  static ceres::CostFunction* Create(const Matrix6d& sqrt_information) {
    return new ConstantVelocityError(sqrt_information);
  }
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  Matrix6d sqrt_information_;
};

}  // namespace motslam
