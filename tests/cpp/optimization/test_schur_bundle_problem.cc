// The built-in Schur-complement solver (bundle_problem.h) against Ceres' DENSE_SCHUR, its
// reference, on random bundle problems with every residual kind the local BA builds:
// monocular and stereo reprojections of world points, object reprojections through a camera
// and an object pose, the pose priors, constant poses, the Huber loss and outliers.

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <memory>
#include <random>
#include <stdexcept>
#include <vector>

#include "motslam/geometry/camera.h"
#include "motslam/geometry/se3.h"
#include "motslam/optimization/bundle_problem.h"
#include "motslam/optimization/depth_reprojection_error.h"
#include "motslam/optimization/object_reprojection_error.h"
#include "motslam/optimization/pose_prior.h"
#include "motslam/optimization/reprojection_error.h"
#include "motslam/optimization/se3_manifold.h"

namespace motslam {
namespace {

PinholeCamera kitti() { return PinholeCamera(718.856, 718.856, 607.19, 185.22, 1241, 376); }

SE3 jitter(const SE3& T, double metres, double radians, std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  SE3::Tangent xi;
  xi << metres * n(rng), metres * n(rng), metres * n(rng), radians * n(rng), radians * n(rng),
      radians * n(rng);
  return T * SE3::exp(xi);
}

// Cameras driving along z, world points ahead of them, and (with objects) two objects whose
// points are seen through each camera's pose and the object's pose at that camera.
struct Scene {
  std::vector<SE3> T_cw;                    // per camera
  std::vector<Eigen::Vector3d> p_w;         // world points
  std::vector<std::vector<SE3>> T_wo;       // per object, per camera
  std::vector<std::vector<Eigen::Vector3d>> p_o;  // per object
  // Each cost function with its block indices: a pose slot, a point slot, and for an object
  // residual the object pose slot.
  struct Term {
    std::unique_ptr<ceres::CostFunction> cost;
    std::vector<int> poses;  // pose slots, in the cost function's order before the point
    int point = -1;
    bool robust = true;
    double huber = 0.0;
  };
  std::vector<Term> terms;
  std::vector<double> poses, points;  // the start: truth disturbed
  std::vector<int> constant;          // pose slots held
};

Scene make_scene(unsigned seed, bool objects, bool priors, double outliers) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> pixel(0.0, 1.0);
  const PinholeCamera cam = kitti();
  Scene s;
  constexpr int kCameras = 8;
  for (int c = 0; c < kCameras; ++c) {
    s.T_cw.push_back(SE3(SO3::exp(Eigen::Vector3d(0.0, 0.01 * c, 0.0)),
                         Eigen::Vector3d(0.05 * c, 0.0, -1.5 * c)));
  }
  for (int i = 0; i < 300; ++i) {
    s.p_w.emplace_back(-15.0 + 30.0 * u(rng), -3.0 + 5.0 * u(rng), 12.0 + 40.0 * u(rng));
  }
  const int n_objects = objects ? 2 : 0;
  for (int k = 0; k < n_objects; ++k) {
    std::vector<SE3> track;
    for (int c = 0; c < kCameras; ++c) {
      track.push_back(SE3(SO3::exp(Eigen::Vector3d(0.0, 0.3 + 0.02 * c, 0.0)),
                          Eigen::Vector3d(-3.0 + 6.0 * k, 0.5, 15.0 + 8.0 * k + 1.0 * c)));
    }
    s.T_wo.push_back(track);
    std::vector<Eigen::Vector3d> pts;
    for (int i = 0; i < 40; ++i) {
      pts.emplace_back(-1.0 + 2.0 * u(rng), -0.7 + 1.4 * u(rng), -2.0 + 4.0 * u(rng));
    }
    s.p_o.push_back(pts);
  }
  // Pose slots: cameras, then each object's poses; point slots: world, then object points.
  const int n_world = static_cast<int>(s.p_w.size());
  auto object_pose_slot = [&](int k, int c) { return kCameras + k * kCameras + c; };
  auto object_point_slot = [&](int k, int i) { return n_world + k * 40 + i; };
  const int n_poses = kCameras + n_objects * kCameras;
  s.poses.resize(7 * static_cast<size_t>(n_poses));
  s.points.resize(3 * static_cast<size_t>(n_world + 40 * n_objects));
  auto measured = [&](const Eigen::Vector3d& p_c) {
    Eigen::Vector2d uv = cam.project(p_c) + Eigen::Vector2d(pixel(rng), pixel(rng));
    if (u(rng) < outliers) uv += Eigen::Vector2d(40.0 * pixel(rng), 40.0 * pixel(rng));
    return uv;
  };
  const double bf = cam.fx() * 0.54;
  // A world point seen once, or with only the short baselines of far points, has a direction
  // that the data hardly fix, where two solvers may end far apart: each one is seen at least
  // twice, the first time with its depth.
  for (int i = 0; i < n_world; ++i) {
    std::vector<int> seen_by;
    for (int c = 0; c < kCameras; ++c) {
      const Eigen::Vector3d p_c = s.T_cw[static_cast<size_t>(c)] * s.p_w[static_cast<size_t>(i)];
      if (p_c.z() > 1.0 && cam.in_image(cam.project(p_c)) && u(rng) > 0.4) seen_by.push_back(c);
    }
    if (seen_by.size() < 2) continue;
    for (int c : seen_by) {
      const Eigen::Vector3d p_c = s.T_cw[static_cast<size_t>(c)] * s.p_w[static_cast<size_t>(i)];
      Scene::Term t;
      const Eigen::Vector2d uv = measured(p_c);
      const double inv_sigma = 1.0 / std::pow(1.2, static_cast<int>(4.0 * u(rng)));
      if (c == seen_by.front() || u(rng) < 0.3) {
        const double depth = p_c.z() * (1.0 + 0.01 * pixel(rng));
        t.cost.reset(DepthReprojectionError::Create(cam, uv, depth, bf, inv_sigma));
        t.huber = std::sqrt(7.815);
      } else {
        t.cost.reset(ReprojectionError::Create(cam, uv, inv_sigma));
        t.huber = std::sqrt(5.991);
      }
      t.poses.push_back(c);
      t.point = i;
      s.terms.push_back(std::move(t));
    }
  }
  for (int k = 0; k < n_objects; ++k) {
    for (int c = 0; c < kCameras; ++c) {
      const SE3 T_co = s.T_cw[static_cast<size_t>(c)] * s.T_wo[static_cast<size_t>(k)][static_cast<size_t>(c)];
      for (int i = 0; i < 40; ++i) {
        const Eigen::Vector3d p_c = T_co * s.p_o[static_cast<size_t>(k)][static_cast<size_t>(i)];
        // Every other camera sees each object point, so that each is seen at least four times.
        if (p_c.z() < 1.0 || !cam.in_image(cam.project(p_c)) || (i + c) % 2 == 1) continue;
        Scene::Term t;
        t.cost.reset(ObjectReprojectionError::Create(cam, measured(p_c)));
        t.huber = std::sqrt(5.991);
        t.poses = std::vector<int>{c, object_pose_slot(k, c)};
        t.point = object_point_slot(k, i);
        s.terms.push_back(std::move(t));
      }
      if (priors) {
        Scene::Term t;
        const SE3 det = jitter(s.T_wo[static_cast<size_t>(k)][static_cast<size_t>(c)], 0.1, 0.02, rng);
        t.cost.reset(SE3PriorError::Create(det, pose_sqrt_information(0.3, 0.05)));
        t.poses.push_back(object_pose_slot(k, c));
        t.robust = false;
        s.terms.push_back(std::move(t));
        if (c >= 2) {
          Scene::Term v;
          v.cost.reset(ConstantVelocityError::Create(pose_sqrt_information(0.5, 0.1)));
          v.poses = std::vector<int>{object_pose_slot(k, c - 2), object_pose_slot(k, c - 1),
                                     object_pose_slot(k, c)};
          v.robust = false;
          s.terms.push_back(std::move(v));
        }
      }
    }
  }
  // The start: poses and points disturbed; the first two cameras and each object's first pose
  // held, as the local BA holds its gauge and its fixed keyframes.
  for (int c = 0; c < kCameras; ++c) {
    const SE3 T = c < 2 ? s.T_cw[static_cast<size_t>(c)] : jitter(s.T_cw[static_cast<size_t>(c)], 0.05, 0.005, rng);
    SE3Manifold::to_params(T, &s.poses[7 * static_cast<size_t>(c)]);
  }
  s.constant = {0, 1};
  for (int k = 0; k < n_objects; ++k) {
    for (int c = 0; c < kCameras; ++c) {
      const SE3 T = jitter(s.T_wo[static_cast<size_t>(k)][static_cast<size_t>(c)], c == 0 ? 0.0 : 0.1, c == 0 ? 0.0 : 0.01, rng);
      SE3Manifold::to_params(T, &s.poses[7 * static_cast<size_t>(object_pose_slot(k, c))]);
    }
    s.constant.push_back(object_pose_slot(k, 0));
  }
  std::normal_distribution<double> metres(0.0, 0.2);
  for (int i = 0; i < n_world; ++i) {
    Eigen::Map<Eigen::Vector3d>(&s.points[3 * static_cast<size_t>(i)]) =
        s.p_w[static_cast<size_t>(i)] + Eigen::Vector3d(metres(rng), metres(rng), metres(rng));
  }
  for (int k = 0; k < n_objects; ++k) {
    for (int i = 0; i < 40; ++i) {
      Eigen::Map<Eigen::Vector3d>(&s.points[3 * static_cast<size_t>(object_point_slot(k, i))]) =
          s.p_o[static_cast<size_t>(k)][static_cast<size_t>(i)] +
          0.2 * Eigen::Vector3d(metres(rng), metres(rng), metres(rng));
    }
  }
  return s;
}

struct Solved {
  std::vector<double> poses, points;
  BundleSolveSummary summary;
};

Solved solve(const Scene& s, bool ceres, bool robust, const BundleSolveOptions& options) {
  Solved out{s.poses, s.points, {}};
  const int n_poses = static_cast<int>(out.poses.size() / 7);
  const int n_points = static_cast<int>(out.points.size() / 3);
  auto problem = ceres ? make_ceres_bundle_problem(out.poses.data(), n_poses, out.points.data(), n_points)
                       : make_schur_bundle_problem(out.poses.data(), n_poses, out.points.data(), n_points);
  for (int slot : s.constant) problem->set_constant(&out.poses[7 * static_cast<size_t>(slot)]);
  for (const Scene::Term& t : s.terms) {
    std::vector<double*> blocks;
    for (int p : t.poses) blocks.push_back(&out.poses[7 * static_cast<size_t>(p)]);
    const double huber = robust && t.robust ? t.huber : 0.0;
    if (t.point >= 0) {
      double* point = &out.points[3 * static_cast<size_t>(t.point)];
      if (blocks.size() == 1) problem->add_residual(t.cost.get(), huber, {blocks[0], point});
      else problem->add_residual(t.cost.get(), huber, {blocks[0], blocks[1], point});
    } else if (blocks.size() == 1) {
      problem->add_residual(t.cost.get(), huber, {blocks[0]});
    } else {
      problem->add_residual(t.cost.get(), huber, {blocks[0], blocks[1], blocks[2]});
    }
  }
  out.summary = problem->solve(options);
  return out;
}

double max_gap(const std::vector<double>& a, const std::vector<double>& b) {
  double gap = 0.0;
  for (size_t i = 0; i < a.size(); ++i) gap = std::max(gap, std::abs(a[i] - b[i]));
  return gap;
}

TEST(SchurBundleProblem, FollowsCeresDenseSchur) {
  struct Case {
    bool objects, priors, robust;
    double outliers, function_tolerance;
    int iterations;
  };
  const Case cases[] = {{false, false, true, 0.05, 1e-6, 10}, {false, false, false, 0.0, 1e-6, 10},
                        {true, false, true, 0.05, 1e-3, 10},  {true, true, true, 0.05, 1e-6, 10},
                        {true, false, true, 0.05, 1e-6, 5},    {true, true, false, 0.0, 1e-9, 30}};
  double worst_pose = 0.0, worst_point = 0.0, worst_cost = 0.0;
  int residuals = 0;
  for (unsigned seed = 0; seed < 3; ++seed) {
    for (const Case& c : cases) {
      const Scene s = make_scene(10 + seed, c.objects, c.priors, c.outliers);
      residuals = std::max(residuals, static_cast<int>(s.terms.size()));
      BundleSolveOptions options;
      options.max_iterations = c.iterations;
      options.function_tolerance = c.function_tolerance;
      const Solved ours = solve(s, false, c.robust, options);
      const Solved ceres = solve(s, true, c.robust, options);
      SCOPED_TRACE("seed " + std::to_string(seed) + ", objects " + std::to_string(c.objects) +
                   ", priors " + std::to_string(c.priors) + ", robust " + std::to_string(c.robust));
      EXPECT_EQ(ours.summary.iterations, ceres.summary.iterations);
      EXPECT_FALSE(ours.summary.aborted);
      EXPECT_NEAR(ours.summary.initial_cost, ceres.summary.initial_cost,
                  1e-12 * ceres.summary.initial_cost);
      EXPECT_LT(ceres.summary.final_cost, 0.8 * ceres.summary.initial_cost);
      worst_cost = std::max(worst_cost, std::abs(ours.summary.final_cost - ceres.summary.final_cost) /
                                            ceres.summary.final_cost);
      worst_pose = std::max(worst_pose, max_gap(ours.poses, ceres.poses));
      worst_point = std::max(worst_point, max_gap(ours.points, ceres.points));
      std::printf("DBG seed %u obj %d pri %d rob %d it %d/%d cost %.6g/%.6g init %.6g gap %.2e %.2e\n", seed, c.objects, c.priors, c.robust, ours.summary.iterations, ceres.summary.iterations, ours.summary.final_cost, ceres.summary.final_cost, ceres.summary.initial_cost, max_gap(ours.poses, ceres.poses), max_gap(ours.points, ceres.points));
    }
  }
  std::printf("[bundle] built-in against Ceres over 18 problems (up to %d residuals): poses at "
              "most %.2e apart, points %.2e, final costs %.2e (relative)\n",
              residuals, worst_pose, worst_point, worst_cost);
  EXPECT_LT(worst_pose, 1e-9);
  // A monocular object's points are fixed along their rays only by its few keyframes' parallax,
  // so rounding moves them most: measured up to 1e-4 m, on points 15-25 m away.
  EXPECT_LT(worst_point, 1e-3);
  EXPECT_LT(worst_cost, 1e-10);
}

double worst_camera_centre_error(const Scene& s, const std::vector<double>& poses) {
  double worst = 0.0;
  for (size_t c = 2; c < s.T_cw.size(); ++c) {  // the first two are held
    const Eigen::Vector3d truth = s.T_cw[c].inverse().translation();
    worst = std::max(
        worst, (SE3Manifold::from_params(&poses[7 * c]).inverse().translation() - truth).norm());
  }
  return worst;
}

// Against the truth: with 5 % outliers, the Huber loss takes the cameras about as close as the
// solve without outliers does (the noise's floor in this geometry), and plain least squares
// does not.
TEST(SchurBundleProblem, TheHuberLossRecoversTheCamerasThroughOutliers) {
  const BundleSolveOptions options;
  const Scene clean = make_scene(3, false, false, 0.0), dirty = make_scene(3, false, false, 0.05);
  const double start = worst_camera_centre_error(dirty, dirty.poses);
  const double floor = worst_camera_centre_error(clean, solve(clean, false, false, options).poses);
  const double robust = worst_camera_centre_error(dirty, solve(dirty, false, true, options).poses);
  const double plain = worst_camera_centre_error(dirty, solve(dirty, false, false, options).poses);
  std::printf("[bundle] camera centres at most %.3f m off at the start; solved: %.4f m without "
              "outliers, %.4f m with them (Huber), %.4f m (plain)\n",
              start, floor, robust, plain);
  EXPECT_LT(robust, 1.5 * floor);  // measured 0.030 and 0.040 m
  EXPECT_LT(robust, 0.5 * start);
  EXPECT_GT(plain, 3.0 * robust);  // measured 0.179 m
}

TEST(SchurBundleProblem, AnAbortBeforeTheFirstStepMovesNothing) {
  const Scene s = make_scene(4, true, false, 0.05);
  std::atomic<bool> abort{true};
  BundleSolveOptions options;
  options.abort = &abort;
  for (bool ceres : {false, true}) {
    const Solved out = solve(s, ceres, true, options);
    EXPECT_TRUE(out.summary.aborted);
    EXPECT_EQ(out.summary.iterations, 1);
    EXPECT_EQ(out.poses, s.poses);
    EXPECT_EQ(out.points, s.points);
  }
}

TEST(SchurBundleProblem, RejectsBlocksOutsideItsArrays) {
  std::vector<double> poses(14, 0.0), points(6, 0.0), elsewhere(7, 0.0);
  poses[3] = poses[10] = elsewhere[3] = 1.0;
  auto problem = make_schur_bundle_problem(poses.data(), 2, points.data(), 2);
  const std::unique_ptr<ceres::CostFunction> cost(
      ReprojectionError::Create(kitti(), Eigen::Vector2d(600, 180)));
  EXPECT_THROW(problem->add_residual(cost.get(), 0.0, {elsewhere.data(), points.data()}),
               std::invalid_argument);
  EXPECT_THROW(problem->add_residual(cost.get(), 0.0, {poses.data() + 3, points.data()}),
               std::invalid_argument);  // inside the array, not at a block's start
  EXPECT_THROW(problem->add_residual(cost.get(), 0.0, {points.data(), poses.data()}),
               std::invalid_argument);  // sizes 3 and 7 where the cost takes 7 and 3
  EXPECT_THROW(problem->add_residual(cost.get(), 0.0, {poses.data()}), std::invalid_argument);
  EXPECT_THROW(problem->set_constant(points.data()), std::invalid_argument);
  EXPECT_EQ(problem->num_residuals(), 0);
  problem->add_residual(cost.get(), 0.0, {poses.data() + 7, points.data() + 3});
  EXPECT_TRUE(problem->has_block(poses.data() + 7));
  EXPECT_FALSE(problem->has_block(poses.data()));
  EXPECT_EQ(problem->num_residuals(), 1);
}

}  // namespace
}  // namespace motslam
