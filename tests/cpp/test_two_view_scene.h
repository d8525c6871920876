#pragma once

// Synthetic two-view scenes for the initialiser and triangulation tests.

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "motslam/geometry/camera.h"
#include "motslam/geometry/se3.h"
#include "motslam/geometry/so3.h"

namespace motslam::testing {

constexpr double kPi = 3.14159265358979323846;

/// Matched pixels of points seen by a reference camera (identity) and a current camera T_cw.
struct TwoViewScene {
  std::vector<Eigen::Vector3d> points_w;  ///< ground-truth points (reference frame)
  std::vector<Eigen::Vector2d> uv_ref, uv_cur;
  std::vector<bool> outlier;  ///< matches whose current pixel was replaced by a random one
};

inline double rotation_error_deg(const Eigen::Matrix3d& R_est, const Eigen::Matrix3d& R_true) {
  const double c = std::clamp(((R_est * R_true.transpose()).trace() - 1.0) / 2.0, -1.0, 1.0);
  return std::acos(c) * 180.0 / kPi;
}

inline double direction_error_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const double c = std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0);
  return std::acos(c) * 180.0 / kPi;
}

/// Projects `points_w` into both cameras, keeps those in front of both and inside both images,
/// adds Gaussian pixel noise (sigma_px) and replaces a fraction `outlier_fraction` of the current
/// pixels by uniform random ones. Deterministic for a seed.
inline TwoViewScene make_scene(const PinholeCamera& camera, const SE3& T_cw,
                               const std::vector<Eigen::Vector3d>& points_w, double sigma_px,
                               double outlier_fraction, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, sigma_px);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  TwoViewScene scene;
  for (const Eigen::Vector3d& p : points_w) {
    const Eigen::Vector3d p_c = T_cw * p;
    if (p.z() <= 0.1 || p_c.z() <= 0.1) continue;
    const Eigen::Vector2d a = camera.project(p), b = camera.project(p_c);
    if (!camera.in_image(a) || !camera.in_image(b)) continue;
    scene.points_w.push_back(p);
    scene.uv_ref.push_back(a + Eigen::Vector2d(noise(rng), noise(rng)));
    Eigen::Vector2d b_noisy = b + Eigen::Vector2d(noise(rng), noise(rng));
    const bool out = unit(rng) < outlier_fraction;
    if (out) b_noisy = {unit(rng) * camera.width(), unit(rng) * camera.height()};
    scene.uv_cur.push_back(b_noisy);
    scene.outlier.push_back(out);
  }
  return scene;
}

/// The camera of the two-view tests (640 x 480, f = 500 px).
inline PinholeCamera two_view_camera() {
  return PinholeCamera(500.0, 500.0, 320.0, 240.0, 640, 480);
}

/// A general 3D scene, 6 m deep, seen before and after a 1 m sideways/forward step with a
/// few degrees of rotation.
inline SE3 general_motion() {
  return SE3(SO3::exp(Eigen::Vector3d(0.02, -0.04, 0.01)), Eigen::Vector3d(-0.9, 0.05, -0.4));
}

/// A tilted plane at about 6 m, seen after a 1 m sideways step by a camera that turns towards
/// it, so the overlap covers both sides of the image. (With the overlap on one side only, the
/// second physically valid motion of the homography keeps most points in front of both cameras
/// and ORB-SLAM's clear-winner test rightly refuses to choose.)
inline SE3 planar_motion() {
  return SE3(SO3::exp(Eigen::Vector3d(-0.01, -0.16, 0.02)), Eigen::Vector3d(-1.0, 0.1, 0.0));
}

/// n points uniform in the box [x0, x1] x [y0, y1] x [z0, z1] (reference frame).
inline std::vector<Eigen::Vector3d> random_box(int n, const Eigen::Vector3d& lo,
                                               const Eigen::Vector3d& hi, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<Eigen::Vector3d> out;
  for (int i = 0; i < n; ++i) {
    out.emplace_back(lo.x() + unit(rng) * (hi.x() - lo.x()), lo.y() + unit(rng) * (hi.y() - lo.y()),
                     lo.z() + unit(rng) * (hi.z() - lo.z()));
  }
  return out;
}

}  // namespace motslam::testing
