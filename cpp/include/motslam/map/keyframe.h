#pragma once

// A keyframe: a Frame kept in the map, with its covisibility weights (the number of map points
// it shares with each other keyframe). Once erased from the map its features are released and
// only its pose remains.

#include <map>
#include <memory>
#include <optional>
#include <utility>
#include <vector>

#include "motslam/map/frame.h"

namespace motslam {

class KeyFrame {
 public:
  KeyFrame(long id, const Frame& frame)
      : id_(id), frame_id_(frame.id()), T_cw_(frame.T_cw()), frame_(frame) {}

  long id() const { return id_; }
  long frame_id() const { return frame_id_; }
  /// The features, associations and pose (a copy of the frame it was made from). Throws
  /// std::logic_error once the features were released (an erased keyframe).
  Frame& frame() {
    if (!frame_) throw_released();
    return *frame_;
  }
  const Frame& frame() const {
    if (!frame_) throw_released();
    return *frame_;
  }
  const SE3& T_cw() const { return frame_ ? frame_->T_cw() : T_cw_; }
  void set_T_cw(const SE3& T) {
    if (frame_) {
      frame_->set_T_cw(T);
    } else {
      T_cw_ = T;
    }
  }

  /// Frees the features, depths, labels and map-point associations; the id, frame id and pose
  /// stay (Map::erase_keyframe calls it: an erased keyframe is only ever asked for its pose,
  /// by the trajectory records of the frames that had it as reference).
  void release_features();
  /// Whether release_features ran (frame() then throws).
  bool released() const { return !frame_.has_value(); }

  /// Other keyframe id -> shared points, only edges with at least the configured minimum
  /// weight (or the single strongest edge when none reaches it, as ORB-SLAM).
  const std::map<long, int>& covisibility() const { return covisibility_; }
  void set_covisibility(long other, int weight) { covisibility_[other] = weight; }
  void erase_covisibility(long other) { covisibility_.erase(other); }
  void clear_covisibility() { covisibility_.clear(); }
  int weight(long other) const;
  /// Up to n (n < 0: all) covisible keyframe ids, strongest first (lower id on ties).
  std::vector<long> best_covisibles(int n = -1) const;

  /// Keypoints with a good map point observed by at least min_observations keyframes (0 once
  /// released).
  int num_tracked_points(int min_observations) const;
  /// Median camera-frame depth (z) of the keyframe's usable points, -1 when it has none
  /// (ORB-SLAM's ComputeSceneMedianDepth). Throws std::logic_error once released.
  double median_depth() const;

  bool bad() const { return bad_; }
  void set_bad() { bad_ = true; }

  /// Archive (io/system_archive.h; a table entry of map/archive_refs.h).
  void save(ArchiveWriter& w, ArchiveSaveRefs& refs) const;
  static std::shared_ptr<KeyFrame> load(ArchiveReader& r, const ArchiveLoadRefs& refs);

 private:
  KeyFrame(long id, long frame_id, const SE3& T_cw, std::optional<Frame> frame)
      : id_(id), frame_id_(frame_id), T_cw_(T_cw), frame_(std::move(frame)) {}
  [[noreturn]] void throw_released() const;

  long id_;
  long frame_id_;
  SE3 T_cw_;  // the pose once the frame is released (frame_->T_cw() before)
  std::optional<Frame> frame_;
  std::map<long, int> covisibility_;
  bool bad_ = false;
};

}  // namespace motslam
