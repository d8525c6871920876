// Descriptor matching: Hamming distance, grid radius queries, projection search, brute force
// and the rotation-consistency filter, each against a plain reference.

#include <gtest/gtest.h>

#include <algorithm>
#include <bitset>
#include <climits>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include "motslam/features/orb_matcher.h"

namespace motslam {
namespace {

cv::Mat random_descriptors(int n, std::uint64_t seed) {
  cv::RNG rng(seed);
  cv::Mat d(n, 32, CV_8UC1);
  rng.fill(d, cv::RNG::UNIFORM, 0, 256);
  return d;
}

// `d` with `bits` distinct bits flipped.
cv::Mat flip_bits(const cv::Mat& d, int bits, cv::RNG& rng) {
  cv::Mat out = d.clone();
  std::vector<int> idx(256);
  for (int i = 0; i < 256; ++i) idx[i] = i;
  for (int k = 0; k < bits; ++k) {
    std::swap(idx[k], idx[k + rng.uniform(0, 256 - k)]);
    out.at<uchar>(0, idx[k] / 8) ^= static_cast<uchar>(1u << (idx[k] % 8));
  }
  return out;
}

int reference_hamming(const cv::Mat& a, const cv::Mat& b) {
  int n = 0;
  for (int k = 0; k < 32; ++k) n += std::bitset<8>(a.at<uchar>(0, k) ^ b.at<uchar>(0, k)).count();
  return n;
}

std::vector<cv::KeyPoint> random_keypoints(int n, double w, double h, std::uint64_t seed,
                                           double margin = 0.0) {
  cv::RNG rng(seed);
  std::vector<cv::KeyPoint> kps;
  for (int i = 0; i < n; ++i) {
    cv::KeyPoint kp(static_cast<float>(rng.uniform(-margin, w + margin)),
                    static_cast<float>(rng.uniform(-margin, h + margin)), 31.f,
                    static_cast<float>(rng.uniform(0.0, 360.0)), 20.f, rng.uniform(0, 8));
    kps.push_back(kp);
  }
  return kps;
}

TEST(OrbMatcher, HammingDistanceMatchesBitCount) {
  const cv::Mat a = random_descriptors(40, 1), b = random_descriptors(30, 2);
  cv::Mat D;
  hamming_distances(a, b, D);
  ASSERT_EQ(D.rows, 40);
  ASSERT_EQ(D.cols, 30);
  ASSERT_EQ(D.type(), CV_32SC1);
  for (int i = 0; i < 40; ++i) {
    for (int j = 0; j < 30; ++j) {
      const int ref = reference_hamming(a.row(i), b.row(j));
      EXPECT_EQ(D.at<int>(i, j), ref);
      EXPECT_EQ(hamming_distance(a.row(i), b.row(j)), ref);
      // OpenCV's own Hamming norm as a second reference.
      EXPECT_EQ(cv::norm(a.row(i), b.row(j), cv::NORM_HAMMING), ref);
    }
  }
  EXPECT_EQ(hamming_distance(a.row(3), a.row(3)), 0);
  cv::Mat ones(1, 32, CV_8UC1, cv::Scalar(255)), zeros(1, 32, CV_8UC1, cv::Scalar(0));
  EXPECT_EQ(hamming_distance(ones, zeros), 256);
  // Rows of a non-contiguous view work too.
  const cv::Mat wide = random_descriptors(10, 3);
  cv::Mat big(10, 64, CV_8UC1, cv::Scalar(0));
  wide.copyTo(big.colRange(16, 48));
  cv::Mat D2;
  hamming_distances(big.colRange(16, 48), wide, D2);
  for (int i = 0; i < 10; ++i) EXPECT_EQ(D2.at<int>(i, i), 0);
  EXPECT_THROW(hamming_distances(cv::Mat(3, 31, CV_8UC1), wide, D2), std::invalid_argument);
}

TEST(OrbMatcher, GridRadiusQueryEqualsBruteForce) {
  const int W = 1242, H = 375;
  const std::vector<cv::KeyPoint> kps = random_keypoints(3000, W, H, 5, 30.0);
  const KeypointGrid grid(kps, W, H);
  cv::RNG rng(6);
  int total = 0;
  for (int q = 0; q < 400; ++q) {
    const double u = rng.uniform(-40.0, W + 40.0), v = rng.uniform(-40.0, H + 40.0);
    const double r = rng.uniform(0.0, 60.0);
    const int lo = q % 3 == 0 ? -1 : rng.uniform(0, 8);
    const int hi = q % 3 == 0 ? -1 : std::min(7, lo + rng.uniform(0, 3));
    std::vector<int> ref;
    for (int i = 0; i < static_cast<int>(kps.size()); ++i) {
      if (lo >= 0 && kps[i].octave < lo) continue;
      if (hi >= 0 && kps[i].octave > hi) continue;
      if (std::hypot(kps[i].pt.x - u, kps[i].pt.y - v) <= r) ref.push_back(i);
    }
    EXPECT_EQ(grid.in_radius(u, v, r, lo, hi), ref) << "query " << q;
    total += static_cast<int>(ref.size());
  }
  EXPECT_GT(total, 1000);  // the queries do find things
  EXPECT_TRUE(grid.in_radius(100, 100, -1.0).empty());
  EXPECT_TRUE(grid.in_radius(NAN, 100, 10.0).empty());
  EXPECT_THROW(KeypointGrid(kps, 0, H), std::invalid_argument);
}

// Coordinates far beyond int's range (a corrupt keypoint, a query at a huge projection) land
// in the border cells: the cast to a cell index used to overflow to a negative cell.
TEST(OrbMatcher, GridClampsHugeCoordinates) {
  std::vector<cv::KeyPoint> kps(4);
  kps[0].pt = {1e30f, 10.0f};
  kps[1].pt = {10.0f, std::numeric_limits<float>::infinity()};
  kps[2].pt = {-1e30f, -1e30f};
  kps[3].pt = {50.0f, 40.0f};
  const KeypointGrid grid(kps, 100, 80);
  EXPECT_EQ(grid.in_radius(50.0, 40.0, 1.0), std::vector<int>{3});
  // The clamped keypoints are still found where they are.
  EXPECT_EQ(grid.in_radius(static_cast<double>(1e30f), 10.0, 1.0), std::vector<int>{0});
  EXPECT_TRUE(grid.in_radius(-1e300, 5.0, 1.0).empty());
}

// Train side: random descriptors at random positions; queries: noisy copies of some of them
// predicted near their positions.
struct ProjectionScene {
  std::vector<cv::KeyPoint> kps;
  cv::Mat train;
  std::vector<ProjectionQuery> queries;
  cv::Mat query_desc;
  std::vector<int> truth;  // train index of each query
};

ProjectionScene make_scene() {
  ProjectionScene s;
  s.kps = random_keypoints(2000, 1242, 375, 9);
  s.train = random_descriptors(2000, 10);
  cv::RNG rng(11);
  for (int q = 0; q < 300; ++q) {
    const int j = rng.uniform(0, 2000);
    ProjectionQuery pq;
    pq.uv = Eigen::Vector2d(s.kps[j].pt.x + rng.uniform(-3.0, 3.0),
                            s.kps[j].pt.y + rng.uniform(-3.0, 3.0));
    pq.radius = 15.0;
    pq.predicted_octave = q % 2 == 0 ? s.kps[j].octave : -1;
    s.queries.push_back(pq);
    s.query_desc.push_back(flip_bits(s.train.row(j), rng.uniform(0, 40), rng));
    s.truth.push_back(j);
  }
  return s;
}

TEST(OrbMatcher, ProjectionSearchFindsTheNoisyCopies) {
  const ProjectionScene s = make_scene();
  const KeypointGrid grid(s.kps, 1242, 375);
  ProjectionSearchParams p;
  p.unique_train = false;
  const std::vector<DescriptorMatch> m = match_by_projection(s.queries, s.query_desc, grid,
                                                             s.train, p);
  // Random 256-bit strings are ~128 bits apart, so every copy (<= 40 flips) is found.
  ASSERT_EQ(m.size(), s.queries.size());
  for (const DescriptorMatch& mm : m) {
    EXPECT_EQ(mm.train, s.truth[mm.query]);
    EXPECT_EQ(mm.distance, hamming_distance(s.query_desc.row(mm.query), s.train.row(mm.train)));
  }
  // A taken keypoint is skipped.
  std::vector<std::uint8_t> taken(2000, 0);
  taken[s.truth[0]] = 1;
  const std::vector<DescriptorMatch> m2 =
      match_by_projection(s.queries, s.query_desc, grid, s.train, p, &taken);
  EXPECT_TRUE(m2.empty() || m2.front().query != 0);
}

TEST(OrbMatcher, ProjectionSearchEqualsReferenceOnAmbiguousData) {
  // Descriptors drawn near a few prototypes make many candidates close: distance threshold,
  // ratio test, octave window and uniqueness all matter. Compare with a direct implementation.
  const int N = 1500;
  const std::vector<cv::KeyPoint> kps = random_keypoints(N, 400, 300, 21);
  cv::RNG rng(22);
  const cv::Mat protos = random_descriptors(4, 23);
  cv::Mat train;
  for (int i = 0; i < N; ++i) {
    train.push_back(flip_bits(protos.row(i % 4), rng.uniform(0, 60), rng));
  }
  std::vector<ProjectionQuery> queries;
  cv::Mat qd;
  for (int q = 0; q < 400; ++q) {
    ProjectionQuery pq;
    pq.uv = Eigen::Vector2d(rng.uniform(0.0, 400.0), rng.uniform(0.0, 300.0));
    pq.radius = rng.uniform(5.0, 25.0);
    pq.predicted_octave = rng.uniform(-1, 8);
    queries.push_back(pq);
    qd.push_back(flip_bits(protos.row(q % 4), rng.uniform(0, 60), rng));
  }
  const KeypointGrid grid(kps, 400, 300, 20, 15);
  for (bool unique : {false, true}) {
    ProjectionSearchParams p;
    p.max_distance = 70;
    p.ratio = 0.8;
    p.unique_train = unique;
    std::vector<DescriptorMatch> ref;
    for (int q = 0; q < 400; ++q) {
      const ProjectionQuery& pq = queries[q];
      int best = INT_MAX, bj = -1;
      std::vector<std::pair<int, int>> cand;  // (index, distance)
      for (int j = 0; j < N; ++j) {
        if (std::hypot(kps[j].pt.x - pq.uv.x(), kps[j].pt.y - pq.uv.y()) > pq.radius) continue;
        if (pq.predicted_octave >= 0 && (kps[j].octave < pq.predicted_octave - 1 ||
                                         kps[j].octave > pq.predicted_octave)) {
          continue;
        }
        const int d = reference_hamming(qd.row(q), train.row(j));
        cand.push_back({j, d});
        if (d < best) {
          best = d;
          bj = j;
        }
      }
      if (bj < 0 || best > p.max_distance) continue;
      int second = INT_MAX;
      for (const auto& [j, d] : cand) {
        if (j != bj && kps[j].octave == kps[bj].octave) second = std::min(second, d);
      }
      if (second != INT_MAX && best > 0.8 * second) continue;
      ref.push_back({q, bj, best});
    }
    if (unique) {
      std::vector<DescriptorMatch> kept;
      for (const DescriptorMatch& a : ref) {
        bool wins = true;
        for (const DescriptorMatch& b : ref) {
          if (b.train == a.train &&
              (b.distance < a.distance || (b.distance == a.distance && b.query < a.query))) {
            wins = false;
          }
        }
        if (wins) kept.push_back(a);
      }
      ref = kept;
    }
    const std::vector<DescriptorMatch> got = match_by_projection(queries, qd, grid, train, p);
    EXPECT_EQ(got, ref) << "unique " << unique;
    EXPECT_GT(ref.size(), 20u);
  }
}

TEST(OrbMatcher, RotationFilterKeepsTheDominantRotation) {
  // 200 matches rotated by 40 +- 3 degrees and 60 with random rotations.
  cv::RNG rng(31);
  std::vector<cv::KeyPoint> k1, k2;
  std::vector<DescriptorMatch> m;
  for (int i = 0; i < 260; ++i) {
    const float a = static_cast<float>(rng.uniform(0.0, 360.0));
    const float rot = i < 200 ? static_cast<float>(40.0 + rng.uniform(-3.0, 3.0))
                              : static_cast<float>(rng.uniform(0.0, 360.0));
    k1.emplace_back(0.f, 0.f, 31.f, std::fmod(a + rot, 360.f));
    k2.emplace_back(0.f, 0.f, 31.f, a);
    m.push_back({i, i, 0});
  }
  const std::vector<DescriptorMatch> kept = filter_by_rotation(m, k1, k2);
  int inliers = 0;
  for (const DescriptorMatch& mm : kept) {
    inliers += mm.query < 200;
    const double rot = std::fmod(k1[mm.query].angle - k2[mm.train].angle + 360.0, 360.0);
    EXPECT_GE(rot, 24.0);  // bins of 12 degrees: at most the three around 40
    EXPECT_LT(rot, 60.0);
  }
  EXPECT_EQ(inliers, 200);
  EXPECT_LT(kept.size(), 215u);
  EXPECT_TRUE(std::is_sorted(kept.begin(), kept.end(),
                             [](auto& a, auto& b) { return a.query < b.query; }));
}

TEST(OrbMatcher, BruteForceWithRatioUniquenessAndRotation) {
  const int N = 500;
  const cv::Mat d2 = random_descriptors(N, 41);
  std::vector<cv::KeyPoint> k2 = random_keypoints(N, 640, 480, 42), k1;
  cv::RNG rng(43);
  cv::Mat d1;
  std::vector<int> truth;
  for (int i = 0; i < 300; ++i) {
    const int j = (7 * i) % N;
    d1.push_back(flip_bits(d2.row(j), rng.uniform(0, 30), rng));
    cv::KeyPoint kp = k2[j];
    // 250 consistent with a 90 degree rotation, 50 with a random one.
    kp.angle = std::fmod(kp.angle + (i < 250 ? 90.f : static_cast<float>(rng.uniform(0, 360))),
                         360.f);
    k1.push_back(kp);
    truth.push_back(j);
  }
  BruteForceParams p;
  p.check_orientation = false;
  const std::vector<DescriptorMatch> all = match_brute_force(d1, k1, d2, k2, p);
  ASSERT_EQ(all.size(), 300u);
  for (const DescriptorMatch& m : all) EXPECT_EQ(m.train, truth[m.query]);

  p.check_orientation = true;
  const std::vector<DescriptorMatch> rot = match_brute_force(d1, k1, d2, k2, p);
  int consistent = 0;
  for (const DescriptorMatch& m : rot) consistent += m.query < 250;
  EXPECT_EQ(consistent, 250);
  EXPECT_LT(rot.size(), 262u);

  // Two identical train descriptors: the ratio test rejects the query.
  cv::Mat twin = d2.clone();
  d2.row(truth[0]).copyTo(twin.row((truth[0] + 1) % N));
  p.check_orientation = false;
  const std::vector<DescriptorMatch> amb = match_brute_force(d1, k1, twin, k2, p);
  EXPECT_TRUE(std::none_of(amb.begin(), amb.end(), [](auto& m) { return m.query == 0; }));
  // The same query twice: the keypoint goes to the closer one only.
  cv::Mat dup;
  dup.push_back(flip_bits(d2.row(5), 10, rng));
  dup.push_back(flip_bits(d2.row(5), 3, rng));
  const std::vector<DescriptorMatch> u = match_brute_force(dup, {}, d2, {}, p);
  ASSERT_EQ(u.size(), 1u);
  EXPECT_EQ(u[0].query, 1);
  EXPECT_EQ(u[0].distance, 3);
}

TEST(OrbMatcher, MostDistinctiveDescriptorHasTheLeastMedianDistance) {
  // Noisy observations of one descriptor plus two outliers: the chosen row is the one with the
  // least median distance, checked against a direct computation.
  cv::RNG rng(51);
  const cv::Mat truth = random_descriptors(1, 52);
  cv::Mat obs;
  for (int i = 0; i < 9; ++i) obs.push_back(flip_bits(truth, rng.uniform(2, 30), rng));
  obs.push_back(random_descriptors(2, 53));
  const int k = most_distinctive_descriptor(obs);
  std::vector<int> medians;
  for (int i = 0; i < obs.rows; ++i) {
    std::vector<int> d;
    for (int j = 0; j < obs.rows; ++j) d.push_back(reference_hamming(obs.row(i), obs.row(j)));
    std::sort(d.begin(), d.end());
    medians.push_back(d[(d.size() - 1) / 2]);
  }
  EXPECT_EQ(k, std::min_element(medians.begin(), medians.end()) - medians.begin());
  EXPECT_LT(k, 9);  // an observation, not an outlier
  EXPECT_EQ(most_distinctive_descriptor(cv::Mat(0, 32, CV_8UC1)), -1);
  EXPECT_EQ(most_distinctive_descriptor(truth), 0);
}

TEST(OrbMatcher, PredictOctaveFollowsTheScalePyramid) {
  // Seen at level 0 from 10 m: max_distance 10. From 10 / 1.2^k m it is seen k levels up.
  for (int k = 0; k < 8; ++k) {
    EXPECT_EQ(predict_octave(10.0 / std::pow(1.2, k) * 1.0001, 10.0, 1.2, 8), k) << k;
  }
  EXPECT_EQ(predict_octave(20.0, 10.0, 1.2, 8), 0);   // farther than max: level 0
  EXPECT_EQ(predict_octave(0.01, 10.0, 1.2, 8), 7);   // very close: top level
  EXPECT_EQ(predict_octave(0.0, 10.0, 1.2, 8), 0);
}

}  // namespace
}  // namespace motslam
