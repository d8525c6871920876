#include "motslam/optimization/pose_prior.h"

#include <cmath>
#include <stdexcept>

#include "motslam/optimization/cost_functions.h"
#include "motslam/optimization/se3_manifold.h"

namespace motslam {

namespace {

// Q(v, omega), the top-right block of the left Jacobian of SE(3) (Barfoot's notation, rho = v,
// phi = omega): Q = sum_{n,m >= 0} hat(omega)^n hat(v) hat(omega)^m / (n + m + 2)!.
Eigen::Matrix3d se3_left_jacobian_q(const Eigen::Vector3d& v, const Eigen::Vector3d& omega) {
  const Eigen::Matrix3d V = SO3::hat(v);
  const Eigen::Matrix3d W = SO3::hat(omega);
  const double theta2 = omega.squaredNorm();
  const double theta = std::sqrt(theta2);
  if (theta < 0.1) {
    // The series up to n + m = 6; the first term left out is below 3e-12 |v| here.
    Eigen::Matrix3d Wn[7];
    Wn[0].setIdentity();
    for (int k = 1; k < 7; ++k) Wn[k] = W * Wn[k - 1];
    Eigen::Matrix3d Q = Eigen::Matrix3d::Zero();
    double fact = 1.0;  // (n + m + 2)!
    for (int order = 0; order <= 6; ++order) {
      fact *= (order == 0) ? 2.0 : (order + 2.0);
      Eigen::Matrix3d term = Eigen::Matrix3d::Zero();
      for (int n = 0; n <= order; ++n) term += Wn[n] * V * Wn[order - n];
      Q += term / fact;
    }
    return Q;
  }
  const double s = std::sin(theta), c = std::cos(theta);
  const double c1 = (theta - s) / (theta2 * theta);
  const double c2 = (theta2 + 2.0 * c - 2.0) / (2.0 * theta2 * theta2);
  const double c3 = (2.0 * theta - 3.0 * s + theta * c) / (2.0 * theta2 * theta2 * theta);
  const Eigen::Matrix3d WV = W * V, VW = V * W, WVW = W * V * W;
  return 0.5 * V + c1 * (WV + VW + WVW) + c2 * (W * WV + VW * W - 3.0 * WVW) +
         c3 * (WVW * W + W * WVW);
}

}  // namespace

Matrix6d se3_right_jacobian_inverse(const SE3::Tangent& xi) {
  // J_r(xi) = J_l(-xi) and J_l = [[J, Q], [0, J]], so J_l^-1 = [[J^-1, -J^-1 Q J^-1], [0, J^-1]].
  const Eigen::Vector3d v = -xi.head<3>();
  const Eigen::Vector3d omega = -xi.tail<3>();
  const Eigen::Matrix3d Jinv = SE3::so3_left_jacobian_inverse(omega);
  Matrix6d out = Matrix6d::Zero();
  out.topLeftCorner<3, 3>() = Jinv;
  out.bottomRightCorner<3, 3>() = Jinv;
  out.topRightCorner<3, 3>() = -Jinv * se3_left_jacobian_q(v, omega) * Jinv;
  return out;
}

Matrix6d pose_sqrt_information(double sigma_translation, double sigma_rotation) {
  if (!(sigma_translation > 0.0) || !(sigma_rotation > 0.0)) {
    throw std::invalid_argument(
        "pose_sqrt_information: sigma_translation and sigma_rotation must be > 0");
  }
  Matrix6d S = Matrix6d::Zero();
  S.diagonal().head<3>().setConstant(1.0 / sigma_translation);
  S.diagonal().tail<3>().setConstant(1.0 / sigma_rotation);
  return S;
}

bool SE3PriorError::Evaluate(double const* const* parameters, double* residuals,
                             double** jacobians) const {
  const SE3 T = SE3Manifold::from_params(parameters[0]);
  const SE3::Tangent xi = (T_meas_inv_ * T).log();
  Eigen::Map<SE3::Tangent> r(residuals);
  r = sqrt_information_ * xi;
  if (jacobians != nullptr && jacobians[0] != nullptr) {
    // log(E exp(d)) = xi + J_r^-1(xi) d.
    const Matrix6d J = sqrt_information_ * se3_right_jacobian_inverse(xi);
    lift_pose_jacobian<6>(parameters[0], J, jacobians[0]);
  }
  return true;
}

bool ConstantVelocityError::Evaluate(double const* const* parameters, double* residuals,
                                     double** jacobians) const {
  const SE3 A = SE3Manifold::from_params(parameters[0]);
  const SE3 B = SE3Manifold::from_params(parameters[1]);
  const SE3 C = SE3Manifold::from_params(parameters[2]);
  const SE3 B_inv = B.inverse();
  const SE3 N = B_inv * C;    // motion k1 -> k2
  const SE3 E = B_inv * A * N;  // (B^-1 A)(B^-1 C) = (A^-1 B)^-1 (B^-1 C)
  const SE3::Tangent xi = E.log();
  Eigen::Map<SE3::Tangent> r(residuals);
  r = sqrt_information_ * xi;
  if (jacobians == nullptr) return true;
  const Matrix6d SJ = sqrt_information_ * se3_right_jacobian_inverse(xi);
  // E(A exp(a)) = E exp(Ad_{N^-1} a); E(C exp(c)) = E exp(c);
  // E(B exp(b)) = exp(-b) B^-1 A exp(-b) N = E exp(-(Ad_{E^-1} + Ad_{N^-1}) b) to first order.
  const Matrix6d Ad_N_inv = N.inverse().adjoint();
  if (jacobians[0] != nullptr) {
    lift_pose_jacobian<6>(parameters[0], (SJ * Ad_N_inv).eval(), jacobians[0]);
  }
  if (jacobians[1] != nullptr) {
    lift_pose_jacobian<6>(parameters[1], (-SJ * (E.inverse().adjoint() + Ad_N_inv)).eval(),
                          jacobians[1]);
  }
  if (jacobians[2] != nullptr) lift_pose_jacobian<6>(parameters[2], SJ, jacobians[2]);
  return true;
}

}  // namespace motslam
