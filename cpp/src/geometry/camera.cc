#include "motslam/geometry/camera.h"

#include <cmath>
#include <stdexcept>

namespace motslam {

PinholeCamera::PinholeCamera(double fx, double fy, double cx, double cy, int width, int height)
    : fx_(fx), fy_(fy), cx_(cx), cy_(cy), width_(width), height_(height) {
  if (!(fx > 0.0) || !(fy > 0.0) || !std::isfinite(fx) || !std::isfinite(fy)) {
    throw std::invalid_argument("PinholeCamera: fx and fy must be finite and > 0");
  }
  if (!std::isfinite(cx) || !std::isfinite(cy)) {
    throw std::invalid_argument("PinholeCamera: cx and cy must be finite");
  }
  if (width <= 0 || height <= 0) {
    throw std::invalid_argument("PinholeCamera: width and height must be > 0");
  }
}

Eigen::Matrix3d PinholeCamera::K() const {
  Eigen::Matrix3d K;
  K << fx_, 0.0, cx_, 0.0, fy_, cy_, 0.0, 0.0, 1.0;
  return K;
}

Eigen::Matrix<double, 2, 3> PinholeCamera::project_jacobian(const Eigen::Vector3d& p_c) const {
  const double iz = 1.0 / p_c.z();
  Eigen::Matrix<double, 2, 3> J;
  J << fx_ * iz, 0.0, -fx_ * p_c.x() * iz * iz, 0.0, fy_ * iz, -fy_ * p_c.y() * iz * iz;
  return J;
}

}  // namespace motslam
