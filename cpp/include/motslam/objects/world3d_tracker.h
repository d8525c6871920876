#pragma once

// World-frame 3D multi-object tracking (Config.association = "world3d"): AB3DMOT's tracker
// (Weng et al., IROS 2020) in the world frame of our own SLAM map, with ByteTrack's second,
// low-score stage (Zhang et al., ECCV 2022) and SORT's 2D IoU for detections without a 3D box.
// It returns the same Track rows as SortTracker, so the object pipeline consumes either.
//
// One update(detections, T_wc), T_wc a camera -> world pose for the frame (a prediction: the
// camera is tracked after the association, which labels its keypoints), step by step:
//   1. frame_count += 1. Every track predicts its 2D box filter (BoxKalmanFilter) and, when it
//      has one, its 3D filter (Box3dKalmanFilter); age, hit_streak and time_since_update as in
//      SortTracker. Tracks whose predicted 2D box is not finite are erased.
//   2. The detections split into high (score >= high_score) and low (low_score <= score <
//      high_score); the others are ignored. A 3D box [x, y, z, h, w, l, ry]
//      (camera frame, KITTI) is moved into the world by T_wc.
//   3. Stage 1: high detections with a 3D box against tracks with a 3D state, Hungarian on
//      1 - GIoU_3D (giou3d.h); pairs of other labels (class_aware), with centres more than
//      max_distance apart, or with GIoU < giou_threshold are forbidden.
//   4. Stage 2: the high detections left against the tracks left, on 1 - IoU of the 2D boxes,
//      IoU >= iou_threshold; a detection with a 3D box may not take a track with a 3D state
//      here (stage 1 turned that pair down).
//   5. Stage 3: the low detections against the tracks still unmatched, as stage 1 then as
//      stage 2. Low detections never start a track.
//   6. A matched track fuses the detection's 2D box into its 2D filter (restarts the filter
//      at it when their IoU is under iou_threshold, which a 3D match allows); hits, hit_streak,
//      time_since_update, score and detection_index as in SortTracker; its 3D box is kept for
//      fuse(). Each unmatched high detection starts a track (next id), with a 3D state when it
//      has a 3D box.
//   7. Confirmation and erasure as SortTracker's (min_hits, max_age, persistent confirmation).
// fuse(T_wc, states), once the frame's camera pose is final, fuses each kept 3D box, moved into
// the world with that pose, into its track's 3D filter (or starts the filter). A track given an
// object state's estimate (its pose from points or the object BA, or its standing-fused centre)
// fuses the estimate's box when the frame gave it no 3D box, and the estimate's velocity when
// it has one: the object map's evidence (foreground points over keyframes, a history of
// detections) carries the filter where the detector does not.
//
// Cost: 1 - GIoU (AB3DMOT's best metric on KITTI) rather than a Mahalanobis distance: it needs
// no calibrated covariance of the detector's boxes, and it sees size and heading as well as the
// centre. Settings and their tuning: docs/experiments.md, "World-frame 3D association".

#include <map>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "motslam/geometry/se3.h"
#include "motslam/objects/box3d_kalman_filter.h"
#include "motslam/objects/box_kalman_filter.h"
#include "motslam/objects/sort_tracker.h"

namespace motslam {

struct World3dOptions {
  double giou_threshold = -0.2;  ///< 3D pairs with GIoU below this are not matched
  double iou_threshold = 0.3;    ///< 2D pairs with IoU below this are not matched
  double high_score = 0.9;       ///< detections from this score start tracks
  /// Detections from this score (below high_score) extend tracks; >= high_score: no such stage.
  double low_score = 0.9;
  double max_distance = 10.0;    ///< m: 3D pairs with centres further apart are not matched
  int max_age = 2;
  int min_hits = 3;
  bool class_aware = true;
  bool persistent_confirmation = true;

  /// Throws std::invalid_argument naming the field for a value out of range.
  void validate() const;
};

/// One frame's detections for World3dTracker::update.
struct World3dDetections {
  SortTracker::Boxes boxes;  ///< (N, 4) x1 y1 x2 y2, x2 > x1, y2 > y1
  Eigen::VectorXd scores;    ///< (N,)
  Eigen::VectorXi labels;    ///< (N,)
  /// (N, 7) camera-frame [x, y, z, h, w, l, ry] (KITTI); an all-NaN row: no 3D box.
  Eigen::Matrix<double, Eigen::Dynamic, 7, Eigen::RowMajor> boxes3d;
};

/// A camera-frame KITTI box [x, y, z, h, w, l, ry] as a world box [x, y, z, yaw, l, w, h]
/// (giou3d.h's OrientedBox) under the camera -> world pose T_wc: the geometric centre moved,
/// the yaw the heading of the box's length axis in the world's x-z plane.
Eigen::Matrix<double, 7, 1> world_box(const Eigen::Matrix<double, 7, 1>& box_c, const SE3& T_wc);
/// The world box [x, y, z, yaw, l, w, h] of a box pose T_wo (box3d.h's frame: origin at the
/// geometric centre, x along the length) of size dims_hwl = (h, w, l).
Eigen::Matrix<double, 7, 1> world_box_of_pose(const SE3& T_wo, const Eigen::Vector3d& dims_hwl);

/// An object state's estimate of its track's box, fed back by World3dTracker::fuse.
struct World3dStateEstimate {
  Eigen::Matrix<double, 7, 1> box;          ///< world [x, y, z, yaw, l, w, h]
  std::optional<Eigen::Vector3d> velocity;  ///< the centre's world velocity, m per frame
};

class World3dTracker {
 public:
  explicit World3dTracker(const World3dOptions& options = World3dOptions());

  /// Associates one frame (header comment, steps 1-7). Returns all live tracks in increasing
  /// track id. Throws std::invalid_argument naming the argument for bad input; the tracker is
  /// then unchanged.
  std::vector<Track> update(const World3dDetections& detections, const SE3& T_wc);
  /// Fuses the last update's 3D boxes with the frame's final camera -> world pose, or the
  /// object states' estimates by track id where given (header comment).
  void fuse(const SE3& T_wc, const std::map<int, World3dStateEstimate>& states = {});
  /// The world frame was replaced (a new map): every 3D state is dropped, and restarts from
  /// its track's next 3D detection.
  void forget_world();

  std::vector<Track> tracks() const;
  /// The 3D state [x, y, z, yaw, l, w, h] of a live track, when it has one.
  std::optional<Eigen::Matrix<double, 7, 1>> world_box_of(int track_id) const;
  void reset();

  const World3dOptions& options() const { return options_; }
  long frame_count() const { return frame_count_; }

  /// Archive (io/system_archive.h): the tracks and counters, not the settings.
  void save(ArchiveWriter& w) const;
  void load(ArchiveReader& r);

 private:
  struct Entry {
    Track track;
    BoxKalmanFilter filter;
    std::optional<Box3dKalmanFilter> filter3d;
    bool was_confirmed = false;
    /// This frame's camera-frame 3D box, waiting for fuse().
    std::optional<Eigen::Matrix<double, 7, 1>> pending;

    void save(ArchiveWriter& w) const;
    static Entry load(ArchiveReader& r);
  };

  World3dOptions options_;
  std::vector<Entry> entries_;  // increasing track id
  long frame_count_ = 0;
  int next_id_ = 1;
};

}  // namespace motslam
