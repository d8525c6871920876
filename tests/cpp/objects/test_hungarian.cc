// linear_assignment against brute force over every injection, on random square and
// rectangular matrices, with ties and forbidden (+inf) entries.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <set>
#include <stdexcept>

#include "motslam/objects/hungarian.h"

namespace motslam {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

struct Optimum {
  int pairs = 0;
  double cost = 0.0;
};

// Best (most finite pairs, then least cost) over all injections of the smaller side.
Optimum brute_force(const Eigen::MatrixXd& c) {
  const bool t = c.rows() > c.cols();
  const Eigen::MatrixXd a = t ? Eigen::MatrixXd(c.transpose()) : c;
  const int n = static_cast<int>(a.rows()), m = static_cast<int>(a.cols());
  std::vector<int> cols(m);
  std::iota(cols.begin(), cols.end(), 0);
  Optimum best{-1, 0.0};
  // Every injection rows -> cols is the first n entries of some permutation of the columns.
  std::set<std::vector<int>> seen;
  do {
    std::vector<int> head(cols.begin(), cols.begin() + n);
    if (!seen.insert(head).second) continue;
    Optimum o;
    for (int i = 0; i < n; ++i) {
      if (std::isinf(a(i, head[i]))) continue;
      ++o.pairs;
      o.cost += a(i, head[i]);
    }
    if (o.pairs > best.pairs || (o.pairs == best.pairs && o.cost < best.cost)) best = o;
  } while (std::next_permutation(cols.begin(), cols.end()));
  if (best.pairs < 0) best.pairs = 0;
  return best;
}

void expect_valid(const Eigen::MatrixXd& c, const Assignment& a) {
  ASSERT_EQ(a.rows.size(), a.cols.size());
  std::set<int> rows, cols;
  double cost = 0.0;
  for (int p = 0; p < a.size(); ++p) {
    EXPECT_TRUE(rows.insert(a.rows[p]).second) << "row used twice";
    EXPECT_TRUE(cols.insert(a.cols[p]).second) << "column used twice";
    if (p > 0) {
      EXPECT_LT(a.rows[p - 1], a.rows[p]);
    }
    EXPECT_FALSE(std::isinf(c(a.rows[p], a.cols[p]))) << "forbidden pair assigned";
    cost += c(a.rows[p], a.cols[p]);
  }
  EXPECT_NEAR(cost, a.cost, 1e-12);
}

TEST(LinearAssignment, HandComputed) {
  Eigen::MatrixXd c(3, 3);
  c << 4, 1, 3,  //
      2, 0, 5,   //
      3, 2, 2;
  const Assignment a = linear_assignment(c);
  EXPECT_EQ(a.rows, (std::vector<int>{0, 1, 2}));
  EXPECT_EQ(a.cols, (std::vector<int>{1, 0, 2}));
  EXPECT_DOUBLE_EQ(a.cost, 5.0);
  // Wide and tall: the smaller side is fully assigned.
  Eigen::MatrixXd w(2, 4);
  w << 9, 1, 9, 9,  //
      9, 2, 9, 0.5;
  const Assignment aw = linear_assignment(w);
  EXPECT_EQ(aw.cols, (std::vector<int>{1, 3}));
  const Assignment at = linear_assignment(w.transpose());
  EXPECT_EQ(at.rows, (std::vector<int>{1, 3}));
  EXPECT_EQ(at.cols, (std::vector<int>{0, 1}));
  EXPECT_DOUBLE_EQ(at.cost, 1.5);
}

TEST(LinearAssignment, EmptyAndNegative) {
  EXPECT_EQ(linear_assignment(Eigen::MatrixXd(0, 5)).size(), 0);
  EXPECT_EQ(linear_assignment(Eigen::MatrixXd(4, 0)).size(), 0);
  Eigen::MatrixXd c(2, 2);
  c << -5, -1, -1, -5;  // negative costs are fine (maximising a score = minimising -score)
  const Assignment a = linear_assignment(c);
  EXPECT_EQ(a.cols, (std::vector<int>{0, 1}));
  EXPECT_DOUBLE_EQ(a.cost, -10.0);
}

TEST(LinearAssignment, ForbiddenEntriesGivePartialAssignment) {
  Eigen::MatrixXd c(3, 2);
  // Only column 0 is allowed, for rows 0 and 1: the cheaper row (1) takes it.
  c << 5, kInf,  //
      1, kInf,   //
      kInf, kInf;
  const Assignment a = linear_assignment(c);
  EXPECT_EQ(a.rows, (std::vector<int>{1}));
  EXPECT_EQ(a.cols, (std::vector<int>{0}));
  // More pairs beat a lower cost: 2 pairs at 100 + 100 rather than 1 pair at 1.
  Eigen::MatrixXd d(2, 2);
  d << 1, 100,  //
      100, kInf;
  const Assignment b = linear_assignment(d);
  EXPECT_EQ(b.size(), 2);
  EXPECT_DOUBLE_EQ(b.cost, 200.0);
  EXPECT_EQ(linear_assignment(Eigen::MatrixXd::Constant(3, 3, kInf)).size(), 0);
}

TEST(LinearAssignment, RejectsNaNAndMinusInf) {
  Eigen::MatrixXd c = Eigen::MatrixXd::Zero(2, 2);
  c(1, 0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(linear_assignment(c), std::invalid_argument);
  c(1, 0) = -kInf;
  EXPECT_THROW(linear_assignment(c), std::invalid_argument);
}

TEST(LinearAssignment, MatchesBruteForceOnRandomMatrices) {
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> size(1, 6), small_int(0, 3);
  std::uniform_real_distribution<double> u(-10.0, 10.0), p(0.0, 1.0);
  int trials = 0, with_inf = 0;
  for (int trial = 0; trial < 1500; ++trial) {
    const int n = size(rng), m = size(rng);
    const int kind = trial % 3;  // 0 real, 1 small integers (many ties), 2 with forbidden
    Eigen::MatrixXd c(n, m);
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < m; ++j) {
        c(i, j) = kind == 1 ? small_int(rng) : u(rng);
        if (kind == 2 && p(rng) < 0.4) c(i, j) = kInf;
      }
    }
    with_inf += kind == 2;
    const Assignment a = linear_assignment(c);
    expect_valid(c, a);
    const Optimum o = brute_force(c);
    ASSERT_EQ(a.size(), o.pairs) << "trial " << trial << "\n" << c;
    ASSERT_NEAR(a.cost, o.cost, 1e-9) << "trial " << trial << "\n" << c;
    ++trials;
  }
  EXPECT_EQ(trials, 1500);
  EXPECT_EQ(with_inf, 500);
}

TEST(LinearAssignment, LargeMatrixIsOptimalAgainstPerturbation) {
  // 60 x 80: no brute force, but no pairwise swap or move to a free column may improve it.
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const Eigen::MatrixXd c = Eigen::MatrixXd::NullaryExpr(60, 80, [&]() { return u(rng); });
  const Assignment a = linear_assignment(c);
  ASSERT_EQ(a.size(), 60);
  std::vector<char> used(80, 0);
  for (int j : a.cols) used[j] = 1;
  for (int p = 0; p < 60; ++p) {
    for (int q = p + 1; q < 60; ++q) {
      const double now = c(a.rows[p], a.cols[p]) + c(a.rows[q], a.cols[q]);
      const double swapped = c(a.rows[p], a.cols[q]) + c(a.rows[q], a.cols[p]);
      EXPECT_LE(now, swapped + 1e-12);
    }
    for (int j = 0; j < 80; ++j) {
      if (!used[j]) {
        EXPECT_LE(c(a.rows[p], a.cols[p]), c(a.rows[p], j) + 1e-12);
      }
    }
  }
}

}  // namespace
}  // namespace motslam
