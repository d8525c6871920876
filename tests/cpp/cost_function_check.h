#pragma once

// One generic check for every residual (the Ceres analogue of GTSAM's numericalDerivative
// tests): a cost function is compared with an independent reference implementation of the same
// residual written with the SE3 class,
//   - residuals: equal;
//   - ambient Jacobians (what Evaluate returns, 7 columns per pose block): against central
//     differences of the reference in the ambient parameters;
//   - tangent Jacobians as Ceres uses them (Problem::Evaluate, SE3Manifold on pose blocks):
//     against central differences of the reference through SE3Manifold::Plus.

#include <ceres/ceres.h>

#include <algorithm>
#include <functional>
#include <memory>
#include <vector>

#include <Eigen/Core>

#include "motslam/optimization/se3_manifold.h"

namespace motslam::testing {

/// The reference residual of the parameter blocks, in their order.
using ReferenceResidual = std::function<Eigen::VectorXd(const std::vector<const double*>&)>;

struct CostCheck {
  double residual_error = 0.0;  ///< max |r - r_ref|
  double ambient_error = 0.0;   ///< max |J - J_num| / max(1, max |J_num|), over all blocks
  double tangent_error = 0.0;   ///< same for the manifold (tangent) Jacobians
  bool evaluated = false;       ///< the cost function's Evaluate succeeded
};

inline double relative_error(const Eigen::MatrixXd& J, const Eigen::MatrixXd& J_ref) {
  return (J - J_ref).cwiseAbs().maxCoeff() / std::max(1.0, J_ref.cwiseAbs().maxCoeff());
}

/// Checks `cost` at `blocks` (pose blocks marked in `is_se3`) against `reference`.
inline CostCheck check_cost_function(const ceres::CostFunction& cost,
                                     std::vector<std::vector<double>> blocks,
                                     const std::vector<bool>& is_se3,
                                     const ReferenceResidual& reference, double step = 1e-6) {
  CostCheck out;
  const int m = cost.num_residuals();
  const size_t nb = blocks.size();
  std::vector<const double*> ptrs(nb);
  for (size_t b = 0; b < nb; ++b) ptrs[b] = blocks[b].data();

  // Residuals and ambient Jacobians from Evaluate (row-major per block).
  Eigen::VectorXd r(m);
  std::vector<std::vector<double>> jac(nb);
  std::vector<double*> jac_ptrs(nb);
  for (size_t b = 0; b < nb; ++b) {
    jac[b].assign(static_cast<size_t>(m) * blocks[b].size(), 0.0);
    jac_ptrs[b] = jac[b].data();
  }
  out.evaluated = cost.Evaluate(ptrs.data(), r.data(), jac_ptrs.data());
  if (!out.evaluated) return out;
  out.residual_error = (r - reference(ptrs)).cwiseAbs().maxCoeff();

  for (size_t b = 0; b < nb; ++b) {
    const int n = static_cast<int>(blocks[b].size());
    Eigen::MatrixXd J = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic,
                                                        Eigen::RowMajor>>(jac[b].data(), m, n);
    Eigen::MatrixXd J_num(m, n);
    for (int k = 0; k < n; ++k) {
      std::vector<double> saved = blocks[b];
      blocks[b][k] = saved[k] + step;
      const Eigen::VectorXd rp = reference(ptrs);
      blocks[b][k] = saved[k] - step;
      const Eigen::VectorXd rm = reference(ptrs);
      std::copy(saved.begin(), saved.end(), blocks[b].begin());
      J_num.col(k) = (rp - rm) / (2.0 * step);
    }
    out.ambient_error = std::max(out.ambient_error, relative_error(J, J_num));
  }

  // Tangent Jacobians through Ceres with the manifold.
  ceres::Problem::Options po;
  po.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  SE3Manifold manifold;
  std::vector<double*> mutable_ptrs(nb);
  for (size_t b = 0; b < nb; ++b) {
    mutable_ptrs[b] = blocks[b].data();
    problem.AddParameterBlock(mutable_ptrs[b], static_cast<int>(blocks[b].size()),
                              is_se3[b] ? &manifold : nullptr);
  }
  problem.AddResidualBlock(const_cast<ceres::CostFunction*>(&cost), nullptr, mutable_ptrs);
  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks = mutable_ptrs;
  ceres::CRSMatrix crs;
  problem.Evaluate(eo, nullptr, nullptr, nullptr, &crs);
  Eigen::MatrixXd J_t = Eigen::MatrixXd::Zero(crs.num_rows, crs.num_cols);
  for (int row = 0; row < crs.num_rows; ++row) {
    for (int k = crs.rows[row]; k < crs.rows[row + 1]; ++k) J_t(row, crs.cols[k]) = crs.values[k];
  }
  int col = 0;
  for (size_t b = 0; b < nb; ++b) {
    const int n = is_se3[b] ? 6 : static_cast<int>(blocks[b].size());
    Eigen::MatrixXd J_num(m, n);
    const std::vector<double> saved = blocks[b];
    for (int k = 0; k < n; ++k) {
      Eigen::VectorXd rr[2];
      for (int s = 0; s < 2; ++s) {
        const double h = s == 0 ? step : -step;
        if (is_se3[b]) {
          double d[6] = {0, 0, 0, 0, 0, 0};
          d[k] = h;
          manifold.Plus(saved.data(), d, blocks[b].data());
        } else {
          blocks[b][k] = saved[k] + h;
        }
        rr[s] = reference(ptrs);
        std::copy(saved.begin(), saved.end(), blocks[b].begin());
      }
      J_num.col(k) = (rr[0] - rr[1]) / (2.0 * step);
    }
    out.tangent_error =
        std::max(out.tangent_error, relative_error(J_t.middleCols(col, n), J_num));
    col += n;
  }
  return out;
}

/// Ambient parameters of T.
inline std::vector<double> se3_params(const SE3& T) {
  std::vector<double> p(7);
  SE3Manifold::to_params(T, p.data());
  return p;
}

}  // namespace motslam::testing
