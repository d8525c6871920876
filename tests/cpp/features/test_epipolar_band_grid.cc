// EpipolarBandGrid: every point within the band of a line is visited, and none twice.

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <vector>

#include <opencv2/core.hpp>

#include "motslam/features/epipolar_band_grid.h"

namespace motslam {
namespace {

// Checks that the visits for the line a x + b y + c = 0 reach every point nearer than
// half_width once and no point twice; returns the number of visits.
int expect_band_covered(const EpipolarBandGrid& grid, const std::vector<BandGridPoint>& points,
                        double a, double b, double c, double half_width) {
  std::vector<int> visits(points.size(), 0);
  grid.for_each_near_line(a, b, c, half_width, [&](const BandGridPoint& p) { ++visits[p.id]; });
  const double norm = std::hypot(a, b);
  int total = 0;
  for (size_t k = 0; k < points.size(); ++k) {
    total += visits[k];
    EXPECT_LE(visits[k], 1) << "point " << k << " visited twice";
    const double distance = std::abs(a * points[k].x + b * points[k].y + c) / norm;
    if (distance < half_width) {
      EXPECT_EQ(visits[k], 1) << "point " << k << " at " << distance << " px from the line";
    }
  }
  return total;
}

TEST(EpipolarBandGrid, VisitsEveryPointOfTheBandOnce) {
  cv::RNG rng(5);
  std::vector<BandGridPoint> points;
  for (int k = 0; k < 3000; ++k) {
    points.push_back({rng.uniform(0.0, 1242.0), rng.uniform(0.0, 375.0), k});
  }
  // Points on strip bounds and on the box's far corner.
  for (int k = 0; k < 40; ++k) {
    points.push_back({16.0 * k, 16.0 * (k % 23), static_cast<int>(points.size())});
  }
  for (const double strip : {16.0, 64.0}) {
    const EpipolarBandGrid grid(points, strip);
    long visited = 0;
    for (int trial = 0; trial < 400; ++trial) {
      const double angle = rng.uniform(0.0, CV_PI);
      // Lines through a point of (or near) the image, at every angle, and the exact axes.
      double a = std::cos(angle), b = std::sin(angle);
      if (trial % 50 == 0) a = 0.0, b = 1.0;
      if (trial % 50 == 1) a = 1.0, b = 0.0;
      const double x0 = rng.uniform(-200.0, 1442.0), y0 = rng.uniform(-100.0, 475.0);
      const double scale = rng.uniform(1e-4, 1e3);  // F's lines are not normalised
      const double half_width = rng.uniform(0.5, 20.0);
      visited += expect_band_covered(grid, points, scale * a, scale * b,
                                     -scale * (a * x0 + b * y0), half_width);
    }
    // The grid prunes: the bands, at most 40 px wide over an image of 1242 x 375, visit a small
    // share of the points.
    EXPECT_LT(visited, 400L * static_cast<long>(points.size()) / 5);
  }
}

TEST(EpipolarBandGrid, StrayPointsAndDegenerateLines) {
  std::vector<BandGridPoint> points = {{10.0, 10.0, 0}, {1e9, -1e9, 1}, {20.0, 11.0, 2}};
  const EpipolarBandGrid grid(points, 16.0);  // wider strips, not 1e8 of them
  EXPECT_EQ(expect_band_covered(grid, points, 0.0, 1.0, -10.5, 2.0), 2);
  expect_band_covered(grid, points, 1.0, 1.0, 0.0, 5.0);
  int visits = 0;
  grid.for_each_near_line(0.0, 0.0, 1.0, 5.0, [&](const BandGridPoint&) { ++visits; });
  EXPECT_EQ(visits, 0) << "a = b = 0 is no line";
  const EpipolarBandGrid none({}, 16.0);
  none.for_each_near_line(0.0, 1.0, 0.0, 5.0, [&](const BandGridPoint&) { ++visits; });
  EXPECT_EQ(visits, 0);
  EXPECT_THROW(EpipolarBandGrid(points, 0.0), std::invalid_argument);
  EXPECT_THROW(EpipolarBandGrid({{NAN, 0.0, 0}}, 16.0), std::invalid_argument);
}

}  // namespace
}  // namespace motslam
