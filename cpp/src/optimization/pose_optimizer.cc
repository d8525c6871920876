#include "motslam/optimization/pose_optimizer.h"

#include <cmath>
#include <limits>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>

#include <ceres/ceres.h>

#include "motslam/optimization/pose_levenberg_marquardt.h"
#include "motslam/optimization/reprojection_error.h"
#include "motslam/optimization/se3_manifold.h"

namespace motslam {

namespace {

// One pass solved by Ceres (PoseOptimizerOptions::use_ceres): the reference that the built-in
// solver is checked against.
class CeresPass {
 public:
  CeresPass(const PinholeCamera& camera, const PoseOptimizerOptions& options,
            const std::vector<PoseCorrespondence>& correspondences) {
    costs_.resize(correspondences.size());
    for (size_t i = 0; i < correspondences.size(); ++i) {
      const PoseCorrespondence& c = correspondences[i];
      const double inv_sigma = std::sqrt(c.inv_sigma2);
      costs_[i].reset(options.use_autodiff
                          ? PoseOnlyReprojectionErrorAutoDiff::Create(camera, c.uv, c.p_w, inv_sigma)
                          : PoseOnlyReprojectionError::Create(camera, c.uv, c.p_w, inv_sigma));
    }
    solver_options_.minimizer_type = ceres::TRUST_REGION;
    solver_options_.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
    solver_options_.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
    solver_options_.max_num_iterations = options.iterations_per_pass;
    solver_options_.num_threads = 1;
    solver_options_.logging_type = ceres::SILENT;
    solver_options_.minimizer_progress_to_stdout = false;
    problem_options_.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    problem_options_.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    problem_options_.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  }

  PoseLevenbergMarquardtResult solve(const SE3& start, const std::vector<int>& used,
                                     double huber_delta) {
    double x[SE3Manifold::kAmbient];
    SE3Manifold::to_params(start, x);
    ceres::Problem problem(problem_options_);
    problem.AddParameterBlock(x, SE3Manifold::kAmbient, &manifold_);
    ceres::HuberLoss huber(huber_delta > 0.0 ? huber_delta : 1.0);
    ceres::LossFunction* loss = huber_delta > 0.0 ? &huber : nullptr;
    for (int i : used) problem.AddResidualBlock(costs_[static_cast<size_t>(i)].get(), loss, x);
    ceres::Solver::Summary summary;
    ceres::Solve(solver_options_, &problem, &summary);
    PoseLevenbergMarquardtResult r;
    r.usable = summary.IsSolutionUsable();
    r.T_cw = r.usable ? SE3Manifold::from_params(x) : start;
    r.iterations = summary.num_successful_steps + summary.num_unsuccessful_steps;
    return r;
  }

 private:
  std::vector<std::unique_ptr<ceres::CostFunction>> costs_;
  SE3Manifold manifold_;
  ceres::Solver::Options solver_options_;
  ceres::Problem::Options problem_options_;
};

}  // namespace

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
  const std::vector<bool> in_front_at_init = active;

  // Built only for the reference: tracking runs this several times a frame.
  std::optional<CeresPass> ceres_pass;
  if (options_.use_ceres) ceres_pass.emplace(camera_, options_, correspondences);
  SE3 current = T_cw_init;
  bool ok = true;
  std::vector<int> used;
  used.reserve(n);
  for (int pass = 0; pass < options_.passes; ++pass) {
    const SE3 start = options_.reset_each_pass ? T_cw_init : current;
    used.clear();
    for (size_t i = 0; i < n; ++i) {
      // An inlier at `current` (in front of it) may lie behind the camera at the initial pose
      // that a reset restarts from: leave it out.
      if (active[i] && (!options_.reset_each_pass || in_front_at_init[i])) {
        used.push_back(static_cast<int>(i));
      }
    }
    if (static_cast<int>(used.size()) < options_.min_inliers) break;
    const double huber = pass < options_.robust_passes ? options_.huber_delta : 0.0;
    const PoseLevenbergMarquardtResult solved =
        ceres_pass ? ceres_pass->solve(start, used, huber)
                   : solve_pose_levenberg_marquardt(camera_, start, correspondences, used, huber,
                                                    options_.iterations_per_pass);
    if (!solved.usable) {
      ok = false;
      break;
    }
    current = solved.T_cw;
    result.iterations += solved.iterations;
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
