#pragma once

// A textured plane z = kPlaneDepth seen by cameras stepped sideways along x, for the tests of
// the searches and of relocalisation: a step of dx metres shifts the image by
// -fx * dx / kPlaneDepth pixels, so every keypoint's true position is known.

#include <memory>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "motslam/features/orb_extractor.h"
#include "motslam/geometry/camera.h"
#include "motslam/map/frame.h"
#include "motslam/map/map.h"

namespace motslam::testing {

constexpr double kPlaneDepth = 5.0;

inline OrbConfig plane_orb() { return OrbConfig{1000, 1.2, 8, 20, 7}; }

inline PinholeCamera plane_camera() {
  return PinholeCamera(400.0, 400.0, 319.5, 239.5, 640, 480);
}

/// Blurred uniform noise, 640 x 480: a texture on which ORB finds its keypoints everywhere.
inline cv::Mat plane_texture(int seed) {
  cv::Mat noise(480, 640, CV_8UC1);
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::UNIFORM, 0, 256);
  cv::Mat image;
  cv::GaussianBlur(noise, image, cv::Size(5, 5), 1.5);
  return image;
}

/// The frame (with the plane's depth) of the camera at x = dx looking at `image` on the plane.
inline Frame plane_view(long id, const cv::Mat& image, double dx) {
  static const OrbExtractor extractor(plane_orb());
  cv::Mat shifted;
  const cv::Mat A = (cv::Mat_<double>(2, 3) << 1, 0, -400.0 * dx / kPlaneDepth, 0, 1, 0);
  cv::warpAffine(image, shifted, A, image.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT);
  const cv::Mat depth(480, 640, CV_32FC1, cv::Scalar(kPlaneDepth));
  return Frame(id, 0.1 * id, shifted, depth, extractor, plane_camera(), 0.1, 80.0);
}

/// A keyframe at the origin with a depth point on each of its keypoints.
inline std::shared_ptr<KeyFrame> plane_keyframe(Map& map, const cv::Mat& image) {
  auto kf = map.add_keyframe(plane_view(0, image, 0.0));
  for (int i = 0; i < kf->frame().size(); ++i) {
    auto mp = map.add_point(kf->frame().unproject(i), *kf, i);
    mp->set_from_depth(true);
  }
  return kf;
}

}  // namespace motslam::testing
