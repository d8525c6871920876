#pragma once

// A System-level scene (320 x 240): a fronto-parallel textured plane at kSlidingDepth, the camera
// sliding 8 px (16 cm) right per frame from the origin, with exact depth. Frame k's camera sits
// at x = sliding_x(k), so tracking is checked against ground truth.

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "motslam/config.h"
#include "motslam/system.h"

namespace motslam::testing {

constexpr int kSlidingWidth = 320, kSlidingHeight = 240;
constexpr float kSlidingDepth = 6.0f;
constexpr double kSlidingFx = 300.0;

inline Config sliding_config(Mode mode) {
  Config c;
  c.camera = PinholeCamera(kSlidingFx, kSlidingFx, 159.5, 119.5, kSlidingWidth, kSlidingHeight);
  c.orb.n_features = 600;
  c.mode = mode;
  c.init_min_depth_features = 150;
  return c;
}

/// The camera's true x (m) at frame k: 8 px of image shift at kSlidingDepth.
inline double sliding_x(int k) { return 8.0 * k * kSlidingDepth / kSlidingFx; }

inline const cv::Mat& sliding_texture() {
  static const cv::Mat t = [] {
    cv::Mat noise(kSlidingHeight + 200, kSlidingWidth + 8 * 24, CV_8UC1);
    cv::RNG rng(11);
    rng.fill(noise, cv::RNG::UNIFORM, 0, 256);
    cv::Mat image;
    cv::GaussianBlur(noise, image, cv::Size(5, 5), 1.5);
    return image;
  }();
  return t;
}

/// Frame k (0 <= k <= 24), at timestamp 0.1 k, without detections.
inline FrameInput sliding_frame(int k) {
  FrameInput in;
  in.image = sliding_texture()(cv::Rect(8 * k, 100, kSlidingWidth, kSlidingHeight)).clone();
  in.depth = cv::Mat(kSlidingHeight, kSlidingWidth, CV_32FC1, cv::Scalar(kSlidingDepth));
  in.timestamp = 0.1 * k;
  in.detections.boxes.resize(0, 4);
  in.detections.scores.resize(0);
  in.detections.labels.resize(0);
  in.detections.boxes3d.resize(0, 7);
  return in;
}

}  // namespace motslam::testing
