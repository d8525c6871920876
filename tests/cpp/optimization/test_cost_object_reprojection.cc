// Foreground (object) reprojection residual: zero at the truth, Jacobians of all three blocks
// against numeric differentiation of an independent implementation, analytic = autodiff.

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>
#include <vector>

#include "cost_function_check.h"
#include "motslam/features/orb_extractor.h"
#include "motslam/optimization/object_reprojection_error.h"

namespace motslam {
namespace {

using testing::check_cost_function;
using testing::se3_params;

PinholeCamera kitti() { return PinholeCamera(721.5377, 721.5377, 609.5593, 172.854, 1242, 375); }

struct Case {
  SE3 T_cw, T_wo;
  Eigen::Vector3d p_o;
  Eigen::Vector2d uv;
};

std::vector<Case> cases() {
  std::mt19937 rng(5);
  std::normal_distribution<double> n01;
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Case> out;
  for (int i = 0; i < 12; ++i) {
    SE3::Tangent a, b;
    for (int k = 0; k < 6; ++k) {
      a(k) = n01(rng);
      b(k) = n01(rng);
    }
    if (i % 4 == 0) b.tail<3>() *= 1e-9;
    const SE3 T_cw = SE3::exp(a);
    // The object 8-30 m in front of the camera, a point within a car-sized box around it.
    const Eigen::Vector3d c_c(4.0 * u(rng), 1.0 * u(rng), 19.0 + 11.0 * u(rng));
    const SE3 T_co = SE3(SO3::exp(b.tail<3>()), c_c);
    const SE3 T_wo = T_cw.inverse() * T_co;
    const Eigen::Vector3d p_o(2.0 * u(rng), 0.8 * u(rng), 1.0 * u(rng));
    const Eigen::Vector2d noise(2.0 * u(rng), 2.0 * u(rng));
    out.push_back({T_cw, T_wo, p_o, kitti().project(T_co * p_o) + noise});
  }
  return out;
}

TEST(ObjectReprojectionError, ZeroAtTruth) {
  for (const Case& c : cases()) {
    const Eigen::Vector2d uv = kitti().project(c.T_cw * (c.T_wo * c.p_o));
    const std::vector<double> x = se3_params(c.T_cw), y = se3_params(c.T_wo);
    const double* blocks[3] = {x.data(), y.data(), c.p_o.data()};
    double r[2];
    std::unique_ptr<ceres::CostFunction> cost(ObjectReprojectionError::Create(kitti(), uv, 0.5));
    ASSERT_TRUE(cost->Evaluate(blocks, r, nullptr));
    EXPECT_LT(std::hypot(r[0], r[1]), 1e-9);
    // One pixel off in u at inv_sigma 0.5 gives r = (0.5, 0).
    cost.reset(ObjectReprojectionError::Create(kitti(), uv + Eigen::Vector2d(1.0, 0.0), 0.5));
    ASSERT_TRUE(cost->Evaluate(blocks, r, nullptr));
    EXPECT_NEAR(r[0], 0.5, 1e-9);
    EXPECT_NEAR(r[1], 0.0, 1e-9);
  }
}

TEST(ObjectReprojectionError, FailsBehindCamera) {
  const std::vector<double> x = se3_params(SE3()), y = se3_params(SE3());
  const Eigen::Vector3d p_o(0.0, 0.0, -1.0);
  const double* blocks[3] = {x.data(), y.data(), p_o.data()};
  double r[2];
  std::unique_ptr<ceres::CostFunction> cost(ObjectReprojectionError::Create(kitti(), {0, 0}));
  EXPECT_FALSE(cost->Evaluate(blocks, r, nullptr));
}

TEST(ObjectReprojectionError, JacobiansMatchNumeric) {
  const double w = std::sqrt(octave_inv_sigma2(1));
  for (const Case& c : cases()) {
    const auto ref = [&](const std::vector<const double*>& b) -> Eigen::VectorXd {
      const SE3 T_cw = SE3Manifold::from_params(b[0]);
      const SE3 T_wo = SE3Manifold::from_params(b[1]);
      return w * (c.uv - kitti().project(T_cw * (T_wo * Eigen::Vector3d(b[2]))));
    };
    const std::vector<double> point(c.p_o.data(), c.p_o.data() + 3);
    for (auto* cost : {ObjectReprojectionError::Create(kitti(), c.uv, w),
                       ObjectReprojectionErrorAutoDiff::Create(kitti(), c.uv, w)}) {
      std::unique_ptr<ceres::CostFunction> owned(cost);
      const testing::CostCheck chk = check_cost_function(
          *cost, {se3_params(c.T_cw), se3_params(c.T_wo), point}, {true, true, false}, ref);
      ASSERT_TRUE(chk.evaluated);
      EXPECT_LT(chk.residual_error, 1e-9);
      EXPECT_LT(chk.ambient_error, 1e-6);
      EXPECT_LT(chk.tangent_error, 1e-6);
    }
  }
}

TEST(ObjectReprojectionError, AnalyticEqualsAutoDiff) {
  double worst = 0.0;
  for (const Case& c : cases()) {
    std::unique_ptr<ceres::CostFunction> a(ObjectReprojectionError::Create(kitti(), c.uv));
    std::unique_ptr<ceres::CostFunction> b(ObjectReprojectionErrorAutoDiff::Create(kitti(), c.uv));
    const std::vector<double> x = se3_params(c.T_cw), y = se3_params(c.T_wo);
    const double* blocks[3] = {x.data(), y.data(), c.p_o.data()};
    double ra[2], rb[2], Ja[3][14], Jb[3][14];
    double* pa[3] = {Ja[0], Ja[1], Ja[2]};
    double* pb[3] = {Jb[0], Jb[1], Jb[2]};
    ASSERT_TRUE(a->Evaluate(blocks, ra, pa));
    ASSERT_TRUE(b->Evaluate(blocks, rb, pb));
    for (int blk = 0; blk < 3; ++blk) {
      for (int k = 0; k < (blk < 2 ? 14 : 6); ++k) {
        worst = std::max(worst, std::abs(Ja[blk][k] - Jb[blk][k]));
      }
    }
    EXPECT_LT(std::abs(ra[0] - rb[0]) + std::abs(ra[1] - rb[1]), 1e-12);
  }
  EXPECT_LT(worst, 1e-8);
}

// Ceres may ask for some Jacobians only; the others stay untouched.
TEST(ObjectReprojectionError, PartialJacobians) {
  const Case c = cases()[1];
  std::unique_ptr<ceres::CostFunction> a(ObjectReprojectionError::Create(kitti(), c.uv));
  const std::vector<double> x = se3_params(c.T_cw), y = se3_params(c.T_wo);
  const double* blocks[3] = {x.data(), y.data(), c.p_o.data()};
  double r[2], J_full[3][14], J1[14];
  double* full[3] = {J_full[0], J_full[1], J_full[2]};
  double* part[3] = {nullptr, J1, nullptr};
  ASSERT_TRUE(a->Evaluate(blocks, r, full));
  ASSERT_TRUE(a->Evaluate(blocks, r, part));
  for (int k = 0; k < 14; ++k) EXPECT_EQ(J1[k], J_full[1][k]);
}

}  // namespace
}  // namespace motslam
