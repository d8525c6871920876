// The two-view kernels on exact and noisy synthetic correspondences with known motion: the
// DLT models, their scores, the decompositions, the triangulation check and the refinement.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>
#include <vector>

#include "motslam/geometry/so3.h"
#include "motslam/geometry/two_view_geometry.h"
#include "test_two_view_scene.h"

namespace motslam {
namespace {

using testing::direction_error_deg;
using testing::general_motion;
using testing::make_scene;
using testing::planar_motion;
using testing::random_box;
using testing::rotation_error_deg;
using testing::two_view_camera;
using testing::TwoViewScene;

TEST(TwoViewGeometry, HomographyDltIsExactOnNoiselessPoints) {
  Eigen::Matrix3d H;
  H << 1.1, 0.05, 3.0, -0.02, 0.95, -2.0, 1e-4, -2e-4, 1.0;
  std::vector<Eigen::Vector2d> x1, x2;
  for (int i = 0; i < 8; ++i) {
    x1.emplace_back(37.0 * i, 100.0 + 13.0 * (i * i % 7));
    x2.push_back((H * x1.back().homogeneous()).hnormalized());
  }
  std::vector<Eigen::Vector2d> n1, n2;
  const Eigen::Matrix3d T1 = two_view::hartley_normalisation(x1, &n1);
  const Eigen::Matrix3d T2 = two_view::hartley_normalisation(x2, &n2);
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  double dist = 0.0;
  for (const auto& p : n1) mean += p / 8.0;
  for (const auto& p : n1) dist += p.norm() / 8.0;
  EXPECT_LT(mean.norm(), 1e-12);
  EXPECT_NEAR(dist, std::sqrt(2.0), 1e-12);
  const std::optional<Eigen::Matrix3d> H_px = two_view::homography_from_normalised(n1, n2, T1, T2);
  ASSERT_TRUE(H_px);
  EXPECT_LT((*H_px / (*H_px)(2, 2) - H).norm(), 1e-8);
  const std::vector<double> inv_s2(8, 1.0);
  std::vector<std::uint8_t> in;
  EXPECT_NEAR(two_view::homography_score(H, x1, x2, inv_s2, &in), 8 * 2 * 5.991, 1e-6);
  EXPECT_EQ(std::count(in.begin(), in.end(), 1), 8);
}

TEST(TwoViewGeometry, FundamentalDltSatisfiesEpipolarConstraint) {
  const PinholeCamera cam = testing::two_view_camera();
  const auto pts = random_box(40, {-3, -2, 4}, {3, 2, 9}, 77);
  TwoViewScene s = make_scene(cam, general_motion(), pts, 0.0, 0.0, 1);
  ASSERT_GE(s.uv_ref.size(), 8u);
  s.uv_ref.resize(8);
  s.uv_cur.resize(8);
  std::vector<Eigen::Vector2d> n1, n2;
  const Eigen::Matrix3d T1 = two_view::hartley_normalisation(s.uv_ref, &n1);
  const Eigen::Matrix3d T2 = two_view::hartley_normalisation(s.uv_cur, &n2);
  const std::optional<Eigen::Matrix3d> F_px =
      two_view::fundamental_from_normalised(n1, n2, T1, T2);
  ASSERT_TRUE(F_px);
  const Eigen::Matrix3d F = *F_px;
  EXPECT_LT(std::abs(F.determinant()) / std::pow(F.norm(), 3), 1e-10);
  // Against the true F = K^-T [t]x R K^-1.
  const Eigen::Matrix3d K_inv = cam.K().inverse();
  const SE3 T = general_motion();
  Eigen::Matrix3d F_true = K_inv.transpose() * SO3::hat(T.translation()) * T.rotation() * K_inv;
  F_true /= F_true.norm();
  Eigen::Matrix3d F_n = F / F.norm();
  if (F_n.cwiseProduct(F_true).sum() < 0) F_n = -F_n;
  EXPECT_LT((F_n - F_true).norm(), 1e-6);
}

TEST(TwoViewGeometry, HomographyDecompositionContainsTrueMotion) {
  const SE3 T = planar_motion();
  const Eigen::Vector3d n(-0.4, 0.3, 1.0);  // plane n.p = d in the reference frame
  const double d = 6.0;
  const Eigen::Matrix3d A = 2.5 * (T.rotation() + T.translation() * n.transpose() / d);
  std::vector<two_view::MotionHypothesis> hyps;
  ASSERT_TRUE(two_view::decompose_homography(A, &hyps));
  ASSERT_EQ(hyps.size(), 8u);
  // Each rotation comes with both signs of t; exactly one hypothesis is the true motion.
  int found = 0;
  for (const auto& h : hyps) {
    EXPECT_NEAR(h.R.determinant(), 1.0, 1e-9);
    EXPECT_LT((h.R.transpose() * h.R - Eigen::Matrix3d::Identity()).norm(), 1e-9);
    EXPECT_NEAR(h.t.norm(), 1.0, 1e-9);
    EXPECT_GT(h.n.z(), 0.0);
    if (rotation_error_deg(h.R, T.rotation()) < 1e-4 &&
        direction_error_deg(h.t, T.translation()) < 1e-4) {
      ++found;
      EXPECT_LT(direction_error_deg(h.n, n), 1e-4);
    }
  }
  EXPECT_EQ(found, 1);
  // A pure rotation has three equal singular values.
  EXPECT_FALSE(two_view::decompose_homography(T.rotation(), &hyps));
  EXPECT_TRUE(hyps.empty());
}

TEST(TwoViewGeometry, EssentialDecompositionContainsTrueMotion) {
  const SE3 T = general_motion();
  const Eigen::Matrix3d E = -3.0 * SO3::hat(T.translation()) * T.rotation();
  const auto hyps = two_view::decompose_essential(E);
  int found = 0;
  for (const auto& h : hyps) {
    EXPECT_NEAR(h.R.determinant(), 1.0, 1e-9);
    if (rotation_error_deg(h.R, T.rotation()) < 1e-6 &&
        direction_error_deg(h.t, T.translation()) < 1e-6) {
      ++found;
    }
  }
  EXPECT_EQ(found, 1);
}

// Pixel noise per image (1 px on the difference of a match's two pixels).
constexpr double kNoisePx = 0.70710678118654752;

TEST(TwoViewGeometry, CheckMotionTriangulatesTheTrueMotionAndRejectsItsMirror) {
  const PinholeCamera cam = two_view_camera();
  const SE3 T = general_motion();
  const auto pts = random_box(300, {-4.0, -3.0, 4.0}, {4.0, 3.0, 10.0}, 5);
  const TwoViewScene s = make_scene(cam, T, pts, 0.0, 0.0, 6);
  const std::size_t n = s.points_w.size();
  ASSERT_GT(n, 100u);
  const std::vector<double> sigma2(n, 1.0);
  const std::vector<std::uint8_t> all(n, 1);
  const two_view::HypothesisCheck c =
      two_view::check_motion(cam, T.rotation(), T.translation(), s.uv_ref, s.uv_cur, sigma2, all);
  EXPECT_EQ(c.n_good, static_cast<int>(n));
  std::vector<double> parallax;
  for (std::size_t i = 0; i < n; ++i) {
    ASSERT_TRUE(c.triangulated[i]) << i;
    EXPECT_LT((c.points[i] - s.points_w[i]).norm(), 1e-6 * s.points_w[i].norm()) << i;
    const Eigen::Vector3d to_c2 = T.inverse().translation() - s.points_w[i];
    parallax.push_back(std::acos(s.points_w[i].normalized().dot(-to_c2.normalized())) * 180.0 /
                       testing::kPi);
  }
  // The robust parallax: the 51st largest.
  std::sort(parallax.rbegin(), parallax.rend());
  EXPECT_NEAR(c.parallax_deg, parallax[50], 1e-6);
  // Matches not flagged as inliers are left out.
  std::vector<std::uint8_t> half(n, 0);
  for (std::size_t i = 0; i < n; i += 2) half[i] = 1;
  EXPECT_EQ(two_view::check_motion(cam, T.rotation(), T.translation(), s.uv_ref, s.uv_cur, sigma2,
                                   half)
                .n_good,
            static_cast<int>((n + 1) / 2));
  // The mirrored translation puts the points behind the cameras.
  const two_view::HypothesisCheck mirrored = two_view::check_motion(
      cam, T.rotation(), -T.translation(), s.uv_ref, s.uv_cur, sigma2, all);
  EXPECT_LT(mirrored.n_good, static_cast<int>(n) / 10);
}

TEST(TwoViewGeometry, RefineMotionRecoversTheMotionFromAPerturbedStart) {
  const PinholeCamera cam = two_view_camera();
  const SE3 T = general_motion();
  const auto pts = random_box(300, {-4.0, -3.0, 4.0}, {4.0, 3.0, 10.0}, 7);
  const Eigen::Matrix3d R0 = T.rotation() * SO3::exp(Eigen::Vector3d(0.01, -0.01, 0.005)).matrix();
  const Eigen::Vector3d t0 = T.translation().normalized() + Eigen::Vector3d(0.05, 0.05, 0.0);
  const double rot0 = rotation_error_deg(R0, T.rotation());  // 0.86 deg
  const double dir0 = direction_error_deg(t0, T.translation());  // 3.4 deg
  for (const double noise : {0.0, kNoisePx}) {
    const TwoViewScene s = make_scene(cam, T, pts, noise, 0.0, 8);
    const std::vector<double> sigma2(s.uv_ref.size(), 1.0);
    const std::vector<std::uint8_t> all(s.uv_ref.size(), 1);
    Eigen::Matrix3d R = R0;
    Eigen::Vector3d t = t0;
    two_view::refine_motion(cam, s.uv_ref, s.uv_cur, sigma2, all, &R, &t);
    EXPECT_NEAR(t.norm(), 1.0, 1e-12);
    EXPECT_LT((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), 1e-12);
    const double rot = rotation_error_deg(R, T.rotation());
    const double dir = direction_error_deg(t, T.translation());
    if (noise == 0.0) {
      EXPECT_LT(rot, 1e-4);
      EXPECT_LT(dir, 1e-4);
    } else {
      // 0.7 px of noise on 300 matches: the estimate's own error, 0.03 and 0.38 deg.
      EXPECT_LT(rot, 0.1 * rot0);
      EXPECT_LT(dir, 0.2 * dir0);
    }
  }
  // Fewer than 8 matches: nothing to refine.
  const TwoViewScene s = make_scene(cam, T, pts, 0.0, 0.0, 8);
  std::vector<std::uint8_t> few(s.uv_ref.size(), 0);
  for (int i = 0; i < 7; ++i) few[i] = 1;
  Eigen::Matrix3d R = R0;
  Eigen::Vector3d t = t0;
  two_view::refine_motion(cam, s.uv_ref, s.uv_cur, std::vector<double>(s.uv_ref.size(), 1.0),
                          few, &R, &t);
  EXPECT_EQ(R, R0);
  EXPECT_EQ(t, t0);
}

}  // namespace
}  // namespace motslam
