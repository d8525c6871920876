#include "motslam/geometry/box3d.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <utility>

namespace motslam {

Eigen::Matrix3d rot_y(double ry) {
  const double c = std::cos(ry), s = std::sin(ry);
  Eigen::Matrix3d R;
  R << c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c;
  return R;
}

namespace {
constexpr double kPi = 3.14159265358979323846;
}  // namespace

double wrap_angle(double a) {
  const double two_pi = 2.0 * kPi;
  a = std::fmod(a, two_pi);
  if (a <= -kPi) a += two_pi;
  if (a > kPi) a -= two_pi;
  return a;
}

Box3d Box3d::from_vector(const Eigen::Matrix<double, 7, 1>& v) {
  Box3d b;
  b.location = v.head<3>();
  b.h = v(3);
  b.w = v(4);
  b.l = v(5);
  b.ry = v(6);
  return b;
}

Eigen::Matrix<double, 7, 1> Box3d::to_vector() const {
  Eigen::Matrix<double, 7, 1> v;
  v << location, h, w, l, ry;
  return v;
}

Box3d Box3d::from_pose(const SE3& T_co, const Eigen::Vector3d& dims_hwl) {
  const Eigen::Matrix3d R = T_co.rotation();
  Box3d b;
  b.h = dims_hwl(0);
  b.w = dims_hwl(1);
  b.l = dims_hwl(2);
  // Object x axis in the camera frame is R_y(ry) e_x = (cos ry, 0, -sin ry).
  b.ry = wrap_angle(std::atan2(-R(2, 0), R(0, 0)));
  b.location = T_co.translation() + Eigen::Vector3d(0.0, 0.5 * b.h, 0.0);
  return b;
}

SE3 Box3d::pose() const {
  return SE3(SO3(Eigen::Quaterniond(Eigen::AngleAxisd(ry, Eigen::Vector3d::UnitY()))),
             location - Eigen::Vector3d(0.0, 0.5 * h, 0.0));
}

Eigen::Matrix<double, 8, 3> Box3d::corners() const {
  static constexpr std::array<double, 8> kX = {1, 1, -1, -1, 1, 1, -1, -1};
  static constexpr std::array<double, 8> kY = {0, 0, 0, 0, -1, -1, -1, -1};
  static constexpr std::array<double, 8> kZ = {1, -1, -1, 1, 1, -1, -1, 1};
  const Eigen::Matrix3d R = rot_y(ry);
  Eigen::Matrix<double, 8, 3> C;
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d p(0.5 * l * kX[i], h * kY[i], 0.5 * w * kZ[i]);
    C.row(i) = (R * p + location).transpose();
  }
  return C;
}

Eigen::Vector4d Box3d::project_to_image(const PinholeCamera& camera, double near_z) const {
  // Bottom ring, top ring, verticals (devkit corner indices).
  static constexpr std::array<std::pair<int, int>, 12> kEdges = {{{0, 1},
                                                                  {1, 2},
                                                                  {2, 3},
                                                                  {3, 0},
                                                                  {4, 5},
                                                                  {5, 6},
                                                                  {6, 7},
                                                                  {7, 4},
                                                                  {0, 4},
                                                                  {1, 5},
                                                                  {2, 6},
                                                                  {3, 7}}};
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const Eigen::Vector4d none(nan, nan, nan, nan);
  if (!to_vector().allFinite()) return none;

  const Eigen::Matrix<double, 8, 3> C = corners();
  double x1 = std::numeric_limits<double>::infinity(), y1 = x1;
  double x2 = -x1, y2 = -x1;
  bool any = false;
  auto add = [&](const Eigen::Vector3d& p) {
    const Eigen::Vector2d uv = camera.project(p);
    x1 = std::min(x1, uv.x());
    y1 = std::min(y1, uv.y());
    x2 = std::max(x2, uv.x());
    y2 = std::max(y2, uv.y());
    any = true;
  };
  // The clipped solid's vertices are the corners in front of the plane plus the points where
  // edges cross it; the image of a convex solid is bounded by the images of its vertices.
  for (int i = 0; i < 8; ++i) {
    if (C(i, 2) >= near_z) add(C.row(i).transpose());
  }
  for (const auto& [i, j] : kEdges) {
    const Eigen::Vector3d a = C.row(i).transpose(), b = C.row(j).transpose();
    if ((a.z() < near_z) != (b.z() < near_z)) {
      const double s = (near_z - a.z()) / (b.z() - a.z());
      add(a + s * (b - a));
    }
  }
  if (!any) return none;
  x1 = std::max(x1, 0.0);
  y1 = std::max(y1, 0.0);
  x2 = std::min(x2, static_cast<double>(camera.width()));
  y2 = std::min(y2, static_cast<double>(camera.height()));
  if (!(x2 > x1) || !(y2 > y1)) return none;  // entirely outside the image
  return {x1, y1, x2, y2};
}

}  // namespace motslam
