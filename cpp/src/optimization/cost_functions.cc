#include "motslam/optimization/cost_functions.h"

namespace motslam {

namespace detail {

bool weighted_reprojection(const PinholeCamera& cam, const Eigen::Vector2d& uv, double inv_sigma,
                           const Eigen::Vector3d& p_c, double* residuals,
                           Eigen::Matrix<double, 2, 3>* J_pc) {
  if (!(p_c.z() > kMinReprojectionDepth)) return false;
  const double iz = 1.0 / p_c.z();
  const double x = p_c.x() * iz, y = p_c.y() * iz;
  residuals[0] = inv_sigma * (uv.x() - (cam.fx() * x + cam.cx()));
  residuals[1] = inv_sigma * (uv.y() - (cam.fy() * y + cam.cy()));
  if (J_pc != nullptr) {
    const double a = -inv_sigma * cam.fx() * iz, b = -inv_sigma * cam.fy() * iz;
    *J_pc << a, 0.0, -a * x, 0.0, b, -b * y;
  }
  return true;
}

}  // namespace detail

}  // namespace motslam
