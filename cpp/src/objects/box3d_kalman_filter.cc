#include "motslam/objects/box3d_kalman_filter.h"

#include <cmath>

#include <Eigen/LU>

#include "motslam/geometry/box3d.h"

namespace motslam {

namespace {

using Matrix7x10 = Eigen::Matrix<double, 7, 10>;
using Matrix10x7 = Eigen::Matrix<double, 10, 7>;

Matrix7x10 make_H() {
  Matrix7x10 H = Matrix7x10::Zero();
  H.leftCols<7>().setIdentity();
  return H;
}

}  // namespace

const Box3dKalmanFilter::Covariance& Box3dKalmanFilter::F() {
  static const Covariance F = [] {
    Covariance f = Covariance::Identity();
    f(0, 7) = f(1, 8) = f(2, 9) = 1.0;
    return f;
  }();
  return F;
}

const Box3dKalmanFilter::Covariance& Box3dKalmanFilter::Q() {
  static const Covariance Q = [] {
    Covariance q = Covariance::Identity();
    q.bottomRightCorner<3, 3>() *= 0.01;
    return q;
  }();
  return Q;
}

const Box3dKalmanFilter::Covariance& Box3dKalmanFilter::P0() {
  static const Covariance P0 = [] {
    Covariance p = Covariance::Identity();
    p.bottomRightCorner<3, 3>() *= 1000.0;
    return Covariance(p * 10.0);
  }();
  return P0;
}

const Eigen::Matrix<double, 7, 7>& Box3dKalmanFilter::R() {
  static const Eigen::Matrix<double, 7, 7> R = Eigen::Matrix<double, 7, 7>::Identity();
  return R;
}

double Box3dKalmanFilter::corrected_yaw(double predicted, double measured) {
  double p = wrap_angle(predicted);
  const double m = wrap_angle(measured);
  const double d = std::abs(m - p);
  if (d > M_PI / 2.0 && d < 3.0 * M_PI / 2.0) {
    p = wrap_angle(p + M_PI);
  }
  // Either side of the seam: bring the state's yaw next to the measurement's.
  if (std::abs(m - p) >= 3.0 * M_PI / 2.0) p += m > 0.0 ? 2.0 * M_PI : -2.0 * M_PI;
  return p;
}

Box3dKalmanFilter::Box3dKalmanFilter(const Measurement& z) : P_(P0()) {
  x_.setZero();
  x_.head<7>() = z;
}

void Box3dKalmanFilter::predict() {
  x_ = F() * x_;
  P_ = F() * P_ * F().transpose() + Q();
  x_(3) = wrap_angle(x_(3));
}

void Box3dKalmanFilter::update(const Measurement& z) {
  static const Matrix7x10 H = make_H();
  x_(3) = corrected_yaw(x_(3), z(3));
  Measurement zz = z;
  zz(3) = wrap_angle(z(3));
  const Measurement y = zz - H * x_;
  const Matrix10x7 PHt = P_ * H.transpose();
  const Eigen::Matrix<double, 7, 7> S = H * PHt + R();
  const Matrix10x7 K = PHt * S.inverse();
  x_ += K * y;
  const Covariance I_KH = Covariance::Identity() - K * H;
  P_ = I_KH * P_ * I_KH.transpose() + K * R() * K.transpose();
  x_(3) = wrap_angle(x_(3));
}

void Box3dKalmanFilter::update_velocity(const Eigen::Vector3d& v, double variance) {
  using Matrix3x10 = Eigen::Matrix<double, 3, 10>;
  Matrix3x10 H = Matrix3x10::Zero();
  H.rightCols<3>().setIdentity();
  const Eigen::Matrix3d R = variance * Eigen::Matrix3d::Identity();
  const Eigen::Matrix<double, 10, 3> PHt = P_ * H.transpose();
  const Eigen::Matrix<double, 10, 3> K = PHt * (H * PHt + R).inverse();
  x_ += K * (v - H * x_);
  const Covariance I_KH = Covariance::Identity() - K * H;
  P_ = I_KH * P_ * I_KH.transpose() + K * R * K.transpose();
  x_(3) = wrap_angle(x_(3));
}

}  // namespace motslam
