#pragma once

// The least-squares problem of the local BA (local_bundle_adjustment.h) and the object BA's
// foreground part (object_bundle_adjustment.h), built the same way for either solver:
//
// - the built-in one (make_schur_bundle_problem, the default): Levenberg-Marquardt with the
//   points eliminated by their Schur complement and the reduced camera system solved densely,
//   Ceres' DENSE_SCHUR without Ceres' per-residual bookkeeping, which dominated a keyframe's BA;
// - Ceres (make_ceres_bundle_problem, Config::ba_use_ceres), the reference it is tested against.
//
// Parameters live in two caller-owned arrays: poses, 7 doubles each (SE3Manifold's layout and
// right update), and points, 3 doubles each. A block's kind is the array it lies in. Points are
// eliminated, poses are kept; a pose can be held constant. The residuals are the project's Ceres
// cost functions, with an optional Huber loss.

#include <atomic>
#include <initializer_list>
#include <memory>

#include <ceres/cost_function.h>

namespace motslam {

/// How a BundleProblem is solved (the trust-region rules: levenberg_marquardt_radius.h).
struct BundleSolveOptions {
  int max_iterations = 10;
  double function_tolerance = 1e-6;  ///< stop once a step lowers the cost by less than this part
  int threads = 1;                   ///< Ceres' num_threads (the built-in solver uses one)
  /// Checked before each iteration: once set, the solve stops and keeps its last accepted point
  /// (ORB-SLAM's mbAbortBA).
  const std::atomic<bool>* abort = nullptr;
};

/// What a solve did.
struct BundleSolveSummary {
  bool aborted = false;  ///< `abort` stopped it
  /// Ceres' count (successful + unsuccessful steps): 1 for the start, plus each step taken or
  /// refused.
  int iterations = 0;
  double initial_cost = 0.0, final_cost = 0.0;  ///< 0.5 sum rho(|r|^2)
};

class BundleProblem {
 public:
  virtual ~BundleProblem() = default;
  /// Adds a residual on `blocks`, given in the cost function's parameter order, each inside the
  /// pose or the point array; at most one may be a point. huber_delta <= 0: no loss. The cost
  /// function must outlive the problem.
  virtual void add_residual(const ceres::CostFunction* cost, double huber_delta,
                            std::initializer_list<double*> blocks) = 0;
  /// Holds a pose block (added or not yet) at its value.
  virtual void set_constant(const double* pose) = 0;
  /// Whether a residual uses the block.
  virtual bool has_block(const double* block) const = 0;
  virtual int num_residuals() const = 0;
  /// Minimises 0.5 sum rho(|r|^2) over the free blocks, from their values, in place.
  virtual BundleSolveSummary solve(const BundleSolveOptions& options) = 0;
};

/// Both take the arrays' starts and their block counts; the arrays must outlive the problem.
std::unique_ptr<BundleProblem> make_schur_bundle_problem(double* poses, int num_poses,
                                                         double* points, int num_points);
std::unique_ptr<BundleProblem> make_ceres_bundle_problem(double* poses, int num_poses,
                                                         double* points, int num_points);

}  // namespace motslam
