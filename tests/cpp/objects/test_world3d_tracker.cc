// World-frame 3D association: the 3D filter's rules (yaw correction, constant velocity), 3D GIoU
// on cases with known values, and the tracker on a synthetic crossing pair with a low-score
// detection and a 2D-only one (asserted ids), and its archive round trip. The filter against
// filterpy and GIoU against shapely on random boxes: tests/python/test_world3d.py.

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <stdexcept>

#include "motslam/geometry/box3d.h"
#include "motslam/geometry/camera.h"
#include "motslam/io/archive.h"
#include "motslam/objects/box3d_kalman_filter.h"
#include "motslam/objects/giou3d.h"
#include "motslam/objects/world3d_tracker.h"

namespace motslam {
namespace {

using Vector7 = Eigen::Matrix<double, 7, 1>;

Vector7 box(double x, double y, double z, double yaw, double l, double w, double h) {
  Vector7 v;
  v << x, y, z, yaw, l, w, h;
  return v;
}

TEST(Giou3d, KnownCases) {
  const OrientedBox a = OrientedBox::from_vector(box(0, 0, 0, 0.3, 4, 2, 1.5));
  EXPECT_NEAR(giou_3d(a, a), 1.0, 1e-12);
  EXPECT_NEAR(iou_3d(a, a), 1.0, 1e-12);
  // Half the length overlapping, same height: I = 2 * 2 * 1.5, U = 2 * 12 - 6, C = 6 * 2 * 1.5.
  const OrientedBox p = OrientedBox::from_vector(box(0, 0, 0, 0, 4, 2, 1.5));
  const OrientedBox q = OrientedBox::from_vector(box(2, 0, 0, 0, 4, 2, 1.5));
  EXPECT_NEAR(iou_3d(p, q), 6.0 / 18.0, 1e-12);
  EXPECT_NEAR(giou_3d(p, q), 6.0 / 18.0, 1e-12);  // the hull is the union here
  // Apart by 2 m along x and 1 m in height: I = 0, U = 24, C = 10 * 2 * 2.5 = 50.
  const OrientedBox r = OrientedBox::from_vector(box(6, 1, 0, 0, 4, 2, 1.5));
  EXPECT_NEAR(giou_3d(p, r), -(50.0 - 24.0) / 50.0, 1e-12);
  // A square turned by 90 degrees is itself.
  const OrientedBox s1 = OrientedBox::from_vector(box(1, 2, 3, 0, 2, 2, 2));
  const OrientedBox s2 = OrientedBox::from_vector(box(1, 2, 3, M_PI / 2, 2, 2, 2));
  EXPECT_NEAR(giou_3d(s1, s2), 1.0, 1e-12);
}

TEST(Box3dKalmanFilter, ConstantVelocityAndYawCorrection) {
  Box3dKalmanFilter kf(box(0, 0, 0, 0.1, 4, 2, 1.5));
  for (int k = 1; k <= 30; ++k) {
    kf.predict();
    kf.update(box(0.5 * k, 0, 0.2 * k, 0.1, 4, 2, 1.5));
  }
  EXPECT_NEAR(kf.state()(7), 0.5, 0.02);
  EXPECT_NEAR(kf.state()(9), 0.2, 0.02);
  // A measurement with the heading flipped keeps the box's axis: the yaw stays near 0.1.
  kf.predict();
  kf.update(box(15.5, 0, 6.2, 0.1 + M_PI, 4, 2, 1.5));
  EXPECT_NEAR(wrap_angle(kf.state()(3) - (0.1 + M_PI)), 0.0, 1e-9);
  EXPECT_NEAR(Box3dKalmanFilter::corrected_yaw(3.0, -3.0), 3.0 - 2 * M_PI, 1e-12);
  EXPECT_NEAR(Box3dKalmanFilter::corrected_yaw(0.0, 3.0), M_PI, 1e-12);
}

TEST(Box3dKalmanFilter, VelocityMeasurement) {
  // A new filter's velocity variance is 10^4 and uncorrelated: a measured velocity of variance
  // 0.01 sets it to v * 10^4 / (10^4 + 0.01) and leaves the box as it was.
  Box3dKalmanFilter kf(box(1, 2, 3, 0.1, 4, 2, 1.5));
  const Eigen::Vector3d v(1.0, 0.0, -0.5);
  kf.update_velocity(v, 0.01);
  const double gain = 1e4 / (1e4 + 0.01);
  EXPECT_NEAR((kf.state().tail<3>() - gain * v).norm(), 0.0, 1e-12);
  EXPECT_NEAR((kf.box() - box(1, 2, 3, 0.1, 4, 2, 1.5)).norm(), 0.0, 1e-12);
  EXPECT_NEAR(kf.covariance()(7, 7), 1e4 * 0.01 / (1e4 + 0.01), 1e-12);
  EXPECT_NEAR(kf.covariance()(0, 0), 10.0, 1e-12);
  kf.predict();
  EXPECT_NEAR(kf.box()(0), 1.0 + gain, 1e-12);
  EXPECT_NEAR(kf.box()(2), 3.0 - 0.5 * gain, 1e-12);
}

// Two cars whose images cross: A at 12 m moving right, B at 22 m moving left, 1 m per frame.
struct Scene {
  PinholeCamera camera{721.5377, 721.5377, 609.5593, 172.854, 1242, 375};

  Vector7 kitti(double x, double z) const {
    Vector7 v;
    v << x, 1.6, z, 1.5, 1.8, 4.0, 0.0;  // [x, y, z, h, w, l, ry]
    return v;
  }
  World3dDetections frame(int f, double score_a, bool a_3d, bool with_b) const {
    std::vector<Vector7> b3;
    std::vector<double> s;
    b3.push_back(kitti(-6.0 + f, 12.0));
    s.push_back(score_a);
    if (with_b) {
      b3.push_back(kitti(6.0 - f, 22.0));
      s.push_back(0.95);
    }
    World3dDetections d;
    const int n = static_cast<int>(b3.size());
    d.boxes.resize(n, 4);
    d.boxes3d.resize(n, 7);
    d.scores.resize(n);
    d.labels = Eigen::VectorXi::Constant(n, 1);
    for (int i = 0; i < n; ++i) {
      d.boxes.row(i) = Box3d::from_vector(b3[i]).project_to_image(camera).transpose();
      d.boxes3d.row(i) = b3[i].transpose();
      d.scores(i) = s[i];
    }
    if (!a_3d) d.boxes3d.row(0).setConstant(std::nan(""));
    return d;
  }
};

int id_of(const std::vector<Track>& tracks, int detection) {
  for (const Track& t : tracks) {
    if (t.detection_index == detection) return t.track_id;
  }
  return -1;
}

TEST(World3dTracker, CrossingPairLowScoreAndTwoDimensional) {
  const Scene scene;
  World3dOptions o;
  o.min_hits = 1;
  o.low_score = 0.5;
  World3dTracker tracker(o);
  const SE3 T_wc;  // the camera stays at the world origin
  for (int f = 0; f <= 12; ++f) {
    // Frame 5: A's detection scores 0.6 (the second stage); frame 8: A has no 3D box.
    const double score_a = f == 5 ? 0.6 : 0.95;
    const std::vector<Track> tracks = tracker.update(scene.frame(f, score_a, f != 8, true), T_wc);
    tracker.fuse(T_wc);
    EXPECT_EQ(id_of(tracks, 0), 1) << "frame " << f;
    EXPECT_EQ(id_of(tracks, 1), 2) << "frame " << f;
    EXPECT_EQ(static_cast<int>(tracks.size()), 2) << "frame " << f;
  }
  // The filter followed A at 1 m per frame.
  const auto a = tracker.world_box_of(1);
  ASSERT_TRUE(a.has_value());
  EXPECT_NEAR((*a)(0), 6.0, 0.05);
  EXPECT_NEAR((*a)(2), 12.0, 1e-6);
}

TEST(World3dTracker, LowScoreDetectionsNeverStartTracks) {
  const Scene scene;
  World3dOptions o;
  o.low_score = 0.5;
  World3dTracker tracker(o);
  const std::vector<Track> tracks = tracker.update(scene.frame(0, 0.6, true, false), SE3());
  EXPECT_TRUE(tracks.empty());
  // The same detection at a high score does start one.
  const std::vector<Track> t2 = tracker.update(scene.frame(1, 0.95, true, true), SE3());
  EXPECT_EQ(static_cast<int>(t2.size()), 2);
}

TEST(World3dTracker, BelowTheLowScoreIsIgnored) {
  // With the stage off (low_score = high_score), A's 0.6 detection leaves track 1 unmatched.
  const Scene scene;
  World3dOptions o;
  o.min_hits = 1;
  World3dTracker tracker(o);
  tracker.update(scene.frame(0, 0.95, true, true), SE3());
  tracker.fuse(SE3());
  const std::vector<Track> t = tracker.update(scene.frame(1, 0.6, true, true), SE3());
  ASSERT_EQ(static_cast<int>(t.size()), 2);
  EXPECT_EQ(t[0].track_id, 1);
  EXPECT_EQ(t[0].detection_index, -1);
  EXPECT_EQ(t[1].detection_index, 1);
}

TEST(World3dTracker, ConfirmationAndErasure) {
  const Scene scene;
  World3dOptions o;
  o.min_hits = 3;
  o.max_age = 2;
  World3dTracker tracker(o);
  std::vector<Track> t;
  for (int f = 0; f < 8; ++f) {
    t = tracker.update(scene.frame(f, 0.95, true, false), SE3());
    tracker.fuse(SE3());
    ASSERT_EQ(static_cast<int>(t.size()), 1);
    // Frames 1-3 are within min_hits of the start (sort.py's rule), then the streak counts.
    EXPECT_TRUE(t[0].confirmed) << f;
  }
  World3dDetections none;
  none.boxes.resize(0, 4);
  none.boxes3d.resize(0, 7);
  for (int f = 0; f < 3; ++f) t = tracker.update(none, SE3());
  EXPECT_TRUE(t.empty());  // unseen for 3 > max_age frames
}

TEST(World3dTracker, CameraMotionIsTheWorldFrame) {
  // The camera drives forward at 1 m per frame behind a car doing the same: in the camera the
  // car stands still; in the world it moves, and the filter's velocity says so.
  const Scene scene;
  World3dTracker tracker;
  for (int f = 0; f < 20; ++f) {
    const SE3 T_wc(SO3(), Eigen::Vector3d(0.0, 0.0, 1.0 * f));
    World3dDetections d = scene.frame(6, 0.95, true, false);
    tracker.update(d, T_wc);
    tracker.fuse(T_wc);
  }
  const auto a = tracker.world_box_of(1);
  ASSERT_TRUE(a.has_value());
  EXPECT_NEAR((*a)(2), 12.0 + 19.0, 0.1);
  EXPECT_NEAR((*a)(0), 0.0, 1e-9);
}

TEST(World3dTracker, ObjectStateEstimatesCarryTheFilter) {
  // Car A stands at x = 0, z = 12. A frame's 3D detection is fused as it is; a frame without
  // one fuses the object state's box (its points' pose), and the state's velocity moves the
  // prediction.
  const Scene scene;
  const SE3 T_wc;
  World3dStateEstimate state;
  state.box = world_box(scene.kitti(0.0, 12.0), T_wc);
  state.box(2) = 11.0;  // the points' pose, 1 m nearer than the detection
  state.velocity = Eigen::Vector3d(1.0, 0.0, 0.0);
  const std::map<int, World3dStateEstimate> states{{1, state}};
  World3dTracker fed, plain;
  World3dDetections d = scene.frame(6, 0.95, true, false);
  for (World3dTracker* t : {&fed, &plain}) t->update(d, T_wc);
  fed.fuse(T_wc, states);
  plain.fuse(T_wc);
  ASSERT_TRUE(fed.world_box_of(1) && plain.world_box_of(1));
  EXPECT_NEAR((*fed.world_box_of(1))(2), 12.0, 1e-9);  // the detection's centre
  // Velocity variance 1 against the new filter's 10^4.
  const double gain = 1e4 / (1e4 + 1.0);

  d.boxes3d.row(0).setConstant(std::nan(""));  // the next frame has a 2D box only
  for (World3dTracker* t : {&fed, &plain}) {
    const std::vector<Track> tracks = t->update(d, T_wc);
    ASSERT_EQ(id_of(tracks, 0), 1);
  }
  EXPECT_NEAR((*fed.world_box_of(1))(0), gain, 1e-9);  // predicted with the state's velocity
  EXPECT_NEAR((*plain.world_box_of(1))(0), 0.0, 1e-9);
  fed.fuse(T_wc, states);
  plain.fuse(T_wc);
  // The state's box at z = 11 against the prediction at 12: the filter moves toward it.
  const double z = (*fed.world_box_of(1))(2);
  EXPECT_LT(z, 12.0 - 0.5);
  EXPECT_GT(z, 11.0);
  EXPECT_NEAR((*plain.world_box_of(1))(2), 12.0, 1e-9);  // nothing to fuse
}

TEST(World3dTracker, WorldBoxOfAPoseMatchesTheCameraBox) {
  const Scene scene;
  const SE3 T_wc(SO3::exp(Eigen::Vector3d(0.0, 0.3, 0.0)), Eigen::Vector3d(1.0, 0.0, 2.0));
  const Vector7 b = scene.kitti(2.0, 15.0);
  const Box3d box_c = Box3d::from_vector(b);
  const Vector7 expected = world_box(b, T_wc);
  EXPECT_NEAR((world_box_of_pose(T_wc * box_c.pose(), box_c.dims()) - expected).norm(), 0.0,
              1e-12);
  EXPECT_NEAR(expected(4), 4.0, 1e-12);  // l, w, h
  EXPECT_NEAR(expected(5), 1.8, 1e-12);
  EXPECT_NEAR(expected(6), 1.5, 1e-12);
}

TEST(World3dTracker, ArchiveRoundTripIsBitIdentical) {
  const Scene scene;
  World3dTracker tracker;
  for (int f = 0; f < 6; ++f) {
    tracker.update(scene.frame(f, 0.95, f != 3, true), SE3());
    if (f != 5) tracker.fuse(SE3());  // the last frame's boxes still wait for fuse()
  }
  ArchiveWriter w;
  tracker.save(w);
  World3dTracker loaded;
  ArchiveReader r(w.data().data(), w.data().size());
  loaded.load(r);
  ArchiveWriter w2;
  loaded.save(w2);
  ASSERT_EQ(w.data(), w2.data());
  tracker.fuse(SE3());
  loaded.fuse(SE3());
  const auto a = tracker.update(scene.frame(6, 0.95, true, true), SE3());
  const auto b = loaded.update(scene.frame(6, 0.95, true, true), SE3());
  ASSERT_EQ(a.size(), b.size());
  for (size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(a[k].track_id, b[k].track_id);
    EXPECT_EQ(a[k].box, b[k].box);
  }
  EXPECT_EQ(*tracker.world_box_of(1), *loaded.world_box_of(1));
}

TEST(World3dTracker, BadInputNamesTheField) {
  World3dTracker tracker;
  World3dDetections d = Scene().frame(0, 0.95, true, false);
  d.boxes3d(0, 3) = -1.0;
  EXPECT_THROW(
      {
        try {
          tracker.update(d, SE3());
        } catch (const std::invalid_argument& e) {
          EXPECT_NE(std::string(e.what()).find("boxes3d"), std::string::npos);
          throw;
        }
      },
      std::invalid_argument);
  World3dOptions o;
  o.giou_threshold = 2.0;
  EXPECT_THROW(World3dTracker{o}, std::invalid_argument);
}

}  // namespace
}  // namespace motslam
