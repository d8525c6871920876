// The projection searches against a keyframe of a textured plane seen again after a known
// sideways step: what a point's view predicts, and that each search puts the keyframe's
// points on the keypoints where they truly are.

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <set>
#include <vector>

#include "motslam/map/frame.h"
#include "motslam/map/map.h"
#include "motslam/map/map_point.h"
#include "motslam/slam/projection_search.h"
#include "test_plane_scene.h"

namespace motslam {
namespace {

using testing::kPlaneDepth;
using testing::plane_camera;
using testing::plane_keyframe;
using testing::plane_texture;
using testing::plane_view;

constexpr double kStep = 1.0;  // metres along x between the two views
const OrbConfig kOrb = testing::plane_orb();

SE3 pose_at(double dx) { return SE3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(-dx, 0, 0)); }

// Keypoints given a point, and those of them within `tolerance` px of where the point truly
// projects from the frame's (true) pose.
struct Placement {
  int matched = 0;
  int correct = 0;
};
Placement placement(const Frame& f, double tolerance) {
  Placement p;
  for (int i = 0; i < f.size(); ++i) {
    const auto& mp = f.map_point(i);
    if (!mp) continue;
    ++p.matched;
    if ((plane_camera().project(f.T_cw() * mp->p_w()) - f.uv(i)).norm() <= tolerance) ++p.correct;
  }
  return p;
}

std::vector<std::shared_ptr<MapPoint>> points_of(const KeyFrame& kf) {
  std::vector<std::shared_ptr<MapPoint>> out;
  for (int i = 0; i < kf.frame().size(); ++i) {
    if (kf.frame().map_point(i)) out.push_back(kf.frame().map_point(i));
  }
  return out;
}

TEST(ProjectMapPoint, PredictsPixelDistanceAndViewingAngle) {
  Map map;
  auto kf = plane_keyframe(map, plane_texture(3));
  // The point nearest the image centre.
  int c = 0;
  const Eigen::Vector2d middle(319.5, 239.5);
  for (int i = 0; i < kf->frame().size(); ++i) {
    if ((kf->frame().uv(i) - middle).norm() < (kf->frame().uv(c) - middle).norm()) c = i;
  }
  const auto mp = kf->frame().map_point(c);
  ASSERT_TRUE(mp);
  // One observation from the origin: the normal is the ray, the range is scale^7 wide around
  // the observed distance (in_scale_range adds 20 % slack).
  const double d0 = mp->p_w().norm();
  EXPECT_TRUE(mp->in_scale_range(d0));
  EXPECT_TRUE(mp->in_scale_range(1.19 * mp->max_distance()));
  EXPECT_FALSE(mp->in_scale_range(1.21 * mp->max_distance()));
  EXPECT_TRUE(mp->in_scale_range(0.81 * mp->min_distance()));
  EXPECT_FALSE(mp->in_scale_range(0.79 * mp->min_distance()));

  const SE3 T = pose_at(kStep);
  const Eigen::Vector3d centre(kStep, 0.0, 0.0);
  const auto view_from = project_map_point(*mp, T, centre, plane_camera());
  ASSERT_TRUE(view_from);
  const Eigen::Vector2d shift(400.0 * kStep / kPlaneDepth, 0.0);
  const Eigen::Vector2d expected = kf->frame().uv(c) - shift;
  EXPECT_LT((view_from->uv - expected).norm(), 1e-3);
  EXPECT_NEAR(view_from->distance, (mp->p_w() - centre).norm(), 1e-12);
  const double cos_true = (mp->p_w() - centre).normalized().dot(mp->p_w().normalized());
  EXPECT_NEAR(view_from->view_cos(), cos_true, 1e-12);
  EXPECT_EQ(mp->predict_octave(view_from->distance, kOrb.scale_factor, kOrb.n_levels),
            predict_octave(view_from->distance, mp->max_distance(), 1.2, 8));

  // Behind the camera, outside the image, too far for the descriptor.
  const SE3 turned(SO3::exp(Eigen::Vector3d(0.0, M_PI, 0.0)).matrix(), Eigen::Vector3d::Zero());
  EXPECT_FALSE(project_map_point(*mp, turned, Eigen::Vector3d::Zero(), plane_camera()));
  EXPECT_FALSE(
      project_map_point(*mp, pose_at(100.0), Eigen::Vector3d(100.0, 0, 0), plane_camera()));
  const SE3 far(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 2.0 * mp->max_distance()));
  EXPECT_FALSE(project_map_point(*mp, far, -far.translation(), plane_camera()));
}

TEST(SearchByProjection, KeyframePointsLandWhereTheyProject) {
  Map map;
  const cv::Mat image = plane_texture(3);
  auto kf = plane_keyframe(map, image);
  Frame f = plane_view(1, image, kStep);
  f.set_T_cw(pose_at(kStep));
  const int n = search_by_projection(f, *kf, 10.0, 100, plane_camera(), kOrb);
  const Placement p = placement(f, 3.0);
  EXPECT_EQ(p.matched, n);
  // Measured: 481 of the 1000 points, 96 % of them within 3 px of their true projection.
  EXPECT_GT(n, 0.4 * kf->frame().size());
  EXPECT_GE(p.correct, 0.95 * p.matched);
  // A second search looks only for the points not yet in the frame: none lands twice.
  search_by_projection(f, *kf, 10.0, 100, plane_camera(), kOrb);
  std::set<long> ids;
  int held = 0;
  for (int i = 0; i < f.size(); ++i) {
    if (!f.map_point(i)) continue;
    ++held;
    ids.insert(f.map_point(i)->id());
  }
  EXPECT_GE(held, n);
  EXPECT_EQ(static_cast<int>(ids.size()), held);
  // Another scene has nothing where the points project.
  Frame other = plane_view(2, plane_texture(11), kStep);
  other.set_T_cw(pose_at(kStep));
  const int n_other = search_by_projection(other, *kf, 10.0, 100, plane_camera(), kOrb);
  EXPECT_LT(n_other, n / 10);
}

TEST(SearchByProjection, LastFrameAndLocalMapPointsLandWhereTheyProject) {
  Map map;
  const cv::Mat image = plane_texture(5);
  auto kf = plane_keyframe(map, image);
  for (const bool from_last : {true, false}) {
    Frame f = plane_view(1, image, kStep);
    // The motion model's small error: a centimetre off along x.
    f.set_T_cw(pose_at(kStep + 0.01));
    std::vector<std::shared_ptr<MapPoint>> in_view;
    const int n =
        from_last ? search_by_projection(f, kf->frame(), 15.0, plane_camera())
                  : search_by_projection(f, points_of(*kf), 1.0, plane_camera(), kOrb, &in_view);
    f.set_T_cw(pose_at(kStep));
    const Placement p = placement(f, 3.0);
    EXPECT_EQ(p.matched, n) << from_last;
    EXPECT_GT(n, 0.4 * kf->frame().size()) << from_last;
    EXPECT_GE(p.correct, 0.95 * p.matched) << from_last;
    if (!from_last) {
      // In view: the points that project into the image from x = kStep + 0.01 (923 of 1000).
      int expected = 0;
      for (const auto& mp : points_of(*kf)) {
        const Eigen::Vector3d p_c = pose_at(kStep + 0.01) * mp->p_w();
        expected += plane_camera().in_image(plane_camera().project(p_c)) ? 1 : 0;
      }
      EXPECT_EQ(static_cast<int>(in_view.size()), expected);
      EXPECT_GE(static_cast<int>(in_view.size()), n);
    }
  }
}

}  // namespace
}  // namespace motslam
