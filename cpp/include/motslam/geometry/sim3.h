#pragma once

#include <Eigen/Core>

#include "motslam/geometry/so3.h"

namespace motslam {

/// Similarity transform Sim(3): p -> s R p + t, with s > 0.
///
/// Tangent ordering is [v (translation part), omega (rotation part), sigma (log scale)], the
/// Lie algebra element being [[sigma I + hat(omega), v], [0, 0]].
class Sim3 {
 public:
  static constexpr int kDoF = 7;
  static constexpr int kDim = 4;
  using Tangent = Eigen::Matrix<double, kDoF, 1>;
  using MatrixType = Eigen::Matrix4d;
  using AdjointType = Eigen::Matrix<double, kDoF, kDoF>;
  using Point = Eigen::Vector3d;

  Sim3() : t_(Eigen::Vector3d::Zero()) {}
  /// Throws std::invalid_argument unless t is finite and scale is finite and > 0.
  Sim3(const SO3& R, const Eigen::Vector3d& t, double scale);
  /// Throws std::invalid_argument if R is not a rotation, t is not finite or scale is not > 0.
  Sim3(const Eigen::Matrix3d& R, const Eigen::Vector3d& t, double scale, double tol = 1e-5);

  static Sim3 Identity() { return Sim3(); }
  /// Throws std::invalid_argument if xi has a non-finite entry or exp(sigma) overflows.
  static Sim3 exp(const Tangent& xi);
  /// From a 4x4 matrix [[s R, t], [0, 1]]; s is recovered as cbrt(det(sR)). Throws
  /// std::invalid_argument if sR / s is not a rotation, s <= 0 or the last row is wrong.
  static Sim3 from_matrix(const Eigen::Matrix4d& T, double tol = 1e-5);
  /// Throws std::invalid_argument unless s is finite.
  static Sim3 interpolate(const Sim3& a, const Sim3& b, double s);

  Tangent log() const;
  Sim3 inverse() const;
  Sim3 operator*(const Sim3& o) const;
  Point operator*(const Point& p) const { return act(p); }
  Point act(const Point& p) const { return scale_ * (R_ * p) + t_; }
  MatrixType matrix() const;
  /// Ad_T = [[sR, hat(t) R, -t], [0, R, 0], [0, 0, 1]] in [v, omega, sigma] order.
  AdjointType adjoint() const;

  /// d(T p)/dp = s R.
  Eigen::Matrix3d act_jacobian_point() const { return scale_ * R_.matrix(); }
  /// d(T exp(delta) p)/d delta at delta = 0: [sR, -sR hat(p), sR p].
  Eigen::Matrix<double, 3, kDoF> act_jacobian_right(const Point& p) const;

  const SO3& so3() const { return R_; }
  Eigen::Matrix3d rotation() const { return R_.matrix(); }
  const Eigen::Vector3d& translation() const { return t_; }
  double scale() const { return scale_; }

  /// W(omega, sigma) = integral_0^1 exp(tau (sigma I + hat(omega))) d tau: the matrix that maps
  /// v to the translation of exp([v, omega, sigma]).
  static Eigen::Matrix3d calc_w(const Eigen::Vector3d& omega, double sigma);

 private:
  struct Trusted {};
  // Unchecked: for compositions and inverses of valid elements.
  Sim3(const SO3& R, const Eigen::Vector3d& t, double scale, Trusted)
      : R_(R), t_(t), scale_(scale) {}
  SO3 R_;
  Eigen::Vector3d t_;
  double scale_ = 1.0;
};

}  // namespace motslam
