// Background reprojection residuals: zero at the truth, weighting, failure behind the camera,
// and every Jacobian (ambient and through SE3Manifold) against numeric differentiation of an
// independent implementation; the automatic-differentiation twin agrees with the analytic one.

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <random>
#include <vector>

#include "cost_function_check.h"
#include "motslam/features/orb_extractor.h"
#include "motslam/optimization/reprojection_error.h"

namespace motslam {
namespace {

using testing::check_cost_function;
using testing::se3_params;

PinholeCamera kitti() { return PinholeCamera(721.5377, 721.5377, 609.5593, 172.854, 1242, 375); }

// Random camera poses T_cw and world points in front of them.
struct Case {
  SE3 T_cw;
  Eigen::Vector3d p_w;
  Eigen::Vector2d uv;
};

std::vector<Case> cases() {
  std::mt19937 rng(11);
  std::normal_distribution<double> n01;
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Case> out;
  for (int i = 0; i < 12; ++i) {
    SE3::Tangent xi;
    for (int k = 0; k < 6; ++k) xi(k) = n01(rng);
    xi.tail<3>() *= (i % 3 == 0) ? 1e-9 : 0.8;  // near-identity rotations too
    const SE3 T_cw = SE3::exp(xi);
    const Eigen::Vector3d p_c(8.0 * u(rng), 2.0 * u(rng), 6.0 + 20.0 * (u(rng) + 1.0));
    const Eigen::Vector2d noise(3.0 * u(rng), 3.0 * u(rng));
    out.push_back({T_cw, T_cw.inverse() * p_c, kitti().project(p_c) + noise});
  }
  return out;
}

Eigen::VectorXd reference(const Eigen::Vector2d& uv, double inv_sigma, const SE3& T_cw,
                          const Eigen::Vector3d& p_w) {
  return inv_sigma * (uv - kitti().project(T_cw * p_w));
}

TEST(ReprojectionError, ZeroAtTruthAndWeighted) {
  for (const Case& c : cases()) {
    const Eigen::Vector2d uv = kitti().project(c.T_cw * c.p_w);
    std::vector<double> x = se3_params(c.T_cw);
    const double* blocks[2] = {x.data(), c.p_w.data()};
    double r[2];
    std::unique_ptr<ceres::CostFunction> cost(ReprojectionError::Create(kitti(), uv));
    ASSERT_TRUE(cost->Evaluate(blocks, r, nullptr));
    EXPECT_LT(std::hypot(r[0], r[1]), 1e-9);
    // Off by (3, -4) px with inv_sigma 1/1.2^2 (octave 2): r = (3, -4) / 1.44.
    const double w = std::sqrt(octave_inv_sigma2(2));
    cost.reset(ReprojectionError::Create(kitti(), uv + Eigen::Vector2d(3.0, -4.0), w));
    ASSERT_TRUE(cost->Evaluate(blocks, r, nullptr));
    EXPECT_NEAR(r[0], 3.0 / 1.44, 1e-9);
    EXPECT_NEAR(r[1], -4.0 / 1.44, 1e-9);
  }
}

TEST(ReprojectionError, FailsBehindCamera) {
  const std::vector<double> x = se3_params(SE3());
  const Eigen::Vector3d p_w(1.0, 0.0, -2.0);
  const double* blocks[2] = {x.data(), p_w.data()};
  double r[2];
  std::unique_ptr<ceres::CostFunction> cost(ReprojectionError::Create(kitti(), {0, 0}));
  EXPECT_FALSE(cost->Evaluate(blocks, r, nullptr));
  cost.reset(PoseOnlyReprojectionError::Create(kitti(), {0, 0}, p_w));
  EXPECT_FALSE(cost->Evaluate(blocks, r, nullptr));
  cost.reset(ReprojectionErrorAutoDiff::Create(kitti(), {0, 0}));
  EXPECT_FALSE(cost->Evaluate(blocks, r, nullptr));
}

TEST(ReprojectionError, JacobiansMatchNumeric) {
  const double w = std::sqrt(octave_inv_sigma2(3));
  for (const Case& c : cases()) {
    const auto ref = [&](const std::vector<const double*>& b) {
      return reference(c.uv, w, SE3Manifold::from_params(b[0]), Eigen::Vector3d(b[1]));
    };
    const std::vector<double> pose = se3_params(c.T_cw);
    const std::vector<double> point(c.p_w.data(), c.p_w.data() + 3);
    for (auto* cost : {ReprojectionError::Create(kitti(), c.uv, w),
                       ReprojectionErrorAutoDiff::Create(kitti(), c.uv, w)}) {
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

TEST(PoseOnlyReprojectionError, JacobiansMatchNumeric) {
  for (const Case& c : cases()) {
    const auto ref = [&](const std::vector<const double*>& b) {
      return reference(c.uv, 0.5, SE3Manifold::from_params(b[0]), c.p_w);
    };
    for (auto* cost : {PoseOnlyReprojectionError::Create(kitti(), c.uv, c.p_w, 0.5),
                       PoseOnlyReprojectionErrorAutoDiff::Create(kitti(), c.uv, c.p_w, 0.5)}) {
      std::unique_ptr<ceres::CostFunction> owned(cost);
      const testing::CostCheck chk = check_cost_function(*cost, {se3_params(c.T_cw)}, {true}, ref);
      ASSERT_TRUE(chk.evaluated);
      EXPECT_LT(chk.residual_error, 1e-9);
      EXPECT_LT(chk.ambient_error, 1e-6);
      EXPECT_LT(chk.tangent_error, 1e-6);
    }
  }
}

// Analytic and automatic Jacobians agree to rounding; the analytic one is the faster.
TEST(ReprojectionError, AnalyticEqualsAutoDiff) {
  const std::vector<Case> cs = cases();
  double worst = 0.0;
  for (const Case& c : cs) {
    std::unique_ptr<ceres::CostFunction> a(ReprojectionError::Create(kitti(), c.uv, 0.7));
    std::unique_ptr<ceres::CostFunction> b(ReprojectionErrorAutoDiff::Create(kitti(), c.uv, 0.7));
    const std::vector<double> x = se3_params(c.T_cw);
    const double* blocks[2] = {x.data(), c.p_w.data()};
    double ra[2], rb[2], Ja0[14], Ja1[6], Jb0[14], Jb1[6];
    double* Ja[2] = {Ja0, Ja1};
    double* Jb[2] = {Jb0, Jb1};
    ASSERT_TRUE(a->Evaluate(blocks, ra, Ja));
    ASSERT_TRUE(b->Evaluate(blocks, rb, Jb));
    for (int k = 0; k < 14; ++k) worst = std::max(worst, std::abs(Ja0[k] - Jb0[k]));
    for (int k = 0; k < 6; ++k) worst = std::max(worst, std::abs(Ja1[k] - Jb1[k]));
    EXPECT_LT(std::abs(ra[0] - rb[0]) + std::abs(ra[1] - rb[1]), 1e-12);
  }
  EXPECT_LT(worst, 1e-8);

  // Timing (printed, not asserted): residual + both Jacobians, 200000 evaluations.
  const auto time = [&](bool analytic) {
    std::vector<std::unique_ptr<ceres::CostFunction>> costs;
    std::vector<std::vector<double>> xs;
    for (const Case& c : cs) {
      xs.push_back(se3_params(c.T_cw));
      costs.emplace_back(analytic ? ReprojectionError::Create(kitti(), c.uv)
                                  : ReprojectionErrorAutoDiff::Create(kitti(), c.uv));
    }
    double r[2], J0[14], J1[6], sink = 0.0;
    double* J[2] = {J0, J1};
    const auto t0 = std::chrono::steady_clock::now();
    const int reps = 200000;
    for (int i = 0; i < reps; ++i) {
      const size_t k = i % cs.size();
      const double* blocks[2] = {xs[k].data(), cs[k].p_w.data()};
      costs[k]->Evaluate(blocks, r, J);
      sink += J0[0];
    }
    const double ns =
        std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count() /
        reps;
    return sink != 0.0 ? ns : ns;
  };
  const double t_analytic = time(true), t_auto = time(false);
  std::printf("[timing] ReprojectionError Evaluate with Jacobians: analytic %.0f ns, autodiff %.0f ns\n",
              t_analytic, t_auto);
}

}  // namespace
}  // namespace motslam
