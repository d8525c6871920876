// Kuhn-Munkres with potentials: rows are added one at a time, each by a Dijkstra-like search
// for the shortest augmenting path in reduced costs a(i, j) - u(i) - v(j) >= 0 (the
// O(n^2 m) formulation of the Hungarian method). Forbidden (+inf) entries are handled
// exactly, without a big-M constant: costs are pairs (number of forbidden entries, sum of
// finite entries) compared lexicographically, an ordered group the algorithm works over
// unchanged, so the optimum first minimises the forbidden pairs, then the finite cost.

#include "motslam/objects/hungarian.h"

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace motslam {

namespace {

// (forbidden count, finite sum), ordered lexicographically.
struct LexCost {
  long forbidden = 0;
  double value = 0.0;
  LexCost operator+(const LexCost& o) const { return {forbidden + o.forbidden, value + o.value}; }
  LexCost operator-(const LexCost& o) const { return {forbidden - o.forbidden, value - o.value}; }
  LexCost& operator+=(const LexCost& o) { return *this = *this + o; }
  LexCost& operator-=(const LexCost& o) { return *this = *this - o; }
  bool operator<(const LexCost& o) const {
    return forbidden != o.forbidden ? forbidden < o.forbidden : value < o.value;
  }
};

template <class C>
struct CostTraits;
template <>
struct CostTraits<double> {
  static double entry(double c) { return c; }
  static double zero() { return 0.0; }
  static double infinity() { return std::numeric_limits<double>::infinity(); }
};
template <>
struct CostTraits<LexCost> {
  static LexCost entry(double c) { return std::isinf(c) ? LexCost{1, 0.0} : LexCost{0, c}; }
  static LexCost zero() { return {}; }
  static LexCost infinity() {
    return {std::numeric_limits<long>::max() / 4, 0.0};
  }
};

// Assigns every row of `a` (n x m, n <= m) to a distinct column; returns the column of each row.
// `at(i, j)` reads entry (i, j).
template <class C, class At>
std::vector<int> solve(int n, int m, const At& at) {
  using T = CostTraits<C>;
  // 1-based as in the classic formulation: column 0 is a virtual start, p[j] the row on j.
  std::vector<C> u(n + 1, T::zero()), v(m + 1, T::zero()), minv(m + 1);
  std::vector<int> p(m + 1, 0), way(m + 1, 0);
  std::vector<char> used(m + 1);
  for (int i = 1; i <= n; ++i) {
    p[0] = i;
    int j0 = 0;
    std::fill(minv.begin(), minv.end(), T::infinity());
    std::fill(used.begin(), used.end(), 0);
    do {
      used[j0] = 1;
      const int i0 = p[j0];
      C delta = T::infinity();
      int j1 = 0;
      for (int j = 1; j <= m; ++j) {
        if (used[j]) continue;
        const C cur = T::entry(at(i0 - 1, j - 1)) - u[i0] - v[j];
        if (cur < minv[j]) {
          minv[j] = cur;
          way[j] = j0;
        }
        if (minv[j] < delta) {
          delta = minv[j];
          j1 = j;
        }
      }
      for (int j = 0; j <= m; ++j) {
        if (used[j]) {
          u[p[j]] += delta;
          v[j] -= delta;
        } else {
          minv[j] -= delta;
        }
      }
      j0 = j1;
    } while (p[j0] != 0);
    do {  // augment along the path back to the virtual start
      const int j1 = way[j0];
      p[j0] = p[j1];
      j0 = j1;
    } while (j0 != 0);
  }
  std::vector<int> col_of_row(n, -1);
  for (int j = 1; j <= m; ++j) {
    if (p[j] != 0) col_of_row[p[j] - 1] = j - 1;
  }
  return col_of_row;
}

}  // namespace

Assignment linear_assignment(const Eigen::Ref<const Eigen::MatrixXd>& cost) {
  const int rows = static_cast<int>(cost.rows());
  const int cols = static_cast<int>(cost.cols());
  bool any_inf = false;
  for (int i = 0; i < rows; ++i) {
    for (int j = 0; j < cols; ++j) {
      const double c = cost(i, j);
      if (std::isnan(c) || c == -std::numeric_limits<double>::infinity()) {
        throw std::invalid_argument("cost: expected finite or +inf entries, got " +
                                    std::to_string(c) + " at (" + std::to_string(i) + ", " +
                                    std::to_string(j) + ")");
      }
      any_inf = any_inf || std::isinf(c);
    }
  }
  Assignment out;
  if (rows == 0 || cols == 0) return out;
  // The algorithm wants n <= m: solve the transpose when there are more rows than columns.
  const bool transposed = rows > cols;
  const int n = transposed ? cols : rows;
  const int m = transposed ? rows : cols;
  const auto at = [&](int i, int j) { return transposed ? cost(j, i) : cost(i, j); };
  const std::vector<int> match =
      any_inf ? solve<LexCost>(n, m, at) : solve<double>(n, m, at);
  std::vector<int> col_of_row(rows, -1);
  for (int i = 0; i < n; ++i) {
    const int j = match[i];
    if (j < 0 || std::isinf(at(i, j))) continue;  // forbidden pairs are no pairs
    if (transposed) {
      col_of_row[j] = i;
    } else {
      col_of_row[i] = j;
    }
  }
  for (int i = 0; i < rows; ++i) {
    if (col_of_row[i] < 0) continue;
    out.rows.push_back(i);
    out.cols.push_back(col_of_row[i]);
    out.cost += cost(i, col_of_row[i]);
  }
  return out;
}

}  // namespace motslam
