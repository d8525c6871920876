#pragma once

// Points bucketed in square cells, so that a search along a line (an epipolar line) visits the
// cells its band crosses instead of every point. The triangulation search compared each of a
// keyframe's unmatched keypoints with every unmatched keypoint of each neighbour, and that
// all-pairs epipolar test was a quarter of a keyframe's mapping on real traffic.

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
  /// Buckets `points` (finite coordinates) in cells of `cell_size` px (> 0) over their bounding
  /// box, in larger cells where that box would need more than 4 cells a point. Within a cell the
  /// points keep their order in `points`.
  EpipolarBandGrid(const std::vector<BandGridPoint>& points, double cell_size);

  /// Calls visit(point) for every point whose distance to the line a x + b y + c = 0 is below
  /// `half_width` px, each once, and others in the cells the band crosses (the caller applies
  /// its exact test). Nothing is visited when a = b = 0. The order is cell by cell.
  template <typename Visit>
  void for_each_near_line(double a, double b, double c, double half_width, Visit&& visit) const;

  bool empty() const { return points_.empty(); }

 private:
  template <typename Visit>
  void visit_cell(int col, int row, Visit& visit) const;

  double min_x_ = 0.0, min_y_ = 0.0, cell_ = 1.0;
  int n_cols_ = 0, n_rows_ = 0;
  std::vector<int> cell_start_;         // n_cols * n_rows + 1 offsets into points_, row-major
  std::vector<BandGridPoint> points_;   // grouped by cell
};

template <typename Visit>
void EpipolarBandGrid::visit_cell(int col, int row, Visit& visit) const {
  const int cell = row * n_cols_ + col;
  for (int k = cell_start_[cell]; k < cell_start_[cell + 1]; ++k) visit(points_[k]);
}

template <typename Visit>
void EpipolarBandGrid::for_each_near_line(double a, double b, double c, double half_width,
                                          Visit&& visit) const {
  if (points_.empty()) return;
  const bool along_x = std::abs(b) >= std::abs(a);
  // Nearer horizontal (|b| >= |a|), the band at x is y in -(a x + c) / b -+ half_width |(a, b)|
  // / |b|, so each column of cells meets one span of rows; nearer vertical, the roles swap. The
  // thousandth of a pixel covers the rounding of the cells' bounds.
  const double u = along_x ? a : b, v = along_x ? b : a;
  if (v == 0.0) return;
  const double spread = half_width * std::sqrt(a * a + b * b) / std::abs(v) + 1e-3;
  const double min_u = along_x ? min_x_ : min_y_, min_v = along_x ? min_y_ : min_x_;
  const int n_u = along_x ? n_cols_ : n_rows_, n_v = along_x ? n_rows_ : n_cols_;
  for (int iu = 0; iu < n_u; ++iu) {
    const double u0 = min_u + iu * cell_, u1 = u0 + cell_;
    const double v0 = -(u * u0 + c) / v, v1 = -(u * u1 + c) / v;
    const double lo = (std::min(v0, v1) - spread - min_v) / cell_;
    const double hi = (std::max(v0, v1) + spread - min_v) / cell_;
    if (!(hi >= 0.0) || !(lo < n_v)) continue;
    const int first = std::max(0, static_cast<int>(std::floor(lo)));
    const int last = std::min(n_v - 1, static_cast<int>(std::floor(hi)));
    for (int iv = first; iv <= last; ++iv) {
      if (along_x) {
        visit_cell(iu, iv, visit);
      } else {
        visit_cell(iv, iu, visit);
      }
    }
  }
}

}  // namespace motslam
