#pragma once

// The 3D generalised IoU of two oriented boxes standing on a common ground plane, as AB3DMOT
// computes it (AB3DMOT's dist_metrics.py, giou_3d): the bird's-eye intersection of the two
// rotated rectangles (convex polygon clipping) times the overlap of their vertical extents is
// the intersection volume I; U = V_a + V_b - I; the enclosing volume C is the area of the convex
// hull of the eight bird's-eye corners times the vertical extent of both boxes; GIoU = I / U -
// (C - U) / C, in [-1, 1].
//
// The boxes live in a frame whose y axis is vertical (the camera's and the SLAM world's: y
// down), so the bird's-eye plane is x-z and the yaw turns about y as rot_y does (box3d.h).

#include <array>

#include <Eigen/Core>

namespace motslam {

/// A box [x, y, z, yaw, l, w, h]: geometric centre, heading of its length axis about the
/// vertical y axis (rot_y's sense), length (along its x), width (along its z), height (along y).
struct OrientedBox {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  double yaw = 0.0;
  double l = 0.0;
  double w = 0.0;
  double h = 0.0;

  static OrientedBox from_vector(const Eigen::Matrix<double, 7, 1>& v);
  Eigen::Matrix<double, 7, 1> to_vector() const;
  /// The four bird's-eye corners (x, z), counter-clockwise in the x-z plane.
  std::array<Eigen::Vector2d, 4> bev_corners() const;
};

/// Area of the intersection of two convex polygons given counter-clockwise (x, z) corners.
double convex_intersection_area(const Eigen::Ref<const Eigen::Matrix<double, Eigen::Dynamic, 2>>& a,
                                const Eigen::Ref<const Eigen::Matrix<double, Eigen::Dynamic, 2>>& b);

/// 3D IoU (I / U) of two oriented boxes.
double iou_3d(const OrientedBox& a, const OrientedBox& b);
/// 3D GIoU of two oriented boxes (header comment).
double giou_3d(const OrientedBox& a, const OrientedBox& b);

}  // namespace motslam
