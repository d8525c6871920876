// Triangulation of one point and ORB-SLAM's new-point checks, against known geometry.

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "motslam/geometry/triangulation.h"
#include "test_two_view_scene.h"

namespace motslam {
namespace {

PinholeCamera camera() { return PinholeCamera(700.0, 700.0, 600.0, 180.0, 1226, 370); }

// Two keyframes: world = first camera; the second 1 m to the right and 0.5 m forward, turned
// by a few degrees.
SE3 T_c1w() { return SE3(SO3::exp(Eigen::Vector3d(0.01, 0.02, 0.0)), Eigen::Vector3d(0.1, 0, 0)); }
SE3 T_c2w() {
  return SE3(SO3::exp(Eigen::Vector3d(-0.01, -0.03, 0.01)), Eigen::Vector3d(-1.0, 0.05, -0.5));
}

Eigen::Vector2d xn(const SE3& T_cw, const Eigen::Vector3d& p) {
  return (T_cw * p).hnormalized();
}

TEST(Triangulation, DltIsExactWithoutNoise) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector3d p(4 * u(rng), 2 * u(rng), 12 + 8 * u(rng));
    const auto est = triangulate_dlt(T_c1w(), T_c2w(), xn(T_c1w(), p), xn(T_c2w(), p));
    ASSERT_TRUE(est.has_value());
    EXPECT_LT((*est - p).norm(), 1e-9 * p.norm());
  }
}

TEST(Triangulation, DltErrorWithPixelNoiseFollowsDepthSquared) {
  // One pixel of noise at f = 700 and a 1.1 m baseline: depth error about z^2 / (f b).
  std::mt19937 rng(6);
  std::normal_distribution<double> noise(0.0, 1.0 / 700.0);
  const Eigen::Vector3d p(1.0, 0.5, 15.0);
  double sum_sq = 0.0;
  const int n = 400;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d a = xn(T_c1w(), p) + Eigen::Vector2d(noise(rng), noise(rng));
    const Eigen::Vector2d b = xn(T_c2w(), p) + Eigen::Vector2d(noise(rng), noise(rng));
    const auto est = triangulate_dlt(T_c1w(), T_c2w(), a, b);
    ASSERT_TRUE(est.has_value());
    sum_sq += (*est - p).squaredNorm();
  }
  const double rms = std::sqrt(sum_sq / n);
  const double predicted = 15.0 * 15.0 / (700.0 * 1.1);  // about 0.29 m, one image's noise
  EXPECT_GT(rms, 0.5 * predicted);
  EXPECT_LT(rms, 3.0 * predicted);
}

TEST(Triangulation, PointAtInfinityIsNotTriangulable) {
  // Parallel rays (the same world direction) from two distinct centres meet at infinity.
  const SE3 A = T_c1w(), B = T_c2w();
  const Eigen::Vector3d dir_w(0.2, -0.1, 1.0);
  const Eigen::Vector2d a = (A.rotation() * dir_w).hnormalized();
  const Eigen::Vector2d b = (B.rotation() * dir_w).hnormalized();
  EXPECT_FALSE(triangulate_dlt(A, B, a, b).has_value());
  EXPECT_NEAR(ray_parallax_cosine(A, B, a, b), 1.0, 1e-12);
}

TEST(Triangulation, ParallaxCosines) {
  const Eigen::Vector3d p(0.0, 0.0, 10.0);
  const SE3 left(SO3(), Eigen::Vector3d(0.5, 0, 0));    // centre at x = -0.5
  const SE3 right(SO3(), Eigen::Vector3d(-0.5, 0, 0));  // centre at x = +0.5
  const double expected = std::cos(2.0 * std::atan2(0.5, 10.0));
  EXPECT_NEAR(ray_parallax_cosine(left, right, xn(left, p), xn(right, p)), expected, 1e-12);
  EXPECT_NEAR(point_parallax_cosine(p, {-0.5, 0, 0}, {0.5, 0, 0}), expected, 1e-12);
  EXPECT_NEAR(stereo_parallax_cosine(1.0, 10.0), expected, 1e-12);
  EXPECT_DOUBLE_EQ(point_parallax_cosine(p, p, {0, 0, 0}), 1.0);
  // 0.9998 is about 1.146 degrees.
  EXPECT_TRUE(parallax_ok(std::cos(1.2 * testing::kPi / 180.0)));
  EXPECT_FALSE(parallax_ok(std::cos(1.1 * testing::kPi / 180.0)));
  EXPECT_FALSE(parallax_ok(-0.1));
  EXPECT_TRUE(parallax_ok_with_depth(0.99, 0.995));
  EXPECT_FALSE(parallax_ok_with_depth(0.999, 0.995));
}

TEST(Triangulation, ReprojectionChi2) {
  const PinholeCamera cam = camera();
  const Eigen::Vector3d p(1.0, -0.5, 8.0);
  const Eigen::Vector2d uv = cam.project(T_c1w() * p);
  EXPECT_NEAR(reprojection_chi2(cam, T_c1w(), p, uv, 1.0), 0.0, 1e-18);
  const Eigen::Vector2d off = uv + Eigen::Vector2d(2.0, 1.0);  // 5 px^2
  EXPECT_NEAR(reprojection_chi2(cam, T_c1w(), p, off, 1.0), 5.0, 1e-9);
  EXPECT_NEAR(reprojection_chi2(cam, T_c1w(), p, off, 1.44), 5.0 / 1.44, 1e-9);
  EXPECT_TRUE(reprojection_ok(cam, T_c1w(), p, off, 1.0));
  EXPECT_FALSE(reprojection_ok(cam, T_c1w(), p, uv + Eigen::Vector2d(2.0, 1.5), 1.0));
  EXPECT_TRUE(std::isinf(reprojection_chi2(cam, T_c1w(), Eigen::Vector3d(0, 0, -5), uv, 1.0)));
  EXPECT_TRUE(in_front(T_c1w(), p));
  EXPECT_FALSE(in_front(T_c1w(), Eigen::Vector3d(0, 0, -1)));
}

TEST(Triangulation, ScaleConsistency) {
  // Same distance, same octave: fine. Twice as far in view 2 with the same octave: the ratio 2
  // exceeds 1.8.
  EXPECT_TRUE(scale_consistent(10.0, 10.0, 1.0, 1.0, 1.8));
  EXPECT_TRUE(scale_consistent(10.0, 17.0, 1.0, 1.0, 1.8));
  EXPECT_FALSE(scale_consistent(10.0, 20.0, 1.0, 1.0, 1.8));
  EXPECT_FALSE(scale_consistent(20.0, 10.0, 1.0, 1.0, 1.8));
  // Twice as far in view 1, where it was seen at a coarser octave (1.2^4 = 2.07): consistent.
  // Twice as far from view 1 looks half as big there: found at a finer octave in view 1 than in
  // view 2 (1.2^4 = 2.07 apart), consistent; the other way round, not.
  EXPECT_TRUE(scale_consistent(20.0, 10.0, 1.0, std::pow(1.2, 4), 1.8));
  EXPECT_FALSE(scale_consistent(20.0, 10.0, std::pow(1.2, 4), 1.0, 1.8));
  EXPECT_FALSE(scale_consistent(0.0, 10.0, 1.0, 1.0, 1.8));
}

TEST(Triangulation, CheckNewPointReasons) {
  const PinholeCamera cam = camera();
  const Eigen::Vector3d p(1.0, 0.5, 12.0);
  TriangulationView v1{T_c1w(), cam.project(T_c1w() * p), 1.0, 1.0};
  TriangulationView v2{T_c2w(), cam.project(T_c2w() * p), 1.0, 1.0};
  Eigen::Vector3d out = Eigen::Vector3d::Zero();
  ASSERT_EQ(check_new_point(cam, v1, v2, TriangulationParams(), &out), PointCheck::kOk);
  EXPECT_LT((out - p).norm(), 1e-6);

  // Reprojection: push one observation by 7 px (the triangulation shares it between the views).
  TriangulationView bad = v2;
  bad.uv += Eigen::Vector2d(0.0, 7.0);
  EXPECT_EQ(check_new_point(cam, v1, bad), PointCheck::kReprojection);
  // ... which passes with the variance of a coarse octave (1.2^8 = 4.3 px^2) in both views.
  TriangulationView coarse1 = v1;
  coarse1.sigma2 = bad.sigma2 = std::pow(1.2, 8);
  EXPECT_EQ(check_new_point(cam, coarse1, bad), PointCheck::kOk);

  // Scale: the same point claimed at octave 5 in view 2 (scale 2.49) is inconsistent.
  TriangulationView coarse2 = v2;
  coarse2.scale = std::pow(1.2, 5);
  EXPECT_EQ(check_new_point(cam, v1, coarse2), PointCheck::kScaleInconsistent);

  // Parallax: a far point (300 m) has rays within 0.2 degrees.
  const Eigen::Vector3d far(5.0, 1.0, 300.0);
  const TriangulationView f1{T_c1w(), cam.project(T_c1w() * far), 1.0, 1.0};
  const TriangulationView f2{T_c2w(), cam.project(T_c2w() * far), 1.0, 1.0};
  EXPECT_EQ(check_new_point(cam, f1, f2), PointCheck::kLowParallax);

  // With depth: a stereo parallax better than the rays' turns down the triangulation; a worse
  // one lets it through.
  TriangulationView d1 = v1;
  d1.cos_stereo = stereo_parallax_cosine(5.0, 12.0);
  EXPECT_EQ(check_new_point(cam, d1, v2), PointCheck::kLowParallax);
  d1.cos_stereo = stereo_parallax_cosine(0.1, 12.0);
  EXPECT_EQ(check_new_point(cam, d1, v2), PointCheck::kOk);

  // Behind: a pinhole images a point behind the camera where it images its mirror, so the
  // pixels of a point behind both cameras give rays whose lines meet behind them.
  const Eigen::Vector3d behind(1.0, 0.5, -12.0);
  const TriangulationView c1{T_c1w(), cam.project(T_c1w() * behind), 1.0, 1.0};
  const TriangulationView c2{T_c2w(), cam.project(T_c2w() * behind), 1.0, 1.0};
  EXPECT_EQ(check_new_point(cam, c1, c2), PointCheck::kBehindCamera);
  EXPECT_STREQ(to_string(PointCheck::kBehindCamera), "behind camera");
}

}  // namespace
}  // namespace motslam
