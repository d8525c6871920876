// ObjectMap: objects own their points (erasing an object frees them), the object co-visibility
// graph follows the keyframes' object sets, and a culled keyframe leaves no trace.

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "motslam/map/object_map.h"
#include "motslam/objects/object_tracker.h"

namespace motslam {
namespace {

cv::Mat descriptor(int seed) {
  cv::Mat d(1, 32, CV_8UC1);
  cv::RNG rng(seed);
  rng.fill(d, cv::RNG::UNIFORM, 0, 256);
  return d;
}

TEST(ObjectMap, AddAndEraseObjectFreesItsPoints) {
  ObjectMap map;
  ObjectState& a = map.add_object(3, 1);
  EXPECT_EQ(a.track_id, 3);
  EXPECT_EQ(a.label, 1);
  EXPECT_THROW(map.add_object(3, 1), std::invalid_argument);
  auto p0 = map.add_point(a, {1, 2, 3}, descriptor(0), 10, 5);
  auto p1 = map.add_point(a, {0, 0, 1}, descriptor(1), 10, 6);
  ObjectState& b = map.add_object(7, 2);
  auto q0 = map.add_point(b, {0, 1, 0}, descriptor(2), 11, 0);
  EXPECT_EQ(map.num_points(), 3);
  // Ids are unique and count on; the point knows its owner and its first observation.
  EXPECT_EQ(p0->id, 0);
  EXPECT_EQ(p1->id, 1);
  EXPECT_EQ(q0->id, 2);
  EXPECT_EQ(p1->track_id, 3);
  EXPECT_EQ(p1->first_keyframe_id, 10);
  EXPECT_EQ(p1->observations.at(10), 6);
  EXPECT_EQ(cv::norm(p0->descriptor, descriptor(0), cv::NORM_HAMMING), 0.0);

  map.set_keyframe_objects(10, {3});
  map.set_keyframe_objects(11, {3, 7});
  map.erase_object(3);
  EXPECT_EQ(map.find(3), nullptr);
  EXPECT_TRUE(p0->bad && p1->bad);
  EXPECT_FALSE(q0->bad);
  EXPECT_EQ(map.num_points(), 1);
  EXPECT_TRUE(map.objects_of(10).empty());
  EXPECT_EQ(map.objects_of(11), std::set<int>({7}));
  map.erase_object(42);  // unknown: nothing happens
  EXPECT_EQ(map.objects().size(), 1u);

  map.erase_point(q0);
  EXPECT_TRUE(q0->bad);
  EXPECT_EQ(map.num_points(), 0);
  auto r = map.add_point(*map.find(7), {0, 0, 0}, descriptor(3), 12, 1);
  EXPECT_EQ(r->id, 3);
}

TEST(ObjectMap, CovisibilityGraphLinksKeyframesSharingAnObject) {
  ObjectMap map;
  map.add_object(1, 0);
  map.add_object(2, 0);
  map.add_object(3, 0);
  map.set_keyframe_objects(0, {1});
  map.set_keyframe_objects(1, {1, 2});
  map.set_keyframe_objects(2, {2});
  map.set_keyframe_objects(3, {3});
  map.set_keyframe_objects(4, {});
  EXPECT_EQ(map.object_covisibles(0), std::vector<long>({1}));
  EXPECT_EQ(map.object_covisibles(1), std::vector<long>({0, 2}));
  EXPECT_EQ(map.object_covisibles(2), std::vector<long>({1}));
  EXPECT_TRUE(map.object_covisibles(3).empty());
  EXPECT_TRUE(map.object_covisibles(4).empty());
  EXPECT_TRUE(map.object_covisibles(99).empty());
  EXPECT_TRUE(map.objects_of(99).empty());
  // Replacing a keyframe's set changes its edges.
  map.set_keyframe_objects(3, {1});
  EXPECT_EQ(map.object_covisibles(0), std::vector<long>({1, 3}));
}

TEST(ObjectMap, EraseKeyframeRemovesObservationsPosesAndOrphans) {
  ObjectMap map;
  ObjectState& a = map.add_object(1, 0);
  auto only5 = map.add_point(a, {0, 0, 0}, descriptor(0), 5, 0);
  auto both = map.add_point(a, {1, 0, 0}, descriptor(1), 5, 1);
  both->observations[6] = 4;
  a.keyframe_poses[5] = SE3();
  a.keyframe_poses[6] = SE3();
  a.keyframe_detections[5] = SE3();
  map.set_keyframe_objects(5, {1});
  map.set_keyframe_objects(6, {1});
  map.erase_keyframe(5);
  EXPECT_TRUE(only5->bad);
  EXPECT_FALSE(both->bad);
  EXPECT_EQ(both->observations.size(), 1u);
  EXPECT_EQ(both->observations.count(6), 1u);
  EXPECT_EQ(a.points.size(), 1u);
  EXPECT_EQ(a.keyframe_poses.count(5), 0u);
  EXPECT_EQ(a.keyframe_poses.count(6), 1u);
  EXPECT_TRUE(a.keyframe_detections.empty());
  EXPECT_TRUE(map.objects_of(5).empty());
  EXPECT_TRUE(map.object_covisibles(6).empty());

  map.reset();
  EXPECT_TRUE(both->bad);
  EXPECT_TRUE(map.objects().empty());
  EXPECT_EQ(map.num_points(), 0);
  EXPECT_TRUE(map.objects_of(6).empty());
  // Ids keep counting after a reset.
  ObjectState& b = map.add_object(1, 0);
  EXPECT_EQ(map.add_point(b, {0, 0, 0}, descriptor(2), 7, 0)->id, 2);
}

TEST(ObjectState, LinearVelocityIsTheBodyVelocityInTheWorld) {
  ObjectState o;
  o.T_wo = SE3(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitY()).toRotationMatrix(),
               Eigen::Vector3d(1, 2, 3));
  o.velocity << 2.0, 0.0, 0.0, 0.0, 0.1, 0.0;
  // x of the object turned by 90 degrees about y is -z of the world.
  EXPECT_TRUE(o.linear_velocity_w().isApprox(Eigen::Vector3d(0, 0, -2), 1e-12));
}

TEST(ObjectState, MedianDimsIsComponentWise) {
  EXPECT_TRUE(median_dims({}).isZero());
  EXPECT_TRUE(median_dims({{1, 2, 3}, {5, 1, 4}, {2, 9, 0}}).isApprox(Eigen::Vector3d(2, 2, 3)));
  EXPECT_TRUE(median_dims({{1, 2, 3}, {3, 4, 5}}).isApprox(Eigen::Vector3d(2, 3, 4)));
}

}  // namespace
}  // namespace motslam
