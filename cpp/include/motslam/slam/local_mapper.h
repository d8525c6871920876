#pragma once

// Local mapping (ORB-SLAM's LocalMapping), run on each new keyframe, inside the step that made
// it (Config.mapping "inline") or on the mapping thread (slam/mapping_thread.h): its
// observations and the covisibility graph are updated, recent points culled, new background
// points triangulated with the best covisible keyframes (kMotslam and kMono; kRgbd makes every
// point from depth), a local bundle adjustment refines the window, redundant
// keyframes are culled, and (Config.max_keyframes) the oldest keyframes beyond the bound are
// forgotten.

#include <memory>
#include <vector>

#include "motslam/config.h"
#include "motslam/map/keyframe.h"
#include "motslam/map/map.h"
#include "motslam/map/object_map.h"
#include "motslam/optimization/local_bundle_adjustment.h"

namespace motslam {

class ArchiveLoadRefs;
class ArchiveReader;
class ArchiveSaveRefs;
class ArchiveWriter;

/// What the last LocalMapper::process call did.
struct LocalMappingStats {
  int local_keyframes = 0;    ///< keyframes optimised
  int fixed_keyframes = 0;    ///< keyframes held constant
  int dropped_fixed_keyframes = 0;  ///< second-ring keyframes left out by the cap
  int local_points = 0;       ///< points optimised
  int ba_outliers = 0;        ///< observations erased after the BA
  int culled_points = 0;      ///< recent points culled
  int culled_keyframes = 0;   ///< redundant keyframes erased (ORB-SLAM's KeyFrameCulling)
  int bounded_keyframes = 0;  ///< oldest keyframes erased to keep Config.max_keyframes
  int triangulated_points = 0;  ///< new points triangulated with the covisible keyframes
  int fused_points = 0;         ///< projections fused (observation added or points merged)
  double ba_seconds = 0.0;    ///< wall time of the local BA
  // The object local BA's foreground part (zero when it did not run):
  int object_ba_objects = 0;       ///< objects optimised
  int object_ba_object_poses = 0;  ///< object keyframe poses in the problem (fixed ones too)
  int object_ba_points = 0;        ///< foreground points optimised
  int object_ba_observations = 0;  ///< foreground observations (e_fg residuals)
  int object_ba_outliers = 0;      ///< foreground observations erased after the BA
  // Thread mode only (zero inline):
  int aborted_bas = 0;  ///< 1: a newer keyframe stopped the local BA (ORB-SLAM's mbAbortBA)
  int skipped_bas = 0;  ///< 1: a newer keyframe waited, so fusion, BA and culling were skipped
  int discarded = 0;    ///< 1: the keyframe left the map (a new map) before it was done
  double seconds = 0.0;  ///< wall time of the whole process() call

  /// Archive (io/system_archive.h; local_mapper_archive.cc).
  void save(ArchiveWriter& w) const;
  static LocalMappingStats load(ArchiveReader& r);
};

class LocalMapper {
 public:
  /// `map` (and `objects`, when given) must outlive the mapper. With `objects` in kMotslam mode
  /// and config.object_ba, the local BA is the object local BA (object_bundle_adjustment.h).
  /// Throws std::invalid_argument when config.check() fails (a max_keyframes bound inside the
  /// local BA's window among others).
  LocalMapper(const Config& config, Map& map, ObjectMap* objects = nullptr);

  /// Integrates keyframe `kf` (already in the map) and refines its neighbourhood.
  ///
  /// With `sharing` (thread mode, called with sharing->map_lock held): the BA solves run
  /// without the lock (local_bundle_adjustment.h); while keyframes wait in the queue
  /// (sharing->queued > 0), point fusion, the local BA and keyframe culling are skipped, as
  /// ORB-SLAM's LocalMapping::Run does, so the mapper catches up; a keyframe no longer in the
  /// map (the tracker started a new map) is dropped.
  void process(const std::shared_ptr<KeyFrame>& kf, const MapSharing* sharing = nullptr);

  const LocalMappingStats& last_stats() const { return stats_; }

  /// Archive (io/system_archive.h; local_mapper_archive.cc): the state, not the settings.
  void save(ArchiveWriter& w, ArchiveSaveRefs& refs) const;
  void load(ArchiveReader& r, const ArchiveLoadRefs& refs);

  /// The local BA alone (optimization/local_bundle_adjustment.h) on local_window(kf): `kf` and
  /// its best covisible keyframes free (up to max_local_keyframes_ba), the other keyframes
  /// observing their points fixed, as is the map's first keyframe. Two rounds (Huber, then
  /// without the outliers and the robust loss); observations with chi2 > 5.991 are erased
  /// after. With an object map (see the constructor) the same problem also holds the
  /// foreground part of the object local BA: e_fg over the objects kf observes, in the object
  /// co-visible keyframes (F'). Its counts go to last_stats().
  void local_bundle_adjustment(KeyFrame& kf, const MapSharing* sharing = nullptr);

 private:
  void process_new_keyframe(KeyFrame& kf);
  void cull_recent_points(const KeyFrame& kf);
  /// ORB-SLAM's CreateNewMapPoints: for kf and each of its best covisible keyframes with enough
  /// baseline, unmatched background keypoints matched along the epipolar line
  /// (search_for_triangulation) become points when check_new_point accepts them. With
  /// `sharing`, each search runs without the map lock; false when kf or a neighbour left the
  /// map meanwhile (a new map).
  bool create_new_points(KeyFrame& kf, const MapSharing* sharing);
  /// ORB-SLAM's SearchInNeighbors: kf's points are projected into its 10 best covisible
  /// keyframes and theirs into kf (radius 3 * scale, TH_LOW, reprojection chi2 < 5.991); a hit
  /// on a keypoint without a point adds an observation, on one with a point merges the two
  /// (the point with more observations stays).
  void search_in_neighbours(KeyFrame& kf);
  void fuse_into(KeyFrame& target, const std::vector<std::shared_ptr<MapPoint>>& points);
  /// Moves loser's observations to winner (where winner is not already seen) and erases loser.
  void replace_point(const std::shared_ptr<MapPoint>& loser,
                     const std::shared_ptr<MapPoint>& winner);
  void cull_keyframes(KeyFrame& kf);
  /// Config.max_keyframes: while the map holds more keyframes, the oldest outside the local
  /// BA's window (kf and its max_local_keyframes_ba - 1 best covisibles) is erased with the
  /// points only it observed (Map::erase_keyframe) and its object observations
  /// (ObjectMap::erase_keyframe).
  void bound_keyframes(KeyFrame& kf);
  /// The local BA's free keyframes: kf and its max_local_keyframes_ba - 1 best covisibles
  /// (those still in the map), by id.
  std::map<long, std::shared_ptr<KeyFrame>> local_window(const KeyFrame& kf) const;
  /// Erases k from the map (with the points only it observed) and from the object map.
  void erase_keyframe(const std::shared_ptr<KeyFrame>& k);

  Config config_;
  Map& map_;
  ObjectMap* objects_;
  std::vector<std::shared_ptr<MapPoint>> recent_points_;
  LocalMappingStats stats_;
};

}  // namespace motslam
