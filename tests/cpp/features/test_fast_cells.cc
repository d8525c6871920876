// detect_fast_in_cells against its definition, ORB-SLAM's loop of cv::FAST calls cell by cell,
// and fast_score against the scores cv::FAST reports.

#include <gtest/gtest.h>

#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cstdio>
#include <vector>

#include "motslam/features/fast_cells.h"

namespace motslam {
namespace {

// The definition: cv::FAST with suppression on each cell's image, at `fallback` where `threshold`
// finds nothing (the extractor's loop before detect_fast_in_cells).
std::vector<cv::KeyPoint> cell_by_cell(const cv::Mat& img, const FastCellGrid& g, int threshold,
                                       int fallback) {
  std::vector<cv::KeyPoint> out, found;
  for (int i = 0; i < g.n_rows; ++i) {
    const int y0 = g.min_y + i * g.cell_h;
    if (y0 > g.max_y - 7) continue;
    const int y1 = std::min(y0 + g.cell_h + 6, g.max_y);
    for (int j = 0; j < g.n_cols; ++j) {
      const int x0 = g.min_x + j * g.cell_w;
      if (x0 > g.max_x - 7) continue;
      const int x1 = std::min(x0 + g.cell_w + 6, g.max_x);
      const cv::Mat cell = img(cv::Range(y0, y1), cv::Range(x0, x1));
      found.clear();
      cv::FAST(cell, found, threshold, true);
      if (found.empty() && fallback < threshold) cv::FAST(cell, found, fallback, true);
      for (cv::KeyPoint kp : found) {
        kp.pt.x += static_cast<float>(x0);
        kp.pt.y += static_cast<float>(y0);
        out.push_back(kp);
      }
    }
  }
  return out;
}

// The extractor's grid over a level image (OrbExtractor::extract_level: 19 px edge, 30 px cells).
FastCellGrid extractor_grid(const cv::Mat& img, int cell = 30, int edge = 19) {
  FastCellGrid g;
  g.min_x = edge - 3;
  g.min_y = edge - 3;
  g.max_x = img.cols - edge + 3;
  g.max_y = img.rows - edge + 3;
  const int w = g.max_x - g.min_x, h = g.max_y - g.min_y;
  g.n_cols = std::max(1, w / cell);
  g.n_rows = std::max(1, h / cell);
  g.cell_w = (w + g.n_cols - 1) / g.n_cols;
  g.cell_h = (h + g.n_rows - 1) / g.n_rows;
  return g;
}

// Flat shapes over smooth noise (corners on their outlines, plateaus of equal scores), with
// pixel noise of `noise` grey levels and contrast scaled by `contrast` (low: empty cells).
cv::Mat test_image(int width, int height, std::uint64_t seed, double contrast, double noise) {
  cv::RNG rng(seed);
  cv::Mat coarse(height / 8 + 1, width / 8 + 1, CV_8UC1);
  rng.fill(coarse, cv::RNG::UNIFORM, 0, 256);
  cv::Mat img;
  cv::resize(coarse, img, cv::Size(width, height), 0, 0, cv::INTER_CUBIC);
  for (int s = 0; s < width * height / 200; ++s) {
    const cv::Point c(rng.uniform(0, width), rng.uniform(0, height));
    const int r = rng.uniform(2, 18);
    const cv::Scalar grey(rng.uniform(0, 256));
    if (rng.uniform(0, 2) == 0) {
      cv::rectangle(img, cv::Rect(c.x - r, c.y - r, 2 * r, rng.uniform(2, 30)), grey, cv::FILLED);
    } else {
      cv::circle(img, c, r, grey, cv::FILLED, cv::LINE_8);
    }
  }
  cv::Mat f;
  img.convertTo(f, CV_32F, contrast, 128.0 * (1.0 - contrast));
  cv::Mat n(img.size(), CV_32F);
  rng.fill(n, cv::RNG::NORMAL, 0.0, noise);
  cv::Mat(f + n).convertTo(img, CV_8U);
  return img;
}

void expect_same(const std::vector<cv::KeyPoint>& a, const std::vector<cv::KeyPoint>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t k = 0; k < a.size(); ++k) {
    ASSERT_EQ(a[k].pt, b[k].pt) << "keypoint " << k;
    ASSERT_EQ(a[k].response, b[k].response) << "keypoint " << k;
    ASSERT_EQ(a[k].size, b[k].size);
    ASSERT_EQ(a[k].angle, b[k].angle);
    ASSERT_EQ(a[k].octave, b[k].octave);
    ASSERT_EQ(a[k].class_id, b[k].class_id);
  }
}

TEST(FastCells, ScoreIsTheOneCvFastReports) {
  int checked = 0;
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const cv::Mat img = test_image(400, 200, seed, 1.0, 6.0);
    for (int t : {7, 20, 40}) {
      std::vector<cv::KeyPoint> kps;
      cv::FAST(img, kps, t, true);
      for (const cv::KeyPoint& kp : kps) {
        const int x = static_cast<int>(kp.pt.x), y = static_cast<int>(kp.pt.y);
        ASSERT_EQ(fast_score(img, x, y), static_cast<int>(kp.response)) << x << ", " << y;
        ASSERT_GE(fast_score(img, x, y), t);  // a corner at t scores at least t
        ++checked;
      }
    }
  }
  std::printf("[fast] %d scores checked against cv::FAST\n", checked);
  EXPECT_GT(checked, 5000);
}

// Every keypoint, its order and its fields, on images with many corners, plateaus of equal
// scores (ties suppress each other), and cells empty at the first threshold.
TEST(FastCells, SameKeypointsAsCvFastCellByCell) {
  int total = 0, fallback_cells_images = 0;
  for (std::uint64_t seed : {11u, 12u, 13u}) {
    for (double contrast : {1.0, 0.15}) {
      for (double noise : {0.0, 4.0}) {
        cv::Mat img = test_image(1242, 375, seed, contrast, noise);
        for (int level = 0; level < 3; ++level) {
          const FastCellGrid g = extractor_grid(img);
          for (auto [t, fb] : {std::pair{20, 7}, std::pair{20, 20}, std::pair{12, 3}}) {
            const std::vector<cv::KeyPoint> ref = cell_by_cell(img, g, t, fb);
            const std::vector<cv::KeyPoint> ours = detect_fast_in_cells(img, g, t, fb);
            SCOPED_TRACE(testing::Message() << "seed " << seed << " contrast " << contrast
                                            << " noise " << noise << " level " << level
                                            << " thresholds " << t << "/" << fb);
            expect_same(ours, ref);
            total += static_cast<int>(ref.size());
            if (fb < t && ref.size() != cell_by_cell(img, g, t, t).size()) ++fallback_cells_images;
          }
          cv::resize(img, img, cv::Size(), 1 / 1.2, 1 / 1.2, cv::INTER_LINEAR);
        }
      }
    }
  }
  std::printf("[fast] %d keypoints equal, fallback used in %d of the cases\n", total,
              fallback_cells_images);
  EXPECT_GT(total, 100000);
  EXPECT_GT(fallback_cells_images, 10);
}

TEST(FastCells, OtherGridsSmallImagesAndBadInput) {
  const cv::Mat img = test_image(300, 120, 5, 1.0, 3.0);
  for (int cell : {7, 13, 30, 64, 500}) {
    for (int edge : {3, 10, 19}) {
      const FastCellGrid g = extractor_grid(img, cell, edge);
      SCOPED_TRACE(testing::Message() << "cell " << cell << " edge " << edge);
      expect_same(detect_fast_in_cells(img, g, 20, 7), cell_by_cell(img, g, 20, 7));
    }
  }
  const cv::Mat tiny = test_image(40, 26, 6, 1.0, 3.0);
  FastCellGrid g = extractor_grid(tiny);  // 6 rows of region: nothing fits FAST's 7 x 7
  EXPECT_TRUE(detect_fast_in_cells(tiny, g, 20, 7).empty());
  cv::Mat colour(100, 100, CV_8UC3, cv::Scalar::all(0));
  EXPECT_THROW(detect_fast_in_cells(colour, extractor_grid(colour), 20, 7), std::invalid_argument);
}

}  // namespace
}  // namespace motslam
