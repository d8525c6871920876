#pragma once

// ORB-SLAM's FAST pass, cell by cell, from one whole-image detection. ORB-SLAM calls cv::FAST
// with non-maximum suppression on each cell's own image (the cell and 3 px around it), and
// again at a lower threshold in a cell where that finds nothing: over a thousand calls a frame,
// whose fixed costs add up. Here cv::FAST finds the corners of the whole region
// once, without suppression; each corner is scored, and each cell keeps the corners whose score
// beats every corner neighbour inside the same cell, which is exactly what the call on the
// cell's image returns (its neighbours outside the cell are not in that image). The output is
// the same keypoints in the same order.

#include <vector>

#include <opencv2/core.hpp>

namespace motslam {

/// A grid of cells over img's columns [min_x, max_x) and rows [min_y, max_y): cell (i, j) is the
/// image img(rows [y0, min(y0 + cell_h + 6, max_y)), cols [x0, min(x0 + cell_w + 6, max_x)))
/// with y0 = min_y + i * cell_h and x0 = min_x + j * cell_w, i < n_rows, j < n_cols; a cell with
/// y0 > max_y - 7 or x0 > max_x - 7 is skipped. FAST keeps 3 px from the border of each cell
/// image, so the cells' own pixels tile the region inside 3 px of its border.
struct FastCellGrid {
  int min_x = 0, min_y = 0, max_x = 0, max_y = 0;
  int n_cols = 1, n_rows = 1, cell_w = 1, cell_h = 1;
};

/// ORB-SLAM's grid over a level image of `size`: FAST on [edge - 3, size - edge + 3) in both
/// directions, so that keypoints keep `edge` px from every side, cut into as many cells of at
/// least `cell` px as fit (one at least), of equal size rounded up.
FastCellGrid orb_cell_grid(const cv::Size& size, int edge, int cell);

/// FAST-9 score of the pixel (x, y) of an 8-bit image, as cv::FAST reports it in
/// KeyPoint::response: the largest threshold t at which it is still a corner (9 contiguous
/// pixels of its radius-3 circle all brighter than centre + t or all darker than centre - t),
/// that is, the best over the 16 arcs of the smallest difference along the arc, less one.
/// Requires 3 <= x < cols - 3 and 3 <= y < rows - 3 (unchecked: called per corner).
int fast_score(const cv::Mat& img, int x, int y);

/// The corners that cv::FAST(cell, threshold, nonmax_suppression = true) finds in each cell of
/// `grid`, and in a cell where it finds none, those of cv::FAST(cell, fallback_threshold, true)
/// when fallback_threshold < threshold. Cells in row-major order, each cell's corners in
/// cv::FAST's order (row-major); KeyPoint as cv::FAST makes it (size 7, angle -1, response the
/// score) with pt in img's pixels. img must be CV_8UC1 (std::invalid_argument otherwise).
std::vector<cv::KeyPoint> detect_fast_in_cells(const cv::Mat& img, const FastCellGrid& grid,
                                               int threshold, int fallback_threshold);

}  // namespace motslam
