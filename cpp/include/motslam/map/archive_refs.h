#pragma once

// Shared objects in an archive (io/system_archive.h). Copies of one frame share its features,
// and frames, keyframes and components share map points and keyframes through shared
// pointers. A file stores each such object once, in its table (the frames' features, the map
// points, the keyframes), and a reference to it as its index there (-1 for null); these two
// classes are the pointer <-> index maps that the classes' save and load pass around.

#include <cstddef>
#include <cstdint>
#include <map>
#include <memory>
#include <unordered_map>
#include <vector>

#include "motslam/features/orb_extractor.h"
#include "motslam/geometry/camera.h"
#include "motslam/map/frame.h"
#include "motslam/map/keyframe.h"
#include "motslam/map/map_point.h"

namespace motslam {

class ArchiveReader;
class ArchiveWriter;
class Map;

/// Saving: an object gets its index at its first reference, so the tables, written after
/// every reference (keyframes first: their frames refer to points and features), hold exactly
/// the objects referred to. The objects must outlive it.
class ArchiveSaveRefs {
 public:
  /// The index of `kf` / `mp` (-1 for null), and of the frame's features.
  std::int64_t index(const std::shared_ptr<KeyFrame>& kf);
  std::int64_t index(const std::shared_ptr<MapPoint>& mp);
  std::size_t features_index(const Frame& frame);
  /// index() as an int64.
  void write(ArchiveWriter& w, const std::shared_ptr<KeyFrame>& kf);
  void write(ArchiveWriter& w, const std::shared_ptr<MapPoint>& mp);
  /// Count, then index() of each.
  void write(ArchiveWriter& w, const std::vector<std::shared_ptr<KeyFrame>>& kfs);
  void write(ArchiveWriter& w, const std::vector<std::shared_ptr<MapPoint>>& mps);

  /// The tables, in this order (each closes its table: a later new reference to it throws
  /// std::logic_error).
  void save_keyframes(ArchiveWriter& w);
  void save_points(ArchiveWriter& w);
  void save_features(ArchiveWriter& w);

 private:
  std::unordered_map<const KeyFrame*, std::size_t> keyframe_index_;
  std::vector<const KeyFrame*> keyframes_;
  std::unordered_map<const MapPoint*, std::size_t> point_index_;
  std::vector<const MapPoint*> points_;
  std::unordered_map<const KeypointGrid*, std::size_t> features_index_;
  std::vector<const Frame*> features_;
  bool keyframes_closed_ = false, points_closed_ = false, features_closed_ = false;
};

/// Loading: the tables read back (features, points, then keyframes), and references resolved
/// against them; an index out of range is an ArchiveError.
class ArchiveLoadRefs {
 public:
  /// Frames' features must have been taken with this camera and these ORB levels.
  ArchiveLoadRefs(const PinholeCamera& camera, const OrbConfig& orb) : camera_(camera), orb_(orb) {}

  void load_features(ArchiveReader& r);
  void load_points(ArchiveReader& r);
  void load_keyframes(ArchiveReader& r);

  /// Reads an int64 index.
  std::shared_ptr<KeyFrame> keyframe(ArchiveReader& r, const char* what) const;
  std::shared_ptr<MapPoint> point(ArchiveReader& r, const char* what) const;
  /// The point of an index already read.
  std::shared_ptr<MapPoint> point(std::int64_t index, ArchiveReader& r, const char* what) const;
  /// Count, then the indices.
  std::vector<std::shared_ptr<KeyFrame>> keyframes(ArchiveReader& r, const char* what) const;
  std::vector<std::shared_ptr<MapPoint>> points(ArchiveReader& r, const char* what) const;
  /// A frame holding features `index` (read by the caller) and nothing else.
  const Frame& features(std::uint64_t index, ArchiveReader& r, const char* what) const;

  /// Every map point of the table (in the map or not).
  const std::vector<std::shared_ptr<MapPoint>>& all_points() const { return points_; }
  const PinholeCamera& camera() const { return camera_; }
  const OrbConfig& orb() const { return orb_; }

 private:
  PinholeCamera camera_;
  OrbConfig orb_;
  std::vector<Frame> features_;
  std::vector<std::shared_ptr<MapPoint>> points_;
  std::vector<std::shared_ptr<KeyFrame>> keyframes_;
};

/// Observations (keyframe id -> keypoint index) must index their keyframe's keypoints where
/// the keyframe is in `map` with its features: the engine reads those keypoints unchecked.
void check_observations(ArchiveReader& r, const Map& map,
                        const std::map<long, int>& observations, const char* what);

}  // namespace motslam
