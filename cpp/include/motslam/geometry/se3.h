#pragma once

#include <Eigen/Core>

#include "motslam/geometry/so3.h"

namespace motslam {

/// Rigid transform SE(3): p -> R p + t.
///
/// Tangent ordering is [v (translation part), omega (rotation part)], so
/// exp([v, omega]) = [[exp(omega), V(omega) v], [0, 1]] with V the left Jacobian of SO(3).
/// A transform named T_ab maps points from frame b into frame a (T_wc: camera -> world).
class SE3 {
 public:
  static constexpr int kDoF = 6;
  static constexpr int kDim = 4;
  using Tangent = Eigen::Matrix<double, kDoF, 1>;
  using MatrixType = Eigen::Matrix4d;
  using AdjointType = Eigen::Matrix<double, kDoF, kDoF>;
  using Point = Eigen::Vector3d;

  SE3() : t_(Eigen::Vector3d::Zero()) {}
  /// From a rotation and a translation, unchecked: the engine builds transforms this way per
  /// point and per composition. Data from outside goes through the checked factories below.
  SE3(const SO3& R, const Eigen::Vector3d& t) : R_(R), t_(t) {}
  /// From a rotation matrix and translation; throws std::invalid_argument if R is not a rotation
  /// or t has a non-finite entry.
  SE3(const Eigen::Matrix3d& R, const Eigen::Vector3d& t, double tol = 1e-5);

  static SE3 Identity() { return SE3(); }
  /// Throws std::invalid_argument if xi has a non-finite entry.
  static SE3 exp(const Tangent& xi);
  /// From a 4x4 homogeneous matrix; throws std::invalid_argument unless the top-left block is
  /// a rotation and the last row is [0 0 0 1] (within `tol`).
  static SE3 from_matrix(const Eigen::Matrix4d& T, double tol = 1e-5);
  /// Throws std::invalid_argument unless s is finite.
  static SE3 interpolate(const SE3& a, const SE3& b, double s);

  Tangent log() const;
  SE3 inverse() const;
  SE3 operator*(const SE3& other) const { return SE3(R_ * other.R_, R_ * other.t_ + t_); }
  Point operator*(const Point& p) const { return R_ * p + t_; }
  Point act(const Point& p) const { return R_ * p + t_; }
  MatrixType matrix() const;
  /// Ad_T = [[R, hat(t) R], [0, R]] in [v, omega] order: T exp(x) T^-1 == exp(Ad_T x).
  AdjointType adjoint() const;

  /// d(T p)/dp = R.
  Eigen::Matrix3d act_jacobian_point() const { return R_.matrix(); }
  /// d(T exp(delta) p)/d delta at delta = 0: [R, -R hat(p)].
  Eigen::Matrix<double, 3, kDoF> act_jacobian_right(const Point& p) const;

  const SO3& so3() const { return R_; }
  Eigen::Matrix3d rotation() const { return R_.matrix(); }
  const Eigen::Vector3d& translation() const { return t_; }

  /// Left Jacobian of SO(3), V(omega) = sum_k hat(omega)^k / (k+1)!.
  static Eigen::Matrix3d so3_left_jacobian(const Eigen::Vector3d& omega);
  /// Its inverse (valid for |omega| < 2 pi).
  static Eigen::Matrix3d so3_left_jacobian_inverse(const Eigen::Vector3d& omega);

 private:
  SO3 R_;
  Eigen::Vector3d t_;
};

}  // namespace motslam
