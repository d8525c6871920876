#pragma once

// Pose-only optimisation of a camera from 2D-3D correspondences: ORB-SLAM's PoseOptimization
// written with Ceres and the residuals of reprojection_error.h.
//
// The estimate is T_cw (world -> camera). Each pass restarts from the initial pose (as ORB-SLAM
// does, unless Options::reset_each_pass is false), runs a few Levenberg-Marquardt iterations
// over the correspondences currently classified inliers, then classifies every correspondence
// again by its chi-square at the new pose: chi2 = |uv - pi(K T_cw p_w)|^2 * inv_sigma2 greater
// than Options::chi2_threshold (or a point not in front of the camera) is an outlier for the next
// pass. Outliers are re-tested every pass and may come back. The Huber loss is used in the first
// Options::robust_passes passes and dropped after. Each pass is a Levenberg-Marquardt solve on
// the 6x6 normal equations, single-threaded and deterministic: the built-in one of
// pose_levenberg_marquardt.h by default, or Ceres' (DENSE_NORMAL_CHOLESKY) with
// Options::use_ceres, which follows the same step rules and is the reference in the tests.

#include <vector>

#include <Eigen/Core>

#include "motslam/geometry/camera.h"
#include "motslam/geometry/chi_square.h"
#include "motslam/optimization/cost_functions.h"
#include "motslam/geometry/se3.h"

namespace motslam {

/// One 2D-3D correspondence: a keypoint at pixel `uv`, with information weight
/// `inv_sigma2` = 1 / sigma^2 (octave_inv_sigma2 of its pyramid level), of the world point p_w.
struct PoseCorrespondence {
  Eigen::Vector2d uv = Eigen::Vector2d::Zero();
  Eigen::Vector3d p_w = Eigen::Vector3d::Zero();
  double inv_sigma2 = 1.0;
};

struct PoseOptimizerOptions {
  int passes = 4;                ///< ORB-SLAM: 4
  int iterations_per_pass = 10;  ///< Levenberg-Marquardt iterations per pass (ORB-SLAM: 10)
  double chi2_threshold = kChi2TwoDof;
  double huber_delta = 2.447651937;  ///< sqrt(5.991): Huber on the chi-square above 5.991
  int robust_passes = 3;             ///< passes with the Huber loss (ORB-SLAM: all but the last)
  bool reset_each_pass = true;       ///< restart every pass from the initial pose (ORB-SLAM)
  /// Stop (keeping the last estimate and classification) when fewer inliers remain for the next
  /// pass; also the least number of correspondences to optimise at all.
  int min_inliers = 10;
  /// Solve each pass with Ceres instead of the built-in dense solver: the same minimum at
  /// several times the cost (docs/experiments.md, "The step after the mapping thread").
  bool use_ceres = false;
  bool use_autodiff = false;  ///< with use_ceres: automatic instead of analytic Jacobians
};

struct PoseOptimizationResult {
  SE3 T_cw;                  ///< optimised world -> camera pose (the initial one if not run)
  std::vector<bool> inlier;  ///< one flag per correspondence, after the last pass
  int num_inliers = 0;
  int passes_run = 0;
  int iterations = 0;  ///< Levenberg-Marquardt iterations over all passes
  /// False when there were fewer than min_inliers correspondences in front of the camera to
  /// start with (T_cw is then the initial pose and every flag false) or a solve failed.
  bool success = false;
};

class PoseOptimizer {
 public:
  explicit PoseOptimizer(const PinholeCamera& camera,
                         const PoseOptimizerOptions& options = PoseOptimizerOptions());

  /// Optimises T_cw starting at `T_cw_init` over `correspondences`. Throws
  /// std::invalid_argument if an inv_sigma2 is not finite and > 0.
  PoseOptimizationResult optimize(const SE3& T_cw_init,
                                  const std::vector<PoseCorrespondence>& correspondences) const;

  /// chi2 of one correspondence at T_cw, or +infinity if the point is not in front of the camera.
  double chi2(const SE3& T_cw, const PoseCorrespondence& c) const;

  const PinholeCamera& camera() const { return camera_; }
  const PoseOptimizerOptions& options() const { return options_; }

 private:
  PinholeCamera camera_;
  PoseOptimizerOptions options_;
};

}  // namespace motslam
