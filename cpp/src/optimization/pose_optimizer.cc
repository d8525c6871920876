#include "motslam/optimization/pose_optimizer.h"

#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>

#include <ceres/ceres.h>

#include "motslam/optimization/reprojection_error.h"
#include "motslam/optimization/se3_manifold.h"

namespace motslam {

PoseOptimizer::PoseOptimizer(const PinholeCamera& camera, const PoseOptimizerOptions& options)
    : camera_(camera), options_(options) {
  if (options.passes < 1) throw std::invalid_argument("PoseOptimizer: passes must be >= 1");
  if (options.iterations_per_pass < 1) {
    throw std::invalid_argument("PoseOptimizer: iterations_per_pass must be >= 1");
  }
  if (!(options.chi2_threshold > 0.0)) {
    throw std::invalid_argument("PoseOptimizer: chi2_threshold must be > 0");
  }
  if (!(options.huber_delta > 0.0)) {
    throw std::invalid_argument("PoseOptimizer: huber_delta must be > 0");
  }
  if (options.min_inliers < 3) throw std::invalid_argument("PoseOptimizer: min_inliers must be >= 3");
}

double PoseOptimizer::chi2(const SE3& T_cw, const PoseCorrespondence& c) const {
  double r[2];
  if (!detail::weighted_reprojection(camera_, c.uv, 1.0, T_cw * c.p_w, r, nullptr)) {
    return std::numeric_limits<double>::infinity();
  }
  return (r[0] * r[0] + r[1] * r[1]) * c.inv_sigma2;
}

PoseOptimizationResult PoseOptimizer::optimize(
    const SE3& T_cw_init, const std::vector<PoseCorrespondence>& correspondences) const {
  const size_t n = correspondences.size();
  for (size_t i = 0; i < n; ++i) {
    const double w = correspondences[i].inv_sigma2;
    if (!(w > 0.0) || !std::isfinite(w)) {
      throw std::invalid_argument("PoseOptimizer.optimize: correspondences[" + std::to_string(i) +
                                  "].inv_sigma2 must be finite and > 0");
    }
  }
  PoseOptimizationResult result;
  result.T_cw = T_cw_init;
  result.inlier.assign(n, false);

  // ORB-SLAM starts with every correspondence an inlier; those behind the camera cannot be used.
  std::vector<bool> active(n, false);
  int num_active = 0;
  for (size_t i = 0; i < n; ++i) {
    active[i] = std::isfinite(chi2(T_cw_init, correspondences[i]));
    num_active += active[i] ? 1 : 0;
  }
  if (num_active < options_.min_inliers) return result;

  std::vector<std::unique_ptr<ceres::CostFunction>> costs(n);
  for (size_t i = 0; i < n; ++i) {
    const PoseCorrespondence& c = correspondences[i];
    const double inv_sigma = std::sqrt(c.inv_sigma2);
    costs[i].reset(options_.use_autodiff
                       ? PoseOnlyReprojectionErrorAutoDiff::Create(camera_, c.uv, c.p_w, inv_sigma)
                       : PoseOnlyReprojectionError::Create(camera_, c.uv, c.p_w, inv_sigma));
  }
  ceres::HuberLoss huber(options_.huber_delta);
  SE3Manifold manifold;

  ceres::Solver::Options solver_options;
  solver_options.minimizer_type = ceres::TRUST_REGION;
  solver_options.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  solver_options.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  solver_options.max_num_iterations = options_.iterations_per_pass;
  solver_options.num_threads = 1;
  solver_options.logging_type = ceres::SILENT;
  solver_options.minimizer_progress_to_stdout = false;

  ceres::Problem::Options problem_options;
  problem_options.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;

  SE3 current = T_cw_init;
  bool ok = true;
  for (int pass = 0; pass < options_.passes; ++pass) {
    const SE3 start = options_.reset_each_pass ? T_cw_init : current;
    double x[SE3Manifold::kAmbient];
    SE3Manifold::to_params(start, x);
    ceres::Problem problem(problem_options);
    problem.AddParameterBlock(x, SE3Manifold::kAmbient, &manifold);
    ceres::LossFunction* loss = pass < options_.robust_passes ? &huber : nullptr;
    int added = 0;
    for (size_t i = 0; i < n; ++i) {
      // An inlier at `current` may lie behind the camera at `start` (reset): leave it out.
      if (!active[i] || !std::isfinite(chi2(start, correspondences[i]))) continue;
      problem.AddResidualBlock(costs[i].get(), loss, x);
      ++added;
    }
    if (added < options_.min_inliers) break;
    ceres::Solver::Summary summary;
    ceres::Solve(solver_options, &problem, &summary);
    if (!summary.IsSolutionUsable()) {
      ok = false;
      break;
    }
    current = SE3Manifold::from_params(x);
    result.iterations += summary.num_successful_steps + summary.num_unsuccessful_steps;
    ++result.passes_run;

    num_active = 0;
    for (size_t i = 0; i < n; ++i) {
      active[i] = chi2(current, correspondences[i]) <= options_.chi2_threshold;
      num_active += active[i] ? 1 : 0;
    }
    if (num_active < options_.min_inliers) break;
  }

  if (result.passes_run == 0) return result;  // nothing optimised: initial pose, no inliers
  result.T_cw = current;
  result.inlier = active;
  result.num_inliers = 0;
  for (bool a : active) result.num_inliers += a ? 1 : 0;
  result.success = ok;
  return result;
}

}  // namespace motslam
