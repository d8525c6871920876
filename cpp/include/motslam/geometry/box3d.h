#pragma once

#include <Eigen/Core>

#include "motslam/geometry/camera.h"
#include "motslam/geometry/se3.h"

namespace motslam {

/// Rotation by ry about the camera's y axis (KITTI's yaw): [[c, 0, s], [0, 1, 0], [-s, 0, c]].
Eigen::Matrix3d rot_y(double ry);

/// Wraps an angle to (-pi, pi].
double wrap_angle(double a);

/// A 3D box in the KITTI convention: `location` is the bottom centre in the camera frame
/// (y down), dims h (along y), w (along the object's z), l (along the object's x), yaw ry
/// about the camera's y axis.
///
/// The object frame o (of T_co) has its origin at the box's geometric centre,
/// location + (0, -h/2, 0), and axes R_y(ry): x along the length, y down, z along the width.
struct Box3d {
  Eigen::Vector3d location = Eigen::Vector3d::Zero();
  double h = 0.0;
  double w = 0.0;
  double l = 0.0;
  double ry = 0.0;

  /// From [x, y, z, h, w, l, ry].
  static Box3d from_vector(const Eigen::Matrix<double, 7, 1>& v);
  Eigen::Matrix<double, 7, 1> to_vector() const;

  /// From an object pose and dims [h, w, l]. T_co may carry some roll/pitch (e.g. after an
  /// optimisation): ry is the heading of the object's x axis in the camera's x-z plane and the
  /// geometric centre is kept, location = t + (0, h/2, 0). Exact inverse of pose() for upright
  /// poses.
  static Box3d from_pose(const SE3& T_co, const Eigen::Vector3d& dims_hwl);
  /// T_co: object (geometric centre, axes R_y(ry)) -> camera.
  SE3 pose() const;
  Eigen::Vector3d dims() const { return {h, w, l}; }

  /// The 8 corners in the camera frame, one per row, KITTI devkit order: in the box frame
  /// x = l/2 [1,1,-1,-1,1,1,-1,-1], y = [0,0,0,0,-h,-h,-h,-h], z = w/2 [1,-1,-1,1,1,-1,-1,1].
  Eigen::Matrix<double, 8, 3> corners() const;

  /// The 2D box [x1, y1, x2, y2] of the box's image: the solid is clipped by the plane
  /// z = near_z (its 12 edges are cut there), the surviving vertices are projected, and their
  /// bounds are clipped to [0, width] x [0, height]. All NaN when nothing is visible.
  Eigen::Vector4d project_to_image(const PinholeCamera& camera, double near_z = 0.1) const;
};

}  // namespace motslam
