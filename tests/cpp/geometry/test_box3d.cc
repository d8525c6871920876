// KITTI boxes: corners and 2D boxes against hand-computed numbers, pose round trips.

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "motslam/geometry/box3d.h"

namespace motslam {
namespace {

constexpr double kPi = 3.14159265358979323846;

Box3d make_box(double x, double y, double z, double h, double w, double l, double ry) {
  Eigen::Matrix<double, 7, 1> v;
  v << x, y, z, h, w, l, ry;
  return Box3d::from_vector(v);
}

TEST(Box3d, CornersInDevkitOrder) {
  // ry = 0: x = 1 +- 2, y = 2 (bottom) or 0.5 (top), z = 10 +- 1.
  Eigen::Matrix<double, 8, 3> ref;
  ref << 3, 2, 11, 3, 2, 9, -1, 2, 9, -1, 2, 11,  //
      3, 0.5, 11, 3, 0.5, 9, -1, 0.5, 9, -1, 0.5, 11;
  EXPECT_LT((make_box(1, 2, 10, 1.5, 2, 4, 0).corners() - ref).cwiseAbs().maxCoeff(), 1e-14);
  // ry = pi/2: the object's x axis points to -z of the camera, its z axis to +x.
  const Eigen::Matrix<double, 8, 3> c = make_box(1, 2, 10, 1.5, 2, 4, kPi / 2).corners();
  EXPECT_LT((c.row(0) - Eigen::RowVector3d(2, 2, 8)).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_LT((c.row(6) - Eigen::RowVector3d(0, 0.5, 12)).cwiseAbs().maxCoeff(), 1e-14);
}

TEST(Box3d, PoseIsGeometricCentreWithYaw) {
  const Box3d b = make_box(1, 2, 10, 1.5, 2, 4, 0.7);
  const SE3 T_co = b.pose();
  EXPECT_LT((T_co.translation() - Eigen::Vector3d(1, 1.25, 10)).norm(), 1e-15);
  EXPECT_LT((T_co.rotation() - rot_y(0.7)).cwiseAbs().maxCoeff(), 1e-15);
  // Corners are T_co applied to the centred box corners.
  const Eigen::Matrix<double, 8, 3> c = b.corners();
  const Eigen::Vector3d bottom_front_left(2.0, 0.75, 1.0);  // (l/2, h/2, w/2) in o
  EXPECT_LT((T_co * bottom_front_left - c.row(0).transpose()).norm(), 1e-14);
}

TEST(Box3d, PoseRoundTrip) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < 50; ++i) {
    const Box3d b = make_box(10 * u(rng), 2 * u(rng), 30 + 20 * u(rng), 1.5 + u(rng),
                             1.7 + 0.5 * u(rng), 4 + 2 * u(rng), kPi * u(rng));
    const Box3d r = Box3d::from_pose(b.pose(), b.dims());
    EXPECT_LT((r.to_vector() - b.to_vector()).cwiseAbs().maxCoeff(), 1e-12);
  }
  // Roll about the object's own x axis leaves the heading alone.
  const Box3d b = make_box(1, 2, 10, 1.5, 2, 4, 2.0);
  const SE3 tilted = b.pose() * SE3(SO3::exp(Eigen::Vector3d(0.05, 0, 0)), Eigen::Vector3d::Zero());
  EXPECT_NEAR(Box3d::from_pose(tilted, b.dims()).ry, 2.0, 1e-12);
  // Angles are wrapped to (-pi, pi].
  EXPECT_NEAR(Box3d::from_pose(make_box(0, 0, 5, 1, 1, 1, 3 * kPi / 2).pose(), {1, 1, 1}).ry,
              -kPi / 2, 1e-12);
}

TEST(Box3d, ProjectToImageHandComputed) {
  const PinholeCamera cam(100.0, 100.0, 50.0, 40.0, 100, 80);
  // Cube x, y in [-1, 1], z in [9, 11]: extremes at z = 9, u = 50 +- 100/9, v = 40 +- 100/9.
  const Eigen::Vector4d box = make_box(0, 1, 10, 2, 2, 2, 0).project_to_image(cam);
  EXPECT_LT((box - Eigen::Vector4d(50 - 100.0 / 9, 40 - 100.0 / 9, 50 + 100.0 / 9,
                                   40 + 100.0 / 9))
                .cwiseAbs()
                .maxCoeff(),
            1e-12);
  // Shifted right to x in [4, 6]: u from 50 + 400/11 to 50 + 600/9 = 116.7, clipped to 100.
  const Eigen::Vector4d cut = make_box(5, 1, 10, 2, 2, 2, 0).project_to_image(cam);
  EXPECT_LT((cut - Eigen::Vector4d(50 + 400.0 / 11, 40 - 100.0 / 9, 100, 40 + 100.0 / 9))
                .cwiseAbs()
                .maxCoeff(),
            1e-12);
}

TEST(Box3d, ProjectToImageClipsAtNearPlane) {
  // Large image so only the near plane clips. Cube z in [0.05, 2.05]: its near face is
  // behind z = 0.1; the 4 edges along z cross the plane at (+-1, +-1, 0.1), which project to
  // 5000 +- 100 / 0.1. Projecting the corners at z = 0.05 instead would give 5000 +- 2000.
  const PinholeCamera cam(100.0, 100.0, 5000.0, 5000.0, 10000, 10000);
  const Eigen::Vector4d box = make_box(0, 1, 1.05, 2, 2, 2, 0).project_to_image(cam);
  EXPECT_LT((box - Eigen::Vector4d(4000, 4000, 6000, 6000)).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(Box3d, ProjectToImageNothingVisibleIsNaN) {
  const PinholeCamera cam(100.0, 100.0, 50.0, 40.0, 100, 80);
  EXPECT_TRUE(make_box(0, 1, -5, 2, 2, 2, 0).project_to_image(cam).array().isNaN().all());
  EXPECT_TRUE(make_box(100, 1, 10, 2, 2, 2, 0).project_to_image(cam).array().isNaN().all());
  EXPECT_TRUE(make_box(NAN, 1, 10, 2, 2, 2, 0).project_to_image(cam).array().isNaN().all());
}

}  // namespace
}  // namespace motslam
