#pragma once

// The map: owns the keyframes and map points (shared pointers held in id-ordered maps, so
// iteration is deterministic), hands out ids, and keeps the observations, point views and the
// covisibility graph consistent.

#include <map>
#include <memory>
#include <utility>
#include <vector>

#include "motslam/map/keyframe.h"
#include "motslam/map/map_point.h"

namespace motslam {

class ArchiveLoadRefs;
class ArchiveReader;
class ArchiveSaveRefs;
class ArchiveWriter;

class Map {
 public:
  explicit Map(int covisibility_min_weight = 15) : min_weight_(covisibility_min_weight) {}

  /// A new keyframe copied from `frame` (its map-point associations included; they become
  /// observations only through add_observation).
  std::shared_ptr<KeyFrame> add_keyframe(const Frame& frame);
  /// A new point at p_w observed by keypoint `index` of `kf` (the observation, descriptor and
  /// view are set; the keyframe's association too).
  std::shared_ptr<MapPoint> add_point(const Eigen::Vector3d& p_w, KeyFrame& kf, int index);

  /// Records that keypoint `index` of `kf` sees `mp` (both sides).
  void add_observation(const std::shared_ptr<MapPoint>& mp, KeyFrame& kf, int index);
  /// Removes the observation of `mp` by keyframe `kf_id` (both sides); a point left with too
  /// few observations (none for a depth point, fewer than two otherwise) is erased.
  void erase_observation(const std::shared_ptr<MapPoint>& mp, long kf_id);
  /// Marks `mp` bad and removes it from the map and its keyframes.
  void erase_point(const std::shared_ptr<MapPoint>& mp);
  /// Marks `kf` bad, removes its observations (points left with too few are erased, as by
  /// erase_observation) and its covisibility edges, and releases its features
  /// (KeyFrame::release_features: only the id and the pose stay).
  void erase_keyframe(const std::shared_ptr<KeyFrame>& kf);

  /// Starts an empty map (after tracking was lost for good): every point is marked bad and the
  /// keyframes and points leave the map. Ids keep counting; the keyframes' features are
  /// released but their poses stay, so whoever still holds one (a trajectory record) keeps its
  /// last pose.
  void reset();

  /// Recomputes the representative descriptor, normal and distance range of `mp` from its
  /// observations (ORB-SLAM's ComputeDistinctiveDescriptors and UpdateNormalAndDepth).
  void update_point(MapPoint& mp) const;
  /// The normal and distance range alone (UpdateNormalAndDepth): for a point that moved while
  /// its observations, and so its descriptor, stayed.
  void update_view(MapPoint& mp) const;
  /// Recounts the points `kf` shares with every other keyframe and updates both sides' edges.
  void update_covisibility(KeyFrame& kf);

  std::shared_ptr<KeyFrame> keyframe(long id) const;
  /// The keyframe `id` while it is in the map, else null: a binary search of a contiguous
  /// index, for loops over many observations (Map::keyframe walks the tree and copies a
  /// shared pointer).
  const KeyFrame* find_keyframe(long id) const;
  std::shared_ptr<MapPoint> point(long id) const;
  const std::map<long, std::shared_ptr<KeyFrame>>& keyframes() const { return keyframes_; }
  const std::map<long, std::shared_ptr<MapPoint>>& points() const { return points_; }
  int num_keyframes() const { return static_cast<int>(keyframes_.size()); }
  int num_points() const { return static_cast<int>(points_.size()); }
  int covisibility_min_weight() const { return min_weight_; }

  /// Archive (io/system_archive.h): ids and the keyframes and points by table index. load
  /// replaces the content, and checks every loaded point's observations against it.
  void save(ArchiveWriter& w, ArchiveSaveRefs& refs) const;
  void load(ArchiveReader& r, const ArchiveLoadRefs& refs);

 private:
  // Rebuilds keyframe_index_ from keyframes_.
  void index_keyframes();
  // The first entry of keyframe_index_ whose id is not below `id`.
  std::vector<std::pair<long, const KeyFrame*>>::const_iterator index_entry(long id) const;

  int min_weight_;
  long next_keyframe_id_ = 0, next_point_id_ = 0;
  std::map<long, std::shared_ptr<KeyFrame>> keyframes_;
  std::vector<std::pair<long, const KeyFrame*>> keyframe_index_;  // keyframes_, ascending id
  std::map<long, std::shared_ptr<MapPoint>> points_;
};

}  // namespace motslam
