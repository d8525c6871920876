#include "motslam/objects/box_kalman_filter.h"

#include <cmath>

#include <Eigen/LU>

namespace motslam {

namespace {

using Matrix47 = Eigen::Matrix<double, 4, 7>;
using Matrix74 = Eigen::Matrix<double, 7, 4>;

Matrix47 make_H() {
  Matrix47 H = Matrix47::Zero();
  H.leftCols<4>().setIdentity();
  return H;
}

}  // namespace

const Eigen::Matrix<double, 7, 7>& BoxKalmanFilter::F() {
  static const Eigen::Matrix<double, 7, 7> F = [] {
    Eigen::Matrix<double, 7, 7> f = Eigen::Matrix<double, 7, 7>::Identity();
    f(0, 4) = f(1, 5) = f(2, 6) = 1.0;
    return f;
  }();
  return F;
}

const Eigen::Matrix4d& BoxKalmanFilter::R() {
  static const Eigen::Matrix4d R = Eigen::Vector4d(1.0, 1.0, 10.0, 10.0).asDiagonal();
  return R;
}

const BoxKalmanFilter::Covariance& BoxKalmanFilter::Q() {
  static const Covariance Q = [] {
    State d;
    d << 1.0, 1.0, 1.0, 1.0, 1e-2, 1e-2, 1e-4;
    return Covariance(d.asDiagonal());
  }();
  return Q;
}

const BoxKalmanFilter::Covariance& BoxKalmanFilter::P0() {
  static const Covariance P0 = [] {
    State d;
    d << 10.0, 10.0, 10.0, 10.0, 1e4, 1e4, 1e4;
    return Covariance(d.asDiagonal());
  }();
  return P0;
}

BoxKalmanFilter::Measurement BoxKalmanFilter::box_to_measurement(const Eigen::Vector4d& box) {
  const double w = box(2) - box(0);
  const double h = box(3) - box(1);
  return {box(0) + w / 2.0, box(1) + h / 2.0, w * h, w / h};
}

Eigen::Vector4d BoxKalmanFilter::state_to_box(const Eigen::Ref<const Eigen::VectorXd>& x) {
  const double w = std::sqrt(x(2) * x(3));
  const double h = x(2) / w;
  return {x(0) - w / 2.0, x(1) - h / 2.0, x(0) + w / 2.0, x(1) + h / 2.0};
}

BoxKalmanFilter::BoxKalmanFilter(const Eigen::Vector4d& box) : P_(P0()) {
  x_.setZero();
  x_.head<4>() = box_to_measurement(box);
}

void BoxKalmanFilter::predict() {
  if (x_(6) + x_(2) <= 0.0) x_(6) = 0.0;  // the area must not go negative
  x_ = F() * x_;
  P_ = F() * P_ * F().transpose() + Q();
}

void BoxKalmanFilter::update(const Eigen::Vector4d& box) {
  static const Matrix47 H = make_H();
  const Eigen::Vector4d y = box_to_measurement(box) - H * x_;
  const Matrix74 PHt = P_ * H.transpose();
  const Eigen::Matrix4d S = H * PHt + R();
  const Matrix74 K = PHt * S.inverse();
  x_ += K * y;
  const Covariance I_KH = Covariance::Identity() - K * H;
  P_ = I_KH * P_ * I_KH.transpose() + K * R() * K.transpose();
}

}  // namespace motslam
