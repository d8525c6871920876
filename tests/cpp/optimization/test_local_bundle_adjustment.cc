// The local bundle adjustment on three keyframes stepped along x before a textured plane, whose
// points were disturbed: it brings them back onto the plane, keeps the gauge keyframe, and
// erases the observations that do not fit.

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <random>
#include <vector>

#include "motslam/config.h"
#include "motslam/map/map.h"
#include "motslam/map/map_point.h"
#include "motslam/optimization/local_bundle_adjustment.h"
#include "motslam/slam/projection_search.h"
#include "test_plane_scene.h"

namespace motslam {
namespace {

using testing::kPlaneDepth;
using testing::plane_camera;
using testing::plane_keyframe;
using testing::plane_orb;
using testing::plane_texture;
using testing::plane_view;

SE3 pose_at(double dx) { return SE3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(-dx, 0, 0)); }

struct PlaneMap {
  Map map;
  std::map<long, std::shared_ptr<KeyFrame>> window;
  std::map<long, Eigen::Vector3d> truth;  // point id -> true position
};

// Keyframes at x = 0, 0.3, 0.6 m; the first one's depth points are found in the others by
// projection from the true poses.
void build(PlaneMap& s) {
  const cv::Mat image = plane_texture(3);
  auto kf0 = plane_keyframe(s.map, image);
  s.window[kf0->id()] = kf0;
  for (const double dx : {0.3, 0.6}) {
    Frame f = plane_view(static_cast<long>(s.window.size()), image, dx);
    f.set_T_cw(pose_at(dx));
    search_by_projection(f, *kf0, 3.0, 50, plane_camera(), plane_orb());
    auto kf = s.map.add_keyframe(f);
    for (int i = 0; i < kf->frame().size(); ++i) {
      if (const auto mp = kf->frame().map_point(i)) s.map.add_observation(mp, *kf, i);
    }
    s.window[kf->id()] = kf;
  }
  for (const auto& [id, mp] : s.map.points()) {
    s.map.update_point(*mp);
    s.truth[id] = mp->p_w();
  }
  for (const auto& [id, kf] : s.window) s.map.update_covisibility(*kf);
}

double mean_point_error(const PlaneMap& s) {
  double sum = 0.0;
  int n = 0;
  for (const auto& [id, mp] : s.map.points()) {
    if (mp->num_observations() < 2) continue;
    sum += (mp->p_w() - s.truth.at(id)).norm();
    ++n;
  }
  return sum / n;
}

// Points off by 5 cm, the newest keyframe 2 cm off, two observations swapped; the BA with
// `robust` + `refine` iterations must erase the pair and bring kf2 within `pose_bound` (m), with
// the built-in solver or Ceres.
void check_disturbed_window(int robust, int refine, double pose_bound, bool use_ceres) {
  SCOPED_TRACE(use_ceres ? "Ceres" : "built-in solver");
  PlaneMap s;
  build(s);
  const auto kf2 = s.window.rbegin()->second;
  int seen_thrice = 0;
  for (const auto& [id, mp] : s.map.points()) seen_thrice += mp->num_observations() == 3;
  ASSERT_GT(seen_thrice, 200);
  // Points off by 5 cm, the newest keyframe 2 cm off along x.
  std::mt19937 rng(4);
  std::normal_distribution<double> noise(0.0, 0.05);
  for (const auto& [id, mp] : s.map.points()) {
    mp->set_p_w(mp->p_w() + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
  }
  kf2->set_T_cw(pose_at(0.62));
  // Two of kf2's observations swapped: a point on the other's keypoint, tens of pixels away.
  std::vector<int> held;
  for (int i = 0; i < kf2->frame().size(); ++i) {
    if (kf2->frame().map_point(i)) held.push_back(i);
  }
  const int a = held.front(), b = held.back();
  const auto pa = kf2->frame().map_point(a), pb = kf2->frame().map_point(b);
  ASSERT_GT((kf2->frame().uv(a) - kf2->frame().uv(b)).norm(), 50.0);
  s.map.erase_observation(pa, kf2->id());
  s.map.erase_observation(pb, kf2->id());
  s.map.add_observation(pa, *kf2, b);
  s.map.add_observation(pb, *kf2, a);
  const double before = mean_point_error(s);

  Config config;
  config.camera = plane_camera();
  config.orb = plane_orb();
  config.ba_iterations_robust = robust;
  config.ba_iterations_refine = refine;
  config.ba_use_ceres = use_ceres;
  const SE3 T0 = s.window.begin()->second->T_cw();
  const std::optional<LocalBaResult> r =
      local_bundle_adjustment(config, s.map, nullptr, *kf2, s.window);
  ASSERT_TRUE(r);
  EXPECT_TRUE(r->solved);
  EXPECT_EQ(r->local_keyframes, 3);
  EXPECT_EQ(r->fixed_keyframes, 1);  // the map's first keyframe, the gauge
  EXPECT_FALSE(r->object);
  EXPECT_EQ(s.window.begin()->second->T_cw().matrix(), T0.matrix());
  // The swapped pair are the outliers, and only a few others fall beyond chi2 5.991.
  EXPECT_FALSE(pa->observed_by(kf2->id()));
  EXPECT_FALSE(pb->observed_by(kf2->id()));
  EXPECT_GE(r->outliers, 2);
  EXPECT_LE(r->outliers, 2 + 0.05 * seen_thrice);
  const double after = mean_point_error(s);
  // Measured: 8.0 cm -> 1.7 cm, the floor of keypoints placed to a pixel (1.25 cm at 5 m).
  EXPECT_LT(after, 0.3 * before);
  EXPECT_LT((kf2->T_cw().translation() - pose_at(0.6).translation()).norm(), pose_bound);
  // A keyframe outside the window: nothing to do.
  std::map<long, std::shared_ptr<KeyFrame>> without = s.window;
  without.erase(kf2->id());
  EXPECT_FALSE(local_bundle_adjustment(config, s.map, nullptr, *kf2, without));
}

// The default, ORB-SLAM3's single robust round: the swapped pair still pulls kf2 through the
// Huber loss until it is erased (measured 7.9 mm from the truth).
TEST(LocalBundleAdjustment, BringsDisturbedPointsBackAndErasesMismatches) {
  const Config defaults;
  for (bool ceres : {false, true}) {
    check_disturbed_window(defaults.ba_iterations_robust, defaults.ba_iterations_refine, 0.01,
                           ceres);
  }
}

// ORB-SLAM2's second round without the outliers takes kf2 to within 2 mm.
TEST(LocalBundleAdjustment, ASecondRoundWithoutTheOutliersRefinesThePose) {
  for (bool ceres : {false, true}) check_disturbed_window(5, 10, 0.002, ceres);
}

// The disturbance of the test above without the swapped pair: points off by 5 cm, the newest
// keyframe 2 cm off along x.
std::shared_ptr<KeyFrame> disturbed(PlaneMap& s) {
  build(s);
  std::mt19937 rng(4);
  std::normal_distribution<double> noise(0.0, 0.05);
  for (const auto& [id, mp] : s.map.points()) {
    mp->set_p_w(mp->p_w() + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
  }
  const auto kf2 = s.window.rbegin()->second;
  kf2->set_T_cw(pose_at(0.62));
  return kf2;
}

class LocalBundleAdjustmentSolvers : public ::testing::TestWithParam<bool> {};

TEST_P(LocalBundleAdjustmentSolvers, SharingTheMapGivesTheSameResultAndAnAbortStopsIt) {
  Config config;
  config.ba_use_ceres = GetParam();
  config.camera = plane_camera();
  config.orb = plane_orb();
  PlaneMap alone, shared, aborted;
  const auto kf_alone = disturbed(alone), kf_shared = disturbed(shared);
  const auto kf_aborted = disturbed(aborted);
  std::mutex map_mutex;
  std::unique_lock<std::mutex> lock(map_mutex);
  std::atomic<bool> abort{false};
  MapSharing sharing;
  sharing.map_lock = &lock;
  sharing.abort = &abort;

  // Thread mode solves the same problem (its copies, without the lock): the same numbers.
  const auto a = local_bundle_adjustment(config, alone.map, nullptr, *kf_alone, alone.window);
  const auto b =
      local_bundle_adjustment(config, shared.map, nullptr, *kf_shared, shared.window, &sharing);
  ASSERT_TRUE(a && b);
  EXPECT_TRUE(lock.owns_lock());  // taken again for the write-back
  EXPECT_FALSE(b->aborted);
  EXPECT_EQ(kf_alone->T_cw().matrix(), kf_shared->T_cw().matrix());
  EXPECT_EQ(a->outliers, b->outliers);
  EXPECT_LT((kf_shared->T_cw().translation() - pose_at(0.6).translation()).norm(), 0.002);

  // A newer keyframe queued before the solve: the solve stops after its iteration 0, so nothing
  // moves, the second round is skipped, and the result says so.
  abort.store(true);
  std::map<long, Eigen::Vector3d> before;
  for (const auto& [id, mp] : aborted.map.points()) before[id] = mp->p_w();
  const auto c = local_bundle_adjustment(config, aborted.map, nullptr, *kf_aborted,
                                         aborted.window, &sharing);
  ASSERT_TRUE(c);
  EXPECT_TRUE(c->aborted);
  EXPECT_TRUE(c->solved);
  EXPECT_FALSE(c->discarded);
  EXPECT_TRUE(lock.owns_lock());
  EXPECT_NEAR((kf_aborted->T_cw().translation() - pose_at(0.6).translation()).norm(), 0.02,
              1e-9);
  for (const auto& [id, mp] : aborted.map.points()) EXPECT_EQ(mp->p_w(), before.at(id)) << id;
}

INSTANTIATE_TEST_SUITE_P(BuiltInAndCeres, LocalBundleAdjustmentSolvers, ::testing::Bool());

// The two solvers on the same window: the same outliers, and poses and points that agree to
// rounding (the solvers' own comparison: test_schur_bundle_problem.cc).
TEST(LocalBundleAdjustment, TheBuiltInSolverGivesCeresResult) {
  PlaneMap ours, ceres;
  const auto kf_ours = disturbed(ours), kf_ceres = disturbed(ceres);
  Config config;
  config.camera = plane_camera();
  config.orb = plane_orb();
  const auto a = local_bundle_adjustment(config, ours.map, nullptr, *kf_ours, ours.window);
  config.ba_use_ceres = true;
  const auto b = local_bundle_adjustment(config, ceres.map, nullptr, *kf_ceres, ceres.window);
  ASSERT_TRUE(a && b);
  EXPECT_EQ(a->outliers, b->outliers);
  EXPECT_LT((kf_ours->T_cw().matrix() - kf_ceres->T_cw().matrix()).cwiseAbs().maxCoeff(), 1e-9);
  double worst = 0.0;
  for (const auto& [id, mp] : ours.map.points()) {
    worst = std::max(worst, (mp->p_w() - ceres.map.point(id)->p_w()).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(worst, 1e-7);
}

}  // namespace
}  // namespace motslam
