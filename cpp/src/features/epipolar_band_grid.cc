#include "motslam/features/epipolar_band_grid.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace motslam {

EpipolarBandGrid::EpipolarBandGrid(const std::vector<BandGridPoint>& points, double cell_size)
    : cell_(cell_size) {
  if (!(cell_size > 0.0)) throw std::invalid_argument("cell_size: expected a number > 0");
  if (points.empty()) return;
  double max_x = points[0].x, max_y = points[0].y;
  min_x_ = max_x;
  min_y_ = max_y;
  for (const BandGridPoint& p : points) {
    if (!std::isfinite(p.x) || !std::isfinite(p.y)) {
      throw std::invalid_argument("points: expected finite coordinates");
    }
    min_x_ = std::min(min_x_, p.x);
    min_y_ = std::min(min_y_, p.y);
    max_x = std::max(max_x, p.x);
    max_y = std::max(max_y, p.y);
  }
  // A bound on the cells keeps a stray far point from costing memory.
  const double max_cells = 4.0 * static_cast<double>(points.size()) + 64.0;
  while ((std::floor((max_x - min_x_) / cell_) + 1.0) * (std::floor((max_y - min_y_) / cell_) + 1.0) >
         max_cells) {
    cell_ *= 2.0;
  }
  n_cols_ = static_cast<int>((max_x - min_x_) / cell_) + 1;
  n_rows_ = static_cast<int>((max_y - min_y_) / cell_) + 1;
  auto cell_of = [&](const BandGridPoint& p) {
    const int col = std::min(n_cols_ - 1, static_cast<int>((p.x - min_x_) / cell_));
    const int row = std::min(n_rows_ - 1, static_cast<int>((p.y - min_y_) / cell_));
    return row * n_cols_ + col;
  };
  // A counting sort, stable, so that each cell keeps the caller's order.
  cell_start_.assign(static_cast<size_t>(n_cols_) * n_rows_ + 1, 0);
  for (const BandGridPoint& p : points) ++cell_start_[cell_of(p) + 1];
  for (size_t k = 1; k < cell_start_.size(); ++k) cell_start_[k] += cell_start_[k - 1];
  std::vector<int> next(cell_start_.begin(), cell_start_.end() - 1);
  points_.resize(points.size());
  for (const BandGridPoint& p : points) points_[next[cell_of(p)]++] = p;
}

}  // namespace motslam
