#pragma once

// The per-frame object engine (docs/design.md section 1, ideas 3 and 4; the paper's "Separate map
// point creation" and "Foreground data association"): for every confirmed SORT track an ObjectState
// in the ObjectMap, measured from the frame's 3D detection, associated with its foreground points
// by the object-pose-guided reprojection K T_cw T_wo p_o, estimated by a pose-only optimisation on
// those points when enough match, and predicted by a constant-velocity model otherwise. At
// keyframes the matched points gain observations and the object's other labelled keypoints with a
// smooth depth inside its box are lifted into new points.
//
// Runs after the camera pose of the frame is known; it never touches the background map.

#include <map>
#include <optional>
#include <set>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "motslam/config.h"
#include "motslam/map/frame.h"
#include "motslam/map/keyframe.h"
#include "motslam/map/object_map.h"
#include "motslam/optimization/pose_optimizer.h"
#include "motslam/geometry/se3.h"
#include "motslam/objects/standing_object_fusion.h"

namespace motslam {

/// One live SORT track in a frame, as the object engine sees it.
struct ObjectMeasurement {
  int track_id = 0;
  int label = 0;
  bool confirmed = false;
  /// Matched to (or created from) a detection of this frame.
  bool detected = false;
  /// That detection's 3D box, camera frame [x, y, z, h, w, l, ry] (KITTI), when it has one.
  std::optional<Eigen::Matrix<double, 7, 1>> box3d;
};

/// What ObjectTracker::track found for one object in the last frame.
struct ObjectFrameResult {
  bool detected = false;
  /// T_wc * T_co of the frame's 3D box (heading flipped to agree with the prediction).
  std::optional<SE3> T_wo_detection;
  /// The same box in the frame's camera frame (T_co, heading flipped likewise): fuse_outputs
  /// re-expresses it with the camera pose after the keyframe's local BA.
  std::optional<SE3> T_co_detection;
  /// The reported pose of the frame (fuse_outputs): the object's pose with its centre fused
  /// with the detection's when the pose came from points or the object BA; absent when the
  /// object's own pose is reported as it is.
  std::optional<SE3> T_wo_output;
  /// Foreground points matched in the frame (inliers of the point-based pose when it ran):
  /// point id -> keypoint index.
  std::vector<std::pair<long, int>> inliers;
  int num_matches = 0;  ///< descriptor matches before the pose optimisation

  /// Archive (io/system_archive.h).
  void save(ArchiveWriter& w) const;
  static ObjectFrameResult load(ArchiveReader& r);
};

/// Component-wise median of measured sizes (zero when there are none).
Eigen::Vector3d median_dims(const std::vector<Eigen::Vector3d>& dims);

/// Per-keypoint depth-smoothness flags: keypoint i (with depth) is smooth when every valid
/// depth of `depth` (CV_32FC1; finite and in (min_depth, max_depth]) in the (2r+1)^2 window
/// around its nearest pixel is within ratio * d_i of its depth d_i. Keypoints without depth, and
/// those with `only_labelled` set whose label is not > 0, are false. All false when `depth` is
/// empty.
std::vector<bool> smooth_depth_flags(const Frame& frame, const cv::Mat& depth, int radius,
                                     double ratio, double min_depth, double max_depth,
                                     bool only_labelled = true);

/// The information-weighted fusion of two estimates of an object's centre: its point-based
/// pose T_wo_points (from `num_points` inlier matches) and its 3D detection T_wo_detection, seen
/// from a camera centred at camera_w. The detection's covariance is anisotropic about the ray
/// r (range |c_det - camera_w|): sd max(depth_sigma * r, 0.05) along it, max(depth_sigma / 5 *
/// r, 0.05) across; the points' is isotropic, sd points_sigma_scale (0.3 + 0.03 r)
/// sqrt(50 / num_points) m (fuse_outputs halves it for a pose the object BA refined, which
/// averages the detections of up to 5 keyframes). Returns T_wo_points with its translation
/// replaced by the fused centre (the box origin is its geometric centre); the rotation stays the
/// points', which the detection's yaw did not improve. The constants were fitted on the oracle
/// inputs (docs/experiments.md, Output fusion: how far to trust points and detections).
SE3 fuse_detection_centre(const SE3& T_wo_points, int num_points, const SE3& T_wo_detection,
                          const Eigen::Vector3d& camera_w, double depth_sigma,
                          double points_sigma_scale = 1.0);

class ObjectTracker {
 public:
  /// `objects` must outlive the tracker.
  ObjectTracker(const Config& config, ObjectMap& objects);

  /// One frame whose camera pose (frame.T_cw()) is known. `measurements` lists every live SORT
  /// track: objects are made for confirmed ones (class from the track) and erased (freeing
  /// their points) once their track is no longer listed; `depth` (the input depth map, may be
  /// empty) decides which keypoints may be lifted at a keyframe made from this frame. Per
  /// object: the detection pose (yaw turned by pi when it disagrees with the prediction by more
  /// than 90 degrees), the prediction T_wo * exp(velocity * dt), the projection search of its
  /// points from T_wo_init (the detection, else the prediction; both are tried when both exist
  /// and the one with more matches kept), then the pose: points (pose-only optimisation, at least
  /// object_min_points_pose inliers), else detection, else prediction, else none. Velocity:
  /// the body twist between two consecutive measured (not predicted) estimates over dt,
  /// exponentially smoothed by object_velocity_smoothing (the first one taken as it is);
  /// unchanged otherwise.
  void track(const Frame& frame, const cv::Mat& depth,
             const std::vector<ObjectMeasurement>& measurements);

  /// A keyframe made from the last tracked frame (before local mapping runs on it): object
  /// poses and detections at the keyframe, observations of the matched points, new points
  /// lifted from depth (labelled keypoints not matched yet, smooth depth, inside the box grown
  /// by object_box_margin; an object without a size yet: within 3 m of its origin), and the
  /// keyframe's object set. An object whose pose is this frame's detection (its points gave
  /// none) drops its points and keyframe poses first: they were in another object frame.
  /// Does nothing for another frame. (Aligning a new object's depths with its box before the
  /// lifting measured worse: docs/experiments.md, Foreground lifting: aligning the depth to the
  /// box, tried and dropped.)
  void process_keyframe(const KeyFrame& kf);

  /// The reported poses of the last tracked frame, once its camera pose is final (T_cw: after
  /// the keyframe's local BA when the frame made one) and the object BA has run. Per object of
  /// the frame with a detection and a pose from its points or the object BA
  /// (object_output_fusion on): T_wo_output = fuse_detection_centre(T_wo, num_tracked_points,
  /// T_cw^-1 T_co_detection, camera centre, object_detection_depth_sigma). Every object's
  /// detected centre T_cw^-1 T_co_detection also joins its StandingObjectFusion history; an
  /// object posed from its detection alone reports the detection's rotation at the fused centre
  /// of that history while it stands still (object_standing_fusion_max_speed > 0;
  /// standing_object_fusion.h), the detection as it is otherwise. The objects' own states are
  /// untouched: the points, the keyframe poses and the next prediction keep their T_wo.
  /// (A Kalman filter on the outputs lagged behind the detections' time-correlated errors, and
  /// averaging the standing objects' yaw lost AP: docs/experiments.md, Output fusion: how far to
  /// trust points and detections, and Standing-object fusion.)
  void fuse_outputs(const SE3& T_cw);

  /// Forgets the per-frame results and velocity history (the ObjectMap is reset by its owner).
  void reset();

  /// The last frame's per-object results, by track id.
  const std::map<int, ObjectFrameResult>& last_results() const { return results_; }
  /// The last frame's reported pose of the object when fuse_outputs fused one (T_wo_output),
  /// else null: the object's own T_wo is reported.
  const SE3* fused_output(int track_id) const;
  /// Whether the object's velocity has been measured (two measured estimates so far).
  bool velocity_known(int track_id) const { return velocity_known_.count(track_id) > 0; }
  long last_frame_id() const { return frame_id_; }
  /// Points created by the last process_keyframe.
  int last_created_points() const { return created_points_; }

  /// Archive (io/system_archive.h): the per-frame state, not the settings (the ObjectMap is
  /// its owner's to save).
  void save(ArchiveWriter& w) const;
  void load(ArchiveReader& r);

 private:
  /// Projection search of `object`'s points into `frame` at T_co; fills `matches` (point,
  /// keypoint) and returns the points projected inside the image.
  int search(const ObjectState& object, const Frame& frame, const SE3& T_co,
             std::vector<std::pair<std::shared_ptr<ObjectPoint>, int>>& matches) const;
  void update_object(ObjectState& object, const ObjectMeasurement& m, const Frame& frame);
  /// Erases points seen often but rarely matched (found < 0.25 visible after 5 visible).
  void cull_points(ObjectState& object);

  Config config_;
  ObjectMap& objects_;
  PoseOptimizer optimizer_;
  std::map<int, ObjectFrameResult> results_;
  std::vector<bool> smooth_;
  std::set<int> velocity_known_;  // objects with a measured velocity (the first is not smoothed)
  StandingObjectFusion standing_;  // every object's detected centres, for fuse_outputs
  long frame_id_ = -1;
  int created_points_ = 0;
};

}  // namespace motslam
