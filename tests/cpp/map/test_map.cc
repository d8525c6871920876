// The map's bookkeeping: covisibility weights, observation and point erasure, point views, and
// LocalMapper's culling rules, on keyframes made from one textured image.

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "motslam/config.h"
#include "motslam/map/frame.h"
#include "motslam/map/keyframe.h"
#include "motslam/slam/local_mapper.h"
#include "motslam/map/map.h"
#include "motslam/map/map_point.h"

namespace motslam {
namespace {

PinholeCamera small_camera() { return PinholeCamera(400.0, 400.0, 319.5, 239.5, 640, 480); }

cv::Mat textured_image() {
  cv::Mat noise(480, 640, CV_8UC1);
  cv::RNG rng(7);
  rng.fill(noise, cv::RNG::UNIFORM, 0, 256);
  cv::Mat image;
  cv::GaussianBlur(noise, image, cv::Size(5, 5), 1.5);
  return image;
}

// A frame at the identity pose with uniform depth `depth` (0: none).
Frame make_frame(long id, float depth = 0.0f) {
  static const OrbExtractor extractor(OrbConfig{500, 1.2, 8, 20, 7});
  cv::Mat d;
  if (depth > 0.0f) d = cv::Mat(480, 640, CV_32FC1, cv::Scalar(depth));
  return Frame(id, 0.1 * id, textured_image(), d, extractor, small_camera(), 0.1, 80.0);
}

TEST(Frame, SamplesDepthAndRejectsInvalidValues) {
  Frame f = make_frame(0, 5.0f);
  ASSERT_GT(f.size(), 100);
  EXPECT_EQ(f.num_with_depth(), f.size());
  const Eigen::Vector3d p = f.unproject(0);
  EXPECT_NEAR(p.z(), 5.0, 1e-9);
  EXPECT_NEAR(small_camera().project(p).x(), f.uv(0).x(), 1e-9);

  static const OrbExtractor extractor(OrbConfig{500, 1.2, 8, 20, 7});
  cv::Mat d(480, 640, CV_32FC1, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  d(cv::Rect(0, 0, 320, 480)) = 90.0f;  // beyond max_depth
  Frame g(1, 0.0, textured_image(), d, extractor, small_camera(), 0.1, 80.0);
  EXPECT_EQ(g.num_with_depth(), 0);
  EXPECT_THROW(Frame(2, 0.0, textured_image()(cv::Rect(0, 0, 320, 240)).clone(), cv::Mat(),
                     extractor, small_camera(), 0.1, 80.0),
               std::invalid_argument);
}

TEST(Map, CovisibilityWeightsCountSharedPointsWithAMinimum) {
  Map map(15);
  const Frame f = make_frame(0);
  auto a = map.add_keyframe(f), b = map.add_keyframe(f), c = map.add_keyframe(f);
  for (int i = 0; i < 20; ++i) {
    auto mp = map.add_point(a->frame().unproject(i), *a, i);
    map.add_observation(mp, *b, i);
  }
  for (int i = 20; i < 25; ++i) {
    auto mp = map.add_point(a->frame().unproject(i), *a, i);
    map.add_observation(mp, *c, i);
  }
  map.update_covisibility(*a);
  EXPECT_EQ(a->weight(b->id()), 20);
  EXPECT_EQ(b->weight(a->id()), 20);
  EXPECT_EQ(a->weight(c->id()), 0);  // 5 < 15 and a has a stronger edge
  // c's only neighbour is below the minimum: ORB-SLAM keeps the single strongest edge.
  map.update_covisibility(*c);
  EXPECT_EQ(c->weight(a->id()), 5);
  EXPECT_EQ(a->weight(c->id()), 5);
  EXPECT_EQ(a->best_covisibles(), (std::vector<long>{b->id(), c->id()}));
  EXPECT_EQ(a->best_covisibles(1), (std::vector<long>{b->id()}));
  EXPECT_EQ(a->num_tracked_points(2), 25);
  EXPECT_EQ(a->num_tracked_points(3), 0);

  map.erase_keyframe(b);
  EXPECT_TRUE(b->bad());
  EXPECT_EQ(a->weight(b->id()), 0);
  EXPECT_EQ(map.num_keyframes(), 2);
  // The 20 points shared with b were triangulation-style (not from depth): one observation
  // left is too few, so they went too.
  EXPECT_EQ(map.num_points(), 5);
}

TEST(Map, ErasingObservationsKeepsDepthPointsWithOneView) {
  Map map;
  const Frame f = make_frame(0, 4.0f);
  auto a = map.add_keyframe(f), b = map.add_keyframe(f);
  auto depth_pt = map.add_point(a->frame().unproject(0), *a, 0);
  depth_pt->set_from_depth(true);
  map.add_observation(depth_pt, *b, 0);
  auto tri_pt = map.add_point(a->frame().unproject(1), *a, 1);
  map.add_observation(tri_pt, *b, 1);

  map.erase_observation(depth_pt, a->id());
  EXPECT_FALSE(depth_pt->bad());
  EXPECT_EQ(depth_pt->reference_keyframe_id(), b->id());
  EXPECT_EQ(a->frame().map_point(0), nullptr);
  map.erase_observation(depth_pt, b->id());
  EXPECT_TRUE(depth_pt->bad());

  map.erase_observation(tri_pt, a->id());
  EXPECT_TRUE(tri_pt->bad());
  EXPECT_EQ(b->frame().map_point(1), nullptr);
  EXPECT_EQ(map.num_points(), 0);
}

TEST(Map, FindsExactlyTheKeyframesInTheMap) {
  Map map;
  const Frame f = make_frame(0);
  std::vector<std::shared_ptr<KeyFrame>> kfs;
  for (int k = 0; k < 6; ++k) kfs.push_back(map.add_keyframe(f));
  map.erase_keyframe(kfs[2]);
  map.erase_keyframe(kfs[5]);
  for (int k = 0; k < 6; ++k) {
    const bool in_map = k != 2 && k != 5;
    EXPECT_EQ(map.find_keyframe(kfs[k]->id()), in_map ? kfs[k].get() : nullptr) << k;
    EXPECT_EQ(map.keyframe(kfs[k]->id()).get(), map.find_keyframe(kfs[k]->id()));
  }
  EXPECT_EQ(map.find_keyframe(-1), nullptr);
  EXPECT_EQ(map.find_keyframe(99), nullptr);
  auto later = map.add_keyframe(f);  // after the erased last one
  EXPECT_EQ(map.find_keyframe(later->id()), later.get());
  map.reset();
  EXPECT_EQ(map.find_keyframe(kfs[0]->id()), nullptr);
  EXPECT_EQ(map.find_keyframe(later->id()), nullptr);
  auto fresh = map.add_keyframe(f);
  EXPECT_EQ(map.find_keyframe(fresh->id()), fresh.get());
}

TEST(Map, PointViewPredictsTheScaleRange) {
  Map map;
  const Frame f = make_frame(0, 10.0f);
  auto kf = map.add_keyframe(f);
  int i = 0;
  while (kf->frame().octave(i) != 2) ++i;
  auto mp = map.add_point(kf->frame().unproject(i), *kf, i);
  const double dist = mp->p_w().norm();
  EXPECT_NEAR(mp->max_distance(), dist * 1.2 * 1.2, 1e-9);
  EXPECT_NEAR(mp->min_distance(), mp->max_distance() / std::pow(1.2, 7), 1e-9);
  EXPECT_NEAR(mp->normal().dot(mp->p_w().normalized()), 1.0, 1e-12);
  EXPECT_EQ(cv::norm(mp->descriptor(), kf->frame().descriptor(i), cv::NORM_HAMMING), 0.0);
}

TEST(KeyFrame, MedianDepthOfItsUsablePoints) {
  Map map;
  const Frame f = make_frame(0);
  auto kf = map.add_keyframe(f);
  EXPECT_EQ(kf->median_depth(), -1.0);
  // Depths 1, 2, ..., 9 m, the keyframe 0.5 m behind the origin: camera depths 1.5 ... 9.5.
  for (int i = 0; i < 9; ++i) {
    map.add_point(kf->frame().camera().unproject(kf->frame().uv(i), 1.0 + i), *kf, i);
  }
  kf->set_T_cw(SE3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.0, 0.0, 0.5)));
  EXPECT_NEAR(kf->median_depth(), 5.5, 1e-12);
  // Erased points no longer count (of an even number, the upper middle one).
  const auto last = kf->frame().map_point(8), first = kf->frame().map_point(0);
  map.erase_point(first);
  EXPECT_NEAR(kf->median_depth(), 6.5, 1e-12);
  map.erase_point(last);
  EXPECT_NEAR(kf->median_depth(), 5.5, 1e-12);
}

Config mono_config() {
  Config c;
  c.camera = small_camera();
  c.mode = Mode::kMono;  // culling without the close-depth rule
  return c;
}

TEST(LocalMapper, CullsRecentPointsByFoundRatioAndObservations) {
  Map map;
  // Identical keyframes, which fusion would rightly link: the culling counts alone are tested.
  Config config = mono_config();
  config.fuse_points = false;
  LocalMapper mapper(config, map);
  const Frame f = make_frame(0);
  auto kf0 = map.add_keyframe(f);
  std::vector<std::shared_ptr<MapPoint>> pts;
  for (int i = 0; i < 60; ++i) {
    auto mp = map.add_point(kf0->frame().camera().unproject(kf0->frame().uv(i), 8.0), *kf0, i);
    mp->set_from_depth(true);
    pts.push_back(mp);
  }
  mapper.process(kf0);
  EXPECT_EQ(map.num_points(), 60);

  // Points 0-19 seldom found when visible; 20-39 seen by the next keyframe; 40-59 by none.
  for (int i = 0; i < 20; ++i) pts[i]->increase_visible(9);  // found 1 / visible 10
  Frame f1 = f;
  for (int i = 20; i < 40; ++i) f1.set_map_point(i, pts[i]);
  auto kf1 = map.add_keyframe(f1);
  mapper.process(kf1);
  EXPECT_EQ(mapper.last_stats().culled_points, 20);
  for (int i = 0; i < 20; ++i) EXPECT_TRUE(pts[i]->bad());

  auto kf2 = map.add_keyframe(f);
  mapper.process(kf2);
  // Two keyframes on, a single observation is too few.
  EXPECT_EQ(mapper.last_stats().culled_points, 20);
  for (int i = 20; i < 40; ++i) EXPECT_FALSE(pts[i]->bad());
  for (int i = 40; i < 60; ++i) EXPECT_TRUE(pts[i]->bad());
  EXPECT_EQ(map.num_points(), 20);
}

TEST(LocalMapper, CullsKeyframesWhosePointsOthersSee) {
  Map map;
  const Config config = mono_config();
  LocalMapper mapper(config, map);
  Frame f = make_frame(0);
  std::vector<std::shared_ptr<KeyFrame>> kfs;
  kfs.push_back(map.add_keyframe(f));
  for (int i = 0; i < 30; ++i) {
    map.add_point(kfs[0]->frame().camera().unproject(kfs[0]->frame().uv(i), 6.0), *kfs[0], i);
  }
  for (int i = 0; i < 30; ++i) f.set_map_point(i, kfs[0]->frame().map_point(i));
  for (int k = 1; k < 5; ++k) {
    kfs.push_back(map.add_keyframe(f));
    for (int i = 0; i < 30; ++i) map.add_observation(f.map_point(i), *kfs[k], i);
  }
  for (int k = 0; k < 4; ++k) map.update_covisibility(*kfs[k]);
  mapper.process(kfs[4]);
  // kf1 and kf2 have every point seen by >= 3 others; then kf3 has only kf0 and kf4 left.
  EXPECT_EQ(mapper.last_stats().culled_keyframes, 2);
  EXPECT_TRUE(kfs[1]->bad());
  EXPECT_TRUE(kfs[2]->bad());
  EXPECT_FALSE(kfs[3]->bad());
  std::vector<long> ids;
  for (const auto& [id, kf] : map.keyframes()) ids.push_back(id);
  EXPECT_EQ(ids, (std::vector<long>{0, 3, 4}));
  EXPECT_EQ(map.num_points(), 30);
  for (const auto& [id, mp] : map.points()) EXPECT_EQ(mp->num_observations(), 3);
}

TEST(LocalMapper, CapsTheFixedKeyframesOfLocalBA) {
  // Ten keyframes see the same 40 points; the BA of the last takes it and its best neighbour,
  // and keeps at most three of the other eight fixed (by default twice the two in the window).
  for (const int cap : {3, -1}) {
    Map map;
    Config config = mono_config();
    config.max_local_keyframes_ba = 2;
    config.max_fixed_keyframes_ba = cap;
    LocalMapper mapper(config, map);
    Frame f = make_frame(0);
    std::vector<std::shared_ptr<KeyFrame>> kfs;
    kfs.push_back(map.add_keyframe(f));
    for (int i = 0; i < 40; ++i) {
      map.add_point(kfs[0]->frame().camera().unproject(kfs[0]->frame().uv(i), 6.0), *kfs[0], i);
    }
    for (int i = 0; i < 40; ++i) f.set_map_point(i, kfs[0]->frame().map_point(i));
    for (int k = 1; k < 10; ++k) {
      kfs.push_back(map.add_keyframe(f));
      for (int i = 0; i < 40; ++i) map.add_observation(f.map_point(i), *kfs[k], i);
    }
    for (const auto& kf : kfs) map.update_covisibility(*kf);
    mapper.local_bundle_adjustment(*kfs[9]);
    const LocalMappingStats& st = mapper.last_stats();
    EXPECT_EQ(st.local_keyframes, 2);
    const int fixed = cap >= 0 ? cap : 4;
    EXPECT_EQ(st.dropped_fixed_keyframes, 8 - fixed);
    // The best neighbour on equal weights is the lowest id, the map's first keyframe: it is
    // free in the BA's window but held as the gauge, so it counts among the constant ones.
    EXPECT_EQ(st.fixed_keyframes, fixed + 1);
  }
}

}  // namespace
}  // namespace motslam
