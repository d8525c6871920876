#include "motslam/features/fast_cells.h"

#include <algorithm>
#include <cstdint>
#include <stdexcept>

#include <opencv2/core/hal/intrin.hpp>
#include <opencv2/features2d.hpp>

namespace motslam {
namespace {

// The radius-3 Bresenham circle of FAST-9, in order around the centre (cv::FAST's pattern).
constexpr int kCircle[16][2] = {{0, 3},  {1, 3},   {2, 2},   {3, 1},   {3, 0},  {3, -1},
                                {2, -2}, {1, -3},  {0, -3},  {-1, -3}, {-2, -2}, {-3, -1},
                                {-3, 0}, {-3, 1},  {-2, 2},  {-1, 3}};

// A cell's own pixels in region coordinates: [x0, x1) x [y0, y1).
struct CellBox {
  int x0, x1, y0, y1;
};

}  // namespace

FastCellGrid orb_cell_grid(const cv::Size& size, int edge, int cell) {
  FastCellGrid g;
  g.min_x = edge - 3;
  g.min_y = edge - 3;
  g.max_x = size.width - edge + 3;
  g.max_y = size.height - edge + 3;
  const int width = g.max_x - g.min_x, height = g.max_y - g.min_y;
  g.n_cols = std::max(1, width / cell);
  g.n_rows = std::max(1, height / cell);
  g.cell_w = (width + g.n_cols - 1) / g.n_cols;
  g.cell_h = (height + g.n_rows - 1) / g.n_rows;
  return g;
}

int fast_score(const cv::Mat& img, int x, int y) {
  const uchar* centre = img.ptr<uchar>(y) + x;
  const int v = centre[0];
  const int step = static_cast<int>(img.step1());
  // d around the circle, repeated so that every arc is contiguous. Eight starts s at a time in
  // OpenCV's 8-lane vectors: the extreme of d over s+1 .. s+8, then with s or with s+9 for the
  // two arcs of 9 that contain those 8.
  std::int16_t d[32];
  for (int k = 0; k < 16; ++k) {
    d[k] = static_cast<std::int16_t>(v - centre[kCircle[k][1] * step + kCircle[k][0]]);
  }
  for (int k = 16; k < 32; ++k) d[k] = d[k - 16];
  cv::v_int16x8 darker = cv::v_setall_s16(-1000), brighter = cv::v_setall_s16(1000);
  for (int s = 0; s < 16; s += 8) {
    cv::v_int16x8 lo = cv::v_load(d + s + 1), hi = lo;
    for (int m = 2; m <= 8; ++m) {
      const cv::v_int16x8 dm = cv::v_load(d + s + m);
      lo = cv::v_min(lo, dm);
      hi = cv::v_max(hi, dm);
    }
    for (int end : {0, 9}) {
      const cv::v_int16x8 de = cv::v_load(d + s + end);
      darker = cv::v_max(darker, cv::v_min(lo, de));
      brighter = cv::v_min(brighter, cv::v_max(hi, de));
    }
  }
  return std::max<int>(cv::v_reduce_max(darker), -cv::v_reduce_min(brighter)) - 1;
}

std::vector<cv::KeyPoint> detect_fast_in_cells(const cv::Mat& img, const FastCellGrid& grid,
                                               int threshold, int fallback_threshold) {
  if (img.type() != CV_8UC1) {
    throw std::invalid_argument("detect_fast_in_cells: img: expected a CV_8UC1 image");
  }
  std::vector<cv::KeyPoint> out;
  const int width = grid.max_x - grid.min_x, height = grid.max_y - grid.min_y;
  if (width < 7 || height < 7) return out;
  const cv::Mat region =
      img(cv::Range(grid.min_y, grid.max_y), cv::Range(grid.min_x, grid.max_x));
  std::vector<cv::KeyPoint> corners;
  cv::FAST(region, corners, threshold, false);

  // Scores of the corners (0 elsewhere, as in cv::FAST's suppression), and the corners bucketed
  // by cell in a stable counting sort, so each cell keeps cv::FAST's row-major order.
  cv::Mat1b score(region.size(), static_cast<uchar>(0));
  const int n_cells = grid.n_rows * grid.n_cols;
  std::vector<int> cell_of(corners.size()), start(static_cast<size_t>(n_cells) + 1, 0);
  for (size_t k = 0; k < corners.size(); ++k) {
    const int x = static_cast<int>(corners[k].pt.x), y = static_cast<int>(corners[k].pt.y);
    score(y, x) = static_cast<uchar>(fast_score(region, x, y));
    const int i = std::min((y - 3) / grid.cell_h, grid.n_rows - 1);
    const int j = std::min((x - 3) / grid.cell_w, grid.n_cols - 1);
    cell_of[k] = i * grid.n_cols + j;
    ++start[static_cast<size_t>(cell_of[k]) + 1];
  }
  for (int c = 0; c < n_cells; ++c) start[c + 1] += start[c];
  std::vector<int> order(corners.size());
  {
    std::vector<int> fill(start.begin(), start.end() - 1);
    for (size_t k = 0; k < corners.size(); ++k) order[fill[cell_of[k]]++] = static_cast<int>(k);
  }

  std::vector<cv::KeyPoint> fallback;
  for (int i = 0; i < grid.n_rows; ++i) {
    const int y0 = i * grid.cell_h;
    if (y0 > height - 7) continue;
    const int y1 = std::min(y0 + grid.cell_h + 6, height);
    for (int j = 0; j < grid.n_cols; ++j) {
      const int x0 = j * grid.cell_w;
      if (x0 > width - 7) continue;
      const int x1 = std::min(x0 + grid.cell_w + 6, width);
      const CellBox box{x0 + 3, x1 - 3, y0 + 3, y1 - 3};
      const size_t before = out.size();
      const int c = i * grid.n_cols + j;
      for (int k = start[c]; k < start[c + 1]; ++k) {
        const cv::KeyPoint& kp = corners[static_cast<size_t>(order[k])];
        const int x = static_cast<int>(kp.pt.x), y = static_cast<int>(kp.pt.y);
        const int s = score(y, x);
        bool peak = true;
        for (int dy = -1; dy <= 1 && peak; ++dy) {
          for (int dx = -1; dx <= 1 && peak; ++dx) {
            const int qx = x + dx, qy = y + dy;
            if ((dx == 0 && dy == 0) || qx < box.x0 || qx >= box.x1 || qy < box.y0 ||
                qy >= box.y1) {
              continue;
            }
            peak = s > score(qy, qx);
          }
        }
        if (!peak) continue;
        out.emplace_back(static_cast<float>(x + grid.min_x), static_cast<float>(y + grid.min_y),
                         7.f, -1.f, static_cast<float>(s));
      }
      if (out.size() > before || fallback_threshold >= threshold) continue;
      const cv::Mat cell = region(cv::Range(y0, y1), cv::Range(x0, x1));
      fallback.clear();
      cv::FAST(cell, fallback, fallback_threshold, true);
      for (cv::KeyPoint kp : fallback) {
        kp.pt.x += static_cast<float>(x0 + grid.min_x);
        kp.pt.y += static_cast<float>(y0 + grid.min_y);
        out.push_back(kp);
      }
    }
  }
  return out;
}

}  // namespace motslam
