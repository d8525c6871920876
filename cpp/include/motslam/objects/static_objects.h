#pragma once
// Which tracked objects stand still (parked cars). MOTSLAM keeps every detected object out of
// the camera tracking; a parked car is then texture lost to the background, and on a street of
// parked cars the camera drifts. An object whose estimated world position has not moved over
// the last window returns its keypoints to the camera tracking (Frame::set_static_object).
//
// The speed is the least-squares slope of the object's world centre over the window. Its
// positions come from the object's foreground points (ObjectPoseSource kPoints / kOptimized),
// whose cloud carries the depth map's scale error e (a few per cent): a static object then seems
// to move by about e times the camera's own speed, so the bound is relative to it as well.
#include <cstddef>
#include <deque>
#include <map>
#include <set>

#include <Eigen/Core>

namespace motslam {

class ArchiveReader;
class ArchiveWriter;

struct StaticObjectOptions {
  double window_seconds = 1.0;  ///< positions older than this are forgotten
  int min_samples = 5;          ///< positions needed (spanning half the window) to decide
  double max_speed = 0.5;       ///< m/s: static below max(max_speed, ratio * camera speed)
  double max_speed_ratio = 0.15;
};

class StaticObjectClassifier {
 public:
  explicit StaticObjectClassifier(const StaticObjectOptions& options = StaticObjectOptions())
      : options_(options) {}
  /// One position of object `track_id` (centre, world frame) and of the camera at time t.
  /// A time not after the object's last one is ignored.
  void add(int track_id, double t, const Eigen::Vector3d& centre_w,
           const Eigen::Vector3d& camera_w);
  /// Forgets every object not in `live` (erased tracks).
  void retain(const std::set<int>& live);
  void clear() { history_.clear(); }
  /// Least-squares speed (m/s) of the object and of the camera over the window; false when
  /// there are too few positions, or they span less than half the window.
  bool speeds(int track_id, double* object_speed, double* camera_speed) const;
  bool is_static(int track_id) const;
  const StaticObjectOptions& options() const { return options_; }

  /// Archive (io/system_archive.h): the positions, not the options.
  void save(ArchiveWriter& w) const;
  void load(ArchiveReader& r);

 private:
  struct Sample {
    double t;
    Eigen::Vector3d object;
    Eigen::Vector3d camera;

    static constexpr std::size_t kBytes = 7 * 8;  // in a file
    void save(ArchiveWriter& w) const;
    static Sample load(ArchiveReader& r);
  };
  StaticObjectOptions options_;
  std::map<int, std::deque<Sample>> history_;
};

}  // namespace motslam
