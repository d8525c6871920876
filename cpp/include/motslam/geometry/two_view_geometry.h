#pragma once

// Two-view geometry of matched pixels, as ORB-SLAM's TwoViewReconstruction computes it:
// Hartley normalisation, the DLT homography and eight-point fundamental matrix, their
// symmetric transfer scores, the decompositions of a homography (Faugeras) and of an essential
// matrix into motion hypotheses, the triangulation check of a hypothesis (CheckRT), and a
// Sampson-error refinement of the motion. Conventions: x2 ~ H21 x1, x2^T F21 x1 = 0, and a
// motion maps reference-camera points into the current camera, p_cur = R p_ref + t.

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include "motslam/geometry/camera.h"

namespace motslam {
namespace two_view {

/// One motion hypothesis: p_cur = R p_ref + t (|t| = 1), and for a homography the plane normal
/// n in the reference frame (zero for an essential-matrix hypothesis).
struct MotionHypothesis {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  Eigen::Vector3d n = Eigen::Vector3d::Zero();
};

/// Hartley normalisation: T moves the points' centroid to the origin and scales their mean
/// distance from it to sqrt(2). Writes the normalised points to *normalised (if not null).
Eigen::Matrix3d hartley_normalisation(const std::vector<Eigen::Vector2d>& points,
                                      std::vector<Eigen::Vector2d>* normalised);

/// DLT homography (x2 ~ H x1) from >= 4 correspondences, via SVD; no normalisation inside.
Eigen::Matrix3d homography_dlt(const std::vector<Eigen::Vector2d>& x1,
                               const std::vector<Eigen::Vector2d>& x2);

/// Eight-point fundamental matrix (x2^T F x1 = 0) from >= 8 correspondences, via SVD, with rank 2
/// enforced; no normalisation inside.
Eigen::Matrix3d fundamental_dlt(const std::vector<Eigen::Vector2d>& x1,
                                const std::vector<Eigen::Vector2d>& x2);

/// The homography in pixels (x2 ~ H x1) from points normalised by T1 and T2
/// (hartley_normalisation): T2^-1 homography_dlt(n1, n2) T1; nothing when it is not finite or
/// singular.
std::optional<Eigen::Matrix3d> homography_from_normalised(const std::vector<Eigen::Vector2d>& n1,
                                                          const std::vector<Eigen::Vector2d>& n2,
                                                          const Eigen::Matrix3d& T1,
                                                          const Eigen::Matrix3d& T2);

/// The fundamental matrix in pixels (x2^T F x1 = 0) from normalised points: T2^T
/// fundamental_dlt(n1, n2) T1; nothing when it is not finite.
std::optional<Eigen::Matrix3d> fundamental_from_normalised(const std::vector<Eigen::Vector2d>& n1,
                                                           const std::vector<Eigen::Vector2d>& n2,
                                                           const Eigen::Matrix3d& T1,
                                                           const Eigen::Matrix3d& T2);

/// ORB-SLAM's homography score: for each match the transfer errors |x1 - H^-1 x2|^2 and
/// |x2 - H x1|^2, divided by its variance (inv_sigma2[i]), each adds (5.991 - chi2) when under
/// 5.991; a match is an inlier when both are. H21: x2 ~ H21 x1.
double homography_score(const Eigen::Matrix3d& H21, const std::vector<Eigen::Vector2d>& x1,
                        const std::vector<Eigen::Vector2d>& x2,
                        const std::vector<double>& inv_sigma2, std::vector<std::uint8_t>* inliers);

/// ORB-SLAM's fundamental score: squared distances of x2 to the epipolar line F21 x1 and of x1
/// to x2^T F21, divided by the variance; a match is an inlier when both are under 3.841 and
/// each adds (5.991 - chi2).
double fundamental_score(const Eigen::Matrix3d& F21, const std::vector<Eigen::Vector2d>& x1,
                         const std::vector<Eigen::Vector2d>& x2,
                         const std::vector<double>& inv_sigma2,
                         std::vector<std::uint8_t>* inliers);

/// Faugeras' decomposition of a calibrated homography A = K^-1 H K: the 8 (R, t, n) hypotheses
/// (4 for d' = +d2, 4 for d' = -d2), t normalised, n with n_z > 0. Returns false (and no
/// hypotheses) when two singular values of A are equal within a relative 1e-5.
bool decompose_homography(const Eigen::Matrix3d& A, std::vector<MotionHypothesis>* hypotheses);

/// The 4 (R, t) hypotheses of an essential matrix: (R1, t), (R1, -t), (R2, t), (R2, -t).
std::array<MotionHypothesis, 4> decompose_essential(const Eigen::Matrix3d& E);

/// ORB-SLAM's CheckRT for a motion hypothesis p_cur = R p_ref + t: which inlier matches
/// triangulate in front of both cameras with a reprojection error under 2 sigma in both views.
struct HypothesisCheck {
  int n_good = 0;            ///< matches counted for the hypothesis
  double parallax_deg = 0.0;  ///< the 51st largest parallax of the good matches (or the least)
  std::vector<Eigen::Vector3d> points;     ///< reference frame; NaN unless triangulated
  std::vector<std::uint8_t> triangulated;  ///< good and with parallax cosine < 0.99998
  std::vector<std::uint8_t> good;          ///< counted in n_good
};

/// Triangulates the matches flagged in `inliers` (pixels x1 in the reference camera, x2 in the
/// current one, variances sigma2) under (R, t). Points too far to tell their side (parallax
/// cosine >= 0.99998) count as good without being triangulated, as in ORB-SLAM.
HypothesisCheck check_motion(const PinholeCamera& camera, const Eigen::Matrix3d& R,
                             const Eigen::Vector3d& t, const std::vector<Eigen::Vector2d>& x1,
                             const std::vector<Eigen::Vector2d>& x2,
                             const std::vector<double>& sigma2,
                             const std::vector<std::uint8_t>& inliers);

/// Not in ORB-SLAM (its global BA follows): Levenberg-Marquardt on the Huber-weighted Sampson
/// error (pixels at the focal length, over sigma) of the matches flagged in `use`, over R (3) and
/// the direction of t (2), from (*R, *t); *t comes back unit. Fewer than 8 matches: unchanged.
void refine_motion(const PinholeCamera& camera, const std::vector<Eigen::Vector2d>& x1,
                   const std::vector<Eigen::Vector2d>& x2, const std::vector<double>& sigma2,
                   const std::vector<std::uint8_t>& use, Eigen::Matrix3d* R, Eigen::Vector3d* t);

}  // namespace two_view
}  // namespace motslam
