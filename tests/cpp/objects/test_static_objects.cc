// StaticObjectClassifier: parked objects are static, moving ones are not, with the depth
// scale error's apparent motion tolerated relative to the camera's speed.
#include <gtest/gtest.h>

#include <random>

#include "motslam/objects/static_objects.h"

namespace motslam {
namespace {

// Camera driving along z at 10 m/s, 10 Hz; the object at p0 + v t, seen with a scale error e
// about the camera (the foreground cloud's depth error) and 5 cm of noise.
void feed(StaticObjectClassifier& c, int id, const Eigen::Vector3d& p0, const Eigen::Vector3d& v,
          double e, int frames, unsigned seed = 1) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.05);
  for (int k = 0; k < frames; ++k) {
    const double t = 0.1 * k;
    const Eigen::Vector3d cam(0.0, 0.0, 10.0 * t);
    const Eigen::Vector3d truth = p0 + v * t;
    const Eigen::Vector3d seen = cam + (1.0 + e) * (truth - cam) +
                                 Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    c.add(id, t, seen, cam);
  }
}

TEST(StaticObjects, ParkedCarIsStaticDespiteDepthScaleError) {
  StaticObjectClassifier c;
  feed(c, 1, Eigen::Vector3d(4.0, 1.0, 30.0), Eigen::Vector3d::Zero(), 0.08, 12);
  double vo = 0.0, vc = 0.0;
  ASSERT_TRUE(c.speeds(1, &vo, &vc));
  EXPECT_NEAR(vc, 10.0, 1e-9);
  EXPECT_NEAR(vo, 0.8, 0.2);  // e * camera speed
  EXPECT_TRUE(c.is_static(1));
}

TEST(StaticObjects, MovingCarsAreNotStatic) {
  StaticObjectClassifier c;
  feed(c, 1, Eigen::Vector3d(-3.0, 1.0, 40.0), Eigen::Vector3d(0.0, 0.0, -10.0), 0.05, 12);
  feed(c, 2, Eigen::Vector3d(3.0, 1.0, 15.0), Eigen::Vector3d(0.0, 0.0, 5.0), 0.05, 12);
  feed(c, 3, Eigen::Vector3d(-10.0, 1.0, 20.0), Eigen::Vector3d(4.0, 0.0, 0.0), 0.05, 12);
  for (int id : {1, 2, 3}) EXPECT_FALSE(c.is_static(id)) << id;
}

TEST(StaticObjects, UndecidedWithTooFewOrTooShortHistories) {
  StaticObjectClassifier c;
  feed(c, 1, Eigen::Vector3d(4.0, 1.0, 30.0), Eigen::Vector3d::Zero(), 0.0, 4);
  EXPECT_FALSE(c.is_static(1));  // 4 < min_samples
  StaticObjectOptions o;
  o.min_samples = 2;
  StaticObjectClassifier short_span(o);
  feed(short_span, 1, Eigen::Vector3d(4.0, 1.0, 30.0), Eigen::Vector3d::Zero(), 0.0, 4);
  EXPECT_FALSE(short_span.is_static(1));  // 0.3 s < half the 1 s window
  EXPECT_FALSE(c.is_static(7));           // unknown
}

TEST(StaticObjects, OldPositionsAreForgottenAndErasedTracksDropped) {
  StaticObjectClassifier c;
  // Moving for 2 s, then stopped for 1.2 s: only the stop is in the window.
  for (int k = 0; k < 32; ++k) {
    const double t = 0.1 * k;
    const double z = k < 20 ? 20.0 + 5.0 * t : 30.0;
    c.add(1, t, Eigen::Vector3d(3.0, 1.0, z), Eigen::Vector3d::Zero());
  }
  EXPECT_TRUE(c.is_static(1));
  c.add(1, 3.0, Eigen::Vector3d(0.0, 0.0, 0.0), Eigen::Vector3d::Zero());  // not after: ignored
  EXPECT_TRUE(c.is_static(1));
  c.retain({2});
  EXPECT_FALSE(c.is_static(1));
}

}  // namespace
}  // namespace motslam
