#include "motslam/map/frame.h"

#include <cmath>
#include <stdexcept>
#include <string>

namespace motslam {

namespace {
std::string size_text(const cv::Mat& m) {
  return std::to_string(m.cols) + "x" + std::to_string(m.rows);
}
}  // namespace

Frame::Frame(long id, double timestamp, const cv::Mat& image, const cv::Mat& depth,
             const OrbExtractor& extractor, const PinholeCamera& camera, double min_depth,
             double max_depth)
    : id_(id), timestamp_(timestamp), camera_(camera), orb_(extractor.config()) {
  if (image.cols != camera.width() || image.rows != camera.height()) {
    throw std::invalid_argument("image: expected " + std::to_string(camera.width()) + "x" +
                                std::to_string(camera.height()) + " (the camera's size), got " +
                                size_text(image));
  }
  if (!depth.empty() && (depth.type() != CV_32FC1 || depth.size() != image.size())) {
    throw std::invalid_argument("depth: expected float32 of the image's size, got " +
                                size_text(depth));
  }
  OrbFeatures f = extractor.extract(image);
  keypoints_ = std::move(f.keypoints);
  descriptors_ = f.descriptors;
  grid_ = std::make_shared<const KeypointGrid>(keypoints_, camera.width(), camera.height());
  const int n = size();
  depth_.assign(n, 0.0f);
  if (!depth.empty()) {
    for (int i = 0; i < n; ++i) {
      const int u = std::min(std::max(static_cast<int>(std::lround(keypoints_[i].pt.x)), 0),
                             depth.cols - 1);
      const int v = std::min(std::max(static_cast<int>(std::lround(keypoints_[i].pt.y)), 0),
                             depth.rows - 1);
      const float d = depth.at<float>(v, u);
      if (std::isfinite(d) && d > min_depth && d <= max_depth) depth_[i] = d;
    }
  }
  labels_.assign(n, 0);
  static_object_.assign(n, false);
  map_points_.assign(n, nullptr);
  outlier_.assign(n, false);
}

int Frame::num_with_depth() const {
  int n = 0;
  for (float d : depth_) n += d > 0.0f ? 1 : 0;
  return n;
}

void Frame::clear_map_points() {
  std::fill(map_points_.begin(), map_points_.end(), nullptr);
  std::fill(outlier_.begin(), outlier_.end(), false);
}

Eigen::Vector3d Frame::unproject(int i) const {
  return T_cw_.inverse() * camera_.unproject(uv(i), depth_[i]);
}

double Frame::inv_sigma2(int i) const {
  return octave_inv_sigma2(keypoints_[i].octave, orb_.scale_factor);
}

double Frame::scale_factor(int octave) const { return std::pow(orb_.scale_factor, octave); }

}  // namespace motslam
