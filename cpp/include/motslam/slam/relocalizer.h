#pragma once

// Relocalisation (ORB-SLAM's Tracking::Relocalization without a vocabulary): a frame is matched
// against the map points of candidate keyframes by brute-force descriptor matching (ratio test,
// rotation check), the pose is found by PnP RANSAC (cv::solvePnPRansac, EPnP), refined by the
// pose optimiser, and grown by projection searches of the keyframe's points until enough
// inliers hold. Only background keypoints (label 0) take part. The caller then searches the
// local map from the pose (Tracker::track_local_map), as ORB-SLAM does.

#include <memory>
#include <vector>

#include "motslam/config.h"
#include "motslam/map/frame.h"
#include "motslam/map/keyframe.h"
#include "motslam/optimization/pose_optimizer.h"

namespace motslam {

/// What one relocalisation did.
struct Relocalization {
  bool success = false;
  long keyframe_id = -1;  ///< the keyframe that gave the pose (success only)
  int matches = 0;        ///< descriptor matches with that keyframe (the best tried otherwise)
  int pnp_inliers = 0;
  int inliers = 0;        ///< pose-optimisation inliers at the end
  int keyframes_tried = 0;
};

/// Optimises frame.T_cw() over the frame's background associations (PoseOptimizer), clears the
/// associations found outliers and returns the number of inliers (0, frame unchanged, when the
/// optimiser could not run).
int optimize_frame_pose(const PoseOptimizer& optimizer, Frame& frame);

/// Depth agreement of a frame's associations: counts the inliers (associated background
/// keypoints) with depth, and those whose map point's predicted depth differs from the
/// measured one by more than `tolerance` times it.
struct DepthAgreement {
  int inliers = 0;
  int with_depth = 0;
  int inconsistent = 0;
  /// inconsistent / with_depth (0 without depth).
  double inconsistent_fraction() const {
    return with_depth > 0 ? static_cast<double>(inconsistent) / with_depth : 0.0;
  }
};
/// Which associated keypoints depth_agreement counts.
enum class InlierSet {
  kBackground,      ///< every keypoint serving the background (label 0 or a static object)
  kTrueBackground,  ///< label-0 keypoints alone (static objects left out)
};
DepthAgreement depth_agreement(const Frame& frame, double tolerance,
                               InlierSet set = InlierSet::kBackground);

class Relocalizer {
 public:
  explicit Relocalizer(const Config& config);

  /// Tries `candidates` in order (bad or null ones skipped) and stops at the first that gives
  /// at least config.relocalization_min_inliers inliers. On success the frame holds that pose
  /// and its inlier associations; otherwise the frame's pose and associations are as on entry.
  Relocalization relocalize(Frame& frame,
                            const std::vector<std::shared_ptr<KeyFrame>>& candidates) const;

  /// One keyframe (the steps of relocalize); `out` receives the counts. On failure the frame's
  /// associations are cleared and its pose is left undefined.
  bool try_keyframe(Frame& frame, const KeyFrame& kf, Relocalization& out) const;

 private:
  Config config_;
  PoseOptimizer optimizer_;
};

}  // namespace motslam
