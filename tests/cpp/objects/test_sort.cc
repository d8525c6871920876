// SORT: the box Kalman filter's matrices and behaviour, and the tracker's life-cycle rules
// (confirmation, ageing, erasure, ids, labels, the IoU gate). The frame-by-frame agreement with
// an independent filterpy/scipy SORT is checked in tests/python/test_mot_sort.py.

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "motslam/objects/box_kalman_filter.h"
#include "motslam/objects/sort_tracker.h"

namespace motslam {
namespace {

using Boxes = SortTracker::Boxes;

Boxes rows(std::initializer_list<Eigen::Vector4d> list) {
  Boxes b(static_cast<Eigen::Index>(list.size()), 4);
  Eigen::Index i = 0;
  for (const auto& r : list) b.row(i++) = r.transpose();
  return b;
}

std::vector<Track> step(SortTracker& t, const Boxes& b, int label = 1) {
  return t.update(b, Eigen::VectorXd::Constant(b.rows(), 0.95),
                  Eigen::VectorXi::Constant(b.rows(), label));
}

TEST(BoxKalmanFilter, MeasurementRoundTrip) {
  const Eigen::Vector4d box(10, 20, 50, 40);
  const Eigen::Vector4d z = BoxKalmanFilter::box_to_measurement(box);
  EXPECT_LT((z - Eigen::Vector4d(30, 30, 800, 2)).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((BoxKalmanFilter::state_to_box(z) - box).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(BoxKalmanFilter, ReferenceMatricesAndFirstPrediction) {
  BoxKalmanFilter kf(Eigen::Vector4d(10, 20, 50, 40));
  EXPECT_DOUBLE_EQ(kf.covariance()(0, 0), 10.0);
  EXPECT_DOUBLE_EQ(kf.covariance()(6, 6), 1e4);
  EXPECT_DOUBLE_EQ(BoxKalmanFilter::R()(2, 2), 10.0);
  EXPECT_DOUBLE_EQ(BoxKalmanFilter::R()(1, 1), 1.0);
  EXPECT_DOUBLE_EQ(BoxKalmanFilter::Q()(6, 6), 1e-4);
  EXPECT_DOUBLE_EQ(BoxKalmanFilter::Q()(4, 4), 1e-2);
  EXPECT_DOUBLE_EQ(BoxKalmanFilter::Q()(3, 3), 1.0);
  kf.predict();
  // P = F P0 F^T + Q: P(u, u) = 10 + 1e4 + 1, P(u, du) = 1e4, P(du, du) = 1e4 + 0.01, and r
  // has no velocity: P(r, r) = 10 + 1.
  EXPECT_DOUBLE_EQ(kf.covariance()(0, 0), 10011.0);
  EXPECT_DOUBLE_EQ(kf.covariance()(0, 4), 1e4);
  EXPECT_DOUBLE_EQ(kf.covariance()(4, 4), 1e4 + 0.01);
  EXPECT_DOUBLE_EQ(kf.covariance()(3, 3), 11.0);
  EXPECT_LT((kf.box() - Eigen::Vector4d(10, 20, 50, 40)).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(BoxKalmanFilter, ScalarGainOfTheFirstUpdate) {
  // After one predict the u block is [[10011, 1e4], [1e4, 10000.01]] with R = 1: the gain of
  // u is 10011 / 10012 and that of du is 1e4 / 10012.
  BoxKalmanFilter kf(Eigen::Vector4d(0, 0, 10, 10));
  kf.predict();
  kf.update(Eigen::Vector4d(1, 0, 11, 10));  // u measured 6 instead of 5
  EXPECT_NEAR(kf.state()(0), 5.0 + 10011.0 / 10012.0, 1e-12);
  EXPECT_NEAR(kf.state()(4), 1e4 / 10012.0, 1e-12);
  EXPECT_NEAR(kf.state()(1), 5.0, 1e-12);
}

TEST(BoxKalmanFilter, FollowsConstantVelocity) {
  BoxKalmanFilter kf(Eigen::Vector4d(100, 100, 140, 130));
  const Eigen::Vector4d vel(3, -1, 3, -1);
  for (int k = 1; k <= 30; ++k) {
    kf.predict();
    kf.update(Eigen::Vector4d(100, 100, 140, 130) + k * vel);
  }
  kf.predict();
  EXPECT_LT((kf.box() - (Eigen::Vector4d(100, 100, 140, 130) + 31 * vel)).norm(), 0.05);
  EXPECT_NEAR(kf.state()(4), 3.0, 0.01);
  EXPECT_NEAR(kf.state()(5), -1.0, 0.01);
}

TEST(BoxKalmanFilter, AreaVelocityClampedBeforeTheAreaGoesNegative) {
  BoxKalmanFilter kf(Eigen::Vector4d(0, 0, 20, 20));  // s = 400
  // Shrink fast: the area velocity becomes strongly negative.
  kf.predict();
  kf.update(Eigen::Vector4d(9, 9, 11, 11));  // s = 4
  ASSERT_LT(kf.state()(6) + kf.state()(2), 0.0);
  const double s = kf.state()(2);
  kf.predict();
  EXPECT_DOUBLE_EQ(kf.state()(6), 0.0);
  EXPECT_DOUBLE_EQ(kf.state()(2), s);
  EXPECT_TRUE(kf.box().allFinite());
}

TEST(SortTracker, ConfirmationAfterMinHitsConsecutiveMatches) {
  SortConfig cfg;
  cfg.min_hits = 3;
  cfg.max_age = 1;
  SortTracker t(cfg);
  const Eigen::Vector4d a(100, 100, 150, 140), b(400, 100, 460, 150);
  // Frames 1-4: object a alone (frame_count <= min_hits confirms at once).
  for (int f = 1; f <= 4; ++f) {
    const auto tr = step(t, rows({a}));
    ASSERT_EQ(tr.size(), 1u);
    EXPECT_EQ(tr[0].track_id, 1);
    EXPECT_TRUE(tr[0].confirmed);
  }
  // Frame 5: b appears; it is confirmed at its (min_hits + 1)-th detection, frame 8.
  for (int f = 5; f <= 9; ++f) {
    const auto tr = step(t, rows({a, b}));
    ASSERT_EQ(tr.size(), 2u);
    EXPECT_EQ(tr[1].track_id, 2);
    EXPECT_EQ(tr[1].detection_index, 1);
    EXPECT_EQ(tr[1].hits, f - 5);
    EXPECT_EQ(tr[1].hit_streak, f - 5);
    EXPECT_EQ(tr[1].confirmed, f >= 8) << "frame " << f;
  }
}

TEST(SortTracker, AgesAndErasesAfterMaxAgeFrames) {
  SortConfig cfg;
  cfg.max_age = 2;
  cfg.min_hits = 0;
  SortTracker t(cfg);
  const Eigen::Vector4d a(100, 100, 150, 140);
  step(t, rows({a}));
  step(t, rows({a}));
  auto tr = step(t, Boxes(0, 4));  // unseen 1
  ASSERT_EQ(tr.size(), 1u);
  EXPECT_EQ(tr[0].time_since_update, 1);
  EXPECT_EQ(tr[0].detection_index, -1);
  tr = step(t, Boxes(0, 4));  // unseen 2 = max_age: still alive
  ASSERT_EQ(tr.size(), 1u);
  EXPECT_EQ(tr[0].time_since_update, 2);
  EXPECT_EQ(tr[0].age, 3);
  // Back in time: the same id, hit_streak restarted.
  tr = step(t, rows({a}));
  ASSERT_EQ(tr.size(), 1u);
  EXPECT_EQ(tr[0].track_id, 1);
  EXPECT_EQ(tr[0].hit_streak, 1);
  EXPECT_EQ(tr[0].hits, 2);
  step(t, Boxes(0, 4));
  step(t, Boxes(0, 4));
  EXPECT_TRUE(step(t, Boxes(0, 4)).empty());  // unseen 3 > max_age
  // A new object gets a fresh id.
  tr = step(t, rows({a}));
  ASSERT_EQ(tr.size(), 1u);
  EXPECT_EQ(tr[0].track_id, 2);
}

TEST(SortTracker, PersistentConfirmationSurvivesAMiss) {
  for (const bool persistent : {false, true}) {
    SortConfig cfg;
    cfg.min_hits = 2;
    cfg.max_age = 3;
    cfg.persistent_confirmation = persistent;
    SortTracker t(cfg);
    const Eigen::Vector4d a(100, 100, 150, 140);
    for (int f = 0; f < 6; ++f) step(t, Boxes(0, 4));  // past the start-up frames
    for (int f = 0; f < 3; ++f) step(t, rows({a}));
    ASSERT_TRUE(t.tracks()[0].confirmed);
    step(t, Boxes(0, 4));
    const auto tr = step(t, rows({a}));
    ASSERT_EQ(tr.size(), 1u);
    EXPECT_EQ(tr[0].hit_streak, 1);
    EXPECT_EQ(tr[0].confirmed, persistent);
  }
}

TEST(SortTracker, GateClassesAndIds) {
  SortConfig cfg;
  cfg.min_hits = 0;
  SortTracker t(cfg);
  const Eigen::Vector4d a(100, 100, 150, 140);
  step(t, rows({a}));
  // Same place, other class: not matched with class_aware (default).
  auto tr = t.update(rows({a}), Eigen::VectorXd::Constant(1, 0.9), Eigen::VectorXi::Constant(1, 2));
  ASSERT_EQ(tr.size(), 2u);
  EXPECT_EQ(tr[0].time_since_update, 1);
  EXPECT_EQ(tr[1].label, 2);
  EXPECT_EQ(tr[1].track_id, 2);
  // Class-agnostic: matched, and the track keeps its first label.
  cfg.class_aware = false;
  SortTracker u(cfg);
  step(u, rows({a}), 1);
  tr = step(u, rows({a}), 2);
  ASSERT_EQ(tr.size(), 1u);
  EXPECT_EQ(tr[0].label, 1);
  // The gate: IoU(a, shifted) = 0.25 < 0.3 -> a new track; IoU 0.333 >= 0.3 -> matched.
  SortTracker g(cfg);
  step(g, rows({a}));
  const Eigen::Vector4d shifted = a + Eigen::Vector4d(30, 0, 30, 0);  // overlap 20 of 50
  ASSERT_NEAR(box_iou(a, shifted), 20.0 / 80.0, 1e-12);
  tr = step(g, rows({shifted}));
  EXPECT_EQ(tr.size(), 2u);
  SortTracker h(cfg);
  step(h, rows({a}));
  const Eigen::Vector4d near = a + Eigen::Vector4d(25, 0, 25, 0);  // overlap 25 of 75
  tr = step(h, rows({near}));
  ASSERT_EQ(tr.size(), 1u);
  EXPECT_EQ(tr[0].detection_index, 0);
}

TEST(SortTracker, CrossingObjectsKeepTheirIds) {
  SortConfig cfg;
  cfg.min_hits = 0;
  SortTracker t(cfg);
  // Two boxes moving towards each other along x at 6 px / frame, one taller than the other;
  // they overlap for several frames.
  for (int f = 0; f < 40; ++f) {
    const double xa = 100 + 6 * f, xb = 400 - 6 * f;
    Boxes b = rows({Eigen::Vector4d(xb, 100, xb + 60, 140), Eigen::Vector4d(xa, 90, xa + 60, 150)});
    const auto tr = step(t, b);
    ASSERT_EQ(tr.size(), 2u) << "frame " << f;
    EXPECT_EQ(tr[0].detection_index, 0) << "frame " << f;  // track 1 follows the first box
    EXPECT_EQ(tr[1].detection_index, 1) << "frame " << f;
  }
}

TEST(SortTracker, RejectsBadInputAndStaysUnchanged) {
  SortTracker t;
  step(t, rows({Eigen::Vector4d(0, 0, 10, 10)}));
  EXPECT_THROW(step(t, rows({Eigen::Vector4d(0, 0, 0, 10)})), std::invalid_argument);
  EXPECT_THROW(step(t, rows({Eigen::Vector4d(0, 0, NAN, 10)})), std::invalid_argument);
  EXPECT_THROW(t.update(rows({Eigen::Vector4d(0, 0, 10, 10)}), Eigen::VectorXd(2),
                        Eigen::VectorXi(1)),
               std::invalid_argument);
  EXPECT_THROW(t.update(rows({Eigen::Vector4d(0, 0, 10, 10)}), Eigen::VectorXd::Constant(1, NAN),
                        Eigen::VectorXi::Constant(1, 1)),
               std::invalid_argument);
  EXPECT_EQ(t.frame_count(), 1);
  EXPECT_EQ(t.tracks()[0].age, 0);
  SortConfig bad;
  bad.max_age = -1;
  EXPECT_THROW(SortTracker{bad}, std::invalid_argument);
  bad = SortConfig();
  bad.iou_threshold = 1.5;
  EXPECT_THROW(SortTracker{bad}, std::invalid_argument);
}

TEST(SortTracker, ResetAndDetectionTrackIds) {
  SortConfig cfg;
  cfg.min_hits = 1;
  SortTracker t(cfg);
  const Eigen::Vector4d a(100, 100, 150, 140), b(300, 100, 350, 140);
  step(t, rows({a}));
  step(t, rows({a}));
  step(t, rows({a}));
  const auto tr = step(t, rows({b, a}));  // b is new (unconfirmed), a is track 1 (confirmed)
  EXPECT_EQ(detection_track_ids(tr, 2), (std::vector<int>{-1, 1}));
  EXPECT_THROW(detection_track_ids(tr, 1), std::invalid_argument);
  t.reset();
  EXPECT_EQ(t.frame_count(), 0);
  EXPECT_TRUE(t.tracks().empty());
  EXPECT_EQ(step(t, rows({b}))[0].track_id, 1);
}

TEST(SortTracker, LowScoreDetectionsExtendTracksButNeverStartOne) {
  SortTracker t(SortConfig(), 0.9);
  const Eigen::Vector4d a(100, 100, 150, 140), b(300, 100, 350, 140), c(600, 100, 650, 140);
  const Eigen::VectorXi car = Eigen::VectorXi::Constant(2, 1);
  t.update(rows({a, b}), Eigen::Vector2d(0.95, 0.95), car);
  t.update(rows({a, b}), Eigen::Vector2d(0.95, 0.95), car);
  // a is detected at a low score: only the second stage may take it, and it does; c, low and
  // overlapping nothing, starts no track.
  auto tr = t.update(rows({b, a, c}), Eigen::Vector3d(0.95, 0.5, 0.5),
                     Eigen::VectorXi::Constant(3, 1));
  ASSERT_EQ(tr.size(), 2u);
  EXPECT_EQ(tr[0].track_id, 1);
  EXPECT_EQ(tr[0].detection_index, 1);
  EXPECT_EQ(tr[0].time_since_update, 0);
  EXPECT_DOUBLE_EQ(tr[0].score, 0.5);
  EXPECT_EQ(tr[1].detection_index, 0);
  // The first stage has precedence: a high detection over a takes it, the low one is left.
  tr = t.update(rows({a, a}), Eigen::Vector2d(0.6, 0.95), car);
  EXPECT_EQ(tr[0].detection_index, 1);
  // Without high_score (sort.py) the low detection starts a track as any other.
  SortTracker plain;
  plain.update(rows({a}), Eigen::VectorXd::Constant(1, 0.95), Eigen::VectorXi::Constant(1, 1));
  tr = plain.update(rows({a, c}), Eigen::Vector2d(0.95, 0.5), car);
  EXPECT_EQ(tr.size(), 2u);
  EXPECT_THROW(SortTracker(SortConfig(), 1.5), std::invalid_argument);
}

}  // namespace
}  // namespace motslam
