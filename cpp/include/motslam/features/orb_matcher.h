#pragma once

// Matching of 256-bit ORB descriptors as ORB-SLAM does it: Hamming distances, a grid over a
// frame's keypoints for radius queries, a search around predicted positions (projection
// search) and a brute-force matcher with a rotation-consistency check.

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <cstdint>
#include <optional>
#include <vector>

namespace motslam {

/// Bytes of an ORB descriptor.
constexpr int kOrbDescriptorBytes = 32;
/// ORB-SLAM's strict descriptor distance (initialisation, triangulation).
constexpr int kOrbThLow = 50;
/// ORB-SLAM's loose descriptor distance (projection search against the map).
constexpr int kOrbThHigh = 100;
/// Bins of the rotation-consistency histogram.
constexpr int kRotationHistogramBins = 30;

/// Number of differing bits of two 32-byte descriptors.
int hamming_distance(const std::uint8_t* a, const std::uint8_t* b);

/// Hamming distance of two descriptor rows (1 x 32 CV_8UC1 each).
inline int hamming_distance(const cv::Mat& a, const cv::Mat& b) {
  return hamming_distance(a.ptr<std::uint8_t>(), b.ptr<std::uint8_t>());
}

/// All distances between the rows of `a` (N x 32 CV_8UC1) and of `b` (M x 32 CV_8UC1) into
/// `out`, N x M CV_32SC1 (reallocated unless it already has that size and type). Throws
/// std::invalid_argument naming the argument for other shapes or types.
void hamming_distances(const cv::Mat& a, const cv::Mat& b, cv::Mat& out);

/// One correspondence: row `query` of the query side, keypoint `train` of the searched side.
struct DescriptorMatch {
  int query = -1;
  int train = -1;
  int distance = 0;
  bool operator==(const DescriptorMatch& o) const {
    return query == o.query && train == o.train && distance == o.distance;
  }
};

/// Keypoints bucketed into a regular grid over the image (ORB-SLAM's frame grid, 64 x 48 cells
/// by default) for radius queries that look at a few cells only. Keypoints outside the image are
/// kept in the nearest border cell, so a query finds exactly what a brute-force scan finds.
class KeypointGrid {
 public:
  /// Throws std::invalid_argument unless width, height, cols, rows >= 1.
  KeypointGrid(const std::vector<cv::KeyPoint>& keypoints, int width, int height, int cols = 64,
               int rows = 48);

  /// Indices, ascending, of the keypoints with |pt - (u, v)| <= radius (Euclidean, level-0
  /// pixels) and min_octave <= octave <= max_octave (a negative bound is no bound).
  std::vector<int> in_radius(double u, double v, double radius, int min_octave = -1,
                             int max_octave = -1) const;

  int size() const { return static_cast<int>(points_.size()); }
  /// Position and octave of keypoint i as stored.
  const Eigen::Vector2d& point(int i) const { return points_[i]; }
  int octave(int i) const { return octaves_[i]; }
  int cols() const { return cols_; }
  int rows() const { return rows_; }

 private:
  int cell_col(double u) const;
  int cell_row(double v) const;

  int width_, height_, cols_, rows_;
  double cell_w_, cell_h_;
  std::vector<Eigen::Vector2d> points_;
  std::vector<int> octaves_;
  // The cells in compressed rows (one allocation, not one per cell): cell k, row-major, holds
  // the keypoints cell_items_[cell_start_[k] .. cell_start_[k + 1]), in increasing index, and
  // cell_points_ / cell_octaves_ repeat their positions and octaves in that order, so that a
  // query reads memory in sequence.
  std::vector<int> cell_start_;
  std::vector<int> cell_items_;
  std::vector<Eigen::Vector2d> cell_points_;
  std::vector<int> cell_octaves_;
};

/// A predicted position of a query descriptor (a map point projected into the frame).
struct ProjectionQuery {
  Eigen::Vector2d uv = Eigen::Vector2d::Zero();  ///< predicted pixel, level-0 px
  double radius = 0.0;     ///< search radius, level-0 px (the caller scales it by the level)
  int predicted_octave = -1;  ///< expected pyramid level; -1: any level
};

/// Settings of match_by_projection.
struct ProjectionSearchParams {
  int max_distance = kOrbThHigh;  ///< accept only best distances <= this
  /// Reject when best > ratio * second best (second best taken among keypoints of the best's
  /// octave when ratio_same_octave_only, as ORB-SLAM; >= 1 disables the test).
  double ratio = 0.8;
  bool ratio_same_octave_only = true;
  /// With a predicted octave p, candidates have octave in [p - octaves_below, p + octaves_above].
  int octaves_below = 1;
  int octaves_above = 0;
  /// Each keypoint matched at most once: the lowest distance wins (the lower query on ties).
  bool unique_train = true;
};

/// For each query i (row i of `query_descriptors`, N x 32 CV_8UC1), the best keypoint of `grid`
/// (descriptors `train_descriptors`, rows in the grid's keypoint order) within the query's
/// radius and octave window that passes the distance and ratio tests. Keypoints with
/// `train_taken[j]` != 0 (if given, one entry per keypoint) are skipped. Returns the matches
/// sorted by query. Throws std::invalid_argument for inconsistent sizes.
///
/// Recipes: tracking against the map is ORB-SLAM's SearchByProjection with the defaults and
/// radius = th * scale_factor^predicted_octave; two-view initialisation (SearchForInitialization)
/// is a query per level-0 keypoint of frame 1 at its previous position, radius 100,
/// predicted_octave 0 with octaves_below = octaves_above = 0, max_distance kOrbThLow,
/// ratio 0.9, ratio_same_octave_only false, followed by filter_by_rotation.
std::vector<DescriptorMatch> match_by_projection(
    const std::vector<ProjectionQuery>& queries, const cv::Mat& query_descriptors,
    const KeypointGrid& grid, const cv::Mat& train_descriptors,
    const ProjectionSearchParams& params = ProjectionSearchParams(),
    const std::vector<std::uint8_t>* train_taken = nullptr);

/// One query of match_by_projection, its candidates given: the nearest of `candidates`
/// (keypoint indices of `grid`, rows of `train_descriptors`, ascending) to `descriptor` (32
/// bytes) that passes the distance and ratio tests of `params`, the first on ties; candidates
/// with `train_taken[j]` != 0 are skipped. Nothing when none passes. For callers that choose
/// their candidates otherwise than by radius and octave window; sizes are not checked.
std::optional<DescriptorMatch> best_projection_match(
    int query, const std::uint8_t* descriptor, const std::vector<int>& candidates,
    const KeypointGrid& grid, const cv::Mat& train_descriptors,
    const ProjectionSearchParams& params,
    const std::vector<std::uint8_t>* train_taken = nullptr);

/// Keeps, for each train index, the match of lowest distance (the lower query on ties); the
/// result is sorted by query.
std::vector<DescriptorMatch> unique_by_train(std::vector<DescriptorMatch> matches);

/// Settings of match_brute_force.
struct BruteForceParams {
  int max_distance = kOrbThLow;  ///< accept only best distances <= this
  double ratio = 0.8;            ///< accept only best < ratio * second best (>= 1: no test)
  bool check_orientation = true;  ///< keep only the rotation-consistent matches
  int histogram_bins = kRotationHistogramBins;
};

/// Matches every descriptor of set 1 against all of set 2 (N1 x 32 and N2 x 32 CV_8UC1):
/// nearest neighbour with the distance and ratio tests, each keypoint of set 2 used once
/// (lowest distance wins), then, when check_orientation, the rotation-consistency filter.
/// Keypoints supply the angles (one per descriptor row; may be empty when !check_orientation).
/// Returns the matches sorted by query (index in set 1); train indexes set 2.
std::vector<DescriptorMatch> match_brute_force(const cv::Mat& descriptors1,
                                               const std::vector<cv::KeyPoint>& keypoints1,
                                               const cv::Mat& descriptors2,
                                               const std::vector<cv::KeyPoint>& keypoints2,
                                               const BruteForceParams& params = BruteForceParams());

/// ORB-SLAM's rotation-consistency check: a histogram of angle(query) - angle(train) over
/// `bins` bins of 360 / bins degrees; the matches of the three fullest bins are kept, the
/// second and third only when they hold at least a tenth of the fullest. Keeps the order.
std::vector<DescriptorMatch> filter_by_rotation(const std::vector<DescriptorMatch>& matches,
                                                const std::vector<cv::KeyPoint>& query_keypoints,
                                                const std::vector<cv::KeyPoint>& train_keypoints,
                                                int bins = kRotationHistogramBins);

/// Settings of search_for_triangulation.
struct TriangulationSearchParams {
  int max_distance = kOrbThLow;  ///< accept only best distances <= this
  /// A pair is kept when its squared distance to the epipolar line is < this * sigma2 of the
  /// second keypoint's level (ORB-SLAM: 3.84, chi-square 95 % with 1 DoF).
  double epipolar_chi2 = 3.84;
  /// Second keypoints nearer the epipole than sqrt(this * scale) px are skipped (ORB-SLAM: 100).
  double min_epipole_distance2 = 100.0;
  bool check_orientation = true;
  double scale_factor = 1.2;  ///< pyramid scale factor (sigma2 = scale^(2 octave))
};

/// ORB-SLAM's SearchForTriangulation without a vocabulary: each keypoint candidates1[k] of view 1
/// is compared with every candidates2 keypoint of view 2 not matched yet; the nearest descriptor
/// (<= max_distance) that lies within the epipolar band of F21 (x2^T F21 x1 = 0, pixels) and not
/// next to the epipole `epipole2` (pixels in view 2) is taken, greedily in candidates1's order;
/// then the rotation check. query indexes keypoints1, train keypoints2. Sorted by query.
std::vector<DescriptorMatch> search_for_triangulation(
    const std::vector<cv::KeyPoint>& keypoints1, const cv::Mat& descriptors1,
    const std::vector<int>& candidates1, const std::vector<cv::KeyPoint>& keypoints2,
    const cv::Mat& descriptors2, const std::vector<int>& candidates2, const Eigen::Matrix3d& F21,
    const Eigen::Vector2d& epipole2,
    const TriangulationSearchParams& params = TriangulationSearchParams());

/// ORB-SLAM's representative descriptor of a map point: the index of the row of
/// `descriptors` (N x 32 CV_8UC1, one per observation) whose median Hamming distance to all
/// rows is least (the lower index on ties); -1 when there are no rows.
int most_distinctive_descriptor(const cv::Mat& descriptors);

/// ORB-SLAM's predicted pyramid level of a point seen at `distance` whose descriptor was taken
/// at level 0 from `max_distance` (= reference distance * scale_factor^reference level):
/// ceil(log(max_distance / distance) / log(scale_factor)), clamped to [0, n_levels - 1].
int predict_octave(double distance, double max_distance, double scale_factor, int n_levels);

}  // namespace motslam
