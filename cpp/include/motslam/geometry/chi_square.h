#pragma once

// Chi-square quantiles at 95 %: the outlier bounds ORB-SLAM puts on a squared residual divided
// by its variance, by the residual's degrees of freedom.

namespace motslam {

/// 1 degree of freedom: a point-to-line distance (an epipolar residual).
inline constexpr double kChi2OneDof = 3.841;
/// 2 degrees of freedom: a pixel residual (reprojection, homography transfer).
inline constexpr double kChi2TwoDof = 5.991;
/// 3 degrees of freedom: a pixel residual with a depth (the stereo-like reprojection).
inline constexpr double kChi2ThreeDof = 7.815;

}  // namespace motslam
