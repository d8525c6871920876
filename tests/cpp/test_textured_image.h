#pragma once

// The feature tests' procedural image: smooth noise under filled rectangles and discs of random
// grey levels, so corners and blobs appear at every scale of the pyramid, spread uniformly,
// with flat plateaus between them.

#include <cstdint>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace motslam::testing {

inline cv::Mat textured_image(int width, int height, std::uint64_t seed, int n_shapes = 2500) {
  cv::RNG rng(seed);
  cv::Mat coarse(height / 8 + 1, width / 8 + 1, CV_8UC1);
  rng.fill(coarse, cv::RNG::UNIFORM, 0, 256);
  cv::Mat img;
  cv::resize(coarse, img, cv::Size(width, height), 0, 0, cv::INTER_CUBIC);
  for (int s = 0; s < n_shapes; ++s) {
    const cv::Point c(rng.uniform(0, width), rng.uniform(0, height));
    const int r = rng.uniform(3, 22);
    const cv::Scalar grey(rng.uniform(0, 256));
    if (rng.uniform(0, 2) == 0) {
      cv::rectangle(img, cv::Rect(c.x - r, c.y - r, 2 * r, rng.uniform(3, 44)), grey, cv::FILLED);
    } else {
      cv::circle(img, c, r, grey, cv::FILLED, cv::LINE_8);
    }
  }
  return img;
}

}  // namespace motslam::testing
