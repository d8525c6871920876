#pragma once
// The dynamic objects of the map (docs/design.md section 1, ideas 3 and 4): per confirmed SORT
// track an ObjectState (class, size, pose history, velocity) owning its foreground points,
// stored in the object's own frame; and the object co-visibility graph, in which two keyframes
// are linked iff they observe at least one common object (the paper's F' for the object local
// BA).
//
// Frames: T_wo is object -> world; the object frame is the 3D box's (box3d.h: origin at the
// geometric centre, x along the length, y down, z along the width).
#include <map>
#include <memory>
#include <set>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "motslam/geometry/se3.h"

namespace motslam {

class ArchiveReader;
class ArchiveWriter;

/// A foreground map point: fixed in its object's frame (p_o), with a representative descriptor
/// and the keyframes that observe it.
struct ObjectPoint {
  long id = -1;
  int track_id = 0;                       ///< the owning object
  Eigen::Vector3d p_o = Eigen::Vector3d::Zero();
  cv::Mat descriptor;                     ///< 1 x 32 CV_8UC1
  std::map<long, int> observations;       ///< keyframe id -> keypoint index in that keyframe
  long first_keyframe_id = -1;
  long last_seen_frame = -1;              ///< last frame whose keypoint matched it
  int visible = 0;                        ///< frames where it was projected inside the image
  int found = 0;                          ///< frames where it was matched and an inlier
  bool bad = false;

  /// Archive (io/system_archive.h).
  void save(ArchiveWriter& w) const;
  static ObjectPoint load(ArchiveReader& r);
};

/// Where a frame's object pose came from.
enum class ObjectPoseSource {
  kNone,        ///< no estimate yet (a track without a 3D box so far)
  kDetection,   ///< the frame's 3D detection (T_wc * T_co of the box)
  kPoints,      ///< pose-only optimisation on the object's matched foreground points
  kPredicted,   ///< the constant-velocity model (no usable 3D box nor points this frame)
  kOptimized,   ///< the object local BA (keyframes)
};

/// The state of one tracked object.
struct ObjectState {
  int track_id = 0;
  int label = 0;                                    ///< class id
  /// Size h, w, l (m): the median of the 3D detections' sizes so far (zero before the first).
  Eigen::Vector3d dims = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> measured_dims;       ///< every 3D detection's size, in order
  /// Current estimate: the pose at frame `frame_id` and where it came from.
  SE3 T_wo;
  bool has_pose = false;
  ObjectPoseSource source = ObjectPoseSource::kNone;
  long frame_id = -1;
  double timestamp = 0.0;
  /// Body-frame twist per second, tangent order [v, omega] of SE3::log: the constant-velocity
  /// prediction after dt seconds is T_wo * SE3::exp(velocity * dt).
  SE3::Tangent velocity = SE3::Tangent::Zero();
  /// Linear velocity in the world frame (m/s), R_wo * v.
  Eigen::Vector3d linear_velocity_w() const;
  /// Per keyframe observing the object: its pose there (refined by the object local BA) and the
  /// pose measured from that keyframe's 3D detection (absent when the keyframe had none).
  std::map<long, SE3> keyframe_poses;
  std::map<long, SE3> keyframe_detections;
  /// The object's foreground points, by id.
  std::map<long, std::shared_ptr<ObjectPoint>> points;
  /// Points matched (and inliers) in the current frame.
  int num_tracked_points = 0;

  /// Archive (io/system_archive.h).
  void save(ArchiveWriter& w) const;
  static ObjectState load(ArchiveReader& r);
};

/// Owns the objects and their points, hands out point ids, and keeps the object co-visibility
/// graph. Ordered containers throughout, so iteration (and so the optimisation) is
/// deterministic.
class ObjectMap {
 public:
  /// The object of track `track_id`, or null.
  ObjectState* find(int track_id);
  const ObjectState* find(int track_id) const;
  /// A new object for track `track_id` (replaces nothing: throws std::invalid_argument when one
  /// exists).
  ObjectState& add_object(int track_id, int label);
  /// Removes the object, marks its points bad, and removes it from every keyframe's set.
  void erase_object(int track_id);
  /// A new point of `object` at p_o observed by keypoint `index` of keyframe `keyframe_id`.
  std::shared_ptr<ObjectPoint> add_point(ObjectState& object, const Eigen::Vector3d& p_o,
                                         const cv::Mat& descriptor, long keyframe_id, int index);
  /// Marks the point bad and removes it from its object.
  void erase_point(const std::shared_ptr<ObjectPoint>& point);
  /// Records that keyframe `keyframe_id` observes these objects (the co-visibility graph's
  /// nodes and edges follow from it).
  void set_keyframe_objects(long keyframe_id, const std::set<int>& track_ids);
  /// The objects keyframe `keyframe_id` observes (empty when none or unknown).
  const std::set<int>& objects_of(long keyframe_id) const;
  /// Keyframes sharing at least one object with `keyframe_id`, ascending id, itself excluded.
  std::vector<long> object_covisibles(long keyframe_id) const;
  /// A culled keyframe: its object set, its points' observations and the objects' poses at it
  /// are removed (points left without observations are erased).
  void erase_keyframe(long keyframe_id);
  /// Empties the map (a new map after tracking was lost for good); ids keep counting.
  void reset();
  const std::map<int, ObjectState>& objects() const { return objects_; }
  std::map<int, ObjectState>& objects() { return objects_; }
  int num_points() const;

  /// Archive (io/system_archive.h); load replaces the content.
  void save(ArchiveWriter& w) const;
  void load(ArchiveReader& r);

 private:
  std::map<int, ObjectState> objects_;
  std::map<long, std::set<int>> keyframe_objects_;
  long next_point_id_ = 0;
};

}  // namespace motslam
