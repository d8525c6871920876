#include "motslam/optimization/pose_levenberg_marquardt.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>

#include "motslam/optimization/cost_functions.h"
#include "motslam/optimization/levenberg_marquardt_radius.h"
#include "motslam/optimization/pose_optimizer.h"
#include "motslam/optimization/se3_manifold.h"

namespace motslam {
namespace {

using namespace lm_defaults;

using Matrix6 = Eigen::Matrix<double, 6, 6>;
using Vector6 = Eigen::Matrix<double, 6, 1>;

struct Residual {
  Eigen::Vector2d uv;
  Eigen::Vector3d p_w;
  double inv_sigma;
};

// The cost 0.5 sum rho(|r|^2) at T_cw, with the Gauss-Newton matrix and gradient of the
// loss-weighted residuals; false when a point is at or behind kMinReprojectionDepth.
struct Linearization {
  Matrix6 H = Matrix6::Zero();
  Vector6 g = Vector6::Zero();
  double cost = 0.0;
};

bool linearize(const PinholeCamera& cam, const SE3& T_cw, const std::vector<Residual>& residuals,
               double huber_delta, Linearization& out) {
  const Eigen::Matrix3d R = T_cw.rotation();
  const Eigen::Vector3d& t = T_cw.translation();
  Matrix6 H = Matrix6::Zero();
  Vector6 g = Vector6::Zero();
  double cost = 0.0;
  for (const Residual& res : residuals) {
    const Eigen::Vector3d p_c = R * res.p_w + t;
    double r[2];
    Eigen::Matrix<double, 2, 3> J_pc;
    if (!detail::weighted_reprojection(cam, res.uv, res.inv_sigma, p_c, r, &J_pc)) return false;
    const HuberTerms huber = huber_terms(r[0] * r[0] + r[1] * r[1], huber_delta);
    cost += 0.5 * huber.rho;
    const double weight = huber.weight;
    const Eigen::Matrix<double, 2, 6> J = pose_tangent_jacobian<2>(J_pc * R, res.p_w);
    const Eigen::Map<const Eigen::Vector2d> rv(r);
    H.noalias() += weight * (J.transpose() * J);
    g.noalias() += weight * (J.transpose() * rv);
  }
  out.H = H;
  out.g = g;
  out.cost = cost;
  return true;
}

// |x - y| and |x| over SE3Manifold's 7 ambient parameters, as Ceres' parameter tolerance reads.
bool step_below_parameter_tolerance(const SE3& from, const SE3& to) {
  double x[SE3Manifold::kAmbient], y[SE3Manifold::kAmbient];
  SE3Manifold::to_params(from, x);
  SE3Manifold::to_params(to, y);
  const Eigen::Map<const Eigen::Matrix<double, SE3Manifold::kAmbient, 1>> xv(x), yv(y);
  return below_parameter_tolerance((xv - yv).norm(), xv.norm());
}

}  // namespace

PoseLevenbergMarquardtResult solve_pose_levenberg_marquardt(
    const PinholeCamera& camera, const SE3& start,
    const std::vector<PoseCorrespondence>& correspondences, const std::vector<int>& used,
    double huber_delta, int max_iterations) {
  std::vector<Residual> residuals;
  residuals.reserve(used.size());
  for (int i : used) {
    const PoseCorrespondence& c = correspondences[static_cast<size_t>(i)];
    residuals.push_back({c.uv, c.p_w, std::sqrt(c.inv_sigma2)});
  }
  PoseLevenbergMarquardtResult result;
  result.T_cw = start;
  Linearization at;
  if (!linearize(camera, start, residuals, huber_delta, at)) return result;
  result.usable = true;
  result.iterations = 1;  // Ceres counts the evaluation at the start as its iteration zero
  if (at.g.lpNorm<Eigen::Infinity>() <= kGradientTolerance) return result;

  LevenbergMarquardtRadius radius;
  int invalid_in_a_row = 0;
  for (int step = 0; step < max_iterations; ++step) {
    Matrix6 A = at.H;
    for (int k = 0; k < 6; ++k) {
      A(k, k) += radius.damping(at.H(k, k));
    }
    const Vector6 dx = A.llt().solve(-at.g);
    const double model_decrease = -(at.g.dot(dx) + 0.5 * dx.dot(at.H * dx));
    if (!dx.allFinite() || !(model_decrease > 0.0)) {  // Ceres' invalid step
      if (++invalid_in_a_row > kMaxConsecutiveInvalidSteps) {
        result.usable = false;
        return result;
      }
      radius.reject();
      ++result.iterations;
      continue;
    }
    invalid_in_a_row = 0;
    const SE3 candidate = result.T_cw * SE3::exp(dx);
    if (step_below_parameter_tolerance(result.T_cw, candidate)) break;
    Linearization next;
    if (linearize(camera, candidate, residuals, huber_delta, next)) {
      // Ceres ends here, before taking the step, when the cost barely changes.
      if (std::abs(at.cost - next.cost) <= kFunctionTolerance * at.cost) break;
      const double ratio = (at.cost - next.cost) / model_decrease;
      if (ratio > kMinRelativeDecrease) {
        result.T_cw = candidate;
        at = next;
        radius.accept(ratio);
        ++result.iterations;
        if (at.g.lpNorm<Eigen::Infinity>() <= kGradientTolerance) break;
        continue;
      }
    }
    radius.reject();
    ++result.iterations;
    if (radius.collapsed()) break;
  }
  return result;
}

}  // namespace motslam
