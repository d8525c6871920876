#pragma once

// The SLAM system behind motslam.System.step (docs/design.md section 3): a frame in, the camera
// pose and tracking state out. With Config.mapping "inline" (default) it is synchronous and
// deterministic: a keyframe's local mapping runs inside the step that made it, single-threaded,
// so two runs on the same input give identical outputs. With "thread" the local mapping runs on
// its own thread (slam/mapping_thread.h) and a step never waits for a local BA.
//
// Locks: mutex_ serialises the steps and the readers; map_mutex_ (the map lock) guards the Map,
// the ObjectMap, the object tracker and the LocalMapper, and is held by a step from the camera
// tracking to its end and by the mapping thread outside its Ceres solves. The order is mutex_,
// then map_mutex_, then the mapping thread's queue lock.

#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "motslam/config.h"
#include "motslam/slam/local_mapper.h"
#include "motslam/slam/mapping_thread.h"
#include "motslam/map/map.h"
#include "motslam/map/object_map.h"
#include "motslam/objects/object_tracker.h"
#include "motslam/features/orb_extractor.h"
#include "motslam/geometry/se3.h"
#include "motslam/objects/sort_tracker.h"
#include "motslam/objects/world3d_tracker.h"
#include "motslam/objects/static_objects.h"
#include "motslam/slam/tracker.h"

namespace motslam {

/// The network outputs of one frame (docs/design.md section 3), one row per detection. Stored
/// with the frame; the multi-object tracking of a later issue consumes them.
struct Detections {
  Eigen::Matrix<double, Eigen::Dynamic, 4, Eigen::RowMajor> boxes;    ///< x1 y1 x2 y2, pixels
  Eigen::VectorXd scores;                                             ///< in [0, 1]
  Eigen::VectorXi labels;                                             ///< class ids
  /// (H, W) CV_32SC1 instance map: k + 1 marks detection k, 0 none; empty when absent.
  cv::Mat instance_map;
  Eigen::Matrix<double, Eigen::Dynamic, 7, Eigen::RowMajor> boxes3d;  ///< x y z h w l ry; NaN row = none
  int size() const { return static_cast<int>(boxes.rows()); }

  /// Archive (io/system_archive.h).
  void save(ArchiveWriter& w) const;
  static Detections load(ArchiveReader& r);
};

struct FrameInput {
  cv::Mat image;  ///< CV_8UC1 grey or CV_8UC3 RGB, the camera's size
  cv::Mat depth;  ///< CV_32FC1 metres of the image's size (0, NaN, inf = none), or empty
  double timestamp = 0.0;
  Detections detections;
};

/// Mask pixels may stray this far outside their box (a fraction of its size on each side, at
/// least kMaskBoxMinMarginPx) and no more than kMaskMaxOutside of them beyond that: dilated
/// masks and noisy boxes pass, masks and boxes out of order (or of another frame) do not.
inline constexpr double kMaskBoxMargin = 0.25;
inline constexpr double kMaskBoxMinMarginPx = 4.0;
inline constexpr double kMaskMaxOutside = 0.5;

/// The rules of the step contract (docs/design.md section 3) that need no history: throws
/// std::invalid_argument "<field>: expected <form>, got <what>" for the first field of `input`
/// that breaks one, given the camera of the system.
///  - image: CV_8UC1 or CV_8UC3 of the camera's size; depth: empty or CV_32FC1 of that size;
///  - timestamp: finite;
///  - detections: N rows in every field; boxes finite with x1 < x2, y1 < y2, each meeting
///    the image [0, W] x [0, H]; scores in [0, 1]; labels object class ids
///    (objects/object_classes.h); boxes3d rows all finite with h, w, l > 0, or all NaN; the
///    instance map, when present, of the image's size with values 0..N and each mask lying
///    in its box (kMaskBoxMargin).
void check_frame_input(const FrameInput& input, const PinholeCamera& camera);

/// A tracked object of the frame: a confirmed SORT track matched to one of this frame's
/// detections (out.objects of docs/design.md section 3), with its 3D state when
/// Config.object_states.
struct TrackedObject {
  int track_id = 0;            ///< stable id, >= 1
  int label = 0;               ///< class id
  double score = 0.0;          ///< the matched detection's score
  Eigen::Vector4d box = Eigen::Vector4d::Zero();  ///< x1 y1 x2 y2 (px), the filter's box
  int detection_index = -1;    ///< index of the matched detection in the step's input; -1
                               ///< for a track reported while missed
  /// The object's 3D state at the end of the step (after the keyframe's local BA): pose
  /// (object -> world; identity when has_pose is false), size h, w, l (m; zero before its first
  /// 3D box), world-frame linear velocity (m/s), where the pose came from and the foreground
  /// points matched in this frame.
  bool has_pose = false;
  SE3 T_wo;
  Eigen::Vector3d dims = Eigen::Vector3d::Zero();
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();
  ObjectPoseSource pose_source = ObjectPoseSource::kNone;
  int num_points = 0;
  /// Found static (Config.static_object_*) before this frame's camera tracking: its keypoints
  /// served the camera tracking and the background map of this frame.
  bool is_static = false;
  /// False for a tentative track (Config.report_tentative_objects): no 3D state yet; its pose
  /// and size are its detection's (pose_source "detection"), when the detection has a 3D box.
  bool confirmed = true;
};

/// "none" | "detection" | "points" | "predicted" | "optimized".
std::string pose_source_name(ObjectPoseSource source);

/// The parts of a System's state in an archive; io/system_archive.h orders and frames them.
/// kRecords is the System's own: the trajectory records, the last detections, the frame ids.
enum class SystemPart {
  kMap,
  kTracker,
  kLocalMapper,
  kObjectMap,
  kObjectTracker,
  kSort,
  kStaticObjects,
  kRecords,
};

/// Wall-clock milliseconds of one step's stages (steady clock). They sum to about `total`; the
/// rest is bookkeeping (trajectory records, the reported object states).
struct StepTimings {
  double validation = 0.0;  ///< check_frame_input and the timestamp rule
  double extraction = 0.0;  ///< the Frame: ORB pyramid, keypoints, descriptors, depth lookup
  double mot = 0.0;         ///< kMotslam: the score filter, SORT and the keypoint labels
  double map_wait = 0.0;    ///< for the map lock (held by the mapping thread outside its solves)
  double tracking = 0.0;    ///< the camera: initialisation or tracking, keyframe decision
  double objects = 0.0;     ///< kMotslam: object poses and points, output fusion, static objects
  /// Keyframes only: local mapping inline (local BA with the object BA); with the mapping
  /// thread, the hand-over to its queue.
  double mapping = 0.0;
  double total = 0.0;       ///< the whole step, from the lock to the result
};

struct StepResult {
  long frame_id = -1;
  SE3 T_wc;                 ///< camera -> world at the end of the step
  TrackingState state = TrackingState::kInitializing;
  std::string tracking_state = "initializing";
  int num_tracked = 0;      ///< inlier map points of the frame
  bool is_keyframe = false;
  /// kMotslam: the confirmed tracks matched in this frame (and the tentative ones with
  /// Config.report_tentative_objects, the missed ones with Config.report_missed_frames), in
  /// increasing track id; else empty.
  std::vector<TrackedObject> objects;
  /// Keypoints labelled as objects, kMotslam only: kept out of the camera tracking unless ...
  int num_object_keypoints = 0;
  /// ... their object is static (a subset of num_object_keypoints).
  int num_static_object_keypoints = 0;
  /// Foreground points in the object map at the end of the step.
  int num_object_points = 0;
  StepTimings timings;
};

class System {
 public:
  /// Throws std::invalid_argument naming the setting when config.check() fails. Starts the
  /// mapping thread with Config.mapping "thread".
  explicit System(const Config& config);
  /// Stops the mapping thread first (a running BA is aborted, queued keyframes dropped).
  ~System();
  System(const System&) = delete;
  System& operator=(const System&) = delete;

  /// Tracks one frame. Throws std::invalid_argument naming the field for an input that breaks
  /// check_frame_input or whose timestamp is not greater than the last frame's; the state is
  /// then unchanged. Calls from several threads are serialised (the bindings release the GIL).
  /// With the mapping thread, a keyframe's pose (T_wc) is its tracking pose: its local BA
  /// runs later, and reaches the trajectory through the frame records.
  StepResult step(const FrameInput& input);

  /// The readers below wait for a running step and, with the mapping thread, for it to go
  /// idle, so that they see every keyframe mapped.
  /// Per tracked frame so far (frames before the initialisation have none, as in ORB-SLAM; the
  /// reference frame of a monocular initialisation has the identity): timestamps and T_wc, the
  /// latter re-expressed through each frame's reference keyframe so that the local BA's
  /// corrections reach every frame (as ORB-SLAM).
  std::vector<double> timestamps() const;
  std::vector<SE3> trajectory() const;
  /// Positions of the map's points (id order).
  std::vector<Eigen::Vector3d> map_points() const;
  /// Ids of the map's keyframes and the frame ids they were made from (id order).
  std::vector<long> keyframe_ids() const;
  std::vector<long> keyframe_frame_ids() const;

  int num_map_points() const;
  int num_keyframes() const;

  const Config& config() const { return config_; }
  /// The map and the dynamic objects with their foreground points (empty unless kMotslam with
  /// Config.object_states). Read them under hold_steps() only: the mapping thread writes them.
  const Map& map() const { return *map_; }
  const ObjectMap& object_map() const { return *object_map_; }
  /// What the last keyframe's local mapping did (the last one the mapping thread finished).
  LocalMappingStats last_mapping_stats() const;
  /// Totals of the mapping thread (all zero inline, where no thread runs).
  MappingThreadStats mapping_thread_stats() const;
  /// The timestamp of the last frame stepped, if any.
  std::optional<double> last_timestamp() const;

  /// Archive (io/system_archive.h): one part of the state. The saves of one file run under
  /// one hold_steps() so that they see one state; the loads go into a System just made from
  /// the file's Config, in the file's order (the object map's observations are checked
  /// against the map loaded before it).
  void save(SystemPart part, ArchiveWriter& w, ArchiveSaveRefs& refs) const;
  void load(SystemPart part, ArchiveReader& r, const ArchiveLoadRefs& refs);
  /// Waits for a running step, and for the mapping thread to go idle; the next step waits
  /// until the lock is released, so the state stands still meanwhile. Do not call the other
  /// public methods while holding it: they take it too.
  [[nodiscard]] std::unique_lock<std::mutex> hold_steps() const;

 private:
  /// kMotslam: SORT on the detections scoring at least min_detection_score, or from
  /// sort_low_score with its low-score stage; or with association world3d the World3dTracker
  /// on those from world3d_low_score (the low ones kept only where they extend a track, in
  /// either association), then the frame's
  /// keypoint labels from the instance map (or the boxes).
  /// `measurements` receives every live track for the object engine.
  void track_objects(const Detections& detections, Frame& frame, StepResult& out,
                     std::vector<ObjectMeasurement>& measurements);
  /// The 3D state of the frame's objects into out.objects (after local mapping; T_wc: the
  /// frame's final pose).
  void fill_object_states(StepResult& out, const SE3& T_wc) const;
  /// world3d_state_feedback: per object of this frame (its state's frame) posed from its
  /// points or the object BA, or reported at its standing-fused centre, its world box and
  /// centre velocity (m per frame: the state's m/s times `frame_dt`, zero for a standing one).
  std::map<int, World3dStateEstimate> world3d_state_estimates(double frame_dt) const;
  /// A tentative track's pose and size from its detection's 3D box (when it has one).
  void fill_from_detection(TrackedObject& t, const SE3& T_wc) const;
  /// check_frame_input and the timestamp rule; call with mutex_ held.
  void validate(const FrameInput& input) const;
  /// The frame's point-based (or BA-refined) object centres into the static classifier, and
  /// erased tracks out of it.
  void update_static_objects(const Frame& frame,
                             const std::vector<ObjectMeasurement>& measurements);
  bool static_objects_on() const;
  /// Labels from the kept detections' masks (or boxes when there are none).
  std::vector<int> label_detections(const Detections& d, const std::vector<int>& kept,
                                    const SortTracker::Boxes& boxes,
                                    const std::vector<Track>& tracks, const Frame& frame) const;

 private:
  struct FrameRecord {
    double timestamp;
    SE3 T_wc;                           // at tracking time
    std::shared_ptr<KeyFrame> reference;  // null before initialisation
    SE3 T_cr;                           // frame pose relative to the reference keyframe

    void save(ArchiveWriter& w, ArchiveSaveRefs& refs) const;
    static FrameRecord load(ArchiveReader& r, const ArchiveLoadRefs& refs);
  };

  Config config_;
  OrbExtractor extractor_;
  // The map lock (see the top of the file); declared before what it guards and the thread.
  mutable std::mutex map_mutex_;
  std::unique_ptr<Map> map_;
  std::unique_ptr<ObjectMap> object_map_;
  std::unique_ptr<Tracker> tracker_;
  std::unique_ptr<ObjectTracker> object_tracker_;
  std::unique_ptr<LocalMapper> mapper_;
  std::vector<FrameRecord> records_;
  std::vector<Detections> detections_;  // of the last frame only (later issues use them)
  SortTracker sort_;
  World3dTracker world3d_;  // Config.association world3d (sort_ otherwise)
  StaticObjectClassifier static_objects_;
  long next_frame_id_ = 0;
  mutable std::mutex mutex_;  // one step at a time; readers wait for it
  // Config.mapping "thread": runs mapper_ on its own thread. Last, so it stops (in ~System)
  // before anything it uses is destroyed.
  std::unique_ptr<MappingThread> mapping_;
};

}  // namespace motslam
