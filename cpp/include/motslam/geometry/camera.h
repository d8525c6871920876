#pragma once

#include <Eigen/Core>

namespace motslam {

/// Pinhole camera without distortion. Pixel coordinates (u, v): u to the right, v down, with
/// the centre of the top-left pixel at (0, 0); points are in the camera frame (x right, y down,
/// z forward).
class PinholeCamera {
 public:
  /// Throws std::invalid_argument unless fx, fy > 0 and width, height > 0.
  PinholeCamera(double fx, double fy, double cx, double cy, int width, int height);

  /// Intrinsic matrix [[fx, 0, cx], [0, fy, cy], [0, 0, 1]].
  Eigen::Matrix3d K() const;

  /// Pinhole projection of a camera-frame point; the caller ensures z > 0.
  Eigen::Vector2d project(const Eigen::Vector3d& p_c) const {
    return {fx_ * p_c.x() / p_c.z() + cx_, fy_ * p_c.y() / p_c.z() + cy_};
  }
  /// d(project)/d(p_c), a 2x3 matrix.
  Eigen::Matrix<double, 2, 3> project_jacobian(const Eigen::Vector3d& p_c) const;
  /// Back-projection of pixel uv at depth z (the z coordinate, not the ray length).
  Eigen::Vector3d unproject(const Eigen::Vector2d& uv, double depth) const {
    return {(uv.x() - cx_) / fx_ * depth, (uv.y() - cy_) / fy_ * depth, depth};
  }
  /// True when border <= u < width - border and border <= v < height - border (false for NaN).
  bool in_image(const Eigen::Vector2d& uv, double border = 0.0) const {
    return uv.x() >= border && uv.x() < width_ - border && uv.y() >= border &&
           uv.y() < height_ - border;
  }

  double fx() const { return fx_; }
  double fy() const { return fy_; }
  double cx() const { return cx_; }
  double cy() const { return cy_; }
  int width() const { return width_; }
  int height() const { return height_; }

 private:
  double fx_, fy_, cx_, cy_;
  int width_, height_;
};

}  // namespace motslam
