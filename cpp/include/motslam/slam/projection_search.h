#pragma once

// ORB-SLAM's SearchByProjection, once for the three places that look for known background
// points in a frame: tracking against the last frame, tracking against the local map, and the
// relocaliser growing a pose by a keyframe's points. Each projects its points from the frame's
// current pose, keeps those the frame can see, predicts where and at which pyramid level each
// should be found, and matches them (match_by_projection) to the frame's free background
// keypoints, which then hold the matched points. The descriptor searches without a pose
// (reference keyframe, relocalisation) start from a KeypointSelection.

#include <memory>
#include <optional>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "motslam/features/orb_extractor.h"
#include "motslam/geometry/camera.h"
#include "motslam/geometry/se3.h"
#include "motslam/map/frame.h"
#include "motslam/map/keyframe.h"
#include "motslam/map/map_point.h"

namespace motslam {

/// Where a map point falls in a camera (ORB-SLAM's Frame::isInFrustum; the viewing-angle bound
/// is the caller's).
struct PointInView {
  Eigen::Vector2d uv = Eigen::Vector2d::Zero();  ///< predicted pixel, level-0 px
  double distance = 0.0;  ///< from the camera centre
  double view_dot = 0.0;  ///< (p_w - centre) . normal(): distance * cos(viewing angle)
  /// Cosine of the angle between the ray and the point's mean viewing direction.
  double view_cos() const { return view_dot / distance; }
};

/// The point seen from camera `T_cw` (centre `centre`, world frame); nothing when it is behind
/// the camera, outside the image or outside its scale range (MapPoint::in_scale_range).
std::optional<PointInView> project_map_point(const MapPoint& mp, const SE3& T_cw,
                                             const Eigen::Vector3d& centre,
                                             const PinholeCamera& camera);

/// Some keypoints of a frame for a descriptor search: their indices in the frame, keypoints and
/// descriptors (row k for index[k]).
struct KeypointSelection {
  std::vector<int> index;
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
};
/// The keypoints of `frame` that hold a usable (not bad) map point.
KeypointSelection keypoints_with_points(const Frame& frame);
/// The background keypoints of `frame` (Frame::is_background).
KeypointSelection background_keypoints(const Frame& frame);

/// Against the last frame (ORB-SLAM's SearchByProjection(CurrentFrame, LastFrame)): each usable
/// point `last` holds (outliers left out) is looked for within radius * scale^octave of its
/// projection, at its keypoint's octave +- 1, with the keypoint's descriptor; no ratio test,
/// then the rotation check. Returns the number of keypoints given a point.
int search_by_projection(Frame& frame, const Frame& last, double radius,
                         const PinholeCamera& camera);

/// Against the local map (ORB-SLAM's SearchByProjection(Frame, MapPoints)): `points` (none of
/// them in the frame yet) seen at less than 60 degrees from their mean viewing direction are
/// looked for at their predicted level (and the one below) within radius * (2.5 when seen
/// within about 3.6 degrees of that direction, else 4) * scale^level, with their own
/// descriptors and the ratio test (0.8, same level). The points found in view are appended to
/// *in_view (if not null) before matching.
int search_by_projection(Frame& frame, const std::vector<std::shared_ptr<MapPoint>>& points,
                         double radius, const PinholeCamera& camera, const OrbConfig& orb,
                         std::vector<std::shared_ptr<MapPoint>>* in_view);

/// Against a keyframe (ORB-SLAM's SearchByProjection(Frame, KeyFrame), relocalisation): kf's
/// usable points not yet in the frame, looked for at their predicted level +- 1 within
/// radius * scale^level, descriptor distance <= max_distance, no ratio test, then the
/// rotation check against kf's keypoints.
int search_by_projection(Frame& frame, const KeyFrame& kf, double radius, int max_distance,
                         const PinholeCamera& camera, const OrbConfig& orb);

}  // namespace motslam
