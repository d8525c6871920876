// Two-view initialisation on synthetic scenes with known motion: model selection, motion and
// structure accuracy, failure reasons and determinism (the kernels: test_two_view_geometry).

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <vector>

#include "motslam/slam/two_view_initializer.h"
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


// Pixel noise per image: 1 px on the difference of a match's two pixels, what ORB-SLAM's
// sigma = 1 models (its transfer and epipolar errors compare the two pixels of a match).
constexpr double kNoisePx = 0.70710678118654752;


TwoViewScene general_scene(double outliers, unsigned seed) {
  const auto pts = random_box(500, {-4.0, -3.0, 4.0}, {4.0, 3.0, 10.0}, seed);
  return make_scene(two_view_camera(), general_motion(), pts, kNoisePx, outliers, seed + 1);
}


TwoViewScene planar_scene(double outliers, unsigned seed) {
  auto pts = random_box(500, {-5.0, -4.0, 0.0}, {5.0, 4.0, 0.0}, seed);
  for (auto& p : pts) p.z() = 6.0 + 0.4 * p.x() - 0.3 * p.y();
  return make_scene(two_view_camera(), planar_motion(), pts, kNoisePx, outliers, seed + 1);
}

// Median and 90th percentile of |s * p_est - p_true| / |p_true| over the triangulated points,
// s aligning the estimated baseline with the true one.
void structure_errors(const TwoViewResult& r, const TwoViewScene& scene, const SE3& T_true,
                      double* median, double* p90) {
  const double s = T_true.translation().norm() / r.T_cw.translation().norm();
  std::vector<double> errors;
  for (std::size_t i = 0; i < scene.points_w.size(); ++i) {
    if (!r.triangulated[i]) continue;
    errors.push_back((s * r.points_w[i] - scene.points_w[i]).norm() / scene.points_w[i].norm());
  }
  ASSERT_FALSE(errors.empty());
  std::sort(errors.begin(), errors.end());
  *median = errors[errors.size() / 2];
  *p90 = errors[errors.size() * 9 / 10];
}

TEST(TwoViewInitializer, GeneralSceneSelectsFundamentalAndRecoversMotion) {
  const TwoViewInitializer init(two_view_camera());
  const SE3 T_true = general_motion();
  double worst_rot = 0.0, worst_dir = 0.0;
  for (unsigned seed = 1; seed <= 3; ++seed) {
    const TwoViewScene scene = general_scene(0.10, 10 * seed);
    const TwoViewResult r = init.initialize(scene.uv_ref, scene.uv_cur);
    ASSERT_TRUE(r.ok()) << r.message;
    EXPECT_EQ(r.model, TwoViewModel::kFundamental) << r.message;
    EXPECT_LT(r.ratio_h, 0.40);
    const double rot = rotation_error_deg(r.T_cw.rotation(), T_true.rotation());
    const double dir = direction_error_deg(r.T_cw.translation(), T_true.translation());
    worst_rot = std::max(worst_rot, rot);
    worst_dir = std::max(worst_dir, dir);
    EXPECT_LT(rot, 0.2);
    EXPECT_LT(dir, 1.0);
    // Outliers are rejected, most inliers become points.
    int outliers_kept = 0, n_outliers = 0;
    for (std::size_t i = 0; i < scene.outlier.size(); ++i) {
      if (!scene.outlier[i]) continue;
      ++n_outliers;
      outliers_kept += r.triangulated[i];
    }
    EXPECT_GT(n_outliers, 20);
    EXPECT_LE(outliers_kept, 2);
    EXPECT_GT(r.n_triangulated, 0.8 * (scene.points_w.size() - n_outliers));
    double median = 0.0, p90 = 0.0;
    structure_errors(r, scene, T_true, &median, &p90);
    EXPECT_LT(median, 0.03);
    EXPECT_LT(p90, 0.08);
    std::printf("F scene seed %u: R err %.3f deg, t dir err %.3f deg, structure median %.4f "
                "p90 %.4f, %d points, ratio_h %.3f\n",
                seed, rot, dir, median, p90, r.n_triangulated, r.ratio_h);
  }
  std::printf("F scene worst: R %.3f deg, t dir %.3f deg\n", worst_rot, worst_dir);
}

TEST(TwoViewInitializer, PlanarSceneSelectsHomographyAndRecoversMotion) {
  const TwoViewInitializer init(two_view_camera());
  const SE3 T_true = planar_motion();
  for (unsigned seed = 1; seed <= 3; ++seed) {
    const TwoViewScene scene = planar_scene(0.10, 100 * seed);
    const TwoViewResult r = init.initialize(scene.uv_ref, scene.uv_cur);
    ASSERT_TRUE(r.ok()) << r.message;
    EXPECT_EQ(r.model, TwoViewModel::kHomography) << r.message;
    EXPECT_GT(r.ratio_h, 0.40);
    const double rot = rotation_error_deg(r.T_cw.rotation(), T_true.rotation());
    const double dir = direction_error_deg(r.T_cw.translation(), T_true.translation());
    EXPECT_LT(rot, 0.2);
    EXPECT_LT(dir, 1.0);
    double median = 0.0, p90 = 0.0;
    structure_errors(r, scene, T_true, &median, &p90);
    EXPECT_LT(median, 0.03);
    EXPECT_LT(p90, 0.08);
    std::printf("H scene seed %u: R err %.3f deg, t dir err %.3f deg, structure median %.4f "
                "p90 %.4f, %d points, ratio_h %.3f\n",
                seed, rot, dir, median, p90, r.n_triangulated, r.ratio_h);
  }
}

TEST(TwoViewInitializer, RefinementImprovesOnTheMinimalSetEstimate) {
  // ORB-SLAM's plain output (best 8-point model, no refit, no Sampson polish) against ours.
  TwoViewParams plain;
  plain.refine = false;
  const TwoViewInitializer refined_init(two_view_camera()), plain_init(two_view_camera(), plain);
  const SE3 T_true = general_motion();
  double sum_refined = 0.0, sum_plain = 0.0;
  int n_plain = 0;
  for (unsigned seed = 1; seed <= 5; ++seed) {
    const TwoViewScene scene = general_scene(0.10, 1000 + seed);
    const TwoViewResult a = refined_init.initialize(scene.uv_ref, scene.uv_cur);
    const TwoViewResult b = plain_init.initialize(scene.uv_ref, scene.uv_cur);
    ASSERT_TRUE(a.ok()) << a.message;
    EXPECT_EQ(a.ratio_h, b.ratio_h);  // the selection does not depend on the refinement
    const double err_a = rotation_error_deg(a.T_cw.rotation(), T_true.rotation()) +
                         direction_error_deg(a.T_cw.translation(), T_true.translation());
    sum_refined += err_a;
    if (b.ok()) {
      sum_plain += rotation_error_deg(b.T_cw.rotation(), T_true.rotation()) +
                   direction_error_deg(b.T_cw.translation(), T_true.translation());
      ++n_plain;
    }
  }
  ASSERT_GT(n_plain, 0);
  std::printf("mean (rotation + direction) error: refined %.3f deg (5 of 5 ok), plain %.3f deg "
              "(%d of 5 ok)\n",
              sum_refined / 5, sum_plain / n_plain, n_plain);
  EXPECT_LT(sum_refined / 5, sum_plain / n_plain);
}

TEST(TwoViewInitializer, MedianDepthIsNormalisedToOne) {
  const TwoViewInitializer init(two_view_camera());
  const TwoViewScene scene = general_scene(0.0, 7);
  const TwoViewResult r = init.initialize(scene.uv_ref, scene.uv_cur);
  ASSERT_TRUE(r.ok()) << r.message;
  std::vector<double> z;
  for (std::size_t i = 0; i < r.points_w.size(); ++i) {
    if (r.triangulated[i]) {
      z.push_back(r.points_w[i].z());
    } else {
      EXPECT_TRUE(std::isnan(r.points_w[i].x()));
    }
  }
  std::nth_element(z.begin(), z.begin() + z.size() / 2, z.end());
  EXPECT_NEAR(z[z.size() / 2], 1.0, 1e-9);
  // The true baseline over the true median depth (about 7 m) is what the estimate should show.
  std::vector<double> z_true;
  for (const auto& p : scene.points_w) z_true.push_back(p.z());
  std::nth_element(z_true.begin(), z_true.begin() + z_true.size() / 2, z_true.end());
  const double expected = general_motion().translation().norm() / z_true[z_true.size() / 2];
  EXPECT_NEAR(r.T_cw.translation().norm(), expected, 0.10 * expected);
  // Before the normalisation |t| was 1: median_depth was in baselines.
  EXPECT_NEAR(r.median_depth * r.T_cw.translation().norm(), 1.0, 1e-9);
}

TEST(TwoViewInitializer, PureRotationFailsForLowParallax) {
  const TwoViewInitializer init(two_view_camera());
  const SE3 T_rot(SO3::exp(Eigen::Vector3d(0.01, 0.06, -0.02)), Eigen::Vector3d::Zero());
  const auto pts = random_box(500, {-4.0, -3.0, 4.0}, {4.0, 3.0, 10.0}, 3);
  const TwoViewScene scene = make_scene(two_view_camera(), T_rot, pts, kNoisePx, 0.10, 4);
  const TwoViewResult r = init.initialize(scene.uv_ref, scene.uv_cur);
  EXPECT_FALSE(r.ok());
  EXPECT_NE(r.model, TwoViewModel::kNone) << r.message;
  EXPECT_TRUE(r.status == TwoViewStatus::kLowParallax || r.status == TwoViewStatus::kDegenerate)
      << to_string(r.status) << ": " << r.message;
  EXPECT_EQ(r.n_triangulated, 0);
}

TEST(TwoViewInitializer, TooFewMatchesFails) {
  const TwoViewInitializer init(two_view_camera());
  TwoViewScene scene = general_scene(0.0, 5);
  scene.uv_ref.resize(60);
  scene.uv_cur.resize(60);
  const TwoViewResult r = init.initialize(scene.uv_ref, scene.uv_cur);
  EXPECT_EQ(r.status, TwoViewStatus::kTooFewMatches);
  EXPECT_EQ(r.model, TwoViewModel::kNone);
  EXPECT_EQ(r.triangulated.size(), 60u);
  // With the bar lowered the same 60 matches initialise.
  TwoViewParams params;
  params.min_matches = 50;
  params.min_triangulated = 30;
  const TwoViewResult r2 = TwoViewInitializer(two_view_camera(), params)
                               .initialize(scene.uv_ref, scene.uv_cur);
  EXPECT_TRUE(r2.ok()) << r2.message;
}

TEST(TwoViewInitializer, TooFewGoodPointsFails) {
  // Enough matches, but 45 % of them are outliers: the fraction of inliers that triangulate
  // stays high, yet with min_triangulated above the inlier count nothing is accepted.
  TwoViewParams params;
  params.min_triangulated = 400;
  const TwoViewInitializer init(two_view_camera(), params);
  const TwoViewScene scene = general_scene(0.45, 9);
  const TwoViewResult r = init.initialize(scene.uv_ref, scene.uv_cur);
  EXPECT_EQ(r.status, TwoViewStatus::kTooFewTriangulated) << r.message;
}

TEST(TwoViewInitializer, DeterministicAndParallelMatchesSerial) {
  const TwoViewScene scene = general_scene(0.10, 21);
  TwoViewParams serial;
  serial.parallel = false;
  const TwoViewInitializer init(two_view_camera());
  const TwoViewResult a = init.initialize(scene.uv_ref, scene.uv_cur);
  const TwoViewResult b = init.initialize(scene.uv_ref, scene.uv_cur);
  const TwoViewResult c =
      TwoViewInitializer(two_view_camera(), serial).initialize(scene.uv_ref, scene.uv_cur);
  ASSERT_TRUE(a.ok());
  for (const TwoViewResult* o : {&b, &c}) {
    EXPECT_EQ(o->status, a.status);
    EXPECT_EQ(o->score_h, a.score_h);
    EXPECT_EQ(o->score_f, a.score_f);
    EXPECT_EQ(o->T_cw.matrix(), a.T_cw.matrix());
    EXPECT_EQ(o->triangulated, a.triangulated);
  }
  // Another seed gives other sets, hence (slightly) other scores.
  TwoViewParams other;
  other.seed = 99;
  const TwoViewResult d =
      TwoViewInitializer(two_view_camera(), other).initialize(scene.uv_ref, scene.uv_cur);
  EXPECT_NE(d.score_f, a.score_f);
}

TEST(TwoViewInitializer, KeypointOverloadMatchesPixelOverload) {
  const TwoViewScene scene = general_scene(0.10, 31);
  std::vector<cv::KeyPoint> ref, cur;
  std::vector<DescriptorMatch> matches;
  for (std::size_t i = 0; i < scene.uv_ref.size(); ++i) {
    ref.emplace_back(static_cast<float>(scene.uv_ref[i].x()),
                     static_cast<float>(scene.uv_ref[i].y()), 31.f, 0.f, 1.f, 0);
    cur.emplace_back(static_cast<float>(scene.uv_cur[i].x()),
                     static_cast<float>(scene.uv_cur[i].y()), 31.f, 0.f, 1.f, 1);
  }
  // Matches in shuffled order of the current keypoints.
  std::vector<cv::KeyPoint> cur_rev(cur.rbegin(), cur.rend());
  const int n = static_cast<int>(ref.size());
  for (int i = 0; i < n; ++i) matches.push_back({i, n - 1 - i, 0});
  const TwoViewInitializer init(two_view_camera());
  std::vector<Eigen::Vector2d> uv_ref, uv_cur;
  for (int i = 0; i < n; ++i) {
    uv_ref.emplace_back(ref[i].pt.x, ref[i].pt.y);
    uv_cur.emplace_back(cur[i].pt.x, cur[i].pt.y);
  }
  const TwoViewResult a = init.initialize(uv_ref, uv_cur);
  const TwoViewResult b = init.initialize(ref, cur_rev, matches);
  ASSERT_TRUE(a.ok());
  EXPECT_EQ(a.T_cw.matrix(), b.T_cw.matrix());
  EXPECT_EQ(a.triangulated, b.triangulated);
  // With level variances the thresholds widen: sigma2 = 1.44 for octave 1.
  const TwoViewResult c = init.initialize(ref, cur_rev, matches, {1.0, 1.44, 2.0736});
  EXPECT_TRUE(c.ok());
  EXPECT_GE(c.n_inliers, a.n_inliers);
  EXPECT_THROW(init.initialize(ref, cur_rev, matches, {1.0}), std::invalid_argument);
  matches.push_back({n, 0, 0});
  EXPECT_THROW(init.initialize(ref, cur_rev, matches), std::invalid_argument);
}

TEST(TwoViewInitializer, RejectsBadArguments) {
  TwoViewParams p;
  p.max_iterations = 0;
  EXPECT_THROW(TwoViewInitializer(two_view_camera(), p), std::invalid_argument);
  p = TwoViewParams();
  p.min_matches = 7;
  EXPECT_THROW(TwoViewInitializer(two_view_camera(), p), std::invalid_argument);
  p = TwoViewParams();
  p.sigma = 0.0;
  EXPECT_THROW(TwoViewInitializer(two_view_camera(), p), std::invalid_argument);
  const TwoViewInitializer init(two_view_camera());
  const std::vector<Eigen::Vector2d> a(120, Eigen::Vector2d::Zero()), b(119);
  EXPECT_THROW(init.initialize(a, b), std::invalid_argument);
  EXPECT_THROW(init.initialize(a, a, std::vector<double>(3, 1.0)), std::invalid_argument);
}

TEST(TwoViewInitializer, StatusNames) {
  EXPECT_STREQ(to_string(TwoViewStatus::kLowParallax), "low parallax");
  EXPECT_STREQ(to_string(TwoViewModel::kFundamental), "fundamental");
}

}  // namespace
}  // namespace motslam
