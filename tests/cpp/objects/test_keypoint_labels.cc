// Keypoint labels from instance maps (with the dilation margin) and from boxes.

#include <gtest/gtest.h>

#include <stdexcept>

#include "motslam/objects/keypoint_labels.h"

namespace motslam {
namespace {

using Points = Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>;

Points pts(std::initializer_list<std::pair<double, double>> list) {
  Points p(static_cast<Eigen::Index>(list.size()), 2);
  Eigen::Index i = 0;
  for (const auto& [u, v] : list) p.row(i++) << u, v;
  return p;
}

// 40 x 30 map: detection 0 on columns 5-9 rows 5-9, detection 1 on columns 20-29 rows 10-19.
cv::Mat two_masks() {
  cv::Mat m = cv::Mat::zeros(30, 40, CV_32SC1);
  m(cv::Rect(5, 5, 5, 5)).setTo(1);
  m(cv::Rect(20, 10, 10, 10)).setTo(2);
  return m;
}

TEST(KeypointLabels, InsideMasksAndBackground) {
  const cv::Mat m = two_masks();
  // Rounded to the nearest pixel: 9.4 -> 9 (inside), 9.6 -> 10 (outside).
  const Points p = pts({{7, 7}, {9.4, 9.4}, {9.6, 7}, {25, 15}, {0, 0}, {39, 29}});
  EXPECT_EQ(label_keypoints(p, m, {4, 7}, 0), (std::vector<int>{4, 4, 0, 7, 0, 0}));
  // An unconfirmed detection marks its keypoints -1, not background.
  EXPECT_EQ(label_keypoints(p, m, {-1, 7}, 0), (std::vector<int>{-1, -1, 0, 7, 0, 0}));
  // cv::KeyPoint input gives the same.
  std::vector<cv::KeyPoint> kps;
  for (Eigen::Index i = 0; i < p.rows(); ++i) kps.emplace_back(float(p(i, 0)), float(p(i, 1)), 7.f);
  EXPECT_EQ(label_keypoints(kps, m, {4, 7}, 0), (std::vector<int>{4, 4, 0, 7, 0, 0}));
}

TEST(KeypointLabels, DilationMarginIsAEuclideanDisc) {
  const cv::Mat m = two_masks();
  // (12, 7) is 3 px right of the mask's column 9; (12, 12) is (3, 3) from corner (9, 9),
  // distance 4.24; (3, 3) is (2, 2) from corner (5, 5), distance 2.83.
  const Points p = pts({{12, 7}, {12, 12}, {3, 3}, {13, 7}});
  EXPECT_EQ(label_keypoints(p, m, {4, 7}, 3), (std::vector<int>{4, 0, 4, 0}));
  EXPECT_EQ(label_keypoints(p, m, {4, 7}, 2), (std::vector<int>{0, 0, 0, 0}));
  EXPECT_EQ(label_keypoints(p, m, {4, 7}, 5), (std::vector<int>{4, 4, 4, 4}));
  // Out of the image but within the margin of a mask pixel at the border.
  cv::Mat edge = cv::Mat::zeros(10, 10, CV_32SC1);
  edge.at<int>(0, 0) = 1;
  EXPECT_EQ(label_keypoints(pts({{-2, 0}, {-3, 0}}), edge, {9}, 2), (std::vector<int>{9, 0}));
}

TEST(KeypointLabels, NearestMaskWinsAndOwnMaskHasPriority) {
  cv::Mat m = cv::Mat::zeros(20, 30, CV_32SC1);
  m(cv::Rect(0, 0, 10, 20)).setTo(1);   // columns 0-9
  m(cv::Rect(14, 0, 10, 20)).setTo(2);  // columns 14-23
  // Column 11 is 2 from mask 1 and 3 from mask 2; column 12 the reverse; between 10 and 13
  // with a margin of 5 both reach.
  const Points p = pts({{11, 5}, {12, 5}, {9, 5}, {14, 5}});
  EXPECT_EQ(label_keypoints(p, m, {1, 2}, 5), (std::vector<int>{1, 2, 1, 2}));
  // Equidistant: the lower detection index.
  cv::Mat t = cv::Mat::zeros(5, 5, CV_32SC1);
  t.at<int>(2, 0) = 2;
  t.at<int>(2, 4) = 1;
  EXPECT_EQ(label_keypoints(pts({{2, 2}}), t, {5, 6}, 2), (std::vector<int>{5}));
}

TEST(KeypointLabels, RejectsBadInput) {
  const cv::Mat m = two_masks();
  const Points p = pts({{7, 7}});
  EXPECT_EQ(label_keypoints(p, m, {4}, 0), (std::vector<int>{4}));  // only pixels read count
  EXPECT_THROW(label_keypoints(pts({{25, 15}}), m, {4}, 0), std::invalid_argument);  // 2 > 1
  EXPECT_THROW(label_keypoints(p, m, {0, 7}, 0), std::invalid_argument);   // id 0
  EXPECT_THROW(label_keypoints(p, m, {4, 7}, -1), std::invalid_argument);  // margin
  cv::Mat f;
  m.convertTo(f, CV_16UC1);
  EXPECT_THROW(label_keypoints(p, f, {4, 7}, 0), std::invalid_argument);  // type
}

TEST(KeypointLabels, Boxes) {
  Eigen::Matrix<double, Eigen::Dynamic, 4, Eigen::RowMajor> b(2, 4);
  b << 0, 0, 100, 100,  //
      40, 40, 60, 60;
  const Points p = pts({{10, 10}, {50, 50}, {101, 50}, {103, 50}, {61.5, 50}});
  EXPECT_EQ(label_keypoints_in_boxes(p, b, {3, -1}, 0), (std::vector<int>{3, -1, 0, 0, 3}));
  // With a margin of 2 the keypoint at u = 61.5 is on the smaller box too and takes it.
  EXPECT_EQ(label_keypoints_in_boxes(p, b, {3, -1}, 2), (std::vector<int>{3, -1, 3, 0, -1}));
  EXPECT_THROW(label_keypoints_in_boxes(p, b, {3}, 0), std::invalid_argument);
  EXPECT_THROW(label_keypoints_in_boxes(p, b, {3, 4}, -1.0), std::invalid_argument);
}

}  // namespace
}  // namespace motslam
