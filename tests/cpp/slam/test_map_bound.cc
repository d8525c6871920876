// Long runs: an erased keyframe releases its features (only its pose stays) and the points
// only it observed; LocalMapper's keyframe culling in forward motion; Config.max_keyframes
// keeps the map at its bound, forgetting the oldest keyframes outside the local window, with
// the covisibility graph and the object map consistent.

#include <gtest/gtest.h>

#include <memory>
#include <set>
#include <stdexcept>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "motslam/config.h"
#include "motslam/map/frame.h"
#include "motslam/map/keyframe.h"
#include "motslam/slam/local_mapper.h"
#include "motslam/map/map.h"
#include "motslam/map/map_point.h"
#include "motslam/map/object_map.h"

namespace motslam {
namespace {

PinholeCamera bound_camera() { return PinholeCamera(400.0, 400.0, 319.5, 239.5, 640, 480); }

// One textured image's features at the identity pose (no depth).
const Frame& base_frame() {
  static const Frame frame = [] {
    cv::Mat noise(480, 640, CV_8UC1);
    cv::RNG rng(11);
    rng.fill(noise, cv::RNG::UNIFORM, 0, 256);
    cv::Mat image;
    cv::GaussianBlur(noise, image, cv::Size(5, 5), 1.5);
    const OrbExtractor extractor(OrbConfig{600, 1.2, 8, 20, 7});
    return Frame(0, 0.0, image, cv::Mat(), extractor, bound_camera(), 0.1, 80.0);
  }();
  return frame;
}

Config bound_config(int max_keyframes) {
  Config c;
  c.camera = bound_camera();
  c.mode = Mode::kMono;  // no close-depth rule; identical views triangulate nothing
  c.max_local_keyframes_ba = 3;
  c.max_keyframes = max_keyframes;
  // The keyframes share one image: fusion would link their point sets, which the tests lay out
  // by hand (keyframe k sees sets k - 1 and k), and culling would follow.
  c.fuse_points = false;
  return c;
}

constexpr int kSetSize = 20;  // points per set; keyframe k observes sets k - 1 and k

// Keyframe k of a forward run: it sees point set k - 1 (made by the keyframe before) and makes
// set k from depth (each point at keypoint indices kSetSize * (k % 25) + j).
std::shared_ptr<KeyFrame> add_forward_keyframe(Map& map, int k,
                                               std::vector<std::shared_ptr<MapPoint>>& last_set) {
  Frame f = base_frame();
  f.clear_map_points();
  auto kf = map.add_keyframe(f);
  for (const auto& mp : last_set) {
    if (mp->bad()) continue;
    const int index = mp->observations().begin()->second;
    kf->frame().set_map_point(index, mp);  // tracked: process_new_keyframe adds the observation
  }
  std::vector<std::shared_ptr<MapPoint>> set;
  for (int j = 0; j < kSetSize; ++j) {
    const int index = kSetSize * (k % 25) + j;
    auto mp = map.add_point(kf->frame().camera().unproject(kf->frame().uv(index), 6.0), *kf,
                            index);
    mp->set_from_depth(true);
    set.push_back(mp);
  }
  last_set = std::move(set);
  return kf;
}

TEST(MapBound, ErasedKeyframeReleasesItsFeaturesAndItsOwnPoints) {
  Map map;
  Frame f = base_frame();
  auto a = map.add_keyframe(f), b = map.add_keyframe(f);
  std::vector<std::weak_ptr<MapPoint>> own, shared;
  for (int i = 0; i < 10; ++i) {
    auto mp = map.add_point(a->frame().camera().unproject(a->frame().uv(i), 6.0), *a, i);
    mp->set_from_depth(true);
    own.push_back(mp);
  }
  for (int i = 10; i < 20; ++i) {
    auto mp = map.add_point(a->frame().camera().unproject(a->frame().uv(i), 6.0), *a, i);
    mp->set_from_depth(true);
    map.add_observation(mp, *b, i);
    shared.push_back(mp);
  }
  map.update_covisibility(*a);
  const SE3 T_cw = SE3(SO3::exp(Eigen::Vector3d(0.1, -0.2, 0.05)), Eigen::Vector3d(1, 2, 3));
  a->set_T_cw(T_cw);
  const long frame_id = a->frame_id();

  map.erase_keyframe(a);
  EXPECT_TRUE(a->bad());
  EXPECT_TRUE(a->released());
  EXPECT_THROW(a->frame(), std::logic_error);
  EXPECT_EQ(a->num_tracked_points(1), 0);
  // The pose and ids stay for the trajectory records that reference the keyframe.
  EXPECT_EQ(a->frame_id(), frame_id);
  EXPECT_LT((a->T_cw().matrix() - T_cw.matrix()).norm(), 1e-15);
  a->set_T_cw(SE3());
  EXPECT_LT((a->T_cw().matrix() - Eigen::Matrix4d::Identity()).norm(), 1e-15);
  // Its own points are freed (nothing else holds them); b's points stay with b alone.
  for (const auto& w : own) EXPECT_TRUE(w.expired());
  for (const auto& w : shared) {
    ASSERT_FALSE(w.expired());
    EXPECT_EQ(w.lock()->num_observations(), 1);
    EXPECT_EQ(w.lock()->reference_keyframe_id(), b->id());
  }
  EXPECT_EQ(map.num_points(), 10);
  EXPECT_TRUE(b->covisibility().empty());
  EXPECT_FALSE(b->released());
}

TEST(MapBound, ResetReleasesEveryKeyframeButKeepsItsPose) {
  Map map;
  Frame f = base_frame();
  auto a = map.add_keyframe(f);
  std::weak_ptr<MapPoint> w = map.add_point(a->frame().camera().unproject(a->frame().uv(0), 6.0), *a, 0);
  a->set_T_cw(SE3(SO3(), Eigen::Vector3d(0.0, 0.0, 4.0)));
  map.reset();
  EXPECT_TRUE(a->released());
  EXPECT_TRUE(w.expired());
  EXPECT_DOUBLE_EQ(a->T_cw().translation().z(), 4.0);
  EXPECT_EQ(map.num_keyframes(), 0);
}

TEST(MapBound, MaxKeyframesKeepsTheMapAtItsBound) {
  constexpr int kBound = 5;
  Map map;
  ObjectMap objects;
  const Config config = bound_config(kBound);
  LocalMapper mapper(config, map, &objects);
  std::vector<std::shared_ptr<MapPoint>> last_set;
  std::vector<std::weak_ptr<MapPoint>> all_points;  // set k at [kSetSize * k, kSetSize * (k + 1))
  std::vector<std::weak_ptr<KeyFrame>> all_keyframes;
  std::vector<std::weak_ptr<ObjectPoint>> object_points;
  ObjectState& car = objects.add_object(1, 2);
  int bounded = 0;
  for (int k = 0; k < 20; ++k) {
    auto kf = add_forward_keyframe(map, k, last_set);
    for (const auto& mp : last_set) all_points.push_back(mp);
    all_keyframes.push_back(kf);
    // Every keyframe also sees the car and makes one point of it.
    objects.set_keyframe_objects(kf->id(), {1});
    car.keyframe_poses[kf->id()] = SE3();
    object_points.push_back(objects.add_point(car, Eigen::Vector3d(0.0, 0.0, 1.0),
                                              kf->frame().descriptor(0), kf->id(), 599));
    mapper.process(kf);
    bounded += mapper.last_stats().bounded_keyframes;
    EXPECT_LE(map.num_keyframes(), kBound) << "after keyframe " << k;
    EXPECT_EQ(mapper.last_stats().culled_keyframes, 0);
  }
  EXPECT_EQ(map.num_keyframes(), kBound);
  EXPECT_EQ(bounded, 20 - kBound);
  // The newest keyframes stay (ids 15..19); the erased ones are released and, but for the
  // records of a System, held by nobody.
  std::vector<long> ids;
  for (const auto& [id, kf] : map.keyframes()) ids.push_back(id);
  EXPECT_EQ(ids, (std::vector<long>{15, 16, 17, 18, 19}));
  for (int k = 0; k < 15; ++k) EXPECT_TRUE(all_keyframes[k].expired()) << k;
  // Set k is observed by keyframes k and k + 1: sets 0..13 lost both and were freed; set 14
  // lives on in keyframe 15, the later sets in theirs.
  for (int k = 0; k < 20; ++k) {
    for (int j = 0; j < kSetSize; ++j) {
      const auto& w = all_points[static_cast<size_t>(kSetSize * k + j)];
      EXPECT_EQ(w.expired(), k < 14) << "set " << k;
    }
  }
  EXPECT_EQ(map.num_points(), 6 * kSetSize);
  // The map is consistent: every observation names a keyframe in the map with that point at
  // that keypoint, and every covisibility edge a keyframe in the map.
  for (const auto& [pid, mp] : map.points()) {
    for (const auto& [kf_id, index] : mp->observations()) {
      const auto kf = map.keyframe(kf_id);
      ASSERT_TRUE(kf) << "point " << pid << " names erased keyframe " << kf_id;
      EXPECT_EQ(kf->frame().map_point(index), mp);
    }
  }
  for (const auto& [id, kf] : map.keyframes()) {
    for (const auto& [other, w] : kf->covisibility()) EXPECT_TRUE(map.keyframe(other)) << other;
  }
  // The object map forgot the erased keyframes and the points only they observed.
  EXPECT_EQ(car.keyframe_poses.size(), static_cast<size_t>(kBound));
  EXPECT_EQ(car.points.size(), static_cast<size_t>(kBound));
  for (int k = 0; k < 20; ++k) {
    EXPECT_EQ(object_points[k].expired(), k < 15) << k;
    EXPECT_EQ(objects.objects_of(k).empty(), k < 15) << k;
  }
}

TEST(MapBound, TheLocalWindowIsNeverForgotten) {
  // Every keyframe shares points with keyframe 0, which so stays in the new keyframes' local BA
  // window (its best covisible): the bound forgets the next oldest instead.
  Map map;
  Config config = bound_config(3);
  config.keyframe_redundancy = 2.0;  // no redundancy culling: every point is seen by all
  LocalMapper mapper(config, map);
  Frame f = base_frame();
  f.clear_map_points();
  auto kf0 = map.add_keyframe(f);
  std::vector<std::shared_ptr<MapPoint>> anchor;
  for (int i = 0; i < 40; ++i) {
    auto mp = map.add_point(kf0->frame().camera().unproject(kf0->frame().uv(i), 6.0), *kf0, i);
    mp->set_from_depth(true);
    anchor.push_back(mp);
  }
  mapper.process(kf0);
  for (int k = 1; k < 8; ++k) {
    Frame g = base_frame();
    g.clear_map_points();
    for (int i = 0; i < 40; ++i) g.set_map_point(i, anchor[i]);
    auto kf = map.add_keyframe(g);
    mapper.process(kf);
    EXPECT_LE(map.num_keyframes(), 3);
    EXPECT_TRUE(map.keyframe(0)) << "after keyframe " << k;
    EXPECT_TRUE(map.keyframe(kf->id()));
  }
}

TEST(MapBound, RefusesABoundSmallerThanTheLocalWindow) {
  Map map;
  EXPECT_THROW(LocalMapper(bound_config(2), map), std::invalid_argument);
  EXPECT_THROW(LocalMapper(bound_config(-1), map), std::invalid_argument);
  EXPECT_NO_THROW(LocalMapper(bound_config(0), map));
  EXPECT_NO_THROW(LocalMapper(bound_config(3), map));
}

}  // namespace
}  // namespace motslam
