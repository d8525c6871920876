// ORB-SLAM's stereo / RGB-D residual: zero at the truth, its third component from the measured
// depth, failure behind the camera, and the analytic Jacobians (ambient and through
// SE3Manifold) against numeric differentiation of an independent implementation and against
// the automatic-differentiation twin.

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>
#include <vector>

#include "cost_function_check.h"
#include "motslam/optimization/depth_reprojection_error.h"

namespace motslam {
namespace {

using testing::check_cost_function;
using testing::se3_params;

PinholeCamera kitti() { return PinholeCamera(721.5377, 721.5377, 609.5593, 172.854, 1242, 375); }
constexpr double kBf = 721.5377 * 0.4;  // fx * a 0.4 m virtual baseline

struct Case {
  SE3 T_cw;
  Eigen::Vector3d p_w;
  Eigen::Vector2d uv;
  double depth;
};

std::vector<Case> cases() {
  std::mt19937 rng(23);
  std::normal_distribution<double> n01;
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Case> out;
  for (int i = 0; i < 12; ++i) {
    SE3::Tangent xi;
    for (int k = 0; k < 6; ++k) xi(k) = n01(rng);
    xi.tail<3>() *= (i % 3 == 0) ? 1e-9 : 0.8;
    const SE3 T_cw = SE3::exp(xi);
    const Eigen::Vector3d p_c(8.0 * u(rng), 2.0 * u(rng), 3.0 + 15.0 * (u(rng) + 1.0));
    const Eigen::Vector2d noise(3.0 * u(rng), 3.0 * u(rng));
    out.push_back({T_cw, T_cw.inverse() * p_c, kitti().project(p_c) + noise,
                   p_c.z() * (1.0 + 0.05 * u(rng))});
  }
  return out;
}

// The residual written from its definition: [u, v, u - bf/d] - [u', v', u' - bf/z'].
Eigen::VectorXd reference(const Case& c, double inv_sigma, const SE3& T_cw,
                          const Eigen::Vector3d& p_w) {
  const Eigen::Vector3d p_c = T_cw * p_w;
  const Eigen::Vector2d uv = kitti().project(p_c);
  Eigen::Vector3d r(c.uv.x() - uv.x(), c.uv.y() - uv.y(),
                    (c.uv.x() - kBf / c.depth) - (uv.x() - kBf / p_c.z()));
  return inv_sigma * r;
}

TEST(DepthReprojectionError, ZeroAtTruthAndDepthTerm) {
  for (const Case& c : cases()) {
    const Eigen::Vector3d p_c = c.T_cw * c.p_w;
    const std::vector<double> x = se3_params(c.T_cw);
    const double* blocks[2] = {x.data(), c.p_w.data()};
    double r[3];
    std::unique_ptr<ceres::CostFunction> cost(
        DepthReprojectionError::Create(kitti(), kitti().project(p_c), p_c.z(), kBf));
    ASSERT_TRUE(cost->Evaluate(blocks, r, nullptr));
    EXPECT_LT(std::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]), 1e-9);
    // The pixel right, the depth 10 % long: only the third component, bf (1/z - 1/d), remains,
    // weighted by inv_sigma 0.5.
    cost.reset(DepthReprojectionError::Create(kitti(), kitti().project(p_c), 1.1 * p_c.z(), kBf,
                                              0.5));
    ASSERT_TRUE(cost->Evaluate(blocks, r, nullptr));
    EXPECT_NEAR(r[0], 0.0, 1e-9);
    EXPECT_NEAR(r[1], 0.0, 1e-9);
    EXPECT_NEAR(r[2], 0.5 * kBf * (1.0 / p_c.z() - 1.0 / (1.1 * p_c.z())), 1e-9);
  }
}

TEST(DepthReprojectionError, FailsBehindCamera) {
  const std::vector<double> x = se3_params(SE3());
  const Eigen::Vector3d p_w(1.0, 0.0, -2.0);
  const double* blocks[2] = {x.data(), p_w.data()};
  double r[3];
  for (auto* cost : {DepthReprojectionError::Create(kitti(), {0, 0}, 5.0, kBf),
                     DepthReprojectionErrorAutoDiff::Create(kitti(), {0, 0}, 5.0, kBf)}) {
    std::unique_ptr<ceres::CostFunction> owned(cost);
    EXPECT_FALSE(cost->Evaluate(blocks, r, nullptr));
  }
}

TEST(DepthReprojectionError, JacobiansMatchNumeric) {
  const double w = 0.7;
  for (const Case& c : cases()) {
    const auto ref = [&](const std::vector<const double*>& b) {
      return reference(c, w, SE3Manifold::from_params(b[0]), Eigen::Vector3d(b[1]));
    };
    const std::vector<double> pose = se3_params(c.T_cw);
    const std::vector<double> point(c.p_w.data(), c.p_w.data() + 3);
    for (auto* cost : {DepthReprojectionError::Create(kitti(), c.uv, c.depth, kBf, w),
                       DepthReprojectionErrorAutoDiff::Create(kitti(), c.uv, c.depth, kBf, w)}) {
      std::unique_ptr<ceres::CostFunction> owned(cost);
      const testing::CostCheck chk =
          check_cost_function(*cost, {pose, point}, {true, false}, ref);
      ASSERT_TRUE(chk.evaluated);
      EXPECT_LT(chk.residual_error, 1e-9);
      EXPECT_LT(chk.ambient_error, 1e-6);
      EXPECT_LT(chk.tangent_error, 1e-6);
    }
  }
}

TEST(DepthReprojectionError, AnalyticEqualsAutoDiff) {
  double worst = 0.0;
  for (const Case& c : cases()) {
    std::unique_ptr<ceres::CostFunction> a(
        DepthReprojectionError::Create(kitti(), c.uv, c.depth, kBf, 0.7));
    std::unique_ptr<ceres::CostFunction> b(
        DepthReprojectionErrorAutoDiff::Create(kitti(), c.uv, c.depth, kBf, 0.7));
    const std::vector<double> x = se3_params(c.T_cw);
    const double* blocks[2] = {x.data(), c.p_w.data()};
    double ra[3], rb[3], Ja0[21], Ja1[9], Jb0[21], Jb1[9];
    double* Ja[2] = {Ja0, Ja1};
    double* Jb[2] = {Jb0, Jb1};
    ASSERT_TRUE(a->Evaluate(blocks, ra, Ja));
    ASSERT_TRUE(b->Evaluate(blocks, rb, Jb));
    for (int k = 0; k < 21; ++k) worst = std::max(worst, std::abs(Ja0[k] - Jb0[k]));
    for (int k = 0; k < 9; ++k) worst = std::max(worst, std::abs(Ja1[k] - Jb1[k]));
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(ra[k], rb[k], 1e-10);
  }
  EXPECT_LT(worst, 1e-8);
}

}  // namespace
}  // namespace motslam
