#pragma once

// One pass of the pose-only optimisation as a dense 6-dof Levenberg-Marquardt: the same
// problem that PoseOptimizer hands Ceres (its residuals, the SE3Manifold's right update, the
// Huber loss) with the normal equations summed straight into a 6x6 matrix. Ceres spends most
// of a tracking solve on its per-residual bookkeeping; this keeps only the arithmetic.
//
// The step rules are those of Ceres' default trust-region LM (levenberg_marquardt_radius.h), so
// both reach the same minimum. A candidate with a point at or behind
// kMinReprojectionDepth is refused, as Ceres refuses a failed evaluation. It stops at the
// iteration cap or at Ceres' default function (1e-6), gradient (1e-10) and parameter (1e-8)
// tolerances.

#include <vector>

#include <Eigen/Core>

#include "motslam/geometry/camera.h"
#include "motslam/geometry/se3.h"

namespace motslam {

struct PoseCorrespondence;

struct PoseLevenbergMarquardtResult {
  SE3 T_cw;            ///< the last accepted pose (the start when no step was taken)
  /// Ceres' count (its successful + unsuccessful steps): 1 for the evaluation at the start, plus
  /// each step accepted or refused; a last step cut short by a tolerance does not count.
  int iterations = 0;
  /// False when the start itself cannot be evaluated (a point at or behind the camera).
  bool usable = false;
};

/// Minimises 0.5 sum rho(|r_i|^2) over T_cw, from `start`, over correspondences[used[k]], where
/// r_i = sqrt(inv_sigma2) (uv - pi(K T_cw p_w)) and rho is Huber's loss on the squared norm with
/// threshold huber_delta (huber_delta <= 0: plain least squares). At most max_iterations steps.
PoseLevenbergMarquardtResult solve_pose_levenberg_marquardt(
    const PinholeCamera& camera, const SE3& start,
    const std::vector<PoseCorrespondence>& correspondences, const std::vector<int>& used,
    double huber_delta, int max_iterations);

}  // namespace motslam
