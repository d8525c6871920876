// OrbExtractor: budget, spread, orientation, rotation and scale behaviour on procedural images.

#include <gtest/gtest.h>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <set>
#include <stdexcept>
#include <vector>

#include "motslam/features/orb_extractor.h"
#include "motslam/features/orb_matcher.h"
#include "test_textured_image.h"

namespace motslam {
namespace {

constexpr double kPi = 3.14159265358979323846;

using testing::textured_image;

std::vector<int> per_level_counts(const OrbFeatures& f, int n_levels) {
  std::vector<int> n(n_levels, 0);
  for (const cv::KeyPoint& kp : f.keypoints) ++n[kp.octave];
  return n;
}

double angle_diff_deg(double a, double b) {  // a - b wrapped to (-180, 180]
  double d = std::fmod(a - b, 360.0);
  if (d <= -180.0) d += 360.0;
  if (d > 180.0) d -= 360.0;
  return d;
}

TEST(OrbExtractor, BudgetIsGeometricPerLevel) {
  const OrbExtractor orb;
  const std::vector<int>& n = orb.features_per_level();
  ASSERT_EQ(n.size(), 8u);
  int sum = 0;
  for (int v : n) sum += v;
  EXPECT_EQ(sum, 2000);
  // n_0 = N (1 - 1/s) / (1 - 1/s^8) = 2000 * 0.16667 / 0.76743 = 434.3
  EXPECT_EQ(n[0], 434);
  for (int l = 1; l + 1 < 8; ++l) EXPECT_NEAR(n[l], n[l - 1] / 1.2, 1.0) << "level " << l;
  EXPECT_NEAR(orb.scale_factors()[7], std::pow(1.2, 7), 1e-12);
  EXPECT_NEAR(orb.level_sigma2()[3] * orb.inv_level_sigma2()[3], 1.0, 1e-12);
}

TEST(OrbExtractor, CountSpreadAndLevelsOnKittiSizedTexture) {
  const OrbExtractor orb;
  const cv::Mat img = textured_image(1242, 375, 1);
  const OrbFeatures f = orb.extract(img);
  const int n = static_cast<int>(f.keypoints.size());
  EXPECT_GE(n, 1900);
  EXPECT_LE(n, 2000);
  ASSERT_EQ(f.descriptors.rows, n);
  EXPECT_EQ(f.descriptors.cols, 32);
  EXPECT_EQ(f.descriptors.type(), CV_8UC1);

  // Each level gets its budget (the texture has corners enough at every scale).
  const std::vector<int> counts = per_level_counts(f, 8);
  for (int l = 0; l < 8; ++l) {
    EXPECT_LE(counts[l], orb.features_per_level()[l]) << "level " << l;
    EXPECT_GE(counts[l], 0.9 * orb.features_per_level()[l]) << "level " << l;
  }

  // Spread: every cell of an 8 x 4 grid holds keypoints, and no cell holds more than three
  // times its share.
  std::vector<int> cell(32, 0);
  for (const cv::KeyPoint& kp : f.keypoints) {
    ++cell[std::min(3, static_cast<int>(kp.pt.y * 4 / 375)) * 8 +
           std::min(7, static_cast<int>(kp.pt.x * 8 / 1242))];
  }
  for (int c = 0; c < 32; ++c) {
    EXPECT_GT(cell[c], 0) << "cell " << c;
    EXPECT_LT(cell[c], 3 * n / 32) << "cell " << c;
  }

  // Attributes: octave, size, angle range; back on its level (the inverse mapping is the same
  // function with the sizes swapped) a keypoint sits on an integer FAST pixel at least
  // kEdgeThreshold px inside the border.
  const std::vector<cv::Mat> pyr = orb.build_pyramid(img);
  for (const cv::KeyPoint& kp : f.keypoints) {
    ASSERT_GE(kp.octave, 0);
    ASSERT_LT(kp.octave, 8);
    const double s = orb.scale_factors()[kp.octave];
    EXPECT_NEAR(kp.size, 31.0 * s, 1e-3);
    EXPECT_GE(kp.angle, 0.f);
    EXPECT_LT(kp.angle, 360.f);
    const cv::Size level = pyr[kp.octave].size();
    const cv::Point2f p = level_to_image(kp.pt, img.size(), level);
    EXPECT_NEAR(p.x, std::round(p.x), 1e-3);
    EXPECT_NEAR(p.y, std::round(p.y), 1e-3);
    const float e = OrbExtractor::kEdgeThreshold - 1e-3f;
    EXPECT_TRUE(p.x >= e && p.y >= e && p.x <= level.width - 1 - e && p.y <= level.height - 1 - e)
        << p << " at level " << kp.octave;
    EXPECT_GE(kp.response, 20.f);  // threshold 20 finds corners in every cell here
  }
}

TEST(OrbExtractor, LevelCoordinatesMapToTheImageExactly) {
  // A Gaussian blob at a sub-pixel centre: its intensity centroid on every pyramid level,
  // mapped by level_to_image, lands on the true centre; ORB-SLAM's p * 1.2^l does not.
  const double cu = 401.3, cv_ = 187.7, sigma = 9.0;
  cv::Mat img(375, 1242, CV_8UC1);
  for (int v = 0; v < img.rows; ++v) {
    for (int u = 0; u < img.cols; ++u) {
      const double r2 = (u - cu) * (u - cu) + (v - cv_) * (v - cv_);
      img.at<uchar>(v, u) = cv::saturate_cast<uchar>(250.0 * std::exp(-0.5 * r2 / (sigma * sigma)));
    }
  }
  const OrbExtractor orb;
  const std::vector<cv::Mat> pyr = orb.build_pyramid(img);
  ASSERT_EQ(pyr.size(), 8u);
  EXPECT_EQ(pyr[7].size(), cv::Size(347, 105));  // round(1242 / 1.2^7), round(375 / 1.2^7)
  double worst_nominal = 0.0;
  for (int l = 0; l < 8; ++l) {
    double m = 0.0, mu = 0.0, mv = 0.0;
    for (int v = 0; v < pyr[l].rows; ++v) {
      for (int u = 0; u < pyr[l].cols; ++u) {
        const double I = pyr[l].at<uchar>(v, u);
        m += I;
        mu += I * u;
        mv += I * v;
      }
    }
    const cv::Point2f c_l(static_cast<float>(mu / m), static_cast<float>(mv / m));
    const cv::Point2f c0 = level_to_image(c_l, pyr[l].size(), img.size());
    EXPECT_NEAR(c0.x, cu, 0.1) << "level " << l;
    EXPECT_NEAR(c0.y, cv_, 0.1) << "level " << l;
    const double s = orb.scale_factors()[l];
    worst_nominal = std::max(worst_nominal, std::hypot(c_l.x * s - cu, c_l.y * s - cv_));
  }
  EXPECT_GT(worst_nominal, 0.8);  // measured 1.12 px
}

TEST(OrbExtractor, Deterministic) {
  const OrbExtractor orb;
  const cv::Mat img = textured_image(640, 240, 7);
  const OrbFeatures a = orb.extract(img), b = orb.extract(img.clone());
  ASSERT_EQ(a.keypoints.size(), b.keypoints.size());
  for (size_t i = 0; i < a.keypoints.size(); ++i) {
    EXPECT_EQ(a.keypoints[i].pt, b.keypoints[i].pt);
    EXPECT_EQ(a.keypoints[i].angle, b.keypoints[i].angle);
    EXPECT_EQ(a.keypoints[i].octave, b.keypoints[i].octave);
  }
  EXPECT_EQ(cv::norm(a.descriptors, b.descriptors, cv::NORM_L1), 0.0);
}

TEST(OrbExtractor, ColourInputIsConvertedAsRgb) {
  const OrbExtractor orb;
  const cv::Mat grey = textured_image(400, 200, 3);
  cv::Mat rgb;
  cv::cvtColor(grey, rgb, cv::COLOR_GRAY2RGB);
  const OrbFeatures a = orb.extract(grey), b = orb.extract(rgb);
  ASSERT_EQ(a.keypoints.size(), b.keypoints.size());
  EXPECT_EQ(cv::norm(a.descriptors, b.descriptors, cv::NORM_L1), 0.0);
}

TEST(OrbExtractor, MaskMovesTheBudgetElsewhere) {
  const OrbExtractor orb;
  const cv::Mat img = textured_image(1242, 375, 2);
  cv::Mat mask(img.size(), CV_8UC1, cv::Scalar(255));
  mask(cv::Rect(0, 0, 621, 375)).setTo(0);
  const OrbFeatures f = orb.extract(img, mask);
  EXPECT_GE(f.keypoints.size(), 1800u);
  for (const cv::KeyPoint& kp : f.keypoints) EXPECT_GE(std::lround(kp.pt.x), 621);
}

TEST(OrbExtractor, FallbackThresholdFindsCornersInLowContrastCells) {
  // Left half: the usual texture. Right half: the same texture squeezed into +-8 grey levels,
  // so FAST with threshold 20 finds nothing there and threshold 7 does.
  cv::Mat img = textured_image(800, 300, 5);
  cv::Mat right = img(cv::Rect(400, 0, 400, 300));
  right.convertTo(right, CV_8UC1, 16.0 / 255.0, 120.0);
  const OrbExtractor with_fallback;
  OrbConfig cfg;
  cfg.min_fast = cfg.ini_fast;
  const OrbExtractor without_fallback(cfg);
  const auto count_right = [](const OrbFeatures& f, float* max_response) {
    int n = 0;
    *max_response = 0.f;
    for (const cv::KeyPoint& kp : f.keypoints) {
      if (kp.pt.x >= 420 && kp.octave == 0) {
        ++n;
        *max_response = std::max(*max_response, kp.response);
      }
    }
    return n;
  };
  float max_with = 0.f, max_without = 0.f;
  const int n_with = count_right(with_fallback.extract(img), &max_with);
  const int n_without = count_right(without_fallback.extract(img), &max_without);
  EXPECT_EQ(n_without, 0);
  EXPECT_GT(n_with, 50);
  EXPECT_LT(max_with, 20.f);  // found with threshold 7, so scored below 20
}

TEST(OrbExtractor, IntensityCentroidOfARamp) {
  // A linear ramp rising along direction a has its centroid along a.
  for (double a_deg : {0.0, 30.0, 100.0, 200.0, 315.0}) {
    const double a = a_deg * kPi / 180.0;
    cv::Mat img(64, 64, CV_8UC1);
    for (int v = 0; v < 64; ++v) {
      for (int u = 0; u < 64; ++u) {
        img.at<uchar>(v, u) = cv::saturate_cast<uchar>(
            128.0 + 3.5 * ((u - 32) * std::cos(a) + (v - 32) * std::sin(a)));
      }
    }
    EXPECT_NEAR(angle_diff_deg(intensity_centroid_angle(img, 32, 32), a_deg), 0.0, 1.0)
        << a_deg;
  }
}

TEST(OrbExtractor, RotationInvariance) {
  // Rotate a square texture by 30 degrees about its centre and compare keypoints that land on
  // the same scene point at the same level.
  const int S = 640;
  const cv::Mat img = textured_image(S, S, 11, 4000);
  const cv::Point2f c(0.5f * (S - 1), 0.5f * (S - 1));
  const double rot_deg = 30.0;
  const cv::Mat R = cv::getRotationMatrix2D(c, rot_deg, 1.0);  // counter-clockwise on screen
  cv::Mat rotated;
  cv::warpAffine(img, rotated, R, img.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT_101);

  const OrbExtractor orb;
  const OrbFeatures f0 = orb.extract(img), f1 = orb.extract(rotated);
  // Inverse map: rotated pixel -> original pixel.
  cv::Mat Rinv;
  cv::invertAffineTransform(R, Rinv);
  const KeypointGrid grid0(f0.keypoints, S, S);

  std::vector<double> angle_diffs;
  int n_pairs = 0, n_desc_ok = 0;
  for (size_t i = 0; i < f1.keypoints.size(); ++i) {
    const cv::KeyPoint& k1 = f1.keypoints[i];
    if (cv::norm(k1.pt - c) > 0.4 * S) continue;  // away from the reflected corners
    const double u = Rinv.at<double>(0, 0) * k1.pt.x + Rinv.at<double>(0, 1) * k1.pt.y +
                     Rinv.at<double>(0, 2);
    const double v = Rinv.at<double>(1, 0) * k1.pt.x + Rinv.at<double>(1, 1) * k1.pt.y +
                     Rinv.at<double>(1, 2);
    const double tol = 1.5 * orb.scale_factors()[k1.octave];
    const std::vector<int> near = grid0.in_radius(u, v, tol, k1.octave, k1.octave);
    if (near.empty()) continue;
    const int j = near.front();
    ++n_pairs;
    // In image coordinates (v down) a counter-clockwise turn on screen lowers the angle.
    angle_diffs.push_back(angle_diff_deg(f0.keypoints[j].angle, k1.angle));
    if (hamming_distance(f0.descriptors.row(j), f1.descriptors.row(static_cast<int>(i))) <=
        kOrbThLow) {
      ++n_desc_ok;
    }
  }
  ASSERT_GT(n_pairs, 300);
  std::sort(angle_diffs.begin(), angle_diffs.end());
  EXPECT_NEAR(angle_diffs[angle_diffs.size() / 2], rot_deg, 2.0);
  const auto within = std::count_if(angle_diffs.begin(), angle_diffs.end(),
                                    [&](double d) { return std::abs(d - rot_deg) < 8.0; });
  EXPECT_GT(static_cast<double>(within) / n_pairs, 0.8);  // measured 0.89
  EXPECT_GT(static_cast<double>(n_desc_ok) / n_pairs, 0.8);  // measured 0.93

  // The brute-force matcher, rotation check on, finds mostly correct correspondences.
  const std::vector<DescriptorMatch> m =
      match_brute_force(f1.descriptors, f1.keypoints, f0.descriptors, f0.keypoints);
  ASSERT_GT(m.size(), 400u);
  int correct = 0;
  for (const DescriptorMatch& mm : m) {
    const cv::Point2f p1 = f1.keypoints[mm.query].pt, p0 = f0.keypoints[mm.train].pt;
    const double u = Rinv.at<double>(0, 0) * p1.x + Rinv.at<double>(0, 1) * p1.y +
                     Rinv.at<double>(0, 2);
    const double v = Rinv.at<double>(1, 0) * p1.x + Rinv.at<double>(1, 1) * p1.y +
                     Rinv.at<double>(1, 2);
    if (std::hypot(u - p0.x, v - p0.y) < 3.0 * orb.scale_factors()[f1.keypoints[mm.query].octave])
      ++correct;
  }
  EXPECT_GT(static_cast<double>(correct) / m.size(), 0.95);  // measured 0.995
}

TEST(OrbExtractor, DownscalingByTheScaleFactorShiftsOctavesByOne) {
  const cv::Mat img = textured_image(1242, 375, 13);
  cv::Mat small;
  cv::resize(img, small, cv::Size(1035, 313), 0, 0, cv::INTER_LINEAR);
  const OrbExtractor orb;
  const OrbFeatures f0 = orb.extract(img), f1 = orb.extract(small);
  const KeypointGrid grid0(f0.keypoints, img.cols, img.rows);
  std::vector<int> shift_count(17, 0);
  int n = 0;
  for (size_t i = 0; i < f1.keypoints.size(); ++i) {
    const cv::KeyPoint& k1 = f1.keypoints[i];
    // The same scene point in the full image, at the level one up.
    const double tol = 1.5 * orb.scale_factors()[k1.octave + 1 < 8 ? k1.octave + 1 : 7];
    const std::vector<int> near = grid0.in_radius(k1.pt.x * 1.2, k1.pt.y * 1.2, tol);
    int best = -1, best_d = kOrbThLow + 1;
    for (int j : near) {
      const int d =
          hamming_distance(f0.descriptors.row(j), f1.descriptors.row(static_cast<int>(i)));
      if (d < best_d) {
        best_d = d;
        best = j;
      }
    }
    if (best < 0) continue;
    ++n;
    ++shift_count[8 + f0.keypoints[best].octave - k1.octave];
  }
  ASSERT_GT(n, 300);
  EXPECT_GT(static_cast<double>(shift_count[9]) / n, 0.8);  // measured 0.92
  EXPECT_GT(shift_count[9], 3 * (shift_count[8] + shift_count[10]));
}

TEST(OrbExtractor, DescriptorsSeeTheBlurredImageAndRefuseBorderKeypoints) {
  // A single bright pixel moved over the patch: unblurred, a test pair can only fire when its
  // second point is that pixel, so the bits summed over all positions would be at most 256.
  // After the 7x7 Gaussian the pixel is a blob that fires every pair pointing into it.
  int bits = 0;
  for (int dv = -12; dv <= 12; ++dv) {
    for (int du = -12; du <= 12; ++du) {
      cv::Mat img(101, 101, CV_8UC1, cv::Scalar(0));
      img.at<uchar>(50 + dv, 50 + du) = 255;
      const cv::Mat d = compute_orb_descriptors(img, {cv::KeyPoint(50.f, 50.f, 31.f, 0.f)});
      ASSERT_EQ(d.rows, 1);
      for (int k = 0; k < 32; ++k) bits += __builtin_popcount(d.at<uchar>(0, k));
    }
  }
  EXPECT_GT(bits, 1000);

  // Steering: a patch turned by 90 degrees (a pixel permutation, no resampling) gets its
  // angle turned by 90 and, the pattern being turned with it, the same descriptor up to the
  // rounding of the turned pattern points (measured: 0 bits).
  const cv::Mat tex = textured_image(121, 121, 17, 300);
  cv::Mat turned;
  cv::rotate(tex, turned, cv::ROTATE_90_COUNTERCLOCKWISE);  // (u, v) -> (v, 120 - u)
  const float a = intensity_centroid_angle(tex, 60, 60);
  const float b = intensity_centroid_angle(turned, 60, 60);
  EXPECT_NEAR(angle_diff_deg(a, b), 90.0, 1e-3);
  const cv::Mat da = compute_orb_descriptors(tex, {cv::KeyPoint(60.f, 60.f, 31.f, a)});
  const cv::Mat db = compute_orb_descriptors(turned, {cv::KeyPoint(60.f, 60.f, 31.f, b)});
  EXPECT_LE(hamming_distance(da, db), 4);

  // Keypoints too close to the border are refused, not dropped.
  const cv::Mat img(100, 100, CV_8UC1, cv::Scalar(0));
  EXPECT_NO_THROW(compute_orb_descriptors(img, {cv::KeyPoint(19.f, 80.f, 31.f, 0.f)}));
  EXPECT_THROW(compute_orb_descriptors(img, {cv::KeyPoint(18.9f, 50.f, 31.f, 0.f)}),
               std::invalid_argument);
  EXPECT_THROW(compute_orb_descriptors(img, {cv::KeyPoint(50.f, 81.f, 31.f, 0.f)}),
               std::invalid_argument);
}

TEST(OrbExtractor, InitialisationRecipeMatchesAShiftedFrame) {
  // Frame 2 is frame 1 shifted by (6, -4) px. The SearchForInitialization recipe of
  // orb_matcher.h (window search around the previous position, then the rotation check)
  // finds the level-0 keypoints again at the shifted place.
  const cv::Mat big = textured_image(700, 340, 19);
  const cv::Mat f1_img = big(cv::Rect(20, 20, 640, 300)).clone();
  const cv::Mat f2_img = big(cv::Rect(14, 24, 640, 300)).clone();  // content moves by (6, -4)
  const OrbExtractor orb;
  const OrbFeatures f1 = orb.extract(f1_img), f2 = orb.extract(f2_img);
  const KeypointGrid grid2(f2.keypoints, 640, 300);
  std::vector<ProjectionQuery> queries;
  cv::Mat qd;
  std::vector<int> query_kp;
  for (int i = 0; i < static_cast<int>(f1.keypoints.size()); ++i) {
    if (f1.keypoints[i].octave != 0) continue;
    ProjectionQuery q;
    q.uv = Eigen::Vector2d(f1.keypoints[i].pt.x, f1.keypoints[i].pt.y);
    q.radius = 100.0;
    q.predicted_octave = 0;
    queries.push_back(q);
    qd.push_back(f1.descriptors.row(i));
    query_kp.push_back(i);
  }
  ProjectionSearchParams p;
  p.octaves_below = p.octaves_above = 0;
  p.max_distance = kOrbThLow;
  p.ratio = 0.9;
  p.ratio_same_octave_only = false;
  std::vector<DescriptorMatch> m = match_by_projection(queries, qd, grid2, f2.descriptors, p);
  for (DescriptorMatch& mm : m) mm.query = query_kp[mm.query];
  m = filter_by_rotation(m, f1.keypoints, f2.keypoints);
  ASSERT_GT(m.size(), 200u);  // measured 249 of 434 level-0 keypoints
  int correct = 0;
  for (const DescriptorMatch& mm : m) {
    const cv::Point2f d = f2.keypoints[mm.train].pt - f1.keypoints[mm.query].pt;
    correct += std::hypot(d.x - 6.f, d.y + 4.f) < 1.0;
  }
  EXPECT_GT(static_cast<double>(correct) / m.size(), 0.95);  // measured 0.99
}

TEST(OrbExtractor, OutputDoesNotDependOnOpenCvsThreadCount) {
  // The levels run on OpenCV's threads; sequential, one, two and four threads give the same
  // keypoints, attributes and descriptors, in the same order.
  const int before = cv::getNumThreads();
  const OrbExtractor orb;
  const cv::Mat img = textured_image(1242, 375, 23);
  cv::Mat mask(img.size(), CV_8UC1, cv::Scalar(255));
  mask(cv::Rect(300, 100, 400, 150)).setTo(0);
  cv::setNumThreads(1);
  const OrbFeatures ref = orb.extract(img, mask);
  ASSERT_GT(ref.keypoints.size(), 1800u);
  for (int threads : {0, 2, 4}) {
    cv::setNumThreads(threads);
    const OrbFeatures f = orb.extract(img, mask);
    ASSERT_EQ(f.keypoints.size(), ref.keypoints.size()) << threads;
    for (size_t i = 0; i < f.keypoints.size(); ++i) {
      ASSERT_EQ(f.keypoints[i].pt, ref.keypoints[i].pt) << threads << " " << i;
      ASSERT_EQ(f.keypoints[i].octave, ref.keypoints[i].octave);
      ASSERT_EQ(f.keypoints[i].angle, ref.keypoints[i].angle);
      ASSERT_EQ(f.keypoints[i].response, ref.keypoints[i].response);
    }
    EXPECT_EQ(cv::norm(f.descriptors, ref.descriptors, cv::NORM_L1), 0.0) << threads;
  }
  cv::setNumThreads(before);
}

TEST(OrbExtractor, QuadtreeKeepsTheStrongestPerNodeAndSpreads) {
  // A dense cluster of 2000 candidates in one corner and 7 weaker isolated ones, each alone
  // in a 128 px cell of the rest: unlike a strongest-first cut, the quadtree keeps all
  // isolated ones and fills the rest of the budget from the cluster.
  cv::RNG rng(3);
  std::vector<cv::KeyPoint> cand;
  for (int i = 0; i < 2000; ++i) {
    cand.emplace_back(cv::Point2f(static_cast<float>(rng.uniform(0, 50)),
                                  static_cast<float>(rng.uniform(0, 50))),
                      7.f, -1.f, static_cast<float>(rng.uniform(1, 30)));
  }
  for (int i = 1; i < 8; ++i) {
    cand.emplace_back(cv::Point2f(64.f + 128.f * (i % 4), 64.f + 128.f * (i / 4)), 7.f, -1.f,
                      0.5f);
  }
  const std::vector<cv::KeyPoint> out = distribute_quadtree(cand, 0.f, 512.f, 0.f, 256.f, 100);
  ASSERT_EQ(out.size(), 100u);
  int isolated = 0;
  for (const cv::KeyPoint& kp : out) isolated += kp.pt.x >= 64.f || kp.pt.y >= 64.f;
  EXPECT_EQ(isolated, 7);
  // No duplicates, all from the candidates.
  std::set<std::pair<float, float>> seen;
  for (const cv::KeyPoint& kp : out) EXPECT_TRUE(seen.insert({kp.pt.x, kp.pt.y}).second);

  // Two candidates alone in a node after one split: the stronger one is kept.
  const std::vector<cv::KeyPoint> two = {cv::KeyPoint(10.f, 10.f, 7.f, -1.f, 5.f),
                                         cv::KeyPoint(12.f, 12.f, 7.f, -1.f, 9.f),
                                         cv::KeyPoint(200.f, 200.f, 7.f, -1.f, 1.f)};
  const std::vector<cv::KeyPoint> picked = distribute_quadtree(two, 0.f, 256.f, 0.f, 256.f, 2);
  ASSERT_EQ(picked.size(), 2u);
  EXPECT_EQ(picked[0].pt, cv::Point2f(12.f, 12.f));
  EXPECT_EQ(picked[1].pt, cv::Point2f(200.f, 200.f));

  // Fewer candidates than wanted: all of them.
  EXPECT_EQ(distribute_quadtree(two, 0.f, 256.f, 0.f, 256.f, 10).size(), 3u);
  EXPECT_TRUE(distribute_quadtree({}, 0.f, 256.f, 0.f, 256.f, 10).empty());
}

TEST(OrbExtractor, SmallAndInvalidInput) {
  const OrbExtractor orb;
  const OrbFeatures tiny = orb.extract(cv::Mat(30, 30, CV_8UC1, cv::Scalar(0)));
  EXPECT_TRUE(tiny.keypoints.empty());
  EXPECT_EQ(tiny.descriptors.rows, 0);
  EXPECT_EQ(tiny.descriptors.cols, 32);
  // A flat image has no corners.
  EXPECT_TRUE(orb.extract(cv::Mat(200, 300, CV_8UC1, cv::Scalar(90))).keypoints.empty());

  EXPECT_THROW(orb.extract(cv::Mat()), std::invalid_argument);
  EXPECT_THROW(orb.extract(cv::Mat(50, 50, CV_32FC1)), std::invalid_argument);
  EXPECT_THROW(orb.extract(cv::Mat(50, 50, CV_8UC1), cv::Mat(40, 50, CV_8UC1)),
               std::invalid_argument);
  OrbConfig bad;
  bad.scale_factor = 1.0;
  EXPECT_THROW(OrbExtractor{bad}, std::invalid_argument);
  bad = OrbConfig();
  bad.min_fast = 30;
  EXPECT_THROW(OrbExtractor{bad}, std::invalid_argument);
  bad = OrbConfig();
  bad.n_features = 0;
  EXPECT_THROW(OrbExtractor{bad}, std::invalid_argument);
}

TEST(OrbExtractor, OctaveInvSigma2) {
  EXPECT_DOUBLE_EQ(octave_inv_sigma2(0), 1.0);
  EXPECT_NEAR(octave_inv_sigma2(1), 1.0 / 1.44, 1e-15);
  EXPECT_NEAR(octave_inv_sigma2(7, 1.2), std::pow(1.2, -14.0), 1e-15);
  EXPECT_THROW(octave_inv_sigma2(-1), std::invalid_argument);
  EXPECT_THROW(octave_inv_sigma2(0, 0.5), std::invalid_argument);
}

}  // namespace
}  // namespace motslam
