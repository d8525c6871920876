#include "motslam/features/epipolar_band_grid.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace motslam {

EpipolarBandGrid::EpipolarBandGrid(const std::vector<BandGridPoint>& points, double strip_size)
    : size_(strip_size) {
  if (!(strip_size > 0.0)) throw std::invalid_argument("strip_size: expected a number > 0");
  for (const BandGridPoint& p : points) {
    if (!std::isfinite(p.x) || !std::isfinite(p.y)) {
      throw std::invalid_argument("points: expected finite coordinates");
    }
  }
  if (points.empty()) return;
  // A bound on the strips keeps a stray far point from costing memory.
  const auto [min_x, max_x] = std::minmax_element(
      points.begin(), points.end(), [](const auto& p, const auto& q) { return p.x < q.x; });
  const auto [min_y, max_y] = std::minmax_element(
      points.begin(), points.end(), [](const auto& p, const auto& q) { return p.y < q.y; });
  const double extent = std::max(max_x->x - min_x->x, max_y->y - min_y->y);
  while (extent / size_ + 1.0 > static_cast<double>(points.size()) + 16.0) size_ *= 2.0;
  by_column_.min_u = min_x->x;
  by_row_.min_u = min_y->y;
  by_column_.count = static_cast<int>((max_x->x - min_x->x) / size_) + 1;
  by_row_.count = static_cast<int>((max_y->y - min_y->y) / size_) + 1;
  sort_into(by_column_, true, points);
  sort_into(by_row_, false, points);
}

void EpipolarBandGrid::sort_into(Strips& strips, bool columns,
                                 const std::vector<BandGridPoint>& points) const {
  auto strip_of = [&](const BandGridPoint& p) {
    const double u = columns ? p.x : p.y;
    return std::min(strips.count - 1, static_cast<int>((u - strips.min_u) / size_));
  };
  strips.start.assign(static_cast<size_t>(strips.count) + 1, 0);
  for (const BandGridPoint& p : points) ++strips.start[strip_of(p) + 1];
  for (size_t k = 1; k < strips.start.size(); ++k) strips.start[k] += strips.start[k - 1];
  std::vector<int> next(strips.start.begin(), strips.start.end() - 1);
  strips.points.resize(points.size());
  for (const BandGridPoint& p : points) strips.points[next[strip_of(p)]++] = p;
  strips.v.resize(points.size());
  for (int k = 0; k < strips.count; ++k) {
    const auto first = strips.points.begin() + strips.start[k];
    const auto last = strips.points.begin() + strips.start[k + 1];
    std::sort(first, last, [columns](const BandGridPoint& p, const BandGridPoint& q) {
      return columns ? p.y < q.y : p.x < q.x;
    });
  }
  for (size_t i = 0; i < points.size(); ++i) {
    strips.v[i] = columns ? strips.points[i].y : strips.points[i].x;
  }
}

}  // namespace motslam
