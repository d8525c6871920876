#pragma once

// Camera tracking (ORB-SLAM's Tracking): metric initialisation from the first frame with enough
// depth (kMotslam, kRgbd) or two-view initialisation (kMono), a constant-velocity motion model
// with projection search against the last frame (checked against other hypotheses when it keeps
// too few inliers), a reference-keyframe fallback by descriptor matching, relocalisation
// (Relocalizer) and new maps after a loss, then a projection search against the local map, a
// pose-only optimisation after each search, and the keyframe decision. Keypoints labelled as
// objects (Frame::label != 0) take no part. New keyframes are made here (points lifted from
// depth); LocalMapper refines them.

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "motslam/config.h"
#include "motslam/map/frame.h"
#include "motslam/map/keyframe.h"
#include "motslam/map/map.h"
#include "motslam/optimization/pose_optimizer.h"
#include "motslam/slam/relocalizer.h"

namespace motslam {

/// Per-frame tracking state (StepResult.tracking_state gives the names):
/// - kInitializing "initializing": no map yet (waiting for depth or for a second view); the
///   frame has no pose in the trajectory.
/// - kOk "ok": tracked against the map (motion model or reference keyframe, then local map).
/// - kLost "lost": tracking and relocalisation failed; the pose is the constant-velocity
///   prediction from the last tracked frame.
/// - kRelocalized "relocalized": tracked again after lost frames, or recovered within the frame
///   by relocalisation against recent keyframes when both the motion model and the reference
///   keyframe failed.
/// - kNewMap "new_map": relocalisation failed for Config.relocalization_max_frames frames and a
///   new map was started at this frame (from its depth, or by a new two-view initialisation in
///   kMono), anchored at the predicted pose so that the trajectory stays continuous.
enum class TrackingState { kInitializing, kOk, kLost, kRelocalized, kNewMap };

/// "initializing" | "ok" | "lost" | "relocalized" | "new_map".
std::string tracking_state_name(TrackingState state);

/// What the keyframe decision needs to know of a mapper on its own thread (Config.mapping
/// "thread", slam/mapping_thread.h): ORB-SLAM's AcceptKeyFrames and KeyframesInQueue.
struct MapperStatus {
  bool idle = true;  ///< nothing queued and no keyframe being processed
  int queued = 0;    ///< keyframes waiting
};

struct TrackResult {
  TrackingState state = TrackingState::kInitializing;
  /// Inlier map points of the frame after tracking.
  int num_tracked = 0;
  /// The keyframe made from this frame, if one was (the caller runs local mapping on it).
  std::shared_ptr<KeyFrame> new_keyframe;
  /// Two-view initialisation only: the first keyframe, made from the earlier reference frame;
  /// new_keyframe is the second.
  std::shared_ptr<KeyFrame> initial_keyframe;
  /// The motion-model solution failed the prior check and a prior-free one replaced it.
  bool prior_rejected = false;
  /// Thread mode: the frame wanted to be a keyframe while the mapper was busy, so its running
  /// BA should stop (ORB-SLAM's InterruptBA), whether or not the keyframe was made.
  bool interrupt_mapper = false;
};

class ArchiveLoadRefs;
class ArchiveReader;
class ArchiveSaveRefs;
class ArchiveWriter;

class Tracker {
 public:
  /// `map` must outlive the tracker.
  Tracker(const Config& config, Map& map);

  /// Estimates frame.T_cw(), associates its keypoints with map points and decides whether it
  /// becomes a keyframe. Order: motion model (checked against a prior-free relocalisation when
  /// it keeps too few inliers, Config.prior_check_ratio), reference keyframe, relocalisation;
  /// each followed by the local-map search. A failed frame is reported lost with the
  /// constant-velocity prediction; after Config.relocalization_max_frames such frames a new map
  /// starts (see TrackingState). Never throws for content (blank, repeated or unrelated images).
  /// `mapper`: the mapping thread's status (thread mode), which the keyframe decision obeys as
  /// ORB-SLAM's NeedNewKeyFrame; null when the mapper runs inline (always idle).
  TrackResult track(Frame& frame, const MapperStatus* mapper = nullptr);

  TrackingState state() const { return state_; }
  /// The constant-velocity prediction of the next frame's T_cw (the last frame's pose when no
  /// velocity is known yet); none before the first tracked frame.
  std::optional<SE3> predicted_T_cw() const;
  /// The keyframe sharing most points with the last frame (null before initialisation).
  const std::shared_ptr<KeyFrame>& reference_keyframe() const { return reference_kf_; }

  /// Archive (io/system_archive.h; tracker_archive.cc): the tracking state, not the settings.
  void save(ArchiveWriter& w, ArchiveSaveRefs& refs) const;
  void load(ArchiveReader& r, const ArchiveLoadRefs& refs);

 private:
  /// Frames while no map exists (first initialisation or a kMono re-initialisation).
  TrackResult track_initializing(Frame& frame);
  /// The first map from the frame's depth, the frame at pose `anchor`.
  bool initialize(Frame& frame, const SE3& anchor);
  /// Two-view initialisation (kMono): keeps a reference frame, matches the frame against it
  /// (brute force with the rotation check), runs TwoViewInitializer and on success makes the two
  /// keyframes and their points (median depth 1), refines them with a BA over both and returns
  /// true (result.initial_keyframe, result.new_keyframe set). When re-initialising after a
  /// loss, the map is then moved to the reference frame's predicted pose and scaled so that the
  /// baseline matches the last velocity. `anchor` is the frame's predicted pose.
  bool initialize_monocular(Frame& frame, const SE3& anchor, TrackResult& result);
  void set_init_reference(const Frame& frame, const SE3& T_cw);
  /// Projection search of the last frame's points from pose `prior`, then pose optimisation.
  bool track_motion_model(Frame& frame, const SE3& prior);
  /// Whether the motion-model solution needs checking (Config.prior_check_ratio and the depth
  /// agreement), and the score that ranks the hypotheses: inliers, less twice the inliers at a
  /// depth that disagrees with the measured one.
  /// Both count label-0 keypoints only (not those of static objects): see tracker.cc.
  bool prior_suspicious(const Frame& frame) const;
  int prior_score(const Frame& frame) const;
  /// Inliers of the frame on label-0 keypoints (the true background).
  int background_inliers(const Frame& frame) const;
  bool track_reference_keyframe(Frame& frame);
  /// Relocalisation against the reference keyframe and the newest keyframes.
  bool relocalize(Frame& frame);
  /// Local-map search and pose optimisation; true when enough inliers remain. The map points'
  /// visible / found counters are only updated by commit_counters, for the solution kept.
  bool track_local_map(Frame& frame);
  void commit_counters(const Frame& frame);
  /// Optimises frame.T_cw over its background associations, clears the outliers' associations
  /// and returns the number of inliers (0 when the optimiser did not run).
  int optimize_pose(Frame& frame);
  void update_local_map(const Frame& frame);
  /// The local-map search: the frame's points and the local points found in view become
  /// visible_points_ (committed by commit_counters).
  int search_local_points(Frame& frame);
  /// ORB-SLAM's NeedNewKeyFrame. With a busy `mapper` (thread mode) the least spacing rule
  /// (c1b) does not apply, and a keyframe that is still needed asks for the running BA to stop
  /// (`interrupt`) and is made only with depth and fewer than MappingThread::kQueueCapacity
  /// keyframes queued (a monocular one waits).
  bool need_keyframe(const Frame& frame, const MapperStatus* mapper, bool* interrupt) const;
  std::shared_ptr<KeyFrame> create_keyframe(Frame& frame);
  /// A lost frame: after enough of them, a new map (TrackingState::kNewMap).
  void handle_lost(Frame& frame, const SE3& predicted, TrackResult& result);
  /// Lifts every background keypoint with depth of `kf` (the nearest first; all those closer
  /// than close_depth and at least `min_points` in all) unless it already has a point.
  void add_depth_points(KeyFrame& kf, Frame& frame, int min_points, bool all);
  bool uses_depth() const { return config_.mode != Mode::kMono; }

  Config config_;
  Map& map_;
  PoseOptimizer optimizer_;
  Relocalizer relocalizer_;
  TrackingState state_ = TrackingState::kInitializing;
  std::optional<Frame> last_frame_;
  std::optional<Frame> init_reference_;  // kMono, before initialisation
  SE3 init_reference_T_cw_;              // its predicted pose when re-initialising
  bool reinitializing_ = false;          // kMono: a new two-view map after a loss
  SE3 velocity_;  // T_cw(current) * T_cw(last)^-1
  bool has_velocity_ = false;
  std::shared_ptr<KeyFrame> reference_kf_;
  std::vector<std::shared_ptr<KeyFrame>> local_keyframes_;
  std::vector<std::shared_ptr<MapPoint>> local_points_;
  std::vector<std::shared_ptr<MapPoint>> visible_points_;  // of the last local-map search
  long search_stamp_ = 0;  // one per local-map search (MapPoint bookkeeping)
  long last_keyframe_frame_id_ = -1;
  long last_relocalization_frame_id_ = -1000000;
  int lost_frames_ = 0;
  int inliers_ = 0;
  int last_inliers_ = 0;  // label-0 inliers of the last tracked frame
};

}  // namespace motslam
