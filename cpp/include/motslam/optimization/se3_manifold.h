#pragma once

#include <ceres/manifold.h>

#include "motslam/geometry/se3.h"

namespace motslam {

/// Ceres manifold for SE(3) with the right-multiplicative update x (+) d = x * exp(d).
///
/// Ambient parameters (7 doubles): [qx, qy, qz, qw, tx, ty, tz], the unit quaternion of R in
/// Eigen's storage order followed by t, for T = (R, t) mapping p -> R p + t.
/// Tangent (6 doubles): [v, omega] as in SE3::exp. Minus(y, x) = log(x^-1 * y).
/// Plus normalises its output quaternion; Minus normalises its inputs.
class SE3Manifold final : public ceres::Manifold {
 public:
  static constexpr int kAmbient = 7;
  static constexpr int kTangent = 6;

  int AmbientSize() const override { return kAmbient; }
  int TangentSize() const override { return kTangent; }
  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override;
  /// Row-major 7x6 d Plus(x, d)/d d at d = 0.
  bool PlusJacobian(const double* x, double* jacobian) const override;
  bool Minus(const double* y, const double* x, double* y_minus_x) const override;
  /// Row-major 6x7 d Minus(y, x)/d y at y = x.
  bool MinusJacobian(const double* x, double* jacobian) const override;

  /// Writes T as the 7 ambient parameters.
  static void to_params(const SE3& T, double* params);
  /// Reads 7 ambient parameters (the quaternion is normalised).
  static SE3 from_params(const double* params);
};

}  // namespace motslam
