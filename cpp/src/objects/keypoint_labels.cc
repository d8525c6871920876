#include "motslam/objects/keypoint_labels.h"

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace motslam {

namespace {

using Points = Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>;
using Boxes = Eigen::Matrix<double, Eigen::Dynamic, 4, Eigen::RowMajor>;

void check_track_ids(const std::vector<int>& ids) {
  for (size_t k = 0; k < ids.size(); ++k) {
    if (ids[k] > 0 || ids[k] == kUnconfirmedLabel) continue;
    throw std::invalid_argument("detection_track_ids: expected a track id > 0 or -1 per "
                                "detection, got " +
                                std::to_string(ids[k]) + " at " + std::to_string(k));
  }
}

Points to_points(const std::vector<cv::KeyPoint>& keypoints) {
  Points uv(static_cast<Eigen::Index>(keypoints.size()), 2);
  for (size_t i = 0; i < keypoints.size(); ++i) {
    uv(static_cast<Eigen::Index>(i), 0) = keypoints[i].pt.x;
    uv(static_cast<Eigen::Index>(i), 1) = keypoints[i].pt.y;
  }
  return uv;
}

// The pixel coordinate of a keypoint coordinate; far-away or non-finite values are clamped
// outside the image so that nothing is read for them.
long pixel_of(double x, int size) {
  constexpr long kFar = 1L << 20;
  if (!std::isfinite(x)) return -kFar;
  const double lim = static_cast<double>(size) + kFar;
  return std::lround(std::min(std::max(x, -lim), lim));
}

}  // namespace

std::vector<int> label_keypoints(const Points& uv, const cv::Mat& instance_map,
                                 const std::vector<int>& detection_track_ids, int margin_px) {
  if (instance_map.type() != CV_32SC1 || instance_map.dims != 2) {
    throw std::invalid_argument("instance_map: expected a 2D CV_32SC1 map (k + 1 = detection k)");
  }
  if (margin_px < 0) {
    throw std::invalid_argument("margin_px: expected >= 0, got " + std::to_string(margin_px));
  }
  check_track_ids(detection_track_ids);
  const int num_dets = static_cast<int>(detection_track_ids.size());
  const int H = instance_map.rows, W = instance_map.cols;
  const auto value_at = [&](int r, int c) {
    const int v = instance_map.at<int>(r, c);
    if (v < 0 || v > num_dets) {
      throw std::invalid_argument("instance_map: value " + std::to_string(v) + " at row " +
                                  std::to_string(r) + ", column " + std::to_string(c) +
                                  " is not in 0 .. " + std::to_string(num_dets) +
                                  " (the number of detections)");
    }
    return v;
  };
  const long m = margin_px;
  std::vector<int> labels(static_cast<size_t>(uv.rows()), kBackgroundLabel);
  for (Eigen::Index i = 0; i < uv.rows(); ++i) {
    const long c0 = pixel_of(uv(i, 0), W), r0 = pixel_of(uv(i, 1), H);
    int best = 0;  // k + 1 of the chosen detection
    if (r0 >= 0 && r0 < H && c0 >= 0 && c0 < W) best = value_at(int(r0), int(c0));
    if (best == 0 && m > 0) {
      long best_d2 = std::numeric_limits<long>::max();
      for (long r = std::max(0L, r0 - m); r <= std::min(long(H) - 1, r0 + m); ++r) {
        const int* row = instance_map.ptr<int>(int(r));
        for (long c = std::max(0L, c0 - m); c <= std::min(long(W) - 1, c0 + m); ++c) {
          if (row[c] == 0) continue;
          const long d2 = (r - r0) * (r - r0) + (c - c0) * (c - c0);
          if (d2 > m * m) continue;
          const int v = value_at(int(r), int(c));
          if (d2 < best_d2 || (d2 == best_d2 && v < best)) {
            best_d2 = d2;
            best = v;
          }
        }
      }
    }
    if (best > 0) labels[static_cast<size_t>(i)] = detection_track_ids[best - 1];
  }
  return labels;
}

std::vector<int> label_keypoints(const std::vector<cv::KeyPoint>& keypoints,
                                 const cv::Mat& instance_map,
                                 const std::vector<int>& detection_track_ids, int margin_px) {
  return label_keypoints(to_points(keypoints), instance_map, detection_track_ids, margin_px);
}

std::vector<int> label_keypoints_in_boxes(const Points& uv, const Boxes& boxes,
                                          const std::vector<int>& detection_track_ids,
                                          double margin_px) {
  if (static_cast<size_t>(boxes.rows()) != detection_track_ids.size()) {
    throw std::invalid_argument("boxes: expected one row per detection (" +
                                std::to_string(detection_track_ids.size()) + "), got " +
                                std::to_string(boxes.rows()));
  }
  if (!(margin_px >= 0.0) || !std::isfinite(margin_px)) {
    throw std::invalid_argument("margin_px: expected a finite value >= 0, got " +
                                std::to_string(margin_px));
  }
  if (!boxes.allFinite()) throw std::invalid_argument("boxes: expected finite values");
  check_track_ids(detection_track_ids);
  std::vector<int> labels(static_cast<size_t>(uv.rows()), kBackgroundLabel);
  for (Eigen::Index i = 0; i < uv.rows(); ++i) {
    const double u = uv(i, 0), v = uv(i, 1);
    int best = -1;
    double best_area = std::numeric_limits<double>::infinity();
    for (Eigen::Index k = 0; k < boxes.rows(); ++k) {
      const auto b = boxes.row(k);
      if (!(u >= b(0) - margin_px && u <= b(2) + margin_px && v >= b(1) - margin_px &&
            v <= b(3) + margin_px)) {
        continue;
      }
      const double area = (b(2) - b(0)) * (b(3) - b(1));
      if (area < best_area) {
        best_area = area;
        best = static_cast<int>(k);
      }
    }
    if (best >= 0) labels[static_cast<size_t>(i)] = detection_track_ids[best];
  }
  return labels;
}

std::vector<int> label_keypoints_in_boxes(const std::vector<cv::KeyPoint>& keypoints,
                                          const Boxes& boxes,
                                          const std::vector<int>& detection_track_ids,
                                          double margin_px) {
  return label_keypoints_in_boxes(to_points(keypoints), boxes, detection_track_ids, margin_px);
}

}  // namespace motslam
