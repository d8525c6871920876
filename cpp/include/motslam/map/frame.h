#pragma once

// One image's features: keypoints and descriptors from OrbExtractor, a grid for radius
// queries, the depth under each keypoint, per-keypoint object labels and map-point
// associations, and the pose being estimated.

#include <memory>
#include <optional>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "motslam/geometry/camera.h"
#include "motslam/features/orb_extractor.h"
#include "motslam/features/orb_matcher.h"
#include "motslam/geometry/se3.h"

namespace motslam {

class ArchiveLoadRefs;
class ArchiveReader;
class ArchiveSaveRefs;
class ArchiveWriter;
class MapPoint;

class Frame {
 public:
  /// Extracts the features of `image` (CV_8UC1, or CV_8UC3 as RGB) and samples `depth`
  /// (CV_32FC1 metres of the image's size, or empty) at each keypoint's nearest pixel; depths
  /// that are not finite or outside (min_depth, max_depth] are none (0). Throws
  /// std::invalid_argument when the image or depth does not match the camera.
  Frame(long id, double timestamp, const cv::Mat& image, const cv::Mat& depth,
        const OrbExtractor& extractor, const PinholeCamera& camera, double min_depth,
        double max_depth);

  long id() const { return id_; }
  double timestamp() const { return timestamp_; }
  int size() const { return static_cast<int>(keypoints_.size()); }
  const std::vector<cv::KeyPoint>& keypoints() const { return keypoints_; }
  const cv::Mat& descriptors() const { return descriptors_; }
  cv::Mat descriptor(int i) const { return descriptors_.row(i); }
  int octave(int i) const { return keypoints_[i].octave; }
  Eigen::Vector2d uv(int i) const { return {keypoints_[i].pt.x, keypoints_[i].pt.y}; }
  const KeypointGrid& grid() const { return *grid_; }
  /// Depth (metres) of keypoint i, 0 when none.
  float depth(int i) const { return depth_[i]; }
  bool has_depth(int i) const { return depth_[i] > 0.0f; }
  int num_with_depth() const;
  /// Object label of keypoint i: 0 background, otherwise the object's track id.
  int label(int i) const { return labels_[i]; }
  void set_label(int i, int label) { labels_[i] = label; }
  /// Keypoint i lies on an object found to be static: it keeps its object label (the object's
  /// own tracking uses it) and also serves the camera tracking and the background map.
  void set_static_object(int i, bool on_static) { static_object_[i] = on_static; }
  /// Usable by the camera tracking and the background map: label 0, or on a static object.
  bool is_background(int i) const { return labels_[i] == 0 || static_object_[i]; }

  /// Map point associated with keypoint i (null when none) and its outlier flag.
  const std::shared_ptr<MapPoint>& map_point(int i) const { return map_points_[i]; }
  void set_map_point(int i, std::shared_ptr<MapPoint> mp) {
    map_points_[i] = std::move(mp);
    outlier_[i] = false;
  }
  void clear_map_point(int i) { set_map_point(i, nullptr); }
  void clear_map_points();
  bool outlier(int i) const { return outlier_[i]; }
  void set_outlier(int i, bool o) { outlier_[i] = o; }

  const SE3& T_cw() const { return T_cw_; }
  SE3 T_wc() const { return T_cw_.inverse(); }
  void set_T_cw(const SE3& T_cw) { T_cw_ = T_cw; }
  /// Camera centre in the world frame.
  Eigen::Vector3d centre() const { return T_cw_.inverse().translation(); }
  /// World point of keypoint i from its depth: T_wc * (d * K^-1 [u v 1]); requires depth.
  Eigen::Vector3d unproject(int i) const;
  const PinholeCamera& camera() const { return camera_; }
  const OrbConfig& orb() const { return orb_; }
  /// 1 / sigma^2 of keypoint i's pyramid level.
  double inv_sigma2(int i) const;
  double scale_factor(int octave) const;

  /// Archive (io/system_archive.h): the features (id, time, camera, ORB settings, keypoints,
  /// descriptors, depths), stored once for all copies of a frame (map/archive_refs.h), and
  /// the rest (labels, map points, outlier flags, pose) with each copy. load_features throws
  /// ArchiveError for features that do not fit the config's camera and ORB levels (the engine
  /// indexes images, grids and levels with them unchecked); the grid is rebuilt from them.
  void save_features(ArchiveWriter& w) const;
  static Frame load_features(ArchiveReader& r, const PinholeCamera& config_camera,
                             const OrbConfig& config_orb);
  void save(ArchiveWriter& w, ArchiveSaveRefs& refs) const;
  static Frame load(ArchiveReader& r, const ArchiveLoadRefs& refs);
  /// Whether there is a frame, then save().
  static void save_optional(ArchiveWriter& w, ArchiveSaveRefs& refs,
                            const std::optional<Frame>& frame);
  static std::optional<Frame> load_optional(ArchiveReader& r, const ArchiveLoadRefs& refs,
                                            const char* what);

 private:
  /// A frame without features (load_features fills them in).
  Frame(long id, double timestamp, const PinholeCamera& camera, const OrbConfig& orb)
      : id_(id), timestamp_(timestamp), camera_(camera), orb_(orb) {}

  long id_;
  double timestamp_;
  PinholeCamera camera_;
  OrbConfig orb_;
  std::vector<cv::KeyPoint> keypoints_;
  cv::Mat descriptors_;
  std::shared_ptr<const KeypointGrid> grid_;  // shared: keyframes copy frames cheaply
  std::vector<float> depth_;
  std::vector<int> labels_;
  std::vector<bool> static_object_;
  std::vector<std::shared_ptr<MapPoint>> map_points_;
  std::vector<bool> outlier_;
  SE3 T_cw_;
};

}  // namespace motslam
