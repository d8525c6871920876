// search_for_triangulation: epipolar-constrained descriptor matching between two views.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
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


// Every pair tested in candidates2's order, the first nearest kept: the definition that the
// grid-bucketed search must reproduce exactly, rotation check included.
std::vector<DescriptorMatch> brute_force_reference(
    const std::vector<cv::KeyPoint>& kp1, const cv::Mat& d1, const std::vector<int>& c1,
    const std::vector<cv::KeyPoint>& kp2, const cv::Mat& d2, const std::vector<int>& c2,
    const Eigen::Matrix3d& F21, const Eigen::Vector2d& epipole,
    const TriangulationSearchParams& params) {
  std::vector<DescriptorMatch> matches;
  std::vector<std::uint8_t> taken(kp2.size(), 0);
  for (int i1 : c1) {
    const Eigen::Vector3d line = F21 * Eigen::Vector3d(kp1[i1].pt.x, kp1[i1].pt.y, 1.0);
    const double norm2 = line.x() * line.x() + line.y() * line.y();
    int best = params.max_distance + 1, best_i2 = -1;
    for (int i2 : c2) {
      if (taken[i2]) continue;
      const cv::KeyPoint& k2 = kp2[i2];
      const double scale = std::pow(params.scale_factor, k2.octave);
      const double ex = epipole.x() - k2.pt.x, ey = epipole.y() - k2.pt.y;
      if (ex * ex + ey * ey < params.min_epipole_distance2 * scale) continue;
      const double num = line.x() * k2.pt.x + line.y() * k2.pt.y + line.z();
      if (num * num / norm2 >= params.epipolar_chi2 * scale * scale) continue;
      const int dist = hamming_distance(d1.ptr<std::uint8_t>(i1), d2.ptr<std::uint8_t>(i2));
      if (dist > params.max_distance || dist >= best) continue;
      best = dist;
      best_i2 = i2;
    }
    if (best_i2 < 0) continue;
    taken[best_i2] = 1;
    matches.push_back({i1, best_i2, best});
  }
  if (params.check_orientation) matches = filter_by_rotation(matches, kp1, kp2);
  std::sort(matches.begin(), matches.end(),
            [](const DescriptorMatch& a, const DescriptorMatch& b) { return a.query < b.query; });
  return matches;
}

// The search against the definition for one relative motion, with keypoints spread over a
// KITTI-sized image. Descriptors are few prototypes with 0-3 bits flipped, so that many pairs
// tie on distance and the tie rule is exercised.
void expect_brute_force_result(const Eigen::Matrix3d& R21, const Eigen::Vector3d& t21,
                               std::uint64_t seed) {
  const Eigen::Matrix3d K =
      (Eigen::Matrix3d() << 718.9, 0, 607.2, 0, 718.9, 185.2, 0, 0, 1).finished();
  const Eigen::Matrix3d F21 = K.inverse().transpose() * SO3::hat(t21) * R21 * K.inverse();
  // View 1's centre in view 2 lies on every epipolar line (in front of view 2 or behind it).
  const Eigen::Vector3d e = K * t21;
  const Eigen::Vector2d epipole = std::abs(e.z()) > 1e-9
                                      ? Eigen::Vector2d(e.x() / e.z(), e.y() / e.z())
                                      : Eigen::Vector2d(1e12, 1e12);
  cv::RNG rng(seed);
  cv::Mat prototypes(6, 32, CV_8UC1);
  rng.fill(prototypes, cv::RNG::UNIFORM, 0, 256);
  auto make = [&](int n, std::vector<cv::KeyPoint>& kps, cv::Mat& desc) {
    desc.create(n, 32, CV_8UC1);
    for (int i = 0; i < n; ++i) {
      const int octave = rng.uniform(0, 8);
      kps.emplace_back(rng.uniform(0.0f, 1242.0f), rng.uniform(0.0f, 375.0f), 31.0f,
                       rng.uniform(0.0f, 360.0f), 0.0f, octave);
      flip(prototypes.row(rng.uniform(0, 6)), rng.uniform(0, 4)).copyTo(desc.row(i));
    }
  };
  std::vector<cv::KeyPoint> kp1, kp2;
  cv::Mat d1, d2;
  make(700, kp1, d1);
  make(900, kp2, d2);
  std::vector<int> c1, c2;
  for (int i = 0; i < 700; i += 1 + i % 3) c1.push_back(i);
  for (int j = 0; j < 900; ++j) {
    if (j % 5 != 2) c2.push_back(j);
  }
  for (const bool rotation : {false, true}) {
    for (const double chi2 : {3.84, 40.0}) {
      TriangulationSearchParams params;
      params.check_orientation = rotation;
      params.epipolar_chi2 = chi2;
      const auto got = search_for_triangulation(kp1, d1, c1, kp2, d2, c2, F21, epipole, params);
      const auto want = brute_force_reference(kp1, d1, c1, kp2, d2, c2, F21, epipole, params);
      ASSERT_GT(want.size(), 20u) << "the case must match something";
      ASSERT_EQ(got.size(), want.size()) << "rotation " << rotation << ", chi2 " << chi2;
      for (size_t k = 0; k < got.size(); ++k) {
        EXPECT_EQ(got[k].query, want[k].query);
        EXPECT_EQ(got[k].train, want[k].train);
        EXPECT_EQ(got[k].distance, want[k].distance);
      }
    }
  }
}

TEST(SearchForTriangulation, EqualsTheBruteForceDefinitionInForwardMotion) {
  // Forward motion with a turn: the epipole lies inside the image and the epipolar lines run
  // in every direction.
  expect_brute_force_result(SO3::exp(Eigen::Vector3d(0.01, 0.05, -0.02)).matrix(),
                            Eigen::Vector3d(0.1, -0.05, -1.0), 11);
}

TEST(SearchForTriangulation, EqualsTheBruteForceDefinitionInSidewaysAndVerticalMotion) {
  // Sideways and vertical motion: the lines are parallel, horizontal or vertical, and the
  // epipole lies at infinity; then a diagonal motion whose epipole lies far outside the image.
  const Eigen::Matrix3d identity = Eigen::Matrix3d::Identity();
  expect_brute_force_result(identity, Eigen::Vector3d(-1.0, 0.0, 0.0), 12);
  expect_brute_force_result(identity, Eigen::Vector3d(0.0, 1.0, 0.0), 13);
  expect_brute_force_result(SO3::exp(Eigen::Vector3d(0.0, 0.02, 0.01)).matrix(),
                            Eigen::Vector3d(0.7, 0.4, 0.05), 14);
}

}  // namespace
}  // namespace motslam
