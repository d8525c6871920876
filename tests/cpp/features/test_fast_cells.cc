// detect_fast_in_cells against its definition, ORB-SLAM's loop of cv::FAST calls cell by cell,
// and fast_score against the scores cv::FAST reports.

#include <gtest/gtest.h>

#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cstdio>
#include <vector>

#include "motslam/features/fast_cells.h"
#include "motslam/features/orb_extractor.h"
#include "test_textured_image.h"

namespace motslam {
namespace {

constexpr int kEdge = OrbExtractor::kEdgeThreshold, kCell = OrbExtractor::kCellSize;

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

// textured_image (its shapes give plateaus of equal scores) with its contrast scaled by
// `contrast` (low: cells empty at the first threshold) and pixel noise of `noise` grey levels.
cv::Mat test_image(int width, int height, std::uint64_t seed, double contrast, double noise) {
  const cv::Mat img = testing::textured_image(width, height, seed, width * height / 200);
  cv::Mat f;
  img.convertTo(f, CV_32F, contrast, 128.0 * (1.0 - contrast));
  cv::Mat n(img.size(), CV_32F);
  cv::RNG(seed + 1).fill(n, cv::RNG::NORMAL, 0.0, noise);
  cv::Mat out;
  cv::Mat(f + n).convertTo(out, CV_8U);
  return out;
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
          const FastCellGrid g = orb_cell_grid(img.size(), kEdge, kCell);
          for (auto [t, fb] : {std::pair{20, 7}, std::pair{20, 20}, std::pair{12, 3}}) {
            const std::vector<cv::KeyPoint> ref = cell_by_cell(img, g, t, fb);
            const std::vector<cv::KeyPoint> ours = detect_fast_in_cells(img, g, t, fb);
            SCOPED_TRACE(::testing::Message() << "seed " << seed << " contrast " << contrast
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
      const FastCellGrid g = orb_cell_grid(img.size(), edge, cell);
      SCOPED_TRACE(::testing::Message() << "cell " << cell << " edge " << edge);
      expect_same(detect_fast_in_cells(img, g, 20, 7), cell_by_cell(img, g, 20, 7));
    }
  }
  const cv::Mat tiny = test_image(40, 26, 6, 1.0, 3.0);
  const FastCellGrid g = orb_cell_grid(tiny.size(), kEdge, kCell);  // region of 6 rows: no 7 x 7
  EXPECT_TRUE(detect_fast_in_cells(tiny, g, 20, 7).empty());
  cv::Mat colour(100, 100, CV_8UC3, cv::Scalar::all(0));
  EXPECT_THROW(detect_fast_in_cells(colour, orb_cell_grid(colour.size(), kEdge, kCell), 20, 7), std::invalid_argument);
}

}  // namespace
}  // namespace motslam
