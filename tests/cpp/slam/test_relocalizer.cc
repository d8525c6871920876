// Relocalizer: descriptor matching, PnP RANSAC and refinement against a keyframe of a textured
// plane, from a wrong starting pose; depth agreement; failure leaves the frame as it was.

#include <gtest/gtest.h>

#include <memory>

#include "motslam/config.h"
#include "motslam/map/frame.h"
#include "motslam/map/map.h"
#include "motslam/map/map_point.h"
#include "motslam/slam/relocalizer.h"
#include "test_plane_scene.h"

namespace motslam {
namespace {

using testing::plane_keyframe;
using testing::plane_texture;
using testing::plane_view;

Config config() {
  Config c;
  c.camera = testing::plane_camera();
  c.orb = testing::plane_orb();
  return c;
}

TEST(Relocalizer, FindsThePoseFromAWrongStart) {
  Map map;
  const cv::Mat image = plane_texture(3);
  auto kf = plane_keyframe(map, image);
  Frame f = plane_view(1, image, 0.25);
  const SE3 wrong = SE3::exp((Eigen::Matrix<double, 6, 1>() << 2.0, -1.0, 3.0, 0.2, 0.1, 0.0)
                                 .finished());
  f.set_T_cw(wrong);
  const Relocalizer reloc(config());
  const Relocalization r = reloc.relocalize(f, {nullptr, kf});
  ASSERT_TRUE(r.success);
  EXPECT_EQ(r.keyframe_id, kf->id());
  EXPECT_GE(r.inliers, 50);
  EXPECT_GE(r.pnp_inliers, 10);
  EXPECT_NEAR(f.centre().x(), 0.25, 0.02);
  EXPECT_NEAR(f.centre().y(), 0.0, 0.02);
  EXPECT_NEAR(f.centre().z(), 0.0, 0.05);
  // The associations are the inliers, all at the measured depth.
  const DepthAgreement a = depth_agreement(f, 0.05);
  EXPECT_EQ(a.inliers, r.inliers);
  EXPECT_EQ(a.inconsistent, 0);
}

TEST(Relocalizer, FailsOnAnotherSceneAndLeavesTheFrame) {
  Map map;
  auto kf = plane_keyframe(map, plane_texture(3));
  Frame f = plane_view(1, plane_texture(11), 0.0);
  const SE3 start = SE3::exp((Eigen::Matrix<double, 6, 1>() << 1.0, 0, 0, 0, 0, 0).finished());
  f.set_T_cw(start);
  const Relocalizer reloc(config());
  const Relocalization r = reloc.relocalize(f, {kf});
  EXPECT_FALSE(r.success);
  EXPECT_EQ(r.keyframes_tried, 1);
  EXPECT_TRUE(f.T_cw().matrix().isApprox(start.matrix()));
  for (int i = 0; i < f.size(); ++i) EXPECT_EQ(f.map_point(i), nullptr);
}

TEST(Relocalizer, DepthAgreementFlagsAWrongDepth) {
  Map map;
  const cv::Mat image = plane_texture(3);
  auto kf = plane_keyframe(map, image);
  Frame f = plane_view(1, image, 0.0);
  for (int i = 0; i < f.size(); ++i) f.set_map_point(i, kf->frame().map_point(i));
  EXPECT_EQ(depth_agreement(f, 0.1).inconsistent, 0);
  // One metre closer along the axis: every predicted depth is 20 % short.
  f.set_T_cw(SE3::exp((Eigen::Matrix<double, 6, 1>() << 0, 0, -1.0, 0, 0, 0).finished()));
  const DepthAgreement a = depth_agreement(f, 0.1);
  EXPECT_EQ(a.with_depth, f.size());
  EXPECT_EQ(a.inconsistent, f.size());
  EXPECT_DOUBLE_EQ(a.inconsistent_fraction(), 1.0);
}

TEST(Relocalizer, DepthAgreementCountsStaticObjectsOnlyAsBackground) {
  Map map;
  const cv::Mat image = plane_texture(3);
  auto kf = plane_keyframe(map, image);
  Frame f = plane_view(1, image, 0.0);
  for (int i = 0; i < f.size(); ++i) f.set_map_point(i, kf->frame().map_point(i));
  // A third of the keypoints lie on a static object (id 7), a third on a moving one (id 8).
  int on_static = 0;
  for (int i = 0; i < f.size(); ++i) {
    if (i % 3 == 1) {
      f.set_label(i, 7);
      f.set_static_object(i, true);
      ++on_static;
    } else if (i % 3 == 2) {
      f.set_label(i, 8);
    }
  }
  const DepthAgreement all = depth_agreement(f, 0.1, InlierSet::kBackground);
  const DepthAgreement true_bg = depth_agreement(f, 0.1, InlierSet::kTrueBackground);
  int expected_label0 = 0;
  for (int i = 0; i < f.size(); ++i) expected_label0 += i % 3 == 0;
  EXPECT_EQ(true_bg.inliers, expected_label0);
  EXPECT_EQ(all.inliers, expected_label0 + on_static);
  EXPECT_GT(on_static, 10);
}

}  // namespace
}  // namespace motslam
