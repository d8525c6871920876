// search_for_triangulation: epipolar-constrained descriptor matching between two views.

#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

#include <Eigen/Dense>
#include <opencv2/core.hpp>

#include "motslam/features/orb_matcher.h"
#include "motslam/geometry/so3.h"

namespace motslam {
namespace {

// `d` (1 x 32) with bits 0, 8, 16, ... (n of them) flipped.
cv::Mat flip(const cv::Mat& d, int n) {
  cv::Mat out = d.clone();
  for (int k = 0; k < n; ++k) out.at<uchar>(0, k % 32) ^= static_cast<uchar>(1u << (k / 32));
  return out;
}

TEST(SearchForTriangulation, KeepsEpipolarMatchesAndRejectsCloserDecoysOffTheLine) {
  const Eigen::Matrix3d K = (Eigen::Matrix3d() << 500, 0, 320, 0, 500, 240, 0, 0, 1).finished();
  // View 1 at the origin; view 2 one unit to the right (p_c2 = p_w - (1, 0, 0)).
  const Eigen::Vector3d t21(-1.0, 0.0, 0.0);
  const Eigen::Matrix3d F21 = K.inverse().transpose() * SO3::hat(t21) * K.inverse();
  cv::RNG rng(7);
  const int n = 200;
  std::vector<cv::KeyPoint> kp1, kp2;
  cv::Mat d1(n, 32, CV_8UC1), d2(2 * n, 32, CV_8UC1);
  rng.fill(d1, cv::RNG::UNIFORM, 0, 256);
  std::vector<int> truth;  // keypoint of view 2 that is point i's true match
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d p(rng.uniform(-3.0, 3.0), rng.uniform(-2.0, 2.0), rng.uniform(5.0, 15.0));
    const Eigen::Vector3d x1 = K * p, x2 = K * (p + t21);
    kp1.emplace_back(static_cast<float>(x1.x() / x1.z()), static_cast<float>(x1.y() / x1.z()),
                     31.0f, 0.0f, 0.0f, 0);
    const float u2 = static_cast<float>(x2.x() / x2.z()), v2 = static_cast<float>(x2.y() / x2.z());
    // The true match (10 bits off) and, 30 px off the epipolar line, an exact copy.
    kp2.emplace_back(u2, v2, 31.0f, 0.0f, 0.0f, 0);
    flip(d1.row(i), 10).copyTo(d2.row(2 * i));
    kp2.emplace_back(u2, v2 + 30.0f, 31.0f, 0.0f, 0.0f, 0);
    d1.row(i).copyTo(d2.row(2 * i + 1));
    truth.push_back(2 * i);
  }
  std::vector<int> c1(n), c2(2 * n);
  for (int i = 0; i < n; ++i) c1[i] = i;
  for (int j = 0; j < 2 * n; ++j) c2[j] = j;
  const Eigen::Vector2d far_epipole(1e12, 1e12);  // sideways motion: the epipole is at infinity
  const auto matches = search_for_triangulation(kp1, d1, c1, kp2, d2, c2, F21, far_epipole);
  ASSERT_GE(static_cast<int>(matches.size()), n * 9 / 10);
  for (size_t k = 0; k < matches.size(); ++k) {
    EXPECT_EQ(matches[k].train, truth[matches[k].query]) << "query " << matches[k].query;
    if (k > 0) {
      EXPECT_LT(matches[k - 1].query, matches[k].query);
    }
  }

  // Candidates restrict both sides; the distance bound applies.
  TriangulationSearchParams strict;
  strict.max_distance = 5;
  EXPECT_TRUE(search_for_triangulation(kp1, d1, c1, kp2, d2, c2, F21, far_epipole, strict).empty());
  const std::vector<int> some = {3, 5};
  const auto few = search_for_triangulation(kp1, d1, some, kp2, d2, c2, F21, far_epipole);
  ASSERT_EQ(few.size(), 2u);
  EXPECT_EQ(few[0].query, 3);
  EXPECT_EQ(few[1].query, 5);

  // Keypoints next to the epipole are skipped.
  const Eigen::Vector2d at_first(kp2[0].pt.x, kp2[0].pt.y);
  const auto near = search_for_triangulation(kp1, d1, {0}, kp2, d2, c2, F21, at_first);
  EXPECT_TRUE(near.empty());
}

}  // namespace
}  // namespace motslam
