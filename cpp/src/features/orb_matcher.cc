#include "motslam/features/orb_matcher.h"

#include <algorithm>
#include <array>
#include <climits>
#include <cmath>
#include <cstring>
#include <optional>
#include <stdexcept>
#include <string>

#include "motslam/features/epipolar_band_grid.h"

namespace motslam {

namespace {

// Message as a literal: nothing is built unless the check fails (some run per match).
void require(bool ok, const char* message) {
  if (!ok) throw std::invalid_argument(message);
}

void require_descriptors(const cv::Mat& d, const char* name) {
  if (d.empty() || (d.type() == CV_8UC1 && d.cols == kOrbDescriptorBytes)) return;
  throw std::invalid_argument(std::string(name) + ": expected N x 32 CV_8UC1 descriptors, got " +
                              std::to_string(d.rows) + " x " + std::to_string(d.cols) +
                              " of type " + std::to_string(d.type()));
}

// Strips of the triangulation search's grid: narrower strips read fewer points outside the band
// but search more strips (timings in docs/experiments.md, "The extractor's helper threads, the
// triangulation search and the BA's bookkeeping").
constexpr double kTriangulationStripPx = 64.0;

}  // namespace

// Without -mpopcnt, x86-64 compilers turn __builtin_popcountll into a call to libgcc's software
// count, which took a tenth of a replay run's samples in perf. A popcnt clone, picked when the
// library loads, uses the instruction wherever the CPU has it; the portable build stays as is.
#if defined(__x86_64__) && defined(__GNUC__) && defined(__linux__) && !defined(__POPCNT__)
#define MOTSLAM_POPCNT_CLONES __attribute__((target_clones("popcnt", "default")))
#else
#define MOTSLAM_POPCNT_CLONES
#endif

MOTSLAM_POPCNT_CLONES int hamming_distance(const std::uint8_t* a, const std::uint8_t* b) {
  int bits = 0;
  for (int k = 0; k < kOrbDescriptorBytes; k += 8) {
    std::uint64_t x, y;
    std::memcpy(&x, a + k, 8);
    std::memcpy(&y, b + k, 8);
    bits += __builtin_popcountll(x ^ y);
  }
  return bits;
}

void hamming_distances(const cv::Mat& a, const cv::Mat& b, cv::Mat& out) {
  require_descriptors(a, "a");
  require_descriptors(b, "b");
  out.create(a.rows, b.rows, CV_32SC1);
  for (int i = 0; i < a.rows; ++i) {
    const std::uint8_t* ai = a.ptr<std::uint8_t>(i);
    int* o = out.ptr<int>(i);
    for (int j = 0; j < b.rows; ++j) o[j] = hamming_distance(ai, b.ptr<std::uint8_t>(j));
  }
}

std::vector<DescriptorMatch> unique_by_train(std::vector<DescriptorMatch> matches) {
  std::sort(matches.begin(), matches.end(), [](const DescriptorMatch& a, const DescriptorMatch& b) {
    if (a.train != b.train) return a.train < b.train;
    if (a.distance != b.distance) return a.distance < b.distance;
    return a.query < b.query;
  });
  std::vector<DescriptorMatch> out;
  for (const DescriptorMatch& m : matches) {
    if (out.empty() || out.back().train != m.train) out.push_back(m);
  }
  std::sort(out.begin(), out.end(),
            [](const DescriptorMatch& a, const DescriptorMatch& b) { return a.query < b.query; });
  return out;
}

KeypointGrid::KeypointGrid(const std::vector<cv::KeyPoint>& keypoints, int width, int height,
                           int cols, int rows)
    : width_(width), height_(height), cols_(cols), rows_(rows) {
  require(width >= 1 && height >= 1, "KeypointGrid: expected width, height >= 1");
  require(cols >= 1 && rows >= 1, "KeypointGrid: expected cols, rows >= 1");
  cell_w_ = static_cast<double>(width) / cols;
  cell_h_ = static_cast<double>(height) / rows;
  const std::size_t n = keypoints.size(), n_cells = static_cast<std::size_t>(cols) * rows;
  points_.reserve(n);
  octaves_.reserve(n);
  std::vector<int> cell_of(n);
  cell_start_.assign(n_cells + 1, 0);
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d p(keypoints[i].pt.x, keypoints[i].pt.y);
    points_.push_back(p);
    octaves_.push_back(keypoints[i].octave);
    cell_of[i] = cell_row(p.y()) * cols_ + cell_col(p.x());
    ++cell_start_[static_cast<std::size_t>(cell_of[i]) + 1];
  }
  for (std::size_t k = 0; k < n_cells; ++k) cell_start_[k + 1] += cell_start_[k];
  // A counting sort by cell; within a cell the keypoints keep increasing index.
  std::vector<int> fill(cell_start_.begin(), cell_start_.end() - 1);
  cell_items_.resize(n);
  cell_points_.resize(n);
  cell_octaves_.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const int slot = fill[static_cast<std::size_t>(cell_of[i])]++;
    cell_items_[slot] = static_cast<int>(i);
    cell_points_[slot] = points_[i];
    cell_octaves_[slot] = octaves_[i];
  }
}

// Clamped before the cast: a double beyond int's range (a huge or infinite coordinate) cast to
// int is undefined, and gave a negative cell on x86.
int KeypointGrid::cell_col(double u) const {
  if (!(u >= 0.0)) return 0;  // also NaN
  const double c = u / cell_w_;
  return c >= cols_ - 1 ? cols_ - 1 : static_cast<int>(c);
}

int KeypointGrid::cell_row(double v) const {
  if (!(v >= 0.0)) return 0;
  const double r = v / cell_h_;
  return r >= rows_ - 1 ? rows_ - 1 : static_cast<int>(r);
}

std::vector<int> KeypointGrid::in_radius(double u, double v, double radius, int min_octave,
                                         int max_octave) const {
  std::vector<int> out;
  if (!(radius >= 0.0) || !std::isfinite(u) || !std::isfinite(v)) return out;
  // Clamping the cell range keeps the border cells, where outside keypoints are stored.
  const int c0 = cell_col(u - radius), c1 = cell_col(u + radius);
  const int r0 = cell_row(v - radius), r1 = cell_row(v + radius);
  const double r2 = radius * radius;
  for (int r = r0; r <= r1; ++r) {
    for (int c = c0; c <= c1; ++c) {
      const std::size_t cell = static_cast<std::size_t>(r) * cols_ + c;
      for (int s = cell_start_[cell]; s < cell_start_[cell + 1]; ++s) {
        if (min_octave >= 0 && cell_octaves_[s] < min_octave) continue;
        if (max_octave >= 0 && cell_octaves_[s] > max_octave) continue;
        const double du = cell_points_[s].x() - u, dv = cell_points_[s].y() - v;
        if (du * du + dv * dv <= r2) out.push_back(cell_items_[s]);
      }
    }
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::optional<DescriptorMatch> best_projection_match(int query, const std::uint8_t* descriptor,
                                                    const std::vector<int>& candidates,
                                                    const KeypointGrid& grid,
                                                    const cv::Mat& train_descriptors,
                                                    const ProjectionSearchParams& params,
                                                    const std::vector<std::uint8_t>* train_taken) {
  std::vector<int> dists(candidates.size(), INT_MAX);
  int best = INT_MAX, best_k = -1;
  for (size_t k = 0; k < candidates.size(); ++k) {
    const int j = candidates[k];
    if (train_taken != nullptr && (*train_taken)[j] != 0) continue;
    dists[k] = hamming_distance(descriptor, train_descriptors.ptr<std::uint8_t>(j));
    if (dists[k] < best) {
      best = dists[k];
      best_k = static_cast<int>(k);
    }
  }
  if (best_k < 0 || best > params.max_distance) return std::nullopt;
  const int best_idx = candidates[best_k];
  // The second best: among the best's octave only when asked (a corner seen at two
  // levels is no ambiguity).
  int second = INT_MAX;
  for (size_t k = 0; k < candidates.size(); ++k) {
    if (static_cast<int>(k) == best_k || dists[k] == INT_MAX) continue;
    if (params.ratio_same_octave_only && grid.octave(candidates[k]) != grid.octave(best_idx)) {
      continue;
    }
    second = std::min(second, dists[k]);
  }
  if (params.ratio < 1.0 && second != INT_MAX &&
      static_cast<double>(best) > params.ratio * static_cast<double>(second)) {
    return std::nullopt;
  }
  return DescriptorMatch{query, best_idx, best};
}

std::vector<DescriptorMatch> match_by_projection(const std::vector<ProjectionQuery>& queries,
                                                 const cv::Mat& query_descriptors,
                                                 const KeypointGrid& grid,
                                                 const cv::Mat& train_descriptors,
                                                 const ProjectionSearchParams& params,
                                                 const std::vector<std::uint8_t>* train_taken) {
  require_descriptors(query_descriptors, "query_descriptors");
  require_descriptors(train_descriptors, "train_descriptors");
  require(query_descriptors.rows == static_cast<int>(queries.size()),
          "query_descriptors: expected one row per query");
  require(train_descriptors.rows == grid.size(),
          "train_descriptors: expected one row per keypoint of the grid");
  require(train_taken == nullptr || static_cast<int>(train_taken->size()) == grid.size(),
          "train_taken: expected one entry per keypoint of the grid");

  std::vector<DescriptorMatch> matches;
  for (size_t q = 0; q < queries.size(); ++q) {
    const ProjectionQuery& query = queries[q];
    int min_oct = -1, max_oct = -1;
    if (query.predicted_octave >= 0) {
      min_oct = std::max(0, query.predicted_octave - params.octaves_below);
      max_oct = query.predicted_octave + params.octaves_above;
    }
    const std::vector<int> candidates =
        grid.in_radius(query.uv.x(), query.uv.y(), query.radius, min_oct, max_oct);
    const std::optional<DescriptorMatch> m = best_projection_match(
        static_cast<int>(q), query_descriptors.ptr<std::uint8_t>(static_cast<int>(q)), candidates,
        grid, train_descriptors, params, train_taken);
    if (m) matches.push_back(*m);
  }
  return params.unique_train ? unique_by_train(std::move(matches)) : matches;
}

std::vector<DescriptorMatch> match_brute_force(const cv::Mat& descriptors1,
                                               const std::vector<cv::KeyPoint>& keypoints1,
                                               const cv::Mat& descriptors2,
                                               const std::vector<cv::KeyPoint>& keypoints2,
                                               const BruteForceParams& params) {
  require_descriptors(descriptors1, "descriptors1");
  require_descriptors(descriptors2, "descriptors2");
  if (params.check_orientation) {
    require(static_cast<int>(keypoints1.size()) == descriptors1.rows,
            "keypoints1: expected one keypoint per row of descriptors1");
    require(static_cast<int>(keypoints2.size()) == descriptors2.rows,
            "keypoints2: expected one keypoint per row of descriptors2");
  }
  std::vector<DescriptorMatch> matches;
  for (int i = 0; i < descriptors1.rows; ++i) {
    const std::uint8_t* d = descriptors1.ptr<std::uint8_t>(i);
    int best = INT_MAX, second = INT_MAX, best_j = -1;
    for (int j = 0; j < descriptors2.rows; ++j) {
      const int dist = hamming_distance(d, descriptors2.ptr<std::uint8_t>(j));
      if (dist < best) {
        second = best;
        best = dist;
        best_j = j;
      } else if (dist < second) {
        second = dist;
      }
    }
    if (best_j < 0 || best > params.max_distance) continue;
    if (params.ratio < 1.0 && second != INT_MAX &&
        !(static_cast<double>(best) < params.ratio * static_cast<double>(second))) {
      continue;
    }
    matches.push_back({i, best_j, best});
  }
  matches = unique_by_train(std::move(matches));
  if (params.check_orientation) {
    matches = filter_by_rotation(matches, keypoints1, keypoints2, params.histogram_bins);
  }
  return matches;
}

std::vector<DescriptorMatch> filter_by_rotation(const std::vector<DescriptorMatch>& matches,
                                                const std::vector<cv::KeyPoint>& query_keypoints,
                                                const std::vector<cv::KeyPoint>& train_keypoints,
                                                int bins) {
  if (bins < 1) {
    throw std::invalid_argument("bins: expected an integer >= 1, got " + std::to_string(bins));
  }
  std::vector<int> bin_of(matches.size());
  std::vector<int> count(bins, 0);
  for (size_t k = 0; k < matches.size(); ++k) {
    const DescriptorMatch& m = matches[k];
    require(m.query >= 0 && m.query < static_cast<int>(query_keypoints.size()) && m.train >= 0 &&
                m.train < static_cast<int>(train_keypoints.size()),
            "matches: an index is outside the keypoints");
    double rot = static_cast<double>(query_keypoints[m.query].angle) -
                 static_cast<double>(train_keypoints[m.train].angle);
    // A non-finite angle would index outside the histogram (NaN casts to INT_MIN).
    require(std::isfinite(rot), "keypoint angles: expected finite values (degrees)");
    rot = std::fmod(rot, 360.0);
    if (rot < 0.0) rot += 360.0;
    const int b = std::min(bins - 1, static_cast<int>(rot * bins / 360.0));
    bin_of[k] = b;
    ++count[b];
  }
  // The three fullest bins (the lower bin on ties).
  std::array<int, 3> top = {-1, -1, -1};
  for (int b = 0; b < bins; ++b) {
    for (int t = 0; t < 3; ++t) {
      if (top[t] < 0 || count[b] > count[top[t]]) {
        for (int s = 2; s > t; --s) top[s] = top[s - 1];
        top[t] = b;
        break;
      }
    }
  }
  std::vector<bool> keep(bins, false);
  if (top[0] >= 0) keep[top[0]] = true;
  const double tenth = 0.1 * (top[0] >= 0 ? count[top[0]] : 0);
  if (top[1] >= 0 && count[top[1]] >= tenth) {
    keep[top[1]] = true;
    if (top[2] >= 0 && count[top[2]] >= tenth) keep[top[2]] = true;
  }
  std::vector<DescriptorMatch> out;
  for (size_t k = 0; k < matches.size(); ++k) {
    if (keep[bin_of[k]]) out.push_back(matches[k]);
  }
  return out;
}

int most_distinctive_descriptor(const cv::Mat& descriptors) {
  require_descriptors(descriptors, "descriptors");
  const int n = descriptors.rows;
  if (n == 0) return -1;
  cv::Mat D;
  hamming_distances(descriptors, descriptors, D);
  int best = 0, best_median = INT_MAX;
  std::vector<int> row(n);
  for (int i = 0; i < n; ++i) {
    std::copy(D.ptr<int>(i), D.ptr<int>(i) + n, row.begin());
    // ORB-SLAM's median: the element at (n - 1) / 2 of the sorted distances (self included).
    std::nth_element(row.begin(), row.begin() + (n - 1) / 2, row.end());
    const int median = row[(n - 1) / 2];
    if (median < best_median) {
      best_median = median;
      best = i;
    }
  }
  return best;
}

int predict_octave(double distance, double max_distance, double scale_factor, int n_levels) {
  require(scale_factor > 1.0, "scale_factor: expected a number > 1");
  require(n_levels >= 1, "n_levels: expected an integer >= 1");
  if (!(distance > 0.0) || !(max_distance > 0.0)) return 0;
  const double level = std::ceil(std::log(max_distance / distance) / std::log(scale_factor));
  if (!(level > 0.0)) return 0;
  return level >= n_levels - 1 ? n_levels - 1 : static_cast<int>(level);
}

std::vector<DescriptorMatch> search_for_triangulation(
    const std::vector<cv::KeyPoint>& keypoints1, const cv::Mat& descriptors1,
    const std::vector<int>& candidates1, const std::vector<cv::KeyPoint>& keypoints2,
    const cv::Mat& descriptors2, const std::vector<int>& candidates2, const Eigen::Matrix3d& F21,
    const Eigen::Vector2d& epipole2, const TriangulationSearchParams& params) {
  // The second view's candidates away from the epipole, with their octave's scale, sorted into
  // strips so that each first keypoint reads only the runs its epipolar band crosses: that test
  // does not depend on the first keypoint. Ties on distance go to the earliest candidate in
  // candidates2, as in a scan in that order.
  struct Candidate {
    int index;  // in keypoints2
    double scale;
  };
  std::vector<Candidate> far_from_epipole;
  std::vector<BandGridPoint> positions;
  far_from_epipole.reserve(candidates2.size());
  positions.reserve(candidates2.size());
  double max_scale = 0.0;
  for (int i2 : candidates2) {
    const cv::KeyPoint& k2 = keypoints2[i2];
    const double scale = std::pow(params.scale_factor, k2.octave);
    const double ex = epipole2.x() - k2.pt.x, ey = epipole2.y() - k2.pt.y;
    if (ex * ex + ey * ey < params.min_epipole_distance2 * scale) continue;
    positions.push_back({k2.pt.x, k2.pt.y, static_cast<int>(far_from_epipole.size())});
    far_from_epipole.push_back({i2, scale});
    max_scale = std::max(max_scale, scale);
  }
  const EpipolarBandGrid grid(positions, kTriangulationStripPx);
  const double band = std::sqrt(params.epipolar_chi2) * max_scale;
  std::vector<DescriptorMatch> matches;
  std::vector<std::uint8_t> taken(keypoints2.size(), 0);
  for (int i1 : candidates1) {
    const cv::KeyPoint& k1 = keypoints1[i1];
    const Eigen::Vector3d line = F21 * Eigen::Vector3d(k1.pt.x, k1.pt.y, 1.0);
    const double norm2 = line.x() * line.x() + line.y() * line.y();
    if (!(norm2 > 0.0)) continue;
    const std::uint8_t* d1 = descriptors1.ptr<std::uint8_t>(i1);
    int best = params.max_distance + 1, best_position = -1;
    grid.for_each_near_line(line.x(), line.y(), line.z(), band, [&](const BandGridPoint& p) {
      const Candidate& c = far_from_epipole[p.id];
      if (taken[c.index]) return;
      const double num = line.x() * p.x + line.y() * p.y + line.z();
      if (num * num / norm2 >= params.epipolar_chi2 * c.scale * c.scale) return;
      const int dist = hamming_distance(d1, descriptors2.ptr<std::uint8_t>(c.index));
      if (dist > best || (dist == best && p.id > best_position)) return;
      best = dist;
      best_position = p.id;
    });
    if (best_position < 0) continue;
    const int best_i2 = far_from_epipole[best_position].index;
    taken[best_i2] = 1;
    matches.push_back({i1, best_i2, best});
  }
  if (params.check_orientation) {
    matches = filter_by_rotation(matches, keypoints1, keypoints2);
  }
  std::sort(matches.begin(), matches.end(),
            [](const DescriptorMatch& a, const DescriptorMatch& b) { return a.query < b.query; });
  return matches;
}

}  // namespace motslam
