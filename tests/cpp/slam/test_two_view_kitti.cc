// Two-view initialisation on real images: KITTI odometry sequence 06, frames 0-3 and 0-5 (gray,
// left camera), ORB features and brute-force matching, against the ground-truth motion.
//
// The data folder is $MOTSLAM_SHARED_DATA, else ../shared/data beside the repository (found from
// this file's path); the test is skipped when the snippet is absent.

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "motslam/features/orb_extractor.h"
#include "motslam/features/orb_matcher.h"
#include "motslam/slam/two_view_initializer.h"
#include "test_two_view_scene.h"

namespace motslam {
namespace {

namespace fs = std::filesystem;

fs::path shared_data() {
  if (const char* env = std::getenv("MOTSLAM_SHARED_DATA")) return fs::path(env);
  // tests/cpp/slam/<this file> -> repository root -> its parent -> shared/data
  const fs::path repository = fs::path(__FILE__).parent_path().parent_path().parent_path().parent_path();
  return repository.parent_path() / "shared" / "data";
}

// Rows of 12 numbers (3x4 row-major) of a KITTI calib (no key) or poses file.
std::vector<Eigen::Matrix4d> read_3x4_rows(const fs::path& path) {
  std::ifstream in(path);
  std::vector<Eigen::Matrix4d> rows;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream s(line);
    Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
    int k = 0;
    for (double v; k < 12 && (s >> v); ++k) T(k / 4, k % 4) = v;
    if (k == 12) rows.push_back(T);
  }
  return rows;
}

// ORB-SLAM's SearchForInitialization: each level-0 keypoint of the reference looks for a level-0
// keypoint of the current frame within 100 px of its own position.
std::vector<DescriptorMatch> search_for_initialization(const OrbFeatures& ref,
                                                       const OrbFeatures& cur, int width,
                                                       int height) {
  std::vector<int> level0;
  for (int i = 0; i < static_cast<int>(ref.keypoints.size()); ++i) {
    if (ref.keypoints[i].octave == 0) level0.push_back(i);
  }
  std::vector<ProjectionQuery> queries;
  cv::Mat query_descriptors(static_cast<int>(level0.size()), kOrbDescriptorBytes, CV_8UC1);
  for (int q = 0; q < static_cast<int>(level0.size()); ++q) {
    const cv::KeyPoint& kp = ref.keypoints[level0[q]];
    queries.push_back({Eigen::Vector2d(kp.pt.x, kp.pt.y), 100.0, 0});
    ref.descriptors.row(level0[q]).copyTo(query_descriptors.row(q));
  }
  ProjectionSearchParams params;
  params.max_distance = kOrbThLow;
  params.ratio = 0.9;
  params.ratio_same_octave_only = false;
  params.octaves_below = 0;
  params.octaves_above = 0;
  const KeypointGrid grid(cur.keypoints, width, height);
  std::vector<DescriptorMatch> matches =
      match_by_projection(queries, query_descriptors, grid, cur.descriptors, params);
  for (DescriptorMatch& m : matches) m.query = level0[m.query];
  return filter_by_rotation(matches, ref.keypoints, cur.keypoints);
}

struct PairResult {
  TwoViewResult result;
  double rotation_error_deg = 0.0, direction_error_deg = 0.0;
};

class TwoViewKitti : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = shared_data() / "kitti_odom_snippets" / "seq06_f000-050";
    if (!fs::exists(dir_ / "image_0" / "000005.png")) {
      GTEST_SKIP() << "KITTI snippet not found at " << dir_ << " (set MOTSLAM_SHARED_DATA)";
    }
    const std::vector<Eigen::Matrix4d> calib = read_3x4_rows(dir_ / "calib.txt");
    poses_ = read_3x4_rows(dir_ / "poses.txt");
    ASSERT_GE(calib.size(), 1u);
    ASSERT_GE(poses_.size(), 6u);
    P0_ = calib[0];
  }

  cv::Mat image(int index) const {
    char name[32];
    std::snprintf(name, sizeof(name), "%06d.png", index);
    return cv::imread((dir_ / "image_0" / name).string(), cv::IMREAD_GRAYSCALE);
  }

  // Frames 0 and cur_index: ORB features, brute-force matching with `match_params`, two-view
  // initialisation, errors against the ground truth T_cur_ref = T_w_cur^-1 T_w_ref.
  PairResult run_pair(int cur_index, const BruteForceParams& match_params) const {
    const cv::Mat img_ref = image(0), img_cur = image(cur_index);
    EXPECT_FALSE(img_ref.empty());
    EXPECT_FALSE(img_cur.empty());
    const PinholeCamera camera(P0_(0, 0), P0_(1, 1), P0_(0, 2), P0_(1, 2), img_ref.cols,
                               img_ref.rows);
    const OrbExtractor orb;
    const OrbFeatures f_ref = orb.extract(img_ref), f_cur = orb.extract(img_cur);
    const std::vector<DescriptorMatch> matches = match_brute_force(
        f_ref.descriptors, f_ref.keypoints, f_cur.descriptors, f_cur.keypoints, match_params);
    const std::size_t n_init_search =
        search_for_initialization(f_ref, f_cur, img_ref.cols, img_ref.rows).size();
    PairResult out;
    out.result = TwoViewInitializer(camera).initialize(f_ref.keypoints, f_cur.keypoints, matches);
    const Eigen::Matrix4d T_true = poses_[cur_index].inverse() * poses_[0];
    out.rotation_error_deg =
        testing::rotation_error_deg(out.result.T_cw.rotation(), T_true.topLeftCorner<3, 3>());
    out.direction_error_deg = testing::direction_error_deg(out.result.T_cw.translation(),
                                                           T_true.topRightCorner<3, 1>());
    const TwoViewResult& r = out.result;
    std::printf("KITTI 06 frames 0-%d: %zu brute-force matches (ORB-SLAM's initialisation "
                "search: %zu), %s: %s; true rotation %.3f deg, |t| %.3f m; rotation error "
                "%.3f deg, translation direction error %.3f deg\n",
                cur_index, matches.size(), n_init_search, to_string(r.status), r.message.c_str(),
                testing::rotation_error_deg(T_true.topLeftCorner<3, 3>(),
                                            Eigen::Matrix3d::Identity()),
                T_true.topRightCorner<3, 1>().norm(), out.rotation_error_deg,
                out.direction_error_deg);
    return out;
  }

  fs::path dir_;
  std::vector<Eigen::Matrix4d> poses_;
  Eigen::Matrix4d P0_ = Eigen::Matrix4d::Identity();
};

// OpenCV's five-point RANSAC (findEssentialMat + recoverPose) on the same matches gives similar
// errors (0.34 deg / 0.52 deg for 0-3, 0.54 deg / 0.41 deg for 0-5): the bounds reflect the
// keypoints' accuracy on these images, not the solver.
TEST_F(TwoViewKitti, Frames0And3) {
  const PairResult p = run_pair(3, BruteForceParams());
  ASSERT_TRUE(p.result.ok()) << to_string(p.result.status) << ": " << p.result.message;
  EXPECT_EQ(p.result.model, TwoViewModel::kFundamental);
  EXPECT_LT(p.rotation_error_deg, 0.6);
  EXPECT_LT(p.direction_error_deg, 1.5);
  EXPECT_GT(p.result.n_triangulated, 80);
}

TEST_F(TwoViewKitti, Frames0And5) {
  // Six metres of forward motion: the default matcher keeps 120 matches whose robust parallax
  // falls short of 1 degree; a looser matcher (distance 64, ratio 0.9) gives enough.
  BruteForceParams loose;
  loose.max_distance = 64;
  loose.ratio = 0.9;
  const PairResult p = run_pair(5, loose);
  ASSERT_TRUE(p.result.ok()) << to_string(p.result.status) << ": " << p.result.message;
  EXPECT_EQ(p.result.model, TwoViewModel::kFundamental);
  EXPECT_LT(p.rotation_error_deg, 0.8);
  EXPECT_LT(p.direction_error_deg, 2.0);
  EXPECT_GT(p.result.n_triangulated, 50);
}

}  // namespace
}  // namespace motslam
