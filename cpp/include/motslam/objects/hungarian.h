#pragma once

// Rectangular linear assignment (the Hungarian algorithm, Kuhn-Munkres with row/column
// potentials and shortest augmenting paths), O(n^2 m) for an n x m cost matrix with n <= m.

#include <vector>

#include <Eigen/Core>

namespace motslam {

/// One assignment: pairs (rows[i], cols[i]) in increasing row order.
struct Assignment {
  std::vector<int> rows;
  std::vector<int> cols;
  double cost = 0.0;  ///< sum of the assigned entries
  int size() const { return static_cast<int>(rows.size()); }
};

/// Minimum-cost assignment of the rows of `cost` (n x m, any n, m >= 0) to its columns, each row
/// and column used at most once.
///
/// Entries are finite or +inf; +inf marks a forbidden pair. The result has the largest number
/// of pairs that avoids forbidden entries and, among those, the smallest total cost. With a
/// finite matrix it has min(n, m) pairs and is what scipy.optimize.linear_sum_assignment
/// returns (the same optimum; among tied optima either may be chosen). Unlike scipy, a matrix
/// with no complete assignment gives a partial one instead of an error. Deterministic.
///
/// Throws std::invalid_argument for NaN or -inf entries.
Assignment linear_assignment(const Eigen::Ref<const Eigen::MatrixXd>& cost);

}  // namespace motslam
