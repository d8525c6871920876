// The Ceres SE3 manifold: the invariants Ceres' own manifold tests check, the Jacobians
// against numeric differentiation, and a small solve that uses it.

#include <gtest/gtest.h>

#include <random>
#include <vector>

#include <ceres/ceres.h>

#include "motslam/optimization/se3_manifold.h"
#include "numeric_diff.h"

namespace motslam {
namespace {

using Ambient = Eigen::Matrix<double, 7, 1>;
using Tangent = Eigen::Matrix<double, 6, 1>;

std::vector<Ambient> sample_points() {
  std::mt19937 rng(3);
  std::normal_distribution<double> n01;
  std::vector<Ambient> out;
  for (double angle : {0.0, 1e-8, 0.5, 2.0, 3.1}) {
    Tangent xi;
    xi << n01(rng), n01(rng), n01(rng), Eigen::Vector3d(n01(rng), n01(rng), n01(rng));
    xi.tail<3>() = angle * xi.tail<3>().normalized();
    Ambient x;
    SE3Manifold::to_params(SE3::exp(xi), x.data());
    out.push_back(x);
  }
  return out;
}

std::vector<Tangent> sample_deltas() {
  std::vector<Tangent> out;
  Tangent d;
  out.push_back(Tangent::Zero());
  d << 1e-9, 0, 0, 0, 0, 1e-9;
  out.push_back(d);
  d << 0.1, -0.2, 0.3, 0.05, -0.02, 0.04;
  out.push_back(d);
  d << 1.0, 2.0, -1.0, 0.8, 1.1, -0.4;
  out.push_back(d);
  return out;
}

Ambient plus(const SE3Manifold& m, const Ambient& x, const Tangent& d) {
  Ambient y;
  m.Plus(x.data(), d.data(), y.data());
  return y;
}

Tangent minus(const SE3Manifold& m, const Ambient& y, const Ambient& x) {
  Tangent d;
  m.Minus(y.data(), x.data(), d.data());
  return d;
}

// Compares ambient points as transforms: q and -q are the same rotation.
double se3_distance(const Ambient& a, const Ambient& b) {
  return (SE3Manifold::from_params(a.data()).matrix() -
          SE3Manifold::from_params(b.data()).matrix())
      .cwiseAbs()
      .maxCoeff();
}

TEST(SE3Manifold, Invariants) {
  const SE3Manifold m;
  EXPECT_EQ(m.AmbientSize(), 7);
  EXPECT_EQ(m.TangentSize(), 6);
  for (const Ambient& x : sample_points()) {
    EXPECT_LT(se3_distance(plus(m, x, Tangent::Zero()), x), 1e-15);  // Plus(x, 0) = x
    EXPECT_LT(minus(m, x, x).cwiseAbs().maxCoeff(), 1e-15);           // Minus(x, x) = 0
    for (const Tangent& d : sample_deltas()) {
      // Minus(Plus(x, d), x) = d and Plus(x, Minus(y, x)) = y.
      EXPECT_LT((minus(m, plus(m, x, d), x) - d).cwiseAbs().maxCoeff(), 1e-12);
      const Ambient y = plus(m, sample_points()[2], d);
      EXPECT_LT(se3_distance(plus(m, x, minus(m, y, x)), y), 1e-12);
      // Plus is right multiplication by exp(d).
      const SE3 ref = SE3Manifold::from_params(x.data()) * SE3::exp(d);
      EXPECT_LT((SE3Manifold::from_params(plus(m, x, d).data()).matrix() - ref.matrix())
                    .cwiseAbs()
                    .maxCoeff(),
                1e-14);
    }
  }
}

TEST(SE3Manifold, JacobiansMatchNumeric) {
  const SE3Manifold m;
  for (const Ambient& x : sample_points()) {
    Eigen::Matrix<double, 7, 6, Eigen::RowMajor> Jp;
    Eigen::Matrix<double, 6, 7, Eigen::RowMajor> Jm;
    ASSERT_TRUE(m.PlusJacobian(x.data(), Jp.data()));
    ASSERT_TRUE(m.MinusJacobian(x.data(), Jm.data()));
    // Plus keeps the sign of q near d = 0, so the ambient difference is smooth there.
    const auto f_plus = [&](const Tangent& d) -> Ambient { return plus(m, x, d); };
    EXPECT_LT((Jp - testing::numeric_jacobian<7, 6>(f_plus, Tangent::Zero().eval()))
                  .cwiseAbs()
                  .maxCoeff(),
              1e-8);
    const auto f_minus = [&](const Ambient& y) -> Tangent { return minus(m, y, x); };
    EXPECT_LT((Jm - testing::numeric_jacobian<6, 7>(f_minus, x)).cwiseAbs().maxCoeff(), 1e-7);
    // d Minus(Plus(x, d), x)/d d = I.
    EXPECT_LT(((Jm * Jp) - Eigen::Matrix<double, 6, 6>::Identity()).cwiseAbs().maxCoeff(),
              1e-14);
  }
}

// Residual T p - q over the 7 ambient parameters, differentiated numerically by Ceres.
struct PointAlignResidual {
  Eigen::Vector3d p, q;
  bool operator()(const double* x, double* r) const {
    Eigen::Map<Eigen::Vector3d> res(r);
    res = SE3Manifold::from_params(x) * p - q;
    return true;
  }
};

TEST(SE3Manifold, SolvesPointAlignment) {
  Tangent xi;
  xi << 0.5, -1.0, 2.0, 0.3, -0.6, 1.2;
  const SE3 truth = SE3::exp(xi);
  double x[7];
  SE3Manifold::to_params(SE3(), x);
  ceres::Problem problem;
  const std::vector<Eigen::Vector3d> pts = {
      {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 1}, {-2, 0.5, 3}};
  for (const auto& p : pts) {
    problem.AddResidualBlock(
        new ceres::NumericDiffCostFunction<PointAlignResidual, ceres::CENTRAL, 3, 7>(
            new PointAlignResidual{p, truth * p}),
        nullptr, x);
  }
  problem.SetManifold(x, new SE3Manifold);
  ceres::Solver::Options options;
  options.function_tolerance = 1e-14;
  options.parameter_tolerance = 1e-14;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  const SE3 est = SE3Manifold::from_params(x);
  EXPECT_LT((est.matrix() - truth.matrix()).cwiseAbs().maxCoeff(), 1e-7)
      << summary.BriefReport();
}

}  // namespace
}  // namespace motslam
