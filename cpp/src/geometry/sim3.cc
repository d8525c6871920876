#include "motslam/geometry/sim3.h"

#include <cmath>
#include <stdexcept>
#include <string>

#include <Eigen/LU>

#include "lie_checks.h"

namespace motslam {

Sim3::Sim3(const SO3& R, const Eigen::Vector3d& t, double scale) : R_(R), t_(t), scale_(scale) {
  lie_checks::require_finite(t, "Sim3", "t", "(3,) vector");
  if (!(scale > 0.0) || !std::isfinite(scale)) {
    throw std::invalid_argument("Sim3: scale must be finite and > 0, got " +
                                std::to_string(scale));
  }
}

Sim3::Sim3(const Eigen::Matrix3d& R, const Eigen::Vector3d& t, double scale, double tol)
    : Sim3(SO3::from_matrix(R, tol), t, scale) {}

Eigen::Matrix3d Sim3::calc_w(const Eigen::Vector3d& omega, double sigma) {
  // W = A I + B K + C K^2 with, for z = sigma + i theta,
  //   A = int e^{sigma tau}, B = int e^{sigma tau} sin(theta tau)/theta,
  //   C = int e^{sigma tau} (1 - cos(theta tau))/theta^2   (tau from 0 to 1).
  const double theta2 = omega.squaredNorm();
  const double theta = std::sqrt(theta2);
  const Eigen::Matrix3d K = SO3::hat(omega);
  double A, B, C;
  if (sigma * sigma + theta2 < 1.0) {
    // Near the origin every closed form is 0/0; use the power series of (e^z - 1)/z =
    // sum z^k/(k+1)!. Writing z^k = sigma^k - theta^2 c_k + i theta b_k gives division-free
    // recurrences, exact at theta = 0 and sigma = 0. 20 terms: remainder < 1/21! for |z| < 1.
    double a_k = 1.0, b_k = 0.0, c_k = 0.0, sigma_k = 1.0, f = 1.0;
    A = B = C = 0.0;
    for (int k = 0; k < 20; ++k) {
      f /= (k + 1);  // 1/(k+1)!
      A += sigma_k * f;
      B += b_k * f;
      C += c_k * f;
      const double a_next = sigma * a_k - theta2 * b_k;
      const double b_next = a_k + sigma * b_k;
      c_k = sigma * c_k + b_k;
      a_k = a_next;
      b_k = b_next;
      sigma_k *= sigma;
    }
  } else {
    const double es = std::exp(sigma);
    A = sigma == 0.0 ? 1.0 : std::expm1(sigma) / sigma;
    if (theta < 1e-12) {
      // theta -> 0 limits (|sigma| >= 1 here); the neglected terms are O(theta^2).
      B = (es * (sigma - 1.0) + 1.0) / (sigma * sigma);
      C = (es * (sigma * sigma - 2.0 * sigma + 2.0) - 2.0) / (2.0 * sigma * sigma * sigma);
    } else {
      // Round-off in B and C is amplified by 1/theta and 1/theta^2, but they multiply K and K^2
      // (of size theta and theta^2), so W itself stays accurate.
      const double d = sigma * sigma + theta2;
      const double s_sin =
          (es * (sigma * std::sin(theta) - theta * std::cos(theta)) + theta) / d;
      const double s_cos = (es * (sigma * std::cos(theta) + theta * std::sin(theta)) - sigma) / d;
      B = s_sin / theta;
      C = (A - s_cos) / theta2;
    }
  }
  return A * Eigen::Matrix3d::Identity() + B * K + C * K * K;
}

Sim3 Sim3::exp(const Tangent& xi) {
  lie_checks::require_finite(xi, "Sim3.exp", "xi", "(7,) vector");
  const Eigen::Vector3d v = xi.head<3>();
  const Eigen::Vector3d omega = xi.segment<3>(3);
  const double sigma = xi(6);
  const double scale = std::exp(sigma);
  if (!(scale > 0.0) || !std::isfinite(scale)) {
    throw std::invalid_argument(
        "Sim3.exp: xi[6] = log(scale) must lie in about [-700, 700], got " +
        std::to_string(sigma));
  }
  const Eigen::Vector3d t = calc_w(omega, sigma) * v;
  lie_checks::require_finite(t, "Sim3.exp", "xi",
                             "(7,) vector whose translation does not overflow");
  return Sim3(SO3::exp(omega), t, scale, Trusted{});
}

Sim3::Tangent Sim3::log() const {
  Tangent xi;
  const Eigen::Vector3d omega = R_.log();
  const double sigma = std::log(scale_);
  // W is invertible for |theta| < 2 pi; an LU solve is simpler and as accurate as the closed
  // form of W^-1, which has its own set of singular branches.
  xi.head<3>() = calc_w(omega, sigma).partialPivLu().solve(t_);
  xi.segment<3>(3) = omega;
  xi(6) = sigma;
  return xi;
}

Sim3 Sim3::from_matrix(const Eigen::Matrix4d& T, double tol) {
  lie_checks::require_homogeneous("Sim3.from_matrix", T, tol);
  const Eigen::Matrix3d sR = T.topLeftCorner<3, 3>();
  const double det = sR.determinant();
  if (!(det > 0.0)) {
    throw std::invalid_argument("Sim3.from_matrix: det(sR) must be > 0");
  }
  const double s = std::cbrt(det);
  return Sim3(SO3::from_matrix(sR / s, tol), T.topRightCorner<3, 1>(), s);
}

Sim3 Sim3::interpolate(const Sim3& a, const Sim3& b, double s) {
  lie_checks::require_interpolation_s("Sim3.interpolate", s);
  return a * Sim3::exp(s * (a.inverse() * b).log());
}

Sim3 Sim3::inverse() const {
  const SO3 Rinv = R_.inverse();
  const double sinv = 1.0 / scale_;
  return Sim3(Rinv, -sinv * (Rinv * t_), sinv, Trusted{});
}

Sim3 Sim3::operator*(const Sim3& o) const {
  return Sim3(R_ * o.R_, scale_ * (R_ * o.t_) + t_, scale_ * o.scale_, Trusted{});
}

Sim3::MatrixType Sim3::matrix() const {
  MatrixType T = MatrixType::Identity();
  T.topLeftCorner<3, 3>() = scale_ * R_.matrix();
  T.topRightCorner<3, 1>() = t_;
  return T;
}

Sim3::AdjointType Sim3::adjoint() const {
  const Eigen::Matrix3d R = R_.matrix();
  AdjointType A = AdjointType::Zero();
  A.block<3, 3>(0, 0) = scale_ * R;
  A.block<3, 3>(0, 3) = SO3::hat(t_) * R;
  A.block<3, 1>(0, 6) = -t_;
  A.block<3, 3>(3, 3) = R;
  A(6, 6) = 1.0;
  return A;
}

Eigen::Matrix<double, 3, Sim3::kDoF> Sim3::act_jacobian_right(const Point& p) const {
  Eigen::Matrix<double, 3, kDoF> J;
  const Eigen::Matrix3d sR = scale_ * R_.matrix();
  J.block<3, 3>(0, 0) = sR;
  J.block<3, 3>(0, 3) = -sR * SO3::hat(p);
  J.col(6) = sR * p;
  return J;
}

}  // namespace motslam
