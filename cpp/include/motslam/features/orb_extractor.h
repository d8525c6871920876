#pragma once

// ORB features as ORB-SLAM extracts them: a scale pyramid, FAST corners found cell by cell with
// a fallback threshold (fast_cells.h), a quadtree per level that spreads the keypoints over the image, the
// intensity-centroid orientation and steered BRIEF (rBRIEF) descriptors on the blurred level
// images.

#include <opencv2/core.hpp>

#include <memory>
#include <vector>

#include "motslam/features/worker_threads.h"

namespace motslam {

/// Settings of OrbExtractor (ORB-SLAM's defaults for KITTI-sized images).
struct OrbConfig {
  int n_features = 2000;      ///< keypoints wanted over all levels
  double scale_factor = 1.2;  ///< size ratio between two consecutive pyramid levels (> 1)
  int n_levels = 8;           ///< number of pyramid levels (>= 1)
  int ini_fast = 20;          ///< FAST threshold tried first in each cell
  int min_fast = 7;           ///< FAST threshold of a cell where ini_fast finds nothing
};

/// Information weight 1 / sigma^2 of a keypoint found at pyramid level `octave`, with
/// sigma = scale_factor^octave pixels (ORB-SLAM's mvInvLevelSigma2). Throws
/// std::invalid_argument unless octave >= 0 and scale_factor >= 1.
double octave_inv_sigma2(int octave, double scale_factor = 1.2);

/// Keypoints and their descriptors, level by level. keypoints[i]:
///  - .pt in level-0 pixels (u right, v down, centre of the top-left pixel at (0, 0)), mapped
///    from its level by level_to_image (exact for the bilinear pyramid; ORB-SLAM's
///    pt * 1.2^level is off by about 1 px at the top level);
///  - .octave the pyramid level it was found at;
///  - .angle the orientation in degrees in [0, 360), from the u axis towards the v axis;
///  - .response the FAST score;
///  - .size the patch diameter in level-0 pixels (31 * scale_factor^octave).
/// descriptors is N x 32 CV_8UC1, row i the 256-bit rBRIEF descriptor of keypoints[i].
struct OrbFeatures {
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
};

/// ORB-SLAM-style extractor. Deterministic: the same image and mask give the same output. The
/// object holds only its settings, so one instance may serve several threads.
class OrbExtractor {
 public:
  /// Radius of the circular patch of the orientation, in level pixels.
  static constexpr int kHalfPatchSize = 15;
  /// Diameter of the BRIEF patch, in level pixels.
  static constexpr int kPatchSize = 31;
  /// No keypoint lies closer than this to a level image's border (covers the rotated BRIEF
  /// pattern and the orientation patch).
  static constexpr int kEdgeThreshold = 19;
  /// Side of the cells where FAST runs with its own threshold, in level pixels.
  static constexpr int kCellSize = 30;

  /// Throws std::invalid_argument naming the setting unless n_features >= 1,
  /// scale_factor > 1, n_levels >= 1 and 1 <= min_fast <= ini_fast <= 255.
  explicit OrbExtractor(const OrbConfig& config = OrbConfig());

  /// Features of an 8-bit image (CV_8UC1 grey, or CV_8UC3 taken as RGB). `mask`, if not
  /// empty, is CV_8UC1 of the image's size: keypoints whose level-0 pixel has mask 0 are
  /// dropped before the distribution, so the budget goes elsewhere. Throws
  /// std::invalid_argument for an empty image, another type, or a mask of another size/type.
  OrbFeatures extract(const cv::Mat& image, const cv::Mat& mask = cv::Mat()) const;

  /// The grey pyramid of ORB-SLAM: level 0 the image, level l resized (bilinear) from level
  /// l - 1 to round(size / scale_factor^l).
  std::vector<cv::Mat> build_pyramid(const cv::Mat& grey) const;

  const OrbConfig& config() const { return config_; }
  /// scale_factor^l for l = 0..n_levels-1, the nominal size ratio of level l to level 0
  /// (level_to_image maps pixels exactly).
  const std::vector<double>& scale_factors() const { return scale_factors_; }
  /// 1 / scale_factors().
  const std::vector<double>& inv_scale_factors() const { return inv_scale_factors_; }
  /// scale_factors()^2: variance of a keypoint's position per level, in level-0 px^2.
  const std::vector<double>& level_sigma2() const { return level_sigma2_; }
  /// 1 / level_sigma2().
  const std::vector<double>& inv_level_sigma2() const { return inv_level_sigma2_; }
  /// The keypoint budget of each level: geometric with ratio 1 / scale_factor, summing to
  /// n_features (the last level takes the rest).
  const std::vector<int>& features_per_level() const { return features_per_level_; }

 private:
  /// The keypoints (in level-0 pixels) and descriptors of pyramid level `level` (image `img`)
  /// of an image of size `image_size`.
  OrbFeatures extract_level(int level, const cv::Mat& img, const cv::Mat& mask,
                            const cv::Size& image_size) const;

  OrbConfig config_;
  std::vector<double> scale_factors_, inv_scale_factors_, level_sigma2_, inv_level_sigma2_;
  std::vector<int> features_per_level_;
  // The levels' helper threads; copies of the extractor share them (one extract at a time
  // uses them, a concurrent one runs its levels alone).
  std::shared_ptr<WorkerThreads> workers_ = std::make_shared<WorkerThreads>();
};

/// The level-0 pixel of pixel `p` of a pyramid level of size `level_size` over an image of size
/// `image_size`: (p + 1/2) * image_size / level_size - 1/2 per axis, the pixel-centre mapping of
/// cv::resize's bilinear mode (exact for a chain of such resizes too).
cv::Point2f level_to_image(const cv::Point2f& p, const cv::Size& level_size,
                           const cv::Size& image_size);

/// rBRIEF descriptors (N x 32 CV_8UC1, row i for keypoints[i]) of keypoints given in the pixel
/// coordinates of `level_grey` (CV_8UC1), steered by their angles (degrees): the image is
/// blurred first (7x7 Gaussian, sigma 2, reflected border, as ORB-SLAM) and the standard
/// 256-pair ORB test pattern is rotated by each angle (OpenCV's ORB does the sampling). Throws
/// std::invalid_argument when a keypoint is not at least kEdgeThreshold pixels inside the
/// border (kEdgeThreshold <= u < cols - kEdgeThreshold, likewise v): nothing is dropped
/// silently.
cv::Mat compute_orb_descriptors(const cv::Mat& level_grey,
                                const std::vector<cv::KeyPoint>& keypoints);

/// Intensity-centroid orientation, in degrees in [0, 360), of the circular patch of radius
/// OrbExtractor::kHalfPatchSize centred on the integer pixel (u, v) of `grey` (CV_8UC1); the
/// patch must lie inside the image.
float intensity_centroid_angle(const cv::Mat& grey, int u, int v);

/// Spreads `candidates` (level pixels) inside the box [x0, x1) x [y0, y1) with ORB-SLAM's
/// quadtree: nodes are split in four until there are at least `target` of them or none holds
/// two keypoints, the most crowded first in the last round; each node keeps its strongest
/// response (the earlier candidate on ties). Returns at most `target` keypoints (when the last
/// split overshoots, the weakest of its children go), in the order of `candidates`.
/// Deterministic.
std::vector<cv::KeyPoint> distribute_quadtree(const std::vector<cv::KeyPoint>& candidates,
                                              float x0, float x1, float y0, float y1,
                                              int target);

}  // namespace motslam
