#include "motslam/geometry/so3.h"

#include <cmath>
#include <stdexcept>
#include <string>

#include "lie_checks.h"

namespace motslam {

namespace {
// Below this angle the closed forms lose accuracy (0/0); the Taylor terms kept are exact to
// double precision there.
constexpr double kSmallAngle = 1e-4;
}  // namespace

SO3::SO3(const Eigen::Quaterniond& q) : q_(q) {
  const double n = q.norm();
  if (!q.coeffs().allFinite() || !(n > 0.0) || !std::isfinite(n)) {
    throw std::invalid_argument("SO3: q must be a finite, non-zero quaternion");
  }
  q_.coeffs() /= n;
}

SO3 SO3::exp(const Tangent& omega) {
  lie_checks::require_finite(omega, "SO3.exp", "omega", "(3,) vector");
  const double theta2 = omega.squaredNorm();
  if (!std::isfinite(theta2)) {
    throw std::invalid_argument("SO3.exp: omega must have |omega| < 1e150, got an overflow");
  }
  const double theta = std::sqrt(theta2);
  // sin(theta/2)/theta, with its Taylor series near 0.
  const double k = theta < kSmallAngle ? 0.5 - theta2 / 48.0 : std::sin(0.5 * theta) / theta;
  Eigen::Quaterniond q;
  q.w() = std::cos(0.5 * theta);
  q.vec() = k * omega;
  return SO3(q, 0);
}

SO3::Tangent SO3::log() const {
  // q and -q are the same rotation; w >= 0 picks the angle in [0, pi].
  const double sign = q_.w() < 0.0 ? -1.0 : 1.0;
  const double w = sign * q_.w();
  const Eigen::Vector3d v = sign * q_.vec();
  const double n = v.norm();
  if (n < kSmallAngle * 1e-2) {
    // 2 atan(n/w)/n = 2/w (1 - n^2/(3 w^2) + ...); w ~ 1 here.
    return (2.0 / w) * (1.0 - n * n / (3.0 * w * w)) * v;
  }
  // atan2 stays well conditioned near pi (w -> 0), unlike acos(w).
  return (2.0 * std::atan2(n, w) / n) * v;
}

SO3 SO3::from_matrix(const Eigen::Matrix3d& R, double tol) {
  lie_checks::require_tol("SO3.from_matrix", tol);
  if (!R.allFinite()) throw std::invalid_argument("SO3.from_matrix: R has non-finite entries");
  const double orth = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  const double det = R.determinant();
  if (orth > tol || std::abs(det - 1.0) > tol) {
    throw std::invalid_argument("SO3.from_matrix: R is not a rotation (max |R^T R - I| = " +
                                std::to_string(orth) + ", det = " + std::to_string(det) + ")");
  }
  return SO3(Eigen::Quaterniond(R));
}

SO3 SO3::interpolate(const SO3& a, const SO3& b, double s) {
  lie_checks::require_interpolation_s("SO3.interpolate", s);
  return a * SO3::exp(s * (a.inverse() * b).log());
}

SO3 SO3::operator*(const SO3& other) const {
  // Renormalise so rounding does not accumulate over long chains of products.
  Eigen::Quaterniond q = q_ * other.q_;
  q.normalize();
  return SO3(q, 0);
}

Eigen::Matrix<double, 3, SO3::kDoF> SO3::act_jacobian_right(const Point& p) const {
  return -matrix() * hat(p);
}

Eigen::Matrix3d SO3::hat(const Eigen::Vector3d& a) {
  Eigen::Matrix3d A;
  A << 0.0, -a.z(), a.y(), a.z(), 0.0, -a.x(), -a.y(), a.x(), 0.0;
  return A;
}

Eigen::Vector3d SO3::vee(const Eigen::Matrix3d& A) { return {A(2, 1), A(0, 2), A(1, 0)}; }

}  // namespace motslam
