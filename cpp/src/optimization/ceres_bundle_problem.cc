#include <map>
#include <memory>
#include <optional>
#include <set>
#include <vector>

#include <ceres/ceres.h>

#include "motslam/optimization/bundle_problem.h"
#include "motslam/optimization/se3_manifold.h"

namespace motslam {
namespace {

// Thread mode: stops a solve once a newer keyframe is queued. SOLVER_TERMINATE_SUCCESSFULLY
// rather than SOLVER_ABORT: Ceres only accepts steps that lower the cost, so the iterate it
// stops at is usable (USER_SUCCESS) and is written back, as ORB-SLAM keeps the result of a
// g2o run cut by mbAbortBA.
class AbortCallback : public ceres::IterationCallback {
 public:
  explicit AbortCallback(const std::atomic<bool>& abort) : abort_(abort) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary&) override {
    if (!abort_.load(std::memory_order_relaxed)) return ceres::SOLVER_CONTINUE;
    fired_ = true;
    return ceres::SOLVER_TERMINATE_SUCCESSFULLY;
  }
  bool fired() const { return fired_; }

 private:
  const std::atomic<bool>& abort_;
  bool fired_ = false;
};

// The reference: a ceres::Problem with SE3Manifold on the poses and DENSE_SCHUR with the
// points in the first elimination group. The problem owns no cost function, loss or manifold.
class CeresBundleProblem final : public BundleProblem {
 public:
  CeresBundleProblem(double* poses, int num_poses)
      : poses_(poses), poses_end_(poses + 7 * num_poses), problem_(problem_options()),
        ordering_(std::make_shared<ceres::ParameterBlockOrdering>()) {}

  void add_residual(const ceres::CostFunction* cost, double huber_delta,
                    std::initializer_list<double*> blocks) override {
    std::vector<double*> parameters(blocks);
    for (double* block : parameters) {
      if (problem_.HasParameterBlock(block)) continue;
      if (is_pose(block)) {
        problem_.AddParameterBlock(block, 7, &manifold_);
        if (constant_.count(block)) problem_.SetParameterBlockConstant(block);
        ordering_->AddElementToGroup(block, 1);
      } else {
        problem_.AddParameterBlock(block, 3);
        ordering_->AddElementToGroup(block, 0);
      }
    }
    // Ceres' API takes a mutable cost function; it only evaluates it.
    problem_.AddResidualBlock(const_cast<ceres::CostFunction*>(cost), loss(huber_delta),
                              parameters);
  }

  void set_constant(const double* pose) override {
    constant_.insert(pose);
    double* block = const_cast<double*>(pose);
    if (problem_.HasParameterBlock(block)) problem_.SetParameterBlockConstant(block);
  }

  bool has_block(const double* block) const override {
    return problem_.HasParameterBlock(const_cast<double*>(block));
  }

  int num_residuals() const override { return problem_.NumResidualBlocks(); }

  BundleSolveSummary solve(const BundleSolveOptions& options) override {
    ceres::Solver::Options solver;
    solver.linear_solver_type = ceres::DENSE_SCHUR;
    solver.linear_solver_ordering = ordering_;
    solver.max_num_iterations = options.max_iterations;
    solver.function_tolerance = options.function_tolerance;
    solver.num_threads = options.threads;
    solver.logging_type = ceres::SILENT;
    solver.minimizer_progress_to_stdout = false;
    std::optional<AbortCallback> callback;
    if (options.abort) {
      callback.emplace(*options.abort);
      solver.callbacks.push_back(&*callback);
    }
    ceres::Solver::Summary summary;
    ceres::Solve(solver, &problem_, &summary);
    BundleSolveSummary out;
    out.aborted = callback && callback->fired();
    out.iterations = summary.num_successful_steps + summary.num_unsuccessful_steps;
    out.initial_cost = summary.initial_cost;
    out.final_cost = summary.final_cost;
    return out;
  }

 private:
  static ceres::Problem::Options problem_options() {
    ceres::Problem::Options o;
    o.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    o.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    o.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    return o;
  }
  bool is_pose(const double* block) const { return block >= poses_ && block < poses_end_; }
  ceres::LossFunction* loss(double huber_delta) {
    if (!(huber_delta > 0.0)) return nullptr;
    auto& loss = losses_[huber_delta];
    if (!loss) loss = std::make_unique<ceres::HuberLoss>(huber_delta);
    return loss.get();
  }

  const double *poses_, *poses_end_;
  // Declared before the problem, which refers to them until it is destroyed.
  SE3Manifold manifold_;
  std::map<double, std::unique_ptr<ceres::HuberLoss>> losses_;
  ceres::Problem problem_;
  std::shared_ptr<ceres::ParameterBlockOrdering> ordering_;
  std::set<const double*> constant_;
};

}  // namespace

std::unique_ptr<BundleProblem> make_ceres_bundle_problem(double* poses, int num_poses, double*,
                                                         int) {
  return std::make_unique<CeresBundleProblem>(poses, num_poses);
}

}  // namespace motslam
