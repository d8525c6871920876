// One property harness run over every Lie group (Sophus style): exp against the matrix
// exponential, exp/log round trips near 0 and near pi, group axioms, action, adjoint,
// interpolation and the action Jacobians against numeric differentiation.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include <unsupported/Eigen/MatrixFunctions>

#include "motslam/geometry/se3.h"
#include "motslam/geometry/sim3.h"
#include "motslam/geometry/so3.h"
#include "numeric_diff.h"

namespace motslam {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Per-group test knowledge: the Lie algebra matrix of a tangent, how to apply the matrix to a
// point, and how to build a tangent from a rotation vector plus the other parts.
template <class G>
struct Traits;

template <>
struct Traits<SO3> {
  static Eigen::Matrix3d hat(const SO3::Tangent& x) { return SO3::hat(x); }
  static Eigen::Vector3d apply(const Eigen::Matrix3d& M, const Eigen::Vector3d& p) {
    return M * p;
  }
  static SO3::Tangent tangent(const Eigen::Vector3d& omega, const Eigen::Vector3d& /*v*/,
                              double /*sigma*/) {
    return omega;
  }
  static double angle(const SO3& g) { return g.log().norm(); }
};

template <>
struct Traits<SE3> {
  static Eigen::Matrix4d hat(const SE3::Tangent& x) {
    Eigen::Matrix4d A = Eigen::Matrix4d::Zero();
    A.topLeftCorner<3, 3>() = SO3::hat(x.tail<3>());
    A.topRightCorner<3, 1>() = x.head<3>();
    return A;
  }
  static Eigen::Vector3d apply(const Eigen::Matrix4d& M, const Eigen::Vector3d& p) {
    return (M * p.homogeneous()).head<3>();
  }
  static SE3::Tangent tangent(const Eigen::Vector3d& omega, const Eigen::Vector3d& v,
                              double /*sigma*/) {
    SE3::Tangent x;
    x << v, omega;
    return x;
  }
  static double angle(const SE3& g) { return g.so3().log().norm(); }
};

template <>
struct Traits<Sim3> {
  static Eigen::Matrix4d hat(const Sim3::Tangent& x) {
    Eigen::Matrix4d A = Eigen::Matrix4d::Zero();
    A.topLeftCorner<3, 3>() =
        SO3::hat(x.segment<3>(3)) + x(6) * Eigen::Matrix3d::Identity();
    A.topRightCorner<3, 1>() = x.head<3>();
    return A;
  }
  static Eigen::Vector3d apply(const Eigen::Matrix4d& M, const Eigen::Vector3d& p) {
    return (M * p.homogeneous()).head<3>();
  }
  static Sim3::Tangent tangent(const Eigen::Vector3d& omega, const Eigen::Vector3d& v,
                               double sigma) {
    Sim3::Tangent x;
    x << v, omega, sigma;
    return x;
  }
  static double angle(const Sim3& g) { return g.so3().log().norm(); }
};

// Tangents that exercise every branch: zero, tiny angles on both sides of the Taylor
// thresholds, generic angles, angles just below pi; for Sim3 also scales around the series /
// closed-form boundary (sigma^2 + theta^2 = 1) and a large scale with no rotation.
template <class G>
std::vector<typename G::Tangent> sample_tangents() {
  std::mt19937 rng(7);
  std::normal_distribution<double> n01;
  auto random_unit = [&] {
    return Eigen::Vector3d(n01(rng), n01(rng), n01(rng)).normalized();
  };
  const std::vector<double> angles = {0.0,  1e-12, 1e-9, 1e-6,        9.9e-5,       1.01e-4,
                                      1e-3, 0.3,   1.0,  0.999999,    2.5,          kPi - 1e-3,
                                      kPi - 1e-6,  kPi - 1e-9};
  const std::vector<double> sigmas = {0.0, 1e-10, -1e-5, 0.3, -0.7, 0.9999, 1.0001, -1.5, 2.0};
  std::vector<typename G::Tangent> out;
  int k = 0;
  for (double a : angles) {
    for (int rep = 0; rep < 2; ++rep, ++k) {
      const Eigen::Vector3d v(n01(rng), n01(rng), n01(rng));
      out.push_back(Traits<G>::tangent(a * random_unit(), v, sigmas[k % sigmas.size()]));
    }
  }
  for (double s : sigmas) out.push_back(Traits<G>::tangent(Eigen::Vector3d::Zero(),
                                                           Eigen::Vector3d(1, -2, 3), s));
  return out;
}

template <class G>
std::vector<G> sample_elements() {
  std::vector<G> out;
  for (const auto& x : sample_tangents<G>()) out.push_back(G::exp(x));
  return out;
}

template <class M>
double max_abs_diff(const M& a, const M& b) {
  return (a - b).cwiseAbs().maxCoeff();
}

template <class G>
class LieGroupTest : public ::testing::Test {};

using Groups = ::testing::Types<SO3, SE3, Sim3>;
TYPED_TEST_SUITE(LieGroupTest, Groups);

TYPED_TEST(LieGroupTest, ExpMatchesMatrixExponential) {
  using G = TypeParam;
  for (const auto& x : sample_tangents<G>()) {
    const typename G::MatrixType ref = Traits<G>::hat(x).exp();
    EXPECT_LT(max_abs_diff(G::exp(x).matrix(), ref), 1e-12 * (1.0 + ref.norm()))
        << "x = " << x.transpose();
  }
}

TYPED_TEST(LieGroupTest, LogInvertsExp) {
  using G = TypeParam;
  for (const auto& x : sample_tangents<G>()) {
    const typename G::Tangent y = G::exp(x).log();
    EXPECT_LT(max_abs_diff(y, x), 1e-9 * (1.0 + x.norm())) << "x = " << x.transpose();
  }
}

TYPED_TEST(LieGroupTest, ExpInvertsLogIncludingAngleOfPi) {
  using G = TypeParam;
  std::vector<G> elements = sample_elements<G>();
  // A rotation of exactly pi: log may pick either of +-omega, exp(log) must still be identity.
  elements.push_back(G::exp(Traits<G>::tangent(Eigen::Vector3d(0, kPi, 0),
                                               Eigen::Vector3d(0.5, 1, 2), 0.2)));
  for (const G& g : elements) {
    EXPECT_LT(max_abs_diff(G::exp(g.log()).matrix(), g.matrix()), 1e-10);
  }
}

TYPED_TEST(LieGroupTest, FromMatrixRoundTripAndRejection) {
  using G = TypeParam;
  for (const G& g : sample_elements<G>()) {
    EXPECT_LT(max_abs_diff(G::from_matrix(g.matrix()).matrix(), g.matrix()), 1e-12);
  }
  typename G::MatrixType bad = G::exp(sample_tangents<G>()[12]).matrix();
  bad(0, 1) += 0.01;  // shear: no longer a rotation (times a scale)
  EXPECT_THROW(G::from_matrix(bad), std::invalid_argument);
  typename G::MatrixType reflect = G::Identity().matrix();
  reflect(2, 2) = -1.0;
  EXPECT_THROW(G::from_matrix(reflect), std::invalid_argument);
}

TYPED_TEST(LieGroupTest, GroupAxioms) {
  using G = TypeParam;
  const std::vector<G> e = sample_elements<G>();
  const auto I = G::Identity().matrix();
  for (size_t i = 0; i + 2 < e.size(); ++i) {
    const G &a = e[i], &b = e[i + 1], &c = e[i + 2];
    EXPECT_LT(max_abs_diff((a * G::Identity()).matrix(), a.matrix()), 1e-14);
    EXPECT_LT(max_abs_diff((G::Identity() * a).matrix(), a.matrix()), 1e-14);
    EXPECT_LT(max_abs_diff((a * a.inverse()).matrix(), I), 1e-12);
    EXPECT_LT(max_abs_diff((a.inverse() * a).matrix(), I), 1e-12);
    EXPECT_LT(max_abs_diff(((a * b) * c).matrix(), (a * (b * c)).matrix()), 1e-11);
    EXPECT_LT(max_abs_diff((a * b).matrix(), (a.matrix() * b.matrix()).eval()), 1e-11);
  }
}

TYPED_TEST(LieGroupTest, ActEqualsMatrixTimesPoint) {
  using G = TypeParam;
  const Eigen::Vector3d p(0.3, -1.2, 4.0);
  for (const G& g : sample_elements<G>()) {
    EXPECT_LT(max_abs_diff(g * p, Traits<G>::apply(g.matrix(), p)), 1e-12);
    EXPECT_LT(max_abs_diff(g.inverse() * (g * p), p), 1e-11);
  }
}

TYPED_TEST(LieGroupTest, AdjointConjugatesExp) {
  using G = TypeParam;
  const auto xs = sample_tangents<G>();
  const auto gs = sample_elements<G>();
  for (size_t i = 0; i < gs.size(); ++i) {
    const typename G::Tangent x = 0.1 * xs[(i * 5 + 3) % xs.size()];
    const G lhs = gs[i] * G::exp(x) * gs[i].inverse();
    const G rhs = G::exp(gs[i].adjoint() * x);
    EXPECT_LT(max_abs_diff(lhs.matrix(), rhs.matrix()), 1e-10);
  }
}

TYPED_TEST(LieGroupTest, InterpolationEndpointsAndMidpoint) {
  using G = TypeParam;
  const auto gs = sample_elements<G>();
  for (size_t i = 0; i + 1 < gs.size(); ++i) {
    const G &a = gs[i], &b = gs[i + 1];
    // Skip pairs whose relative rotation is near pi, where the geodesic is not unique.
    if (Traits<G>::angle(a.inverse() * b) > kPi - 1e-3) continue;
    EXPECT_LT(max_abs_diff(G::interpolate(a, b, 0.0).matrix(), a.matrix()), 1e-12);
    EXPECT_LT(max_abs_diff(G::interpolate(a, b, 1.0).matrix(), b.matrix()), 1e-9);
    // The midpoint m splits the geodesic in two equal steps: (a^-1 m)^2 == a^-1 b.
    const G m = G::interpolate(a, b, 0.5);
    const G step = a.inverse() * m;
    EXPECT_LT(max_abs_diff((step * step).matrix(), (a.inverse() * b).matrix()), 1e-9);
    EXPECT_LT(max_abs_diff(step.log(), (m.inverse() * b).log()), 1e-9);
  }
}

TYPED_TEST(LieGroupTest, ActionJacobiansMatchNumeric) {
  using G = TypeParam;
  const Eigen::Vector3d p(0.7, -0.4, 2.5);
  for (const G& g : sample_elements<G>()) {
    const auto f_point = [&](const Eigen::Vector3d& q) -> Eigen::Vector3d { return g * q; };
    EXPECT_LT(max_abs_diff(g.act_jacobian_point(),
                           testing::numeric_jacobian<3, 3>(f_point, p)),
              1e-7);
    using Tangent = typename G::Tangent;
    const auto f_right = [&](const Tangent& d) -> Eigen::Vector3d { return g * G::exp(d) * p; };
    const Eigen::Matrix<double, 3, G::kDoF> num =
        testing::numeric_jacobian<3, G::kDoF>(f_right, Tangent::Zero().eval());
    EXPECT_LT(max_abs_diff(g.act_jacobian_right(p), num), 1e-6);
  }
}

// SO3-specific: rotations whose matrix is built independently.
TEST(SO3, ExpOfAxisAngleMatchesEigen) {
  const Eigen::Vector3d axis = Eigen::Vector3d(1, 2, -0.5).normalized();
  for (double a : {1e-7, 0.4, 3.0, kPi}) {
    const Eigen::Matrix3d ref = Eigen::AngleAxisd(a, axis).toRotationMatrix();
    EXPECT_LT(max_abs_diff(SO3::exp(a * axis).matrix(), ref), 1e-14);
  }
  // Angle exactly pi: log returns an angle of pi about +-axis.
  const Eigen::Vector3d w = SO3::exp(kPi * axis).log();
  EXPECT_NEAR(w.norm(), kPi, 1e-12);
  EXPECT_NEAR(std::abs(w.normalized().dot(axis)), 1.0, 1e-12);
}

TEST(Sim3, ScaleAndConstructorChecks) {
  const Sim3 g(SO3::exp(Eigen::Vector3d(0.1, 0.2, 0.3)), Eigen::Vector3d(1, 2, 3), 2.5);
  EXPECT_DOUBLE_EQ(g.scale(), 2.5);
  EXPECT_NEAR(Sim3::from_matrix(g.matrix()).scale(), 2.5, 1e-14);
  EXPECT_NEAR(g.inverse().scale(), 0.4, 1e-15);
  EXPECT_NEAR(g.log()(6), std::log(2.5), 1e-15);
  EXPECT_THROW(Sim3(SO3(), Eigen::Vector3d::Zero(), 0.0), std::invalid_argument);
  EXPECT_THROW(Sim3(SO3(), Eigen::Vector3d::Zero(), -1.0), std::invalid_argument);
}

// Every factory that takes outside data refuses non-finite input, naming the argument.
template <class F>
void expect_invalid(F&& make, const std::string& names) {
  try {
    make();
    ADD_FAILURE() << "accepted: expected std::invalid_argument naming " << names;
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(names), std::string::npos) << e.what();
  }
}

TEST(LieGroups, NonFiniteInputIsRefused) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  const Eigen::Vector3d t_inf(0, 0, inf);
  expect_invalid([&] { return SE3(I, t_inf); }, "SE3: t");
  expect_invalid([&] { return SE3(I, Eigen::Vector3d(nan, 0, 0)); }, "SE3: t");
  expect_invalid([&] { return Sim3(I, Eigen::Vector3d(nan, 0, 0), 1.0); }, "Sim3: t");
  expect_invalid([&] { return Sim3(SO3(), t_inf, 1.0); }, "Sim3: t");
  expect_invalid([&] { return Sim3(SO3(), Eigen::Vector3d::Zero(), nan); }, "Sim3: scale");
  expect_invalid([&] { return Sim3(SO3(), Eigen::Vector3d::Zero(), inf); }, "Sim3: scale");
  expect_invalid([&] { return SO3(Eigen::Quaterniond(nan, 0, 0, 1)); }, "SO3: q");
  expect_invalid([&] { return SO3(Eigen::Quaterniond(inf, 0, 0, 0)); }, "SO3: q");
  expect_invalid([&] { return SO3::exp(Eigen::Vector3d(0, nan, 0)); }, "SO3.exp: omega");
  expect_invalid([&] { return SO3::exp(Eigen::Vector3d(1e200, 0, 0)); }, "SO3.exp: omega");
  SE3::Tangent xi6 = SE3::Tangent::Zero();
  xi6(2) = inf;
  expect_invalid([&] { return SE3::exp(xi6); }, "SE3.exp: xi");
  xi6(2) = 0.0;
  xi6(4) = nan;
  expect_invalid([&] { return SE3::exp(xi6); }, "SE3.exp: xi");
  Sim3::Tangent xi7 = Sim3::Tangent::Zero();
  xi7(0) = nan;
  expect_invalid([&] { return Sim3::exp(xi7); }, "Sim3.exp: xi");
  xi7(0) = 0.0;
  xi7(6) = 1000.0;  // exp(1000) overflows
  expect_invalid([&] { return Sim3::exp(xi7); }, "Sim3.exp: xi[6]");
  xi7(6) = -1000.0;  // exp(-1000) is 0
  expect_invalid([&] { return Sim3::exp(xi7); }, "Sim3.exp: xi[6]");
  // A NaN tolerance would make every comparison false, i.e. accept anything.
  expect_invalid([&] { return SO3::from_matrix(2.0 * I, nan); }, "SO3.from_matrix: tol");
  expect_invalid([&] { return SE3::from_matrix(2.0 * Eigen::Matrix4d::Identity(), nan); },
                 "SE3.from_matrix: tol");
  expect_invalid([&] { return Sim3::from_matrix(Eigen::Matrix4d::Identity(), -1.0); },
                 "Sim3.from_matrix: tol");
  expect_invalid([&] { return SE3(2.0 * I, Eigen::Vector3d::Zero(), nan); }, "tol");
  expect_invalid([&] { return SO3::interpolate(SO3(), SO3(), nan); }, "SO3.interpolate: s");
  expect_invalid([&] { return SE3::interpolate(SE3(), SE3(), inf); }, "SE3.interpolate: s");
  expect_invalid([&] { return Sim3::interpolate(Sim3(), Sim3(), nan); }, "Sim3.interpolate: s");
}

TEST(LieGroups, CompositionOfValidElementsIsUnchecked) {
  // Products and inverses of valid elements stay valid and do not throw; a large but finite
  // input is accepted.
  const Sim3 a(SO3::exp(Eigen::Vector3d(0.1, 0.2, 0.3)), Eigen::Vector3d(1e150, 0, 0), 1e-3);
  const Sim3 b = a * a.inverse();
  EXPECT_NEAR(b.scale(), 1.0, 1e-12);
  const SE3 c(SO3(), Eigen::Vector3d(1e300, 0, 0));
  EXPECT_TRUE((c * c.inverse()).matrix().allFinite());
}

}  // namespace
}  // namespace motslam
