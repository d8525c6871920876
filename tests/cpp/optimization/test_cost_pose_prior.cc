// SE3 pose prior and constant-velocity prior: zero where they should be, the SE3 right-Jacobian
// inverse, Jacobians against numeric differentiation, and small solves with known answers.

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>
#include <vector>

#include "cost_function_check.h"
#include "motslam/optimization/pose_prior.h"
#include "numeric_diff.h"

namespace motslam {
namespace {

using testing::check_cost_function;
using testing::se3_params;

std::vector<SE3> random_poses(int n, unsigned seed, double angle_scale) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n01;
  std::vector<SE3> out;
  for (int i = 0; i < n; ++i) {
    SE3::Tangent xi;
    for (int k = 0; k < 6; ++k) xi(k) = 2.0 * n01(rng);
    xi.tail<3>() = xi.tail<3>().normalized() * angle_scale * (0.2 + i % 5);
    out.push_back(SE3::exp(xi));
  }
  return out;
}

Matrix6d random_sqrt_information(unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  Matrix6d S = pose_sqrt_information(0.5, 0.05);
  for (int r = 0; r < 6; ++r) {
    for (int c = r + 1; c < 6; ++c) S(r, c) = u(rng);  // upper triangular, full rank
  }
  return S;
}

TEST(SE3RightJacobianInverse, MatchesNumeric) {
  std::mt19937 rng(2);
  std::normal_distribution<double> n01;
  for (double angle : {0.0, 1e-7, 1e-3, 0.05, 0.0999, 0.1001, 0.7, 2.0, 3.0}) {
    SE3::Tangent xi;
    for (int k = 0; k < 6; ++k) xi(k) = n01(rng);
    xi.tail<3>() = xi.tail<3>().normalized() * angle;
    const SE3 E = SE3::exp(xi);
    const auto f = [&](const SE3::Tangent& d) -> SE3::Tangent { return (E * SE3::exp(d)).log(); };
    const Matrix6d J_num = testing::numeric_jacobian<6, 6>(f, SE3::Tangent::Zero().eval());
    EXPECT_LT((se3_right_jacobian_inverse(xi) - J_num).cwiseAbs().maxCoeff(), 1e-8)
        << "angle " << angle;
  }
  EXPECT_TRUE(se3_right_jacobian_inverse(SE3::Tangent::Zero()).isIdentity(0.0));
}

TEST(SE3PriorError, ZeroAtMeasurementAndWeighted) {
  const SE3 T_meas = random_poses(1, 3, 0.3)[0];
  const Matrix6d S = random_sqrt_information(4);
  std::unique_ptr<ceres::CostFunction> cost(SE3PriorError::Create(T_meas, S));
  std::vector<double> x = se3_params(T_meas);
  const double* blocks[1] = {x.data()};
  SE3::Tangent r;
  ASSERT_TRUE(cost->Evaluate(blocks, r.data(), nullptr));
  EXPECT_LT(r.cwiseAbs().maxCoeff(), 1e-12);
  // T = T_meas exp(d): r = S d.
  SE3::Tangent d;
  d << 0.1, -0.2, 0.05, 0.01, 0.02, -0.03;
  x = se3_params(T_meas * SE3::exp(d));
  blocks[0] = x.data();
  ASSERT_TRUE(cost->Evaluate(blocks, r.data(), nullptr));
  EXPECT_LT((r - S * d).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_THROW(pose_sqrt_information(0.0, 1.0), std::invalid_argument);
}

TEST(SE3PriorError, JacobiansMatchNumeric) {
  const std::vector<SE3> meas = random_poses(6, 7, 0.4);
  const std::vector<SE3> est = random_poses(6, 8, 0.3);
  const Matrix6d S = random_sqrt_information(9);
  for (size_t i = 0; i < meas.size(); ++i) {
    // Far from the measurement and near it.
    for (const SE3& T : {est[i], meas[i] * SE3::exp(1e-3 * SE3::Tangent::Ones())}) {
      const auto ref = [&](const std::vector<const double*>& b) -> Eigen::VectorXd {
        return S * (meas[i].inverse() * SE3Manifold::from_params(b[0])).log();
      };
      std::unique_ptr<ceres::CostFunction> cost(SE3PriorError::Create(meas[i], S));
      const testing::CostCheck chk = check_cost_function(*cost, {se3_params(T)}, {true}, ref);
      ASSERT_TRUE(chk.evaluated);
      EXPECT_LT(chk.residual_error, 1e-12);
      EXPECT_LT(chk.ambient_error, 1e-7);
      EXPECT_LT(chk.tangent_error, 1e-7);
    }
  }
}

TEST(ConstantVelocityError, ZeroForConstantMotion) {
  const std::vector<SE3> p = random_poses(2, 10, 0.3);
  const SE3 A = p[0], M = p[1];  // start pose and the motion per step
  const std::vector<double> a = se3_params(A), b = se3_params(A * M), c = se3_params(A * M * M);
  const double* blocks[3] = {a.data(), b.data(), c.data()};
  std::unique_ptr<ceres::CostFunction> cost(ConstantVelocityError::Create(Matrix6d::Identity()));
  SE3::Tangent r;
  ASSERT_TRUE(cost->Evaluate(blocks, r.data(), nullptr));
  EXPECT_LT(r.cwiseAbs().maxCoeff(), 1e-12);
  // A changed motion in the second step: r = log(M^-1 M2).
  const SE3 M2 = M * SE3::exp((SE3::Tangent() << 0.2, 0, 0, 0, 0.05, 0).finished());
  const std::vector<double> c2 = se3_params(A * M * M2);
  blocks[2] = c2.data();
  ASSERT_TRUE(cost->Evaluate(blocks, r.data(), nullptr));
  EXPECT_LT((r - (M.inverse() * M2).log()).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(ConstantVelocityError, JacobiansMatchNumeric) {
  const std::vector<SE3> p = random_poses(9, 12, 0.25);
  const Matrix6d S = random_sqrt_information(13);
  for (int i = 0; i + 2 < 9; i += 3) {
    const auto ref = [&](const std::vector<const double*>& b) -> Eigen::VectorXd {
      const SE3 A = SE3Manifold::from_params(b[0]);
      const SE3 B = SE3Manifold::from_params(b[1]);
      const SE3 C = SE3Manifold::from_params(b[2]);
      return S * ((A.inverse() * B).inverse() * (B.inverse() * C)).log();
    };
    // Poses a car might take: near a constant motion, and arbitrary ones.
    const SE3 M = SE3::exp((SE3::Tangent() << 1.0, 0.0, 0.1, 0.0, 0.05, 0.0).finished());
    const std::vector<std::vector<SE3>> triples = {
        {p[i], p[i] * M, p[i] * M * M * SE3::exp(0.01 * SE3::Tangent::Ones())},
        {p[i], p[i + 1], p[i + 2]}};
    for (const auto& t : triples) {
      std::unique_ptr<ceres::CostFunction> cost(ConstantVelocityError::Create(S));
      const testing::CostCheck chk = check_cost_function(
          *cost, {se3_params(t[0]), se3_params(t[1]), se3_params(t[2])}, {true, true, true}, ref);
      ASSERT_TRUE(chk.evaluated);
      EXPECT_LT(chk.residual_error, 1e-12);
      EXPECT_LT(chk.ambient_error, 1e-7);
      EXPECT_LT(chk.tangent_error, 1e-7);
    }
  }
}

// With the end poses fixed, the velocity prior alone puts the middle pose at the geodesic
// midpoint, A exp(log(A^-1 C) / 2); a prior on the middle pose pulls it to its measurement.
TEST(ConstantVelocityError, SolvesMidpoint) {
  const SE3 A = random_poses(1, 20, 0.2)[0];
  const SE3 C = A * SE3::exp((SE3::Tangent() << 2.0, 0.1, 0.4, 0.02, 0.3, -0.05).finished());
  const SE3 mid = SE3::interpolate(A, C, 0.5);
  std::vector<double> a = se3_params(A), c = se3_params(C);
  std::vector<double> b = se3_params(
      mid * SE3::exp((SE3::Tangent() << 0.3, -0.2, 0.1, 0.05, -0.04, 0.03).finished()));
  ceres::Problem problem;
  for (double* x : {a.data(), b.data(), c.data()}) problem.AddParameterBlock(x, 7, new SE3Manifold);
  problem.SetParameterBlockConstant(a.data());
  problem.SetParameterBlockConstant(c.data());
  problem.AddResidualBlock(ConstantVelocityError::Create(pose_sqrt_information(0.1, 0.01)),
                           nullptr, a.data(), b.data(), c.data());
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  options.function_tolerance = 1e-14;
  options.gradient_tolerance = 1e-14;
  options.parameter_tolerance = 1e-14;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  const SE3 B = SE3Manifold::from_params(b.data());
  EXPECT_LT((mid.inverse() * B).log().cwiseAbs().maxCoeff(), 1e-8) << summary.BriefReport();
  EXPECT_LE(summary.iterations.size(), 10u);  // Gauss-Newton with exact Jacobians: a few steps

  // Add a strong prior at a measured middle pose: B follows the measurement.
  const SE3 meas = mid * SE3::exp((SE3::Tangent() << 0.2, 0, 0, 0, 0, 0.02).finished());
  problem.AddResidualBlock(SE3PriorError::Create(meas, 1e3 * pose_sqrt_information(0.1, 0.01)),
                           nullptr, b.data());
  ceres::Solve(options, &problem, &summary);
  const SE3 B2 = SE3Manifold::from_params(b.data());
  EXPECT_LT((meas.inverse() * B2).log().norm(), 1e-5);
}

}  // namespace
}  // namespace motslam
