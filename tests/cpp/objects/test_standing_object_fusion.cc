// StandingObjectFusion: a parked car's detections fused over time place it better than its last
// detection; moving cars are not fused; a detection outside the gate restarts the history.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include <Eigen/Geometry>

#include "motslam/objects/standing_object_fusion.h"

namespace motslam {
namespace {

// The oracle's monocular box noise (frontends/noise.py Box3DNoise): the centre moves along its
// ray by 5 % of the range and across it by 0.42 %, each error AR(1) in time with rho 0.71.
struct DetectionNoise {
  explicit DetectionNoise(unsigned seed) : rng(seed) {}
  Eigen::Vector3d seen(const Eigen::Vector3d& truth, const Eigen::Vector3d& cam) {
    for (int k = 0; k < 3; ++k) {
      e(k) = first ? n(rng) : 0.71 * e(k) + std::sqrt(1.0 - 0.71 * 0.71) * n(rng);
    }
    first = false;
    const Eigen::Vector3d ray = truth - cam;
    const double range = ray.norm();
    const Eigen::Vector3d u = ray / range;
    const Eigen::Vector3d a = u.cross(Eigen::Vector3d::UnitY()).normalized();
    const Eigen::Vector3d b = u.cross(a);
    return truth + range * (0.05 * e(0) * u + 0.0042 * (e(1) * a + e(2) * b));
  }
  std::mt19937 rng;
  std::normal_distribution<double> n{0.0, 1.0};
  Eigen::Vector3d e = Eigen::Vector3d::Zero();
  bool first = true;
};

// Camera driving along z at 10 m/s, 10 Hz.
Eigen::Vector3d camera_at(int k) { return Eigen::Vector3d(0.0, 0.0, 1.0 * k); }

TEST(StandingObjectFusion, ParkedCarIsPlacedBetterThanByItsLastDetection) {
  // A car parked 4 m to the side, seen from 45 m down to 10 m (36 frames), over 200 runs.
  const Eigen::Vector3d car(4.0, 1.0, 45.0);
  double se_fused = 0.0, se_last = 0.0;
  int fused = 0;
  const int runs = 200, frames = 36;
  for (int run = 0; run < runs; ++run) {
    StandingObjectFusion f;
    DetectionNoise noise(static_cast<unsigned>(run + 1));
    for (int k = 0; k < frames; ++k) {
      const Eigen::Vector3d cam = camera_at(k);
      const Eigen::Vector3d seen = noise.seen(car, cam);
      f.add(1, 0.1 * k, seen, cam);
      if (k < 10) continue;  // score the frames past the first second
      const auto c = f.fused_centre(1, cam);
      if (!c) continue;
      ++fused;
      se_fused += (*c - car).squaredNorm();
      se_last += (seen - car).squaredNorm();
    }
  }
  // Fused in nearly every scored frame (the gate restarts a few histories).
  EXPECT_GT(fused, 0.9 * runs * (frames - 10));
  // RMS error fused / last detection: 0.704 measured (the AR(1) errors average slowly).
  EXPECT_LT(std::sqrt(se_fused / se_last), 0.8);
}

TEST(StandingObjectFusion, MovingCarsAreNotFused) {
  for (const Eigen::Vector3d& v : {Eigen::Vector3d(0.0, 0.0, 8.0), Eigen::Vector3d(6.0, 0.0, 0.0),
                                   Eigen::Vector3d(0.0, 0.0, -12.0)}) {
    StandingObjectFusion f;
    DetectionNoise noise(3);
    for (int k = 0; k < 20; ++k) {
      const Eigen::Vector3d truth = Eigen::Vector3d(-3.0, 1.0, 30.0) + 0.1 * k * v;
      f.add(1, 0.1 * k, noise.seen(truth, camera_at(k)), camera_at(k));
      EXPECT_FALSE(f.fused_centre(1, camera_at(k))) << v.transpose() << " frame " << k;
    }
  }
}

TEST(StandingObjectFusion, UndecidedWithTooFewOrTooShortHistoriesAndOffAtZeroSpeed) {
  StandingObjectFusion f;
  const Eigen::Vector3d car(4.0, 1.0, 30.0);
  f.add(1, 0.0, car, camera_at(0));
  f.add(1, 0.1, car, camera_at(1));
  EXPECT_FALSE(f.fused_centre(1, camera_at(1)));  // 2 < min_samples
  for (int k = 2; k < 5; ++k) f.add(1, 0.1 * k, car, camera_at(k));
  EXPECT_FALSE(f.fused_centre(1, camera_at(4)));  // 0.4 s < min_span
  f.add(1, 0.5, car, camera_at(5));
  ASSERT_TRUE(f.fused_centre(1, camera_at(5)));
  EXPECT_LT((*f.fused_centre(1, camera_at(5)) - car).norm(), 1e-9);
  EXPECT_FALSE(f.fused_centre(7, camera_at(5)));  // unknown
  StandingObjectFusionOptions off;
  off.max_speed = 0.0;
  StandingObjectFusion g(off);
  for (int k = 0; k < 10; ++k) g.add(1, 0.1 * k, car, camera_at(k));
  EXPECT_FALSE(g.fused_centre(1, camera_at(9)));
}

TEST(StandingObjectFusion, DetectionOutsideTheGateRestartsTheHistory) {
  // Parked for 2 s, then the track's box is 6 m further on (another car, or it drove off).
  StandingObjectFusion f;
  const Eigen::Vector3d first(4.0, 1.0, 40.0), second(4.0, 1.0, 46.0);
  for (int k = 0; k < 20; ++k) f.add(1, 0.1 * k, first, camera_at(k));
  ASSERT_TRUE(f.fused_centre(1, camera_at(19)));
  for (int k = 20; k < 26; ++k) {
    f.add(1, 0.1 * k, second, camera_at(k));
    const auto c = f.fused_centre(1, camera_at(k));
    // The old positions are gone: nothing until the new history is long enough, then the new.
    if (k < 25) {
      EXPECT_FALSE(c) << k;
    } else {
      ASSERT_TRUE(c);
      EXPECT_LT((*c - second).norm(), 1e-9);
    }
  }
}

TEST(StandingObjectFusion, DetectionsWeighLessTheFurtherTheCameraMovedSince) {
  // Two clusters of detections 0.3 m apart (a drifting trajectory), from cameras at z 0-4 m and
  // 10-14 m: each camera position's fusion leans towards the cluster taken near it; without the
  // drift term they agree.
  for (double drift : {0.2, 0.0}) {
    StandingObjectFusionOptions o;
    o.drift_ratio = drift;
    StandingObjectFusion f(o);
    for (int k = 0; k < 5; ++k) f.add(1, 0.1 * k, Eigen::Vector3d(4.0, 1.0, 30.0), camera_at(k));
    for (int k = 10; k < 15; ++k) {
      f.add(1, 0.2 * k, Eigen::Vector3d(4.0, 1.0, 30.3), camera_at(k));
    }
    const auto near_first = f.fused_centre(1, camera_at(0));
    const auto near_second = f.fused_centre(1, camera_at(14));
    ASSERT_TRUE(near_first && near_second);
    if (drift > 0.0) {
      EXPECT_GT(near_second->z() - near_first->z(), 0.1);
    } else {
      EXPECT_LT((*near_second - *near_first).norm(), 1e-12);
    }
  }
}

TEST(StandingObjectFusion, IgnoresStaleTimesAndForgetsErasedTracks) {
  StandingObjectFusion f;
  for (int k = 0; k < 6; ++k) f.add(1, 0.1 * k, Eigen::Vector3d(4.0, 1.0, 30.0), camera_at(k));
  f.add(1, 0.2, Eigen::Vector3d(40.0, 1.0, 30.0), camera_at(6));  // not after the last time
  ASSERT_TRUE(f.fused_centre(1, camera_at(6)));
  EXPECT_LT((*f.fused_centre(1, camera_at(6)) - Eigen::Vector3d(4.0, 1.0, 30.0)).norm(), 1e-9);
  EXPECT_NEAR(*f.speed(1), 0.0, 1e-12);
  f.retain({2});
  EXPECT_FALSE(f.speed(1));
}

}  // namespace
}  // namespace motslam
