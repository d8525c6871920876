#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace motslam {

/// Rotation group SO(3), stored as a unit quaternion.
///
/// Tangent vectors are rotation vectors omega (axis * angle, radians); exp(omega) rotates by
/// |omega| about omega / |omega|. Perturbations in this library are right-multiplicative:
/// R * exp(delta).
class SO3 {
  friend class ArchiveReader;  // save / load (system_archive.h)
 public:
  static constexpr int kDoF = 3;  ///< tangent dimension
  static constexpr int kDim = 3;  ///< size of the square matrix representation
  using Tangent = Eigen::Matrix<double, kDoF, 1>;
  using MatrixType = Eigen::Matrix3d;
  using AdjointType = Eigen::Matrix<double, kDoF, kDoF>;
  using Point = Eigen::Vector3d;

  /// Identity rotation.
  SO3() : q_(Eigen::Quaterniond::Identity()) {}
  /// From a quaternion; it is normalised (it must not be zero).
  explicit SO3(const Eigen::Quaterniond& q);

  static SO3 Identity() { return SO3(); }
  /// Exponential map of a rotation vector.
  static SO3 exp(const Tangent& omega);
  /// From a 3x3 matrix; throws std::invalid_argument unless it is a rotation within `tol`
  /// (max |R^T R - I| and |det R - 1|). The result is the nearest unit quaternion.
  static SO3 from_matrix(const Eigen::Matrix3d& R, double tol = 1e-5);
  /// Geodesic interpolation a * exp(s * log(a^-1 b)); s = 0 gives a, s = 1 gives b.
  static SO3 interpolate(const SO3& a, const SO3& b, double s);

  /// Rotation vector with angle in [0, pi].
  Tangent log() const;
  SO3 inverse() const { return SO3(q_.conjugate(), 0); }
  SO3 operator*(const SO3& other) const;
  /// Rotates a point.
  Point operator*(const Point& p) const { return q_ * p; }
  Point act(const Point& p) const { return q_ * p; }
  MatrixType matrix() const { return q_.toRotationMatrix(); }
  /// Ad_R = R: R * exp(x) * R^-1 == exp(Ad_R x).
  AdjointType adjoint() const { return matrix(); }

  /// d(R p)/dp.
  Eigen::Matrix3d act_jacobian_point() const { return matrix(); }
  /// d(R exp(delta) p)/d delta at delta = 0.
  Eigen::Matrix<double, 3, kDoF> act_jacobian_right(const Point& p) const;

  const Eigen::Quaterniond& quaternion() const { return q_; }

  /// Skew-symmetric matrix: hat(a) * b == a x b.
  static Eigen::Matrix3d hat(const Eigen::Vector3d& a);
  /// Inverse of hat for a skew-symmetric matrix.
  static Eigen::Vector3d vee(const Eigen::Matrix3d& A);

 private:
  // Trusted constructor: q is already unit norm.
  SO3(const Eigen::Quaterniond& q, int /*trusted*/) : q_(q) {}
  Eigen::Quaterniond q_;
};

}  // namespace motslam
