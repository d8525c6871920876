#pragma once

// A static world point: position, a representative descriptor, the keyframes that observe it
// (keyframe id -> keypoint index, in id order), the viewing direction and distance range that
// predict its scale, and the found / visible counters that cull unreliable points.

#include <map>
#include <memory>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "motslam/features/orb_matcher.h"

namespace motslam {

class ArchiveReader;
class ArchiveWriter;

class MapPoint {
 public:
  MapPoint(long id, const Eigen::Vector3d& p_w, long first_keyframe_id, long first_frame_id)
      : id_(id), p_w_(p_w), first_keyframe_id_(first_keyframe_id),
        first_frame_id_(first_frame_id), reference_keyframe_id_(first_keyframe_id) {}

  long id() const { return id_; }
  const Eigen::Vector3d& p_w() const { return p_w_; }
  void set_p_w(const Eigen::Vector3d& p) { p_w_ = p; }
  /// Representative descriptor (1 x 32 CV_8UC1).
  const cv::Mat& descriptor() const { return descriptor_; }
  void set_descriptor(const cv::Mat& d) { descriptor_ = d.clone(); }

  /// Observing keyframe id -> keypoint index in that keyframe.
  const std::map<long, int>& observations() const { return observations_; }
  int num_observations() const { return static_cast<int>(observations_.size()); }
  bool observed_by(long keyframe_id) const { return observations_.count(keyframe_id) > 0; }
  /// Map maintains these (and the descriptor, normal and distances) together.
  void add_observation(long keyframe_id, int index) { observations_[keyframe_id] = index; }
  void erase_observation(long keyframe_id) { observations_.erase(keyframe_id); }

  /// Mean viewing direction (unit, world frame, from the cameras towards the point).
  const Eigen::Vector3d& normal() const { return normal_; }
  /// Distances at which the point's descriptor can be matched (ORB-SLAM's scale invariance).
  double min_distance() const { return min_distance_; }
  double max_distance() const { return max_distance_; }
  void set_view(const Eigen::Vector3d& normal, double min_d, double max_d) {
    normal_ = normal;
    min_distance_ = min_d;
    max_distance_ = max_d;
  }
  /// ORB-SLAM's scale-invariance test: whether the point can be matched from `distance`, with
  /// 20 % slack on either side of [min_distance, max_distance].
  bool in_scale_range(double distance) const {
    return !(distance < 0.8 * min_distance_ || distance > 1.2 * max_distance_);
  }
  /// The pyramid level the point should be found at from `distance` (ORB-SLAM's
  /// MapPoint::PredictScale; predict_octave in orb_matcher.h).
  int predict_octave(double distance, double scale_factor, int n_levels) const {
    return motslam::predict_octave(distance, max_distance_, scale_factor, n_levels);
  }

  /// Frames where the point was predicted in view / actually matched and kept as an inlier.
  int visible() const { return visible_; }
  int found() const { return found_; }
  void increase_visible(int n = 1) { visible_ += n; }
  void increase_found(int n = 1) { found_ += n; }
  double found_ratio() const { return static_cast<double>(found_) / visible_; }

  bool bad() const { return bad_; }
  void set_bad() { bad_ = true; }

  long first_keyframe_id() const { return first_keyframe_id_; }
  long first_frame_id() const { return first_frame_id_; }
  long reference_keyframe_id() const { return reference_keyframe_id_; }
  void set_reference_keyframe_id(long id) { reference_keyframe_id_ = id; }
  /// Made from a depth measurement: a single observation keeps it alive.
  bool from_depth() const { return from_depth_; }
  void set_from_depth(bool v) { from_depth_ = v; }

  /// Bookkeeping of the tracker so that a point enters a frame's local map once.
  long last_local_map_frame = -1;
  long last_seen_frame = -1;

  /// Archive (io/system_archive.h; a table entry of map/archive_refs.h).
  void save(ArchiveWriter& w) const;
  static std::shared_ptr<MapPoint> load(ArchiveReader& r);

 private:
  long id_;
  Eigen::Vector3d p_w_;
  cv::Mat descriptor_;
  std::map<long, int> observations_;
  Eigen::Vector3d normal_ = Eigen::Vector3d::Zero();
  double min_distance_ = 0.0, max_distance_ = 0.0;
  int visible_ = 1, found_ = 1;
  bool bad_ = false;
  long first_keyframe_id_, first_frame_id_, reference_keyframe_id_;
  bool from_depth_ = false;
};

/// A point association that counts: present and not erased.
inline bool usable(const std::shared_ptr<MapPoint>& mp) { return mp && !mp->bad(); }

}  // namespace motslam
