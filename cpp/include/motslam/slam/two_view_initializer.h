#pragma once

// Monocular two-view initialisation as ORB-SLAM does it (TwoViewReconstruction): a homography
// and a fundamental matrix are fitted in parallel RANSAC loops over the same random 8-point
// sets, scored with the symmetric transfer scores, one of them is selected by the ratio
// S_H / (S_H + S_F), the motion hypotheses of that model (8 for H, 4 for F) are triangulated
// and checked, and only a clear winner is accepted.
//
// Frames: the reference frame is the world (T_rw = identity); the result's T_cw maps reference
// camera points into the current camera. Pixel correspondences are x_cur ~ H_cr x_ref and
// x_cur^T F_cr x_ref = 0.
//
// Scale: a monocular pair fixes the motion up to scale only. On success the translation and the
// points are divided by the median depth (reference-camera z) of the triangulated points, so the
// median scene depth is 1, as ORB-SLAM's monocular initialisation does. A caller that has depth
// (or any metric cue) rescales the map afterwards; median_depth reports the factor used.

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <cstdint>
#include <string>
#include <vector>

#include "motslam/features/orb_matcher.h"
#include "motslam/geometry/camera.h"
#include "motslam/geometry/se3.h"
#include "motslam/geometry/two_view_geometry.h"

namespace motslam {

/// Settings of TwoViewInitializer (ORB-SLAM's values; the H/F threshold is ORB-SLAM2's 0.40).
struct TwoViewParams {
  int max_iterations = 200;  ///< RANSAC iterations, shared by H and F (>= 1)
  std::uint64_t seed = 0;    ///< seed of the 8-point sets (deterministic std::mt19937_64)
  double sigma = 1.0;        ///< pixel standard deviation when no per-match variance is given
  double homography_ratio = 0.40;  ///< select H when S_H / (S_H + S_F) > this, else F
  double min_parallax_deg = 1.0;   ///< the winner's parallax (see TwoViewResult) must reach this
  int min_triangulated = 50;       ///< the winner must have more good points than this
  double min_good_fraction = 0.9;  ///< ... and more than this fraction of the model's inliers
  /// H: the second-best hypothesis must have fewer than this fraction of the best's good points.
  double max_second_ratio_h = 0.75;
  /// F: a hypothesis with more than this fraction of the best's good points is "similar"; the
  /// best must be the only similar one.
  double similar_ratio_f = 0.7;
  int min_matches = 100;  ///< fewer matches fail at once (ORB-SLAM asks for 100); at least 8
  bool parallel = true;   ///< run the H and F loops in two threads (same result either way)
  /// Polish the models and the motion (not in ORB-SLAM, whose global BA follows the
  /// initialisation): after RANSAC each model is refitted (linear DLT) on its inliers while its
  /// score improves, and the accepted motion (R, t) minimises the Huber-weighted Sampson error of
  /// the winner's good matches (Levenberg-Marquardt) before the points are triangulated again;
  /// the refined motion is kept unless it loses more than 5 % of the good points. The H/F
  /// selection uses the minimal-set RANSAC scores either way (ORB-SLAM's S_H and S_F); the
  /// hypothesis tests run on the refitted model and its inliers.
  bool refine = true;
};

/// Which model explained the pair.
enum class TwoViewModel { kNone = 0, kHomography, kFundamental };

/// Outcome of TwoViewInitializer::initialize.
enum class TwoViewStatus {
  kOk = 0,
  kTooFewMatches,       ///< fewer than max(min_matches, 8) matches
  kDegenerate,          ///< no model could be fitted / decomposed (e.g. repeated singular values)
  kLowParallax,         ///< the best hypothesis has less than min_parallax_deg of parallax
  kTooFewTriangulated,  ///< the best hypothesis has too few good points
  kAmbiguous,           ///< no clear winner among the motion hypotheses
};

/// A short English name ("ok", "too few matches", ...).
const char* to_string(TwoViewStatus status);
const char* to_string(TwoViewModel model);

/// Result of a two-view initialisation. Per-match vectors follow the input order.
struct TwoViewResult {
  TwoViewStatus status = TwoViewStatus::kTooFewMatches;
  std::string message;  ///< a sentence explaining the status, with the numbers behind it
  TwoViewModel model = TwoViewModel::kNone;  ///< the selected model (set once scored)
  double score_h = 0.0, score_f = 0.0;       ///< best minimal-set RANSAC scores
  double ratio_h = 0.0;                      ///< S_H / (S_H + S_F)
  Eigen::Matrix3d H_cr = Eigen::Matrix3d::Zero();  ///< homography (pixels, ref -> cur), refitted
  Eigen::Matrix3d F_cr = Eigen::Matrix3d::Zero();  ///< fundamental matrix (pixels), refitted
  std::vector<std::uint8_t> inliers;  ///< inliers of the selected model
  int n_inliers = 0;
  /// Pose of the current camera, world = reference camera; translation scaled so the median
  /// depth is 1 (valid when ok()).
  SE3 T_cw;
  /// Triangulated points in the reference (world) frame at the normalised scale; NaN where
  /// !triangulated[i].
  std::vector<Eigen::Vector3d> points_w;
  /// Matches that became points: model inliers in front of both cameras, reprojection error
  /// under 2 sigma in both views, parallax cosine < 0.99998 (about 0.36 degrees).
  std::vector<std::uint8_t> triangulated;
  int n_triangulated = 0;
  /// The best hypothesis' parallax in degrees: the 51st largest over its good points (or the
  /// smallest when there are fewer), ORB-SLAM's robust parallax.
  double parallax_deg = 0.0;
  int best_good = 0, second_good = 0;  ///< good points of the best and second hypotheses
  double median_depth = 0.0;  ///< median reference depth before normalisation (t = 1 units)

  bool ok() const { return status == TwoViewStatus::kOk; }
};

/// ORB-SLAM's monocular two-view initialiser. Deterministic for a given seed; holds only its
/// settings and camera, so one instance may serve several threads.
class TwoViewInitializer {
 public:
  /// Throws std::invalid_argument naming the setting unless max_iterations >= 1, sigma > 0,
  /// 0 <= homography_ratio <= 1, min_matches >= 8, min_triangulated >= 0 and the fractions are in
  /// [0, 1].
  TwoViewInitializer(const PinholeCamera& camera, const TwoViewParams& params = TwoViewParams());

  /// Initialises from matched pixels (level-0 px) uv_ref[i] <-> uv_cur[i]. `sigma2`, when not
  /// empty, gives each match's pixel variance (px^2, e.g. the level_sigma2 of the coarser of its
  /// two octaves); it scales the model and reprojection thresholds. Throws
  /// std::invalid_argument when the sizes differ.
  TwoViewResult initialize(const std::vector<Eigen::Vector2d>& uv_ref,
                           const std::vector<Eigen::Vector2d>& uv_cur,
                           const std::vector<double>& sigma2 = {}) const;

  /// The same from keypoints and matches (query indexes keypoints_ref, train keypoints_cur).
  /// When `level_sigma2` (OrbExtractor::level_sigma2()) is given, a match's variance is that of
  /// the coarser octave of its two keypoints; otherwise params.sigma^2 (ORB-SLAM uses 1). Throws
  /// std::invalid_argument for an index out of range or an octave beyond level_sigma2.
  TwoViewResult initialize(const std::vector<cv::KeyPoint>& keypoints_ref,
                           const std::vector<cv::KeyPoint>& keypoints_cur,
                           const std::vector<DescriptorMatch>& matches,
                           const std::vector<double>& level_sigma2 = {}) const;

  const PinholeCamera& camera() const { return camera_; }
  const TwoViewParams& params() const { return params_; }

 private:
  PinholeCamera camera_;
  TwoViewParams params_;
};

}  // namespace motslam
