#pragma once

// Two-view triangulation of one point and the checks ORB-SLAM's local mapping applies to a new
// map point (LocalMapping::CreateNewMapPoints): ray parallax, positive depth in both views,
// reprojection error and scale consistency. Each check is a small pure function; check_new_point
// chains them in ORB-SLAM's order.
//
// Notation: T_cw maps world points into a camera (p_c = T_cw * p_w); a normalised coordinate xn
// is (x / z, y / z) of a camera-frame point, i.e. K^-1 (u, v, 1) without its last entry.

#include <Eigen/Core>

#include <optional>

#include "motslam/geometry/camera.h"
#include "motslam/geometry/chi_square.h"
#include "motslam/geometry/se3.h"

namespace motslam {

/// ORB-SLAM's bound on the cosine of the angle between the two viewing rays of a new background
/// point (about 1.15 degrees): rays more parallel than this are not triangulated.
constexpr double kMaxParallaxCosine = 0.9998;
/// ORB-SLAM's scale-consistency slack: the distance ratio may differ from the octave-scale ratio
/// by this factor times the pyramid scale factor (1.5 * 1.2 by default).
constexpr double kScaleConsistencySlack = 1.5;

/// Linear (DLT) triangulation of one point seen at normalised coordinates xn1 in camera 1 (pose
/// T_c1w) and xn2 in camera 2 (pose T_c2w): the homogeneous least-squares solution of
/// xn * (P.row(2) X) - P.row(0..1) X = 0 with P = [R | t] of each view, by SVD. Returns the
/// world point, or nothing when the solution is at infinity (|w| below 1e-12 of the vector's
/// norm) or not finite. No depth or parallax check is done here.
std::optional<Eigen::Vector3d> triangulate_dlt(const SE3& T_c1w, const SE3& T_c2w,
                                               const Eigen::Vector2d& xn1,
                                               const Eigen::Vector2d& xn2);

/// Cosine of the angle between the viewing rays of xn1 (camera 1) and xn2 (camera 2) expressed
/// in the world frame (R_wc * (xn, 1)). Independent of any triangulated point; ORB-SLAM tests it
/// before triangulating.
double ray_parallax_cosine(const SE3& T_c1w, const SE3& T_c2w, const Eigen::Vector2d& xn1,
                           const Eigen::Vector2d& xn2);

/// Cosine of the angle at point p_w between the directions to the two camera centres c1_w and
/// c2_w (world frame). Returns 1 when p_w coincides with a centre.
double point_parallax_cosine(const Eigen::Vector3d& p_w, const Eigen::Vector3d& c1_w,
                             const Eigen::Vector3d& c2_w);

/// The parallax of a stereo-like observation, i.e. the cosine of the angle a baseline `baseline`
/// subtends at depth `depth`: cos(2 * atan2(baseline / 2, depth)). A monocular system that has a
/// depth map may use the depth sensor's (or the estimated depth's) equivalent baseline here.
double stereo_parallax_cosine(double baseline, double depth);

/// ORB-SLAM's parallax test for a monocular background point: 0 < cos_rays < max_cosine (the rays
/// are neither opposed nor too parallel).
inline bool parallax_ok(double cos_rays, double max_cosine = kMaxParallaxCosine) {
  return cos_rays > 0.0 && cos_rays < max_cosine;
}

/// The stereo-like variant: triangulate from the two rays only when they give more parallax than
/// the depth measurement would (cos_rays < cos_stereo, the smaller stereo cosine of the two
/// views) and they are not opposed (cos_rays > 0).
inline bool parallax_ok_with_depth(double cos_rays, double cos_stereo) {
  return cos_rays > 0.0 && cos_rays < cos_stereo;
}

/// True when p_w lies in front of the camera T_cw (camera-frame z > 0).
inline bool in_front(const SE3& T_cw, const Eigen::Vector3d& p_w) {
  return (T_cw * p_w).z() > 0.0;
}

/// Squared pixel reprojection error of p_w in camera (T_cw, camera) against the observed pixel
/// uv, divided by the observation's variance sigma2 (px^2, e.g. OrbExtractor::level_sigma2()
/// of its octave): a chi-square variable with 2 degrees of freedom. +inf when p_w is not in
/// front of the camera.
double reprojection_chi2(const PinholeCamera& camera, const SE3& T_cw, const Eigen::Vector3d& p_w,
                         const Eigen::Vector2d& uv, double sigma2);

/// reprojection_chi2(...) <= chi2_threshold (ORB-SLAM: 5.991 for each view).
inline bool reprojection_ok(const PinholeCamera& camera, const SE3& T_cw,
                            const Eigen::Vector3d& p_w, const Eigen::Vector2d& uv, double sigma2,
                            double chi2_threshold = kChi2TwoDof) {
  return reprojection_chi2(camera, T_cw, p_w, uv, sigma2) <= chi2_threshold;
}

/// ORB-SLAM's scale-consistency test. dist1, dist2: distances from the point to camera centres 1
/// and 2; scale1, scale2: the pyramid scale factors (scale_factor^octave) of the two keypoints;
/// ratio_factor: kScaleConsistencySlack * the pyramid scale factor (1.8 for 1.2). With
/// ratio_dist = dist2 / dist1 and ratio_octave = scale1 / scale2, the point passes when
/// ratio_octave / ratio_factor <= ratio_dist <= ratio_octave * ratio_factor. False when a
/// distance is not positive.
bool scale_consistent(double dist1, double dist2, double scale1, double scale2,
                      double ratio_factor);

/// One observation of a candidate point.
struct TriangulationView {
  SE3 T_cw;                                      ///< pose of the observing camera
  Eigen::Vector2d uv = Eigen::Vector2d::Zero();  ///< observed pixel, level-0 px
  double sigma2 = 1.0;  ///< variance of uv in px^2 (level_sigma2 of the keypoint's octave)
  double scale = 1.0;   ///< scale_factor^octave of the keypoint
  /// Parallax cosine of a depth measurement of this observation (stereo_parallax_cosine); > 1
  /// (the default) when the observation has no depth.
  double cos_stereo = 2.0;
};

/// Settings of check_new_point.
struct TriangulationParams {
  double max_parallax_cosine = kMaxParallaxCosine;  ///< monocular parallax bound
  double chi2_threshold = kChi2TwoDof;              ///< per-view reprojection bound
  double ratio_factor = kScaleConsistencySlack * 1.2;  ///< scale-consistency slack
};

/// Why check_new_point accepted or rejected a candidate.
enum class PointCheck {
  kOk = 0,
  kLowParallax,        ///< rays too parallel (or opposed)
  kNotTriangulable,    ///< the DLT solution is at infinity or not finite
  kBehindCamera,       ///< non-positive depth in one of the views
  kReprojection,       ///< reprojection chi-square above the bound in one of the views
  kScaleInconsistent,  ///< distance ratio inconsistent with the octave-scale ratio
};

/// A short English name of a PointCheck ("ok", "low parallax", ...).
const char* to_string(PointCheck check);

/// ORB-SLAM's new-point pipeline for one match seen by two keyframes with the same camera:
/// parallax test (parallax_ok, or parallax_ok_with_depth when either view has a depth, i.e.
/// min(cos_stereo) <= 1), DLT triangulation, positive depth in both views, reprojection chi-square
/// in both views, scale consistency. Writes the world point to *p_w (if not null) when the result
/// is kOk, and leaves it untouched otherwise. When the rays fail the parallax test but a view
/// has a depth, ORB-SLAM builds the point from that depth instead: that is the caller's choice.
PointCheck check_new_point(const PinholeCamera& camera, const TriangulationView& view1,
                           const TriangulationView& view2,
                           const TriangulationParams& params = TriangulationParams(),
                           Eigen::Vector3d* p_w = nullptr);

/// Normalised coordinates (x / z, y / z) of pixel uv: ((u - cx) / fx, (v - cy) / fy).
inline Eigen::Vector2d normalised_coordinates(const PinholeCamera& camera,
                                              const Eigen::Vector2d& uv) {
  return {(uv.x() - camera.cx()) / camera.fx(), (uv.y() - camera.cy()) / camera.fy()};
}

}  // namespace motslam
