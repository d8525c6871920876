// Pose-only optimisation (ORB-SLAM's PoseOptimization in Ceres) on synthetic correspondences
// with gross outliers, and a two-keyframe bundle adjustment with the foreground residual.

#include <gtest/gtest.h>

#include <chrono>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include <ceres/ceres.h>

#include "motslam/features/orb_extractor.h"
#include "motslam/optimization/object_reprojection_error.h"
#include "motslam/optimization/pose_optimizer.h"
#include "motslam/optimization/reprojection_error.h"
#include "motslam/optimization/se3_manifold.h"

namespace motslam {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

PinholeCamera kitti() { return PinholeCamera(721.5377, 721.5377, 609.5593, 172.854, 1242, 375); }

double translation_error(const SE3& a, const SE3& b) {
  return (a.inverse() * b).translation().norm();
}
double rotation_error_deg(const SE3& a, const SE3& b) {
  return (a.so3().inverse() * b.so3()).log().norm() / kDeg;
}

// T * exp([v, omega]) with |v| = dt metres and |omega| = dr radians in random directions.
SE3 perturb(const SE3& T, double dt, double dr, std::mt19937& rng) {
  std::normal_distribution<double> n01;
  const Eigen::Vector3d v(n01(rng), n01(rng), n01(rng));
  const Eigen::Vector3d w(n01(rng), n01(rng), n01(rng));
  SE3::Tangent xi;
  xi << dt * v.normalized(), dr * w.normalized();
  return T * SE3::exp(xi);
}

struct Scene {
  SE3 T_cw;
  std::vector<PoseCorrespondence> corr;
  std::vector<bool> is_outlier;
};

// n points 4-60 m in front of a KITTI camera, keypoint octaves 0-7 (scale 1.2), pixel noise of
// sigma = 1.2^octave px (1 px at octave 0); a fraction of them replaced by gross outliers, a
// random pixel at least 20 sigma from the true projection.
Scene make_scene(int n, double outlier_fraction, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::normal_distribution<double> n01;
  std::uniform_int_distribution<int> octave(0, 7);
  const PinholeCamera cam = kitti();
  Scene s;
  s.T_cw = SE3::exp((SE3::Tangent() << 3.0, -0.5, 12.0, 0.05, 0.6, -0.02).finished());
  const SE3 T_wc = s.T_cw.inverse();
  for (int i = 0; i < n; ++i) {
    const double z = 4.0 + 56.0 * u01(rng);
    const Eigen::Vector2d uv_true(cam.width() * u01(rng), cam.height() * u01(rng));
    const Eigen::Vector3d p_w = T_wc * cam.unproject(uv_true, z);
    const int oct = octave(rng);
    const double sigma = std::pow(1.2, oct);
    PoseCorrespondence c;
    c.p_w = p_w;
    c.inv_sigma2 = octave_inv_sigma2(oct);
    const bool outlier = u01(rng) < outlier_fraction;
    if (outlier) {
      do {
        c.uv = Eigen::Vector2d(cam.width() * u01(rng), cam.height() * u01(rng));
      } while ((c.uv - uv_true).norm() < 20.0 * sigma);
    } else {
      c.uv = uv_true + sigma * Eigen::Vector2d(n01(rng), n01(rng));
    }
    s.corr.push_back(c);
    s.is_outlier.push_back(outlier);
  }
  return s;
}

struct FlagStats {
  double precision, recall;  // of the outlier flags
};

FlagStats flag_stats(const Scene& s, const PoseOptimizationResult& r) {
  int tp = 0, fp = 0, fn = 0;
  for (size_t i = 0; i < s.corr.size(); ++i) {
    const bool flagged = !r.inlier[i];
    tp += flagged && s.is_outlier[i];
    fp += flagged && !s.is_outlier[i];
    fn += !flagged && s.is_outlier[i];
  }
  return {tp / double(tp + fp), tp / double(tp + fn)};
}

TEST(PoseOptimizer, RecoversPoseAndFlagsOutliers) {
  for (unsigned seed : {1u, 2u, 3u}) {
    const Scene s = make_scene(300, 0.2, seed);
    std::mt19937 rng(100 + seed);
    const SE3 init = perturb(s.T_cw, 0.3, 3.0 * kDeg, rng);
    const PoseOptimizer opt(kitti());
    const PoseOptimizationResult r = opt.optimize(init, s.corr);
    ASSERT_TRUE(r.success);
    EXPECT_EQ(r.passes_run, 4);
    const double et = translation_error(s.T_cw, r.T_cw);
    const double er = rotation_error_deg(s.T_cw, r.T_cw);
    const FlagStats f = flag_stats(s, r);
    std::printf("[pose] seed %u: %d inliers of %zu, error %.4f m %.4f deg, outlier flags "
                "precision %.3f recall %.3f, %d iterations\n",
                seed, r.num_inliers, s.corr.size(), et, er, f.precision, f.recall, r.iterations);
    EXPECT_LT(et, 0.03);
    EXPECT_LT(er, 0.1);
    // Every gross outlier is flagged; about 5 % of the inliers fall beyond chi2 5.991 by
    // construction (the 95 % quantile), so precision is ~ 0.2 / (0.2 + 0.8 * 0.05) ~ 0.83.
    EXPECT_GE(f.recall, 0.99);
    EXPECT_GE(f.precision, 0.75);
    int count = 0;
    for (bool b : r.inlier) count += b;
    EXPECT_EQ(count, r.num_inliers);
  }
}

// Without the outlier passes (one pass, no Huber) the same data give a much worse pose: the
// robust passes are what does the work.
TEST(PoseOptimizer, PlainLeastSquaresIsWorse) {
  const Scene s = make_scene(300, 0.2, 4);
  std::mt19937 rng(7);
  const SE3 init = perturb(s.T_cw, 0.3, 3.0 * kDeg, rng);
  PoseOptimizerOptions plain;
  plain.passes = 1;
  plain.robust_passes = 0;
  const PoseOptimizationResult r_plain = PoseOptimizer(kitti(), plain).optimize(init, s.corr);
  const PoseOptimizationResult r = PoseOptimizer(kitti()).optimize(init, s.corr);
  ASSERT_TRUE(r_plain.success && r.success);
  EXPECT_GT(translation_error(s.T_cw, r_plain.T_cw), 3.0 * translation_error(s.T_cw, r.T_cw));
}

TEST(PoseOptimizer, ContinuingPassesAndAutoDiffAgree) {
  const Scene s = make_scene(200, 0.2, 5);
  std::mt19937 rng(8);
  const SE3 init = perturb(s.T_cw, 0.3, 3.0 * kDeg, rng);
  PoseOptimizerOptions cont;
  cont.reset_each_pass = false;
  PoseOptimizerOptions ad;
  ad.use_ceres = true;
  ad.use_autodiff = true;
  const PoseOptimizationResult a = PoseOptimizer(kitti()).optimize(init, s.corr);
  const PoseOptimizationResult b = PoseOptimizer(kitti(), cont).optimize(init, s.corr);
  const PoseOptimizationResult c = PoseOptimizer(kitti(), ad).optimize(init, s.corr);
  EXPECT_LT(translation_error(s.T_cw, b.T_cw), 0.03);
  EXPECT_LT(translation_error(a.T_cw, c.T_cw), 1e-9);
  EXPECT_EQ(a.inlier, c.inlier);
  // Deterministic: the same call twice gives the same bits.
  const PoseOptimizationResult a2 = PoseOptimizer(kitti()).optimize(init, s.corr);
  EXPECT_EQ(a.T_cw.matrix(), a2.T_cw.matrix());
}

// Outliers are re-tested every pass: with a single LM iteration per pass (continuing, not
// restarting) the first pass leaves the pose off and flags true inliers, which come back later.
TEST(PoseOptimizer, FlaggedCorrespondencesComeBack) {
  const Scene s = make_scene(300, 0.2, 11);
  std::mt19937 rng(12);
  const SE3 init = perturb(s.T_cw, 0.3, 3.0 * kDeg, rng);
  PoseOptimizerOptions o;
  o.iterations_per_pass = 1;
  o.reset_each_pass = false;
  o.passes = 1;
  const PoseOptimizationResult first = PoseOptimizer(kitti(), o).optimize(init, s.corr);
  o.passes = 8;
  o.robust_passes = 7;
  const PoseOptimizationResult last = PoseOptimizer(kitti(), o).optimize(init, s.corr);
  ASSERT_TRUE(first.success && last.success);
  int came_back = 0;
  for (size_t i = 0; i < s.corr.size(); ++i) came_back += !first.inlier[i] && last.inlier[i];
  std::printf("[pose] after one iteration %d inliers, after eight passes %d (%d came back)\n",
              first.num_inliers, last.num_inliers, came_back);
  EXPECT_GT(came_back, 10);
  EXPECT_LT(translation_error(s.T_cw, last.T_cw), 0.03);
  EXPECT_GE(flag_stats(s, last).recall, 0.99);
}

TEST(PoseOptimizer, TooFewCorrespondencesAndBadInput) {
  const Scene s = make_scene(8, 0.0, 6);
  const PoseOptimizationResult r = PoseOptimizer(kitti()).optimize(s.T_cw, s.corr);
  EXPECT_FALSE(r.success);
  EXPECT_EQ(r.num_inliers, 0);
  EXPECT_EQ(r.T_cw.matrix(), s.T_cw.matrix());
  EXPECT_EQ(r.inlier, std::vector<bool>(8, false));
  std::vector<PoseCorrespondence> bad = make_scene(20, 0.0, 6).corr;
  bad[3].inv_sigma2 = 0.0;
  EXPECT_THROW(PoseOptimizer(kitti()).optimize(s.T_cw, bad), std::invalid_argument);
  PoseOptimizerOptions o;
  o.passes = 0;
  EXPECT_THROW(PoseOptimizer(kitti(), o), std::invalid_argument);
}

// The built-in solver against Ceres on the same passes (the reference: the same residuals,
// manifold and step rules), over settings that exercise the robust and plain passes, the
// iteration cap, continuing passes and a start far off.
TEST(PoseOptimizer, BuiltInSolverMatchesCeres) {
  struct Case {
    int n;
    double outliers, dt, dr_deg;
    int passes, robust, iterations;
    bool reset;
  };
  const Case cases[] = {{300, 0.2, 0.3, 3.0, 4, 3, 10, true},  {1000, 0.3, 1.0, 8.0, 4, 3, 10, true},
                        {200, 0.0, 0.1, 1.0, 1, 0, 10, true},  {300, 0.2, 0.3, 3.0, 8, 7, 1, false},
                        {500, 0.1, 2.0, 15.0, 4, 4, 30, true}, {60, 0.2, 0.3, 3.0, 4, 3, 3, false}};
  double worst_t = 0.0, worst_r = 0.0;
  for (unsigned seed = 0; seed < 4; ++seed) {
    for (const Case& c : cases) {
      const Scene s = make_scene(c.n, c.outliers, 40 + seed);
      std::mt19937 rng(80 + seed);
      const SE3 init = perturb(s.T_cw, c.dt, c.dr_deg * kDeg, rng);
      PoseOptimizerOptions o;
      o.passes = c.passes;
      o.robust_passes = c.robust;
      o.iterations_per_pass = c.iterations;
      o.reset_each_pass = c.reset;
      const PoseOptimizationResult ours = PoseOptimizer(kitti(), o).optimize(init, s.corr);
      o.use_ceres = true;
      const PoseOptimizationResult ceres = PoseOptimizer(kitti(), o).optimize(init, s.corr);
      SCOPED_TRACE("seed " + std::to_string(seed) + ", n " + std::to_string(c.n));
      ASSERT_EQ(ours.success, ceres.success);
      EXPECT_EQ(ours.inlier, ceres.inlier);
      EXPECT_EQ(ours.passes_run, ceres.passes_run);
      EXPECT_EQ(ours.iterations, ceres.iterations);
      worst_t = std::max(worst_t, translation_error(ours.T_cw, ceres.T_cw));
      worst_r = std::max(worst_r, rotation_error_deg(ours.T_cw, ceres.T_cw));
    }
  }
  std::printf("[pose] built-in against Ceres over 24 problems: at most %.2e m, %.2e deg apart\n",
              worst_t, worst_r);
  EXPECT_LT(worst_t, 1e-10);  // measured 2.5e-15 m, 1.3e-14 deg: rounding only
  EXPECT_LT(worst_r, 1e-9);
}

// 1000 correspondences, as in tracking: accuracy, and the time of the built-in solver against
// Ceres with analytic and automatic Jacobians (printed).
TEST(PoseOptimizer, ThousandCorrespondences) {
  const Scene s = make_scene(1000, 0.2, 9);
  std::mt19937 rng(10);
  const SE3 init = perturb(s.T_cw, 0.3, 3.0 * kDeg, rng);
  for (const char* solver : {"built-in", "ceres, analytic", "ceres, autodiff"}) {
    PoseOptimizerOptions o;
    o.use_ceres = solver[0] == 'c';
    o.use_autodiff = std::string(solver) == "ceres, autodiff";
    const PoseOptimizer opt(kitti(), o);
    PoseOptimizationResult r;
    double ms = 1e30;  // the best of 5 runs: the machine is shared
    for (int i = 0; i < 5; ++i) {
      const auto t0 = std::chrono::steady_clock::now();
      r = opt.optimize(init, s.corr);
      ms = std::min(ms, std::chrono::duration<double, std::milli>(
                            std::chrono::steady_clock::now() - t0)
                            .count());
    }
    const FlagStats f = flag_stats(s, r);
    std::printf("[timing] PoseOptimizer 1000 correspondences (%s): %.2f ms, %d iterations, "
                "error %.4f m %.4f deg, precision %.3f recall %.3f\n",
                solver, ms, r.iterations, translation_error(s.T_cw, r.T_cw),
                rotation_error_deg(s.T_cw, r.T_cw), f.precision, f.recall);
    EXPECT_LT(translation_error(s.T_cw, r.T_cw), 0.02);
    EXPECT_LT(rotation_error_deg(s.T_cw, r.T_cw), 0.05);
    EXPECT_GE(f.recall, 0.99);
  }
}

// Two keyframes see a car-sized object crossing the view and a static background. Keyframe 1
// is fixed (the gauge of the world), keyframe 2 free; the background points are known (held
// constant); the object's pose at each keyframe and its points (object frame) are free, except
// kAnchors points held constant (as if lifted from depth) that fix the gauge of the object
// frame, and its scale, which the other, monocular points cannot. From poses 0.3 m / 3 deg off
// and points 5 cm off, the bundle adjustment recovers the object poses.
struct ObjectBAErrors {
  double cam2_t, cam2_r_deg, obj_t[2], obj_r_deg[2], point_before, point_after;
  bool usable;
};

ObjectBAErrors run_two_keyframe_object_ba(double px_noise, unsigned seed) {
  constexpr size_t kAnchors = 8;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::normal_distribution<double> n01;
  const PinholeCamera cam = kitti();
  const SE3 T_cw1 = SE3();
  const SE3 T_cw2 =
      SE3::exp((SE3::Tangent() << 0.05, 0.0, -1.0, 0.0, 0.01, 0.0).finished());  // 1 m forward
  const SE3 T_wo1 = SE3(SO3::exp(Eigen::Vector3d(0.0, 0.3, 0.0)), Eigen::Vector3d(-2.0, 0.8, 12.0));
  // The object moves 2 m to the right and 0.5 m ahead, turning by 3 degrees.
  const SE3 T_wo2 = SE3(SO3::exp(Eigen::Vector3d(0.0, 0.05, 0.0)), Eigen::Vector3d(2.0, 0.0, 0.5)) *
                    T_wo1;

  // Background: 60 points 5-40 m away.
  std::vector<Eigen::Vector3d> bg;
  for (int i = 0; i < 60; ++i) bg.emplace_back(10.0 * u(rng), 2.0 * u(rng), 22.5 + 17.5 * u(rng));
  // Object: 40 points on a 4 x 1.5 x 1.8 m box's surface (approximately), object frame.
  std::vector<Eigen::Vector3d> obj;
  for (int i = 0; i < 40; ++i) {
    Eigen::Vector3d p(2.0 * u(rng), 0.75 * u(rng), 0.9 * u(rng));
    p(i % 3) = (i % 2 ? 1.0 : -1.0) * Eigen::Vector3d(2.0, 0.75, 0.9)(i % 3);
    obj.push_back(p);
  }

  const double w = 1.0 / std::max(px_noise, 0.5);  // inv_sigma of every observation
  const auto noisy = [&](const Eigen::Vector2d& uv) {
    return Eigen::Vector2d(uv + px_noise * Eigen::Vector2d(n01(rng), n01(rng)));
  };
  std::vector<double> x_cw1(7), x_cw2(7), x_wo1(7), x_wo2(7);
  SE3Manifold::to_params(T_cw1, x_cw1.data());
  SE3Manifold::to_params(perturb(T_cw2, 0.2, 2.0 * kDeg, rng), x_cw2.data());
  SE3Manifold::to_params(perturb(T_wo1, 0.3, 3.0 * kDeg, rng), x_wo1.data());
  SE3Manifold::to_params(perturb(T_wo2, 0.3, 3.0 * kDeg, rng), x_wo2.data());
  std::vector<Eigen::Vector3d> bg_est = bg, obj_est = obj;
  for (size_t i = kAnchors; i < obj_est.size(); ++i) {
    obj_est[i] += 0.05 * Eigen::Vector3d(n01(rng), n01(rng), n01(rng)) / std::sqrt(3.0);
  }

  ceres::Problem problem;
  for (double* x : {x_cw1.data(), x_cw2.data(), x_wo1.data(), x_wo2.data()}) {
    problem.AddParameterBlock(x, 7, new SE3Manifold);
  }
  problem.SetParameterBlockConstant(x_cw1.data());
  const double huber = std::sqrt(kChi2TwoDof);
  const SE3 T_cws[2] = {T_cw1, T_cw2};
  double* x_cws[2] = {x_cw1.data(), x_cw2.data()};
  double* x_wos[2] = {x_wo1.data(), x_wo2.data()};
  const SE3 T_wos[2] = {T_wo1, T_wo2};
  for (int k = 0; k < 2; ++k) {
    for (Eigen::Vector3d& p : bg_est) {
      problem.AddResidualBlock(
          ReprojectionError::Create(cam, noisy(cam.project(T_cws[k] * p)), w),
          new ceres::HuberLoss(huber), x_cws[k], p.data());
      problem.SetParameterBlockConstant(p.data());
    }
    for (size_t i = 0; i < obj.size(); ++i) {
      problem.AddResidualBlock(
          ObjectReprojectionError::Create(cam, noisy(cam.project(T_cws[k] * (T_wos[k] * obj[i]))),
                                          w),
          new ceres::HuberLoss(huber), x_cws[k], x_wos[k], obj_est[i].data());
    }
  }
  for (size_t i = 0; i < kAnchors; ++i) problem.SetParameterBlockConstant(obj_est[i].data());

  ObjectBAErrors e{};
  e.point_before = 0.0;
  for (size_t i = kAnchors; i < obj.size(); ++i) e.point_before += (obj_est[i] - obj[i]).norm();
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_SCHUR;
  options.max_num_iterations = 50;
  options.function_tolerance = 1e-12;
  options.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  e.usable = summary.IsSolutionUsable();
  e.point_after = 0.0;
  for (size_t i = kAnchors; i < obj.size(); ++i) e.point_after += (obj_est[i] - obj[i]).norm();
  e.point_before /= obj.size() - kAnchors;
  e.point_after /= obj.size() - kAnchors;
  const SE3 cw2 = SE3Manifold::from_params(x_cw2.data());
  e.cam2_t = translation_error(T_cw2, cw2);
  e.cam2_r_deg = rotation_error_deg(T_cw2, cw2);
  for (int k = 0; k < 2; ++k) {
    const SE3 wo = SE3Manifold::from_params(x_wos[k]);
    e.obj_t[k] = translation_error(T_wos[k], wo);
    e.obj_r_deg[k] = rotation_error_deg(T_wos[k], wo);
  }
  std::printf("[object BA] noise %.1f px seed %u: camera 2 %.4f m %.3f deg; object %.4f m %.3f deg "
              "and %.4f m %.3f deg; mean point error %.4f -> %.4f m; %d iterations\n",
              px_noise, seed, e.cam2_t, e.cam2_r_deg, e.obj_t[0], e.obj_r_deg[0], e.obj_t[1],
              e.obj_r_deg[1], e.point_before, e.point_after,
              summary.num_successful_steps + summary.num_unsuccessful_steps);
  return e;
}

TEST(ObjectBundleAdjustment, TwoKeyframesExactWithoutNoise) {
  const ObjectBAErrors e = run_two_keyframe_object_ba(0.0, 21);
  ASSERT_TRUE(e.usable);
  EXPECT_LT(e.cam2_t, 1e-6);
  for (int k = 0; k < 2; ++k) {
    EXPECT_LT(e.obj_t[k], 1e-6);
    EXPECT_LT(e.obj_r_deg[k], 1e-5);
  }
  EXPECT_LT(e.point_after, 1e-6);
}

// With 0.5 px noise the object poses come back from 0.3 m / 3 deg to a few cm / a few tenths of
// a degree (yaw at 12 m is the weakest direction), over several noise draws.
TEST(ObjectBundleAdjustment, TwoKeyframesRecoverObjectPosesFromNoise) {
  for (unsigned seed : {21u, 22u, 23u, 24u}) {
    const ObjectBAErrors e = run_two_keyframe_object_ba(0.5, seed);
    ASSERT_TRUE(e.usable);
    EXPECT_LT(e.cam2_t, 0.02);
    EXPECT_LT(e.cam2_r_deg, 0.1);
    for (int k = 0; k < 2; ++k) {
      EXPECT_LT(e.obj_t[k], 0.05);
      EXPECT_LT(e.obj_r_deg[k], 0.6);
    }
    // The free points are triangulated over the 2 m baseline (depth sigma ~ 3 cm at 12 m):
    // they stay near their start instead of drifting along their rays.
    EXPECT_LT(e.point_after, 0.08);
  }
}

}  // namespace
}  // namespace motslam
