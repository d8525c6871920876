#pragma once

// The step rules of Ceres' default trust-region Levenberg-Marquardt, shared by the built-in
// solvers (pose_levenberg_marquardt.h, schur_bundle_problem.h) so that they reach the minimum
// that Ceres, their reference, reaches from the same start with the same options.
//
// Each step solves (H + diag(H) / radius) dx = -g, the diagonal clamped to [1e-6, 1e32], from a
// radius of 1e4. A step is taken when it achieves more than 1e-3 of the decrease its model
// predicts, and then radius /= max(1/3, 1 - (2 ratio - 1)^3); a refused step divides the radius
// by a factor that doubles at each refusal in a row. A Huber residual is weighted by rho', which
// is Ceres' correction for a loss whose second derivative is not positive, as Huber's.

#include <algorithm>
#include <cmath>
#include <limits>

namespace motslam {

/// Ceres' Solver::Options defaults that the built-in solvers follow.
namespace lm_defaults {
inline constexpr double kMinRelativeDecrease = 1e-3;
inline constexpr double kFunctionTolerance = 1e-6;
inline constexpr double kGradientTolerance = 1e-10;
inline constexpr double kParameterTolerance = 1e-8;
inline constexpr int kMaxConsecutiveInvalidSteps = 5;
}  // namespace lm_defaults

/// Ceres' parameter tolerance: a step of norm `step_norm` from parameters of norm `x_norm` (both
/// over the ambient parameters) is too small to take.
inline bool below_parameter_tolerance(double step_norm, double x_norm) {
  return step_norm <= lm_defaults::kParameterTolerance * (x_norm + lm_defaults::kParameterTolerance);
}

/// Huber's loss on a squared residual norm (delta <= 0: none): rho, the cost's term, and rho',
/// the weight of the residual's Gauss-Newton terms.
struct HuberTerms {
  double rho;
  double weight;
};
inline HuberTerms huber_terms(double squared, double delta) {
  if (!(delta > 0.0) || squared <= delta * delta) return {squared, 1.0};
  const double norm = std::sqrt(squared);
  return {2.0 * delta * norm - delta * delta,
          std::max(std::numeric_limits<double>::min(), delta / norm)};
}

/// The trust region of one solve.
class LevenbergMarquardtRadius {
 public:
  /// The damping added to a diagonal entry `h` of the Gauss-Newton matrix.
  double damping(double h) const { return std::clamp(h, kMinDiagonal, kMaxDiagonal) / radius_; }
  /// A step taken with `ratio` = actual / predicted decrease (> kMinRelativeDecrease).
  void accept(double ratio) {
    const double shrink = 1.0 - std::pow(2.0 * ratio - 1.0, 3);
    radius_ = std::min(kMaxRadius, radius_ / std::max(1.0 / 3.0, shrink));
    decrease_factor_ = 2.0;
  }
  /// A step refused, or not computable.
  void reject() {
    radius_ /= decrease_factor_;
    decrease_factor_ *= 2.0;
  }
  /// Ceres stops once the radius falls below its minimum.
  bool collapsed() const { return radius_ < kMinRadius; }

 private:
  static constexpr double kInitialRadius = 1e4;
  static constexpr double kMaxRadius = 1e16;
  static constexpr double kMinRadius = 1e-32;
  static constexpr double kMinDiagonal = 1e-6;
  static constexpr double kMaxDiagonal = 1e32;
  double radius_ = kInitialRadius;
  double decrease_factor_ = 2.0;
};

}  // namespace motslam
