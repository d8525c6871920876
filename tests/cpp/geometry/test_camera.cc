#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>

#include "motslam/geometry/camera.h"
#include "numeric_diff.h"

namespace motslam {
namespace {

// KITTI tracking sequence 0000's P2 intrinsics.
PinholeCamera kitti() { return PinholeCamera(721.5377, 721.5377, 609.5593, 172.854, 1242, 375); }

TEST(PinholeCamera, ProjectsHandComputedValues) {
  const PinholeCamera cam(100.0, 200.0, 50.0, 40.0, 100, 80);
  const Eigen::Vector2d uv = cam.project(Eigen::Vector3d(1.0, -2.0, 4.0));
  EXPECT_DOUBLE_EQ(uv.x(), 75.0);   // 100 * 1/4 + 50
  EXPECT_DOUBLE_EQ(uv.y(), -60.0);  // 200 * -2/4 + 40
  Eigen::Matrix3d K;
  K << 100, 0, 50, 0, 200, 40, 0, 0, 1;
  EXPECT_EQ(cam.K(), K);
}

TEST(PinholeCamera, ProjectJacobianMatchesNumeric) {
  const PinholeCamera cam = kitti();
  for (const Eigen::Vector3d& p :
       {Eigen::Vector3d(0.1, 0.2, 5.0), Eigen::Vector3d(-8.0, 1.5, 12.0),
        Eigen::Vector3d(3.0, -1.0, 0.5), Eigen::Vector3d(20.0, 2.0, 60.0)}) {
    const auto f = [&](const Eigen::Vector3d& q) -> Eigen::Vector2d { return cam.project(q); };
    const Eigen::Matrix<double, 2, 3> num = testing::numeric_jacobian<2, 3>(f, p);
    EXPECT_LT((cam.project_jacobian(p) - num).cwiseAbs().maxCoeff(), 1e-6 * num.norm());
  }
}

TEST(PinholeCamera, UnprojectInvertsProject) {
  const PinholeCamera cam = kitti();
  const Eigen::Vector3d p(-4.0, 1.2, 17.0);
  EXPECT_LT((cam.unproject(cam.project(p), p.z()) - p).norm(), 1e-12);
}

TEST(PinholeCamera, InImageBounds) {
  const PinholeCamera cam(100.0, 100.0, 50.0, 40.0, 100, 80);
  EXPECT_TRUE(cam.in_image({0.0, 0.0}));
  EXPECT_TRUE(cam.in_image({99.9, 79.9}));
  EXPECT_FALSE(cam.in_image({100.0, 10.0}));
  EXPECT_FALSE(cam.in_image({10.0, -0.1}));
  EXPECT_FALSE(cam.in_image({5.0, 5.0}, 10.0));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(cam.in_image({nan, 5.0}));
}

TEST(PinholeCamera, RejectsBadIntrinsics) {
  EXPECT_THROW(PinholeCamera(0.0, 1.0, 0, 0, 10, 10), std::invalid_argument);
  EXPECT_THROW(PinholeCamera(1.0, -1.0, 0, 0, 10, 10), std::invalid_argument);
  EXPECT_THROW(PinholeCamera(1.0, 1.0, 0, 0, 0, 10), std::invalid_argument);
}

}  // namespace
}  // namespace motslam
