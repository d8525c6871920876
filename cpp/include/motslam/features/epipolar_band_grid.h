#pragma once

// Points sorted into strips, so that a search along a line (an epipolar line) reads, in each
// strip, only the run of points its band crosses instead of every point. The triangulation
// search compared each of a keyframe's unmatched keypoints with every unmatched keypoint of
// each neighbour, and that all-pairs epipolar test was a quarter of a keyframe's mapping on
// real traffic.

#include <algorithm>
#include <cmath>
#include <vector>

namespace motslam {

/// A point of the grid: its coordinates and the caller's payload `id`.
struct BandGridPoint {
  double x = 0.0, y = 0.0;
  int id = 0;
};

class EpipolarBandGrid {
 public:
  /// Sorts `points` (finite coordinates) into columns and into rows of `strip_size` px (> 0)
  /// over their bounding box, in wider strips where that box would need over 16 more strips
  /// than points.
  EpipolarBandGrid(const std::vector<BandGridPoint>& points, double strip_size);

  /// Calls visit(point) for every point whose distance to the line a x + b y + c = 0 is below
  /// `half_width` px, each once, and for others of the strips' runs that the band crosses (the
  /// caller applies its exact test). Nothing is visited when a = b = 0.
  template <typename Visit>
  void for_each_near_line(double a, double b, double c, double half_width, Visit&& visit) const;

 private:
  // One direction's strips: strip k holds the points with floor((u - min_u) / size) = k, sorted
  // by v (their other coordinate), from start[k] to start[k + 1].
  struct Strips {
    double min_u = 0.0;
    int count = 0;
    std::vector<int> start;
    std::vector<double> v;             // each point's v, for the searches
    std::vector<BandGridPoint> points;
  };
  void sort_into(Strips& strips, bool columns, const std::vector<BandGridPoint>& points) const;

  double size_ = 1.0;
  Strips by_column_, by_row_;
};

template <typename Visit>
void EpipolarBandGrid::for_each_near_line(double a, double b, double c, double half_width,
                                          Visit&& visit) const {
  if (by_column_.points.empty()) return;
  // Nearer horizontal (|b| >= |a|), the band at x is y in -(a x + c) / b -+ half_width |(a, b)|
  // / |b|, so each column meets one run of its points sorted by y; nearer vertical, the rows
  // by x. The thousandth of a pixel covers the rounding of the strips' bounds.
  const bool columns = std::abs(b) >= std::abs(a);
  const double u = columns ? a : b, v = columns ? b : a;
  if (v == 0.0) return;
  const double spread = half_width * std::sqrt(a * a + b * b) / std::abs(v) + 1e-3;
  const Strips& strips = columns ? by_column_ : by_row_;
  for (int k = 0; k < strips.count; ++k) {
    const int begin = strips.start[k], end = strips.start[k + 1];
    if (begin == end) continue;
    const double u0 = strips.min_u + k * size_, u1 = u0 + size_;
    const double v0 = -(u * u0 + c) / v, v1 = -(u * u1 + c) / v;
    const double lo = std::min(v0, v1) - spread, hi = std::max(v0, v1) + spread;
    const double* first = strips.v.data() + begin;
    const double* last = strips.v.data() + end;
    const double* from = std::lower_bound(first, last, lo);
    const double* to = std::upper_bound(from, last, hi);
    for (const double* p = from; p < to; ++p) visit(strips.points[p - strips.v.data()]);
  }
}

}  // namespace motslam
