#include "motslam/optimization/se3_manifold.h"

#include <Eigen/Geometry>

namespace motslam {

void SE3Manifold::to_params(const SE3& T, double* params) {
  Eigen::Map<Eigen::Matrix<double, 4, 1>> q(params);
  Eigen::Map<Eigen::Vector3d> t(params + 4);
  q = T.so3().quaternion().coeffs();
  t = T.translation();
}

SE3 SE3Manifold::from_params(const double* params) {
  const Eigen::Map<const Eigen::Quaterniond> q(params);
  const Eigen::Map<const Eigen::Vector3d> t(params + 4);
  return SE3(SO3(Eigen::Quaterniond(q)), t);
}

bool SE3Manifold::Plus(const double* x, const double* delta, double* x_plus_delta) const {
  const Eigen::Map<const SE3::Tangent> d(delta);
  to_params(from_params(x) * SE3::exp(d), x_plus_delta);
  return true;
}

bool SE3Manifold::PlusJacobian(const double* x, double* jacobian) const {
  // T exp(d) = (R exp(omega), R V(omega) v + t): to first order q' = q (x) [omega/2, 1] and
  // t' = t + R v.
  const Eigen::Map<const Eigen::Quaterniond> qm(x);
  const Eigen::Quaterniond q = qm.normalized();
  Eigen::Map<Eigen::Matrix<double, kAmbient, kTangent, Eigen::RowMajor>> J(jacobian);
  J.setZero();
  // d vec(q (x) p)/d vec(p) = w I + hat(q_v); d w(q (x) p)/d vec(p) = -q_v^T.
  J.block<3, 3>(0, 3) = 0.5 * (q.w() * Eigen::Matrix3d::Identity() + SO3::hat(q.vec()));
  J.block<1, 3>(3, 3) = -0.5 * q.vec().transpose();
  J.block<3, 3>(4, 0) = q.toRotationMatrix();
  return true;
}

bool SE3Manifold::Minus(const double* y, const double* x, double* y_minus_x) const {
  Eigen::Map<SE3::Tangent> d(y_minus_x);
  d = (from_params(x).inverse() * from_params(y)).log();
  return true;
}

bool SE3Manifold::MinusJacobian(const double* x, double* jacobian) const {
  // Near y = x: omega ~ 2 vec(q_x^* (x) q_y) and v ~ R_x^T (t_y - t_x). This is the left
  // inverse of PlusJacobian and has no component along q_x (Minus normalises q_y).
  const Eigen::Map<const Eigen::Quaterniond> qm(x);
  const Eigen::Quaterniond q = qm.normalized();
  Eigen::Map<Eigen::Matrix<double, kTangent, kAmbient, Eigen::RowMajor>> J(jacobian);
  J.setZero();
  J.block<3, 3>(0, 4) = q.toRotationMatrix().transpose();
  J.block<3, 3>(3, 0) = 2.0 * (q.w() * Eigen::Matrix3d::Identity() - SO3::hat(q.vec()));
  J.block<3, 1>(3, 3) = -2.0 * q.vec();
  return true;
}

}  // namespace motslam
