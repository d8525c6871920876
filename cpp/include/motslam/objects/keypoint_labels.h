#pragma once

// Object labels of keypoints (MOTSLAM section III-B, "o_j"): each keypoint takes the track id
// of the instance mask it lies on, 0 for the background, and kUnconfirmedLabel (-1) on a
// detected object that has no confirmed track yet (such keypoints are not background either:
// they are kept out of pose optimisation and background triangulation).
//
// Pixels: a keypoint at (u, v) lies on the pixel (lround(u), lround(v)) (the centre of the
// top-left pixel is (0, 0), as Frame samples depth). With margin_px = m >= 0 every mask is
// dilated by the disc of radius m: a keypoint whose pixel is outside all masks takes the mask
// with a pixel within Euclidean distance m (in whole pixels, di^2 + dj^2 <= m^2) of its pixel,
// the nearest such mask, ties to the lower detection index. A keypoint on a mask pixel keeps
// that mask even if another mask's dilation reaches it. Keypoints outside the image are
// background unless a dilated mask reaches them.

#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

namespace motslam {

constexpr int kBackgroundLabel = 0;
constexpr int kUnconfirmedLabel = -1;

/// Labels from an instance map.
///   instance_map: (H, W) CV_32SC1, k + 1 on the pixels of detection k, 0 elsewhere (the
///                 layout of Detections::instance_map).
///   detection_track_ids: per detection, its confirmed track id (> 0) or -1 (see
///                 detection_track_ids() in sort_tracker.h).
/// Returns one label per keypoint. Throws std::invalid_argument naming the argument when the
/// map is not CV_32SC1, when a pixel read holds a value outside 0 .. detection_track_ids.size(),
/// when a track id is neither > 0 nor -1, or when margin_px < 0.
std::vector<int> label_keypoints(const std::vector<cv::KeyPoint>& keypoints,
                                 const cv::Mat& instance_map,
                                 const std::vector<int>& detection_track_ids, int margin_px);

/// The same for points given as pixel coordinates, one (u, v) per row.
std::vector<int> label_keypoints(
    const Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>& uv,
    const cv::Mat& instance_map, const std::vector<int>& detection_track_ids, int margin_px);

/// Labels from 2D boxes when the frame has no masks (e.g. RRC box detections): a keypoint is
/// on detection k when x1 - m <= u <= x2 + m and y1 - m <= v <= y2 + m (the keypoint's own
/// coordinates, not rounded); inside several boxes it takes the one of smallest area, ties to
/// the lower index. boxes (K, 4) x1 y1 x2 y2, K = detection_track_ids.size(). Throws
/// std::invalid_argument as above (and for non-finite boxes or a size mismatch).
std::vector<int> label_keypoints_in_boxes(
    const Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>& uv,
    const Eigen::Matrix<double, Eigen::Dynamic, 4, Eigen::RowMajor>& boxes,
    const std::vector<int>& detection_track_ids, double margin_px);
std::vector<int> label_keypoints_in_boxes(
    const std::vector<cv::KeyPoint>& keypoints,
    const Eigen::Matrix<double, Eigen::Dynamic, 4, Eigen::RowMajor>& boxes,
    const std::vector<int>& detection_track_ids, double margin_px);

}  // namespace motslam
