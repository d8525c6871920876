#include "motslam/geometry/se3.h"

#include <cmath>
#include <stdexcept>

#include "lie_checks.h"

namespace motslam {

namespace {
constexpr double kSmallAngle = 1e-4;
}  // namespace

Eigen::Matrix3d SE3::so3_left_jacobian(const Eigen::Vector3d& omega) {
  const double theta2 = omega.squaredNorm();
  const double theta = std::sqrt(theta2);
  const Eigen::Matrix3d K = SO3::hat(omega);
  double a, b;  // V = I + a K + b K^2
  if (theta < kSmallAngle) {
    a = 0.5 - theta2 / 24.0;
    b = 1.0 / 6.0 - theta2 / 120.0;
  } else {
    const double s = std::sin(0.5 * theta);
    a = 2.0 * s * s / theta2;  // (1 - cos)/theta^2 without the cancellation of 1 - cos
    b = (theta - std::sin(theta)) / (theta2 * theta);
  }
  return Eigen::Matrix3d::Identity() + a * K + b * K * K;
}

Eigen::Matrix3d SE3::so3_left_jacobian_inverse(const Eigen::Vector3d& omega) {
  const double theta2 = omega.squaredNorm();
  const double theta = std::sqrt(theta2);
  const Eigen::Matrix3d K = SO3::hat(omega);
  // V^-1 = I - K/2 + c K^2, c = (1 - (theta/2) cot(theta/2)) / theta^2.
  const double c = theta < kSmallAngle
                       ? 1.0 / 12.0 + theta2 / 720.0
                       : (1.0 - 0.5 * theta / std::tan(0.5 * theta)) / theta2;
  return Eigen::Matrix3d::Identity() - 0.5 * K + c * K * K;
}

SE3::SE3(const Eigen::Matrix3d& R, const Eigen::Vector3d& t, double tol)
    : R_(SO3::from_matrix(R, tol)), t_(t) {
  lie_checks::require_finite(t, "SE3", "t", "(3,) vector");
}

SE3 SE3::exp(const Tangent& xi) {
  lie_checks::require_finite(xi, "SE3.exp", "xi", "(6,) vector");
  const Eigen::Vector3d v = xi.head<3>();
  const Eigen::Vector3d omega = xi.tail<3>();
  const Eigen::Vector3d t = so3_left_jacobian(omega) * v;
  lie_checks::require_finite(t, "SE3.exp", "xi",
                             "(6,) vector whose translation does not overflow");
  return SE3(SO3::exp(omega), t);
}

SE3::Tangent SE3::log() const {
  Tangent xi;
  const Eigen::Vector3d omega = R_.log();
  xi.head<3>() = so3_left_jacobian_inverse(omega) * t_;
  xi.tail<3>() = omega;
  return xi;
}

SE3 SE3::from_matrix(const Eigen::Matrix4d& T, double tol) {
  lie_checks::require_homogeneous("SE3.from_matrix", T, tol);
  return SE3(SO3::from_matrix(T.topLeftCorner<3, 3>(), tol), T.topRightCorner<3, 1>());
}

SE3 SE3::interpolate(const SE3& a, const SE3& b, double s) {
  lie_checks::require_interpolation_s("SE3.interpolate", s);
  return a * SE3::exp(s * (a.inverse() * b).log());
}

SE3 SE3::inverse() const {
  const SO3 Rinv = R_.inverse();
  return SE3(Rinv, -(Rinv * t_));
}

SE3::MatrixType SE3::matrix() const {
  MatrixType T = MatrixType::Identity();
  T.topLeftCorner<3, 3>() = R_.matrix();
  T.topRightCorner<3, 1>() = t_;
  return T;
}

SE3::AdjointType SE3::adjoint() const {
  const Eigen::Matrix3d R = R_.matrix();
  AdjointType A = AdjointType::Zero();
  A.topLeftCorner<3, 3>() = R;
  A.topRightCorner<3, 3>() = SO3::hat(t_) * R;
  A.bottomRightCorner<3, 3>() = R;
  return A;
}

Eigen::Matrix<double, 3, SE3::kDoF> SE3::act_jacobian_right(const Point& p) const {
  Eigen::Matrix<double, 3, kDoF> J;
  const Eigen::Matrix3d R = R_.matrix();
  J.leftCols<3>() = R;
  J.rightCols<3>() = -R * SO3::hat(p);
  return J;
}

}  // namespace motslam
