#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "motslam/geometry/se3.h"
#include "motslam/optimization/bundle_problem.h"
#include "motslam/optimization/cost_functions.h"
#include "motslam/optimization/levenberg_marquardt_radius.h"
#include "motslam/optimization/se3_manifold.h"

namespace motslam {
namespace {

using namespace lm_defaults;

constexpr int kMaxRows = 6;    // the pose priors' residuals
constexpr int kMaxBlocks = 3;  // the object reprojection error: camera, object pose, point

using Matrix3 = Eigen::Matrix3d;
using Matrix36 = Eigen::Matrix<double, 3, 6>;
using PlusJacobian = Eigen::Matrix<double, 7, 6, Eigen::RowMajor>;

// Calls f with the residual's row count as a compile-time constant (std::integral_constant) for
// the reprojection errors' 2 and 3 rows, so that their small products are unrolled.
template <typename F>
void with_rows(int rows, F&& f) {
  switch (rows) {
    case 2: f(std::integral_constant<int, 2>()); break;
    case 3: f(std::integral_constant<int, 3>()); break;
    default: f(std::integral_constant<int, Eigen::Dynamic>()); break;
  }
}

// A residual's rows as they lie in a Linearization (Ceres' row-major Jacobian layout).
template <int Rows>
constexpr int kMaxRowsOf = Rows == Eigen::Dynamic ? kMaxRows : Rows;
template <int Rows, int Cols>
using RowMatrix = Eigen::Matrix<double, Rows, Cols, Cols == 1 ? Eigen::ColMajor : Eigen::RowMajor,
                                kMaxRowsOf<Rows>, Cols>;
template <int Rows, int Cols>
using RowBlock = Eigen::Map<RowMatrix<Rows, Cols>>;
template <int Rows, int Cols>
using ConstRowBlock = Eigen::Map<const RowMatrix<Rows, Cols>>;

struct Residual {
  const ceres::CostFunction* cost = nullptr;
  const TangentCostFunction* tangent = nullptr;  // when the cost function is one
  double huber_delta = 0.0;
  int rows = 0;
  int num_blocks = 0;
  double* blocks[kMaxBlocks] = {nullptr, nullptr, nullptr};
  int pose_slot[kMaxBlocks] = {-1, -1, -1};  // -1: the point block
  int point_slot = -1;                       // -1: no point
  int point_block = -1;                      // which block is the point
  // Set by prepare(): the free pose index of each block (-1: constant or the point), the
  // point's index and each block's entry among the point's pose couplings, and where the
  // residual's rows and Jacobians lie in a Linearization.
  int free_pose[kMaxBlocks] = {-1, -1, -1};
  int point = -1;
  int coupling[kMaxBlocks] = {-1, -1, -1};
  size_t offset = 0;
};

// The residuals and Jacobians at one point, weighted by Ceres' robust correction.
struct Linearization {
  std::vector<double> values;  // per residual: r (rows), J_point (rows x 3), J_pose (rows x 6)...
  double cost = 0.0;
};

// The built-in solver: bundle_problem.h.
class SchurBundleProblem final : public BundleProblem {
 public:
  SchurBundleProblem(double* poses, int num_poses, double* points, int num_points)
      : poses_(poses), num_poses_(num_poses), points_(points), num_points_(num_points),
        pose_constant_(static_cast<size_t>(num_poses), 0),
        pose_used_(static_cast<size_t>(num_poses), 0),
        point_used_(static_cast<size_t>(num_points), 0) {}

  void add_residual(const ceres::CostFunction* cost, double huber_delta,
                    std::initializer_list<double*> blocks) override {
    const auto sizes = cost->parameter_block_sizes();
    if (blocks.size() != sizes.size() || blocks.size() > kMaxBlocks ||
        cost->num_residuals() > kMaxRows) {
      throw std::invalid_argument("BundleProblem.add_residual: a cost function with " +
                                  std::to_string(sizes.size()) + " blocks and " +
                                  std::to_string(cost->num_residuals()) + " rows, expected " +
                                  std::to_string(blocks.size()) + " blocks of at most " +
                                  std::to_string(kMaxRows) + " rows");
    }
    Residual r;
    r.cost = cost;
    r.tangent = dynamic_cast<const TangentCostFunction*>(cost);
    r.huber_delta = huber_delta;
    r.rows = cost->num_residuals();
    for (double* block : blocks) {
      const int k = r.num_blocks++;
      r.blocks[k] = block;
      if (const int slot = slot_in(block, poses_, num_poses_, 7); slot >= 0) {
        check_size(sizes[static_cast<size_t>(k)], 7);
        r.pose_slot[k] = slot;
        pose_used_[static_cast<size_t>(slot)] = 1;
      } else if (const int p = slot_in(block, points_, num_points_, 3); p >= 0) {
        check_size(sizes[static_cast<size_t>(k)], 3);
        if (r.point_slot >= 0) {
          throw std::invalid_argument("BundleProblem.add_residual: two point blocks");
        }
        r.point_slot = p;
        r.point_block = k;
        point_used_[static_cast<size_t>(p)] = 1;
      } else {
        throw std::invalid_argument(
            "BundleProblem.add_residual: a block outside the pose and point arrays");
      }
    }
    residuals_.push_back(r);
    prepared_ = false;
  }

  void set_constant(const double* pose) override {
    const int slot = slot_in(pose, poses_, num_poses_, 7);
    if (slot < 0) throw std::invalid_argument("BundleProblem.set_constant: not a pose block");
    pose_constant_[static_cast<size_t>(slot)] = 1;
    prepared_ = false;
  }

  bool has_block(const double* block) const override {
    if (const int slot = slot_in(block, poses_, num_poses_, 7); slot >= 0) {
      return pose_used_[static_cast<size_t>(slot)] != 0;
    }
    const int p = slot_in(block, points_, num_points_, 3);
    return p >= 0 && point_used_[static_cast<size_t>(p)] != 0;
  }

  int num_residuals() const override { return static_cast<int>(residuals_.size()); }

  BundleSolveSummary solve(const BundleSolveOptions& options) override;

 private:
  static int slot_in(const double* block, const double* base, int count, int size) {
    if (block < base || block >= base + static_cast<ptrdiff_t>(size) * count) return -1;
    const ptrdiff_t offset = block - base;
    return offset % size == 0 ? static_cast<int>(offset / size) : -1;
  }
  static void check_size(int got, int expected) {
    if (got != expected) {
      throw std::invalid_argument("BundleProblem.add_residual: a block of " +
                                  std::to_string(got) + " parameters, expected " +
                                  std::to_string(expected));
    }
  }
  double* pose_block(int free) { return poses_ + 7 * free_pose_slot_[static_cast<size_t>(free)]; }
  double* point_block(int point) { return points_ + 3 * point_slot_[static_cast<size_t>(point)]; }

  // Numbers the free poses and the points, the couplings of each point with its free poses,
  // and the layout of a Linearization.
  void prepare();
  // The residuals and their tangent Jacobians at the blocks' values (a candidate's too: most
  // steps are taken); false when a cost function fails (a point at or behind a camera).
  bool evaluate(Linearization& out);
  // The Gauss-Newton blocks and the gradient from a Linearization.
  void accumulate(const Linearization& at);
  // Solves the damped system by the points' Schur complement into dx_ (poses, then points);
  // false when the reduced system is not positive definite.
  bool solve_step(const LevenbergMarquardtRadius& radius);
  // -(g dx + 0.5 |J dx|^2), the decrease the linear model predicts for dx_.
  double model_decrease(const Linearization& at) const;
  double gradient_max_norm() const;
  // The ambient parameters of the free blocks, in order.
  void save_parameters(std::vector<double>& out);
  void restore_parameters(const std::vector<double>& from);
  void apply_step();

  double* poses_;
  int num_poses_;
  double* points_;
  int num_points_;
  std::vector<char> pose_constant_, pose_used_, point_used_;
  std::vector<Residual> residuals_;
  bool prepared_ = false;

  std::vector<int> free_pose_slot_, point_slot_;
  std::vector<int> coupling_begin_, coupling_pose_;  // per point, its free poses (ascending)
  size_t values_size_ = 0;
  // Per free pose, at the linearization point, for cost functions with ambient Jacobians only.
  bool any_ambient_ = false;
  std::vector<PlusJacobian> plus_jacobians_;

  // The Gauss-Newton blocks: H_pp and g_p per point, W = J_p^T J_c per coupling, and the
  // dense pose part (upper triangle) with its gradient.
  std::vector<Matrix3> h_points_;
  std::vector<Eigen::Vector3d> g_points_;
  std::vector<Matrix36> couplings_;
  Eigen::MatrixXd h_poses_;
  Eigen::VectorXd g_poses_;
  // Scratch of solve_step: the damped H_pp^-1, H_pp^-1 W per coupling, the reduced system.
  std::vector<Matrix3> inverses_;
  std::vector<Matrix36> scaled_couplings_;
  Eigen::MatrixXd reduced_;
  Eigen::VectorXd dx_;
};

void SchurBundleProblem::prepare() {
  free_pose_slot_.clear();
  std::vector<int> free_of_slot(static_cast<size_t>(num_poses_), -1);
  for (int s = 0; s < num_poses_; ++s) {
    if (pose_used_[static_cast<size_t>(s)] && !pose_constant_[static_cast<size_t>(s)]) {
      free_of_slot[static_cast<size_t>(s)] = static_cast<int>(free_pose_slot_.size());
      free_pose_slot_.push_back(s);
    }
  }
  point_slot_.clear();
  std::vector<int> point_of_slot(static_cast<size_t>(num_points_), -1);
  for (int s = 0; s < num_points_; ++s) {
    if (!point_used_[static_cast<size_t>(s)]) continue;
    point_of_slot[static_cast<size_t>(s)] = static_cast<int>(point_slot_.size());
    point_slot_.push_back(s);
  }
  const size_t n_points = point_slot_.size();
  std::vector<std::vector<int>> poses_of_point(n_points);
  for (Residual& r : residuals_) {
    r.point = r.point_slot >= 0 ? point_of_slot[static_cast<size_t>(r.point_slot)] : -1;
    for (int k = 0; k < r.num_blocks; ++k) {
      r.free_pose[k] = r.pose_slot[k] >= 0 ? free_of_slot[static_cast<size_t>(r.pose_slot[k])] : -1;
      if (r.point >= 0 && r.free_pose[k] >= 0) {
        poses_of_point[static_cast<size_t>(r.point)].push_back(r.free_pose[k]);
      }
    }
  }
  coupling_begin_.assign(n_points + 1, 0);
  coupling_pose_.clear();
  for (size_t p = 0; p < n_points; ++p) {
    auto& list = poses_of_point[p];
    std::sort(list.begin(), list.end());
    list.erase(std::unique(list.begin(), list.end()), list.end());
    coupling_begin_[p] = static_cast<int>(coupling_pose_.size());
    coupling_pose_.insert(coupling_pose_.end(), list.begin(), list.end());
  }
  coupling_begin_[n_points] = static_cast<int>(coupling_pose_.size());
  size_t offset = 0;
  for (Residual& r : residuals_) {
    r.offset = offset;
    offset += static_cast<size_t>(r.rows) * (1 + (r.point >= 0 ? 3 : 0));
    for (int k = 0; k < r.num_blocks; ++k) {
      r.coupling[k] = -1;
      if (r.free_pose[k] < 0) continue;
      offset += static_cast<size_t>(r.rows) * 6;
      if (r.point < 0) continue;
      const auto begin = coupling_pose_.begin() + coupling_begin_[static_cast<size_t>(r.point)];
      const auto end = coupling_pose_.begin() + coupling_begin_[static_cast<size_t>(r.point) + 1];
      r.coupling[k] = static_cast<int>(std::lower_bound(begin, end, r.free_pose[k]) -
                                       coupling_pose_.begin());
    }
  }
  values_size_ = offset;
  any_ambient_ = std::any_of(residuals_.begin(), residuals_.end(),
                             [](const Residual& r) { return r.tangent == nullptr; });
  const size_t n_free = free_pose_slot_.size();
  plus_jacobians_.resize(n_free);
  h_points_.resize(n_points);
  g_points_.resize(n_points);
  inverses_.resize(n_points);
  couplings_.resize(coupling_pose_.size());
  scaled_couplings_.resize(coupling_pose_.size());
  h_poses_.resize(static_cast<Eigen::Index>(6 * n_free), static_cast<Eigen::Index>(6 * n_free));
  g_poses_.resize(static_cast<Eigen::Index>(6 * n_free));
  dx_.resize(static_cast<Eigen::Index>(6 * n_free + 3 * n_points));
  prepared_ = true;
}

bool SchurBundleProblem::evaluate(Linearization& out) {
  out.values.resize(values_size_);
  out.cost = 0.0;
  if (any_ambient_) {
    const SE3Manifold manifold;
    for (size_t c = 0; c < free_pose_slot_.size(); ++c) {
      manifold.PlusJacobian(pose_block(static_cast<int>(c)), plus_jacobians_[c].data());
    }
  }
  double ambient[kMaxBlocks][kMaxRows * 7];
  for (const Residual& r : residuals_) {
    double* values = out.values.data() + r.offset;
    // The Jacobians go straight to their place in `values` (r, J_point, J_pose...), but for
    // a cost function without tangent Jacobians, whose ambient ones are taken to the tangent
    // below.
    double* jac[kMaxBlocks] = {nullptr, nullptr, nullptr};
    double* place = values + r.rows;
    if (r.point >= 0) {
      jac[r.point_block] = place;
      place += 3 * r.rows;
    }
    for (int k = 0; k < r.num_blocks; ++k) {
      if (r.free_pose[k] < 0) continue;
      jac[k] = r.tangent ? place : ambient[k];
      place += 6 * r.rows;
    }
    const bool ok = r.tangent ? r.tangent->evaluate_tangent(r.blocks, values, jac)
                              : r.cost->Evaluate(r.blocks, values, jac);
    if (!ok) return false;
    double squared = 0.0;
    for (int i = 0; i < r.rows; ++i) squared += values[i] * values[i];
    // The weight rho' scales the residual and its Jacobian by sqrt(rho').
    const HuberTerms huber = huber_terms(squared, r.huber_delta);
    out.cost += 0.5 * huber.rho;
    const double scale = huber.weight == 1.0 ? 1.0 : std::sqrt(huber.weight);
    with_rows(r.rows, [&](auto rows_tag) {
      constexpr int R = decltype(rows_tag)::value;
      RowBlock<R, 1> res(values, r.rows, 1);
      double* next = values + r.rows;
      if (r.point >= 0) {
        RowBlock<R, 3> jp(next, r.rows, 3);
        if (scale != 1.0) jp *= scale;
        next += 3 * r.rows;
      }
      for (int k = 0; k < r.num_blocks; ++k) {
        if (r.free_pose[k] < 0) continue;
        RowBlock<R, 6> jc(next, r.rows, 6);
        if (!r.tangent) {
          const RowBlock<R, 7> amb(ambient[k], r.rows, 7);
          jc.noalias() = amb * plus_jacobians_[static_cast<size_t>(r.free_pose[k])];
        }
        if (scale != 1.0) jc *= scale;
        next += 6 * r.rows;
      }
      if (scale != 1.0) res *= scale;
    });
  }
  return true;
}

void SchurBundleProblem::accumulate(const Linearization& at) {
  for (auto& h : h_points_) h.setZero();
  for (auto& g : g_points_) g.setZero();
  for (auto& w : couplings_) w.setZero();
  h_poses_.setZero();
  g_poses_.setZero();
  for (const Residual& r : residuals_) {
    with_rows(r.rows, [&](auto rows_tag) {
      constexpr int R = decltype(rows_tag)::value;
      using ConstRowBlock3 = ConstRowBlock<R, 3>;
      using ConstRowBlock6 = ConstRowBlock<R, 6>;
      const double* values = at.values.data() + r.offset;
      const ConstRowBlock<R, 1> res(values, r.rows, 1);
      const double* next = values + r.rows;
      const double* jp_data = nullptr;
      if (r.point >= 0) {
        jp_data = next;
        next += 3 * r.rows;
        const ConstRowBlock3 jp(jp_data, r.rows, 3);
        h_points_[static_cast<size_t>(r.point)].noalias() += jp.transpose() * jp;
        g_points_[static_cast<size_t>(r.point)].noalias() += jp.transpose() * res;
      }
      const double* jc_data[kMaxBlocks] = {nullptr, nullptr, nullptr};
      for (int k = 0; k < r.num_blocks; ++k) {
        if (r.free_pose[k] < 0) continue;
        jc_data[k] = next;
        next += 6 * r.rows;
        const ConstRowBlock6 jc(jc_data[k], r.rows, 6);
        const Eigen::Index c = 6 * r.free_pose[k];
        g_poses_.segment<6>(c).noalias() += jc.transpose() * res;
        if (jp_data) {
          const ConstRowBlock3 jp(jp_data, r.rows, 3);
          couplings_[static_cast<size_t>(r.coupling[k])].noalias() += jp.transpose() * jc;
        }
        for (int l = 0; l <= k; ++l) {
          if (!jc_data[l]) continue;
          const ConstRowBlock6 jl(jc_data[l], r.rows, 6);
          const Eigen::Index d = 6 * r.free_pose[l];
          // The upper triangle: block (min, max).
          Eigen::Matrix<double, 6, 6> product;  // fixed-size, as in solve_step
          if (d <= c) {
            product.noalias() = jl.transpose() * jc;
            h_poses_.block<6, 6>(d, c) += product;
          } else {
            product.noalias() = jc.transpose() * jl;
            h_poses_.block<6, 6>(c, d) += product;
          }
        }
      }
    });
  }
}

bool SchurBundleProblem::solve_step(const LevenbergMarquardtRadius& radius) {
  const Eigen::Index n_pose = g_poses_.size();
  reduced_ = h_poses_;
  for (Eigen::Index i = 0; i < n_pose; ++i) reduced_(i, i) += radius.damping(h_poses_(i, i));
  Eigen::VectorXd rhs = -g_poses_;
  for (size_t p = 0; p < h_points_.size(); ++p) {
    Matrix3 a = h_points_[p];
    for (int k = 0; k < 3; ++k) a(k, k) += radius.damping(h_points_[p](k, k));
    // The damped block is symmetric positive definite unless the problem is broken: a closed
    // form inverse, checked by its determinant.
    bool invertible = false;
    double determinant = 0.0;
    a.computeInverseAndDetWithCheck(inverses_[p], determinant, invertible, 0.0);
    if (!invertible || !(determinant > 0.0)) return false;
    const Matrix3& inv = inverses_[p];
    const Eigen::Vector3d b = inv * g_points_[p];
    const int begin = coupling_begin_[p], end = coupling_begin_[p + 1];
    for (int i = begin; i < end; ++i) {
      scaled_couplings_[static_cast<size_t>(i)].noalias() = inv * couplings_[static_cast<size_t>(i)];
    }
    for (int i = begin; i < end; ++i) {
      const Matrix36& w = couplings_[static_cast<size_t>(i)];
      const Eigen::Index c = 6 * coupling_pose_[static_cast<size_t>(i)];
      rhs.segment<6>(c).noalias() += w.transpose() * b;
      // Each update goes through a fixed-size matrix, which keeps the product unrolled; a
      // product straight into the dynamic matrix's block was slower.
      const Matrix36 wt_rows = w;
      for (int j = i; j < end; ++j) {
        const Eigen::Index d = 6 * coupling_pose_[static_cast<size_t>(j)];
        Eigen::Matrix<double, 6, 6> update;
        update.noalias() = wt_rows.transpose() * scaled_couplings_[static_cast<size_t>(j)];
        reduced_.block<6, 6>(c, d) -= update;
      }
    }
  }
  if (n_pose > 0) {
    const Eigen::LLT<Eigen::MatrixXd, Eigen::Upper> llt(reduced_);
    if (llt.info() != Eigen::Success) return false;
    dx_.head(n_pose) = llt.solve(rhs);
  }
  for (size_t p = 0; p < h_points_.size(); ++p) {
    Eigen::Vector3d minus_rhs = g_points_[p];
    for (int i = coupling_begin_[p]; i < coupling_begin_[p + 1]; ++i) {
      minus_rhs.noalias() += couplings_[static_cast<size_t>(i)] *
                             dx_.segment<6>(6 * coupling_pose_[static_cast<size_t>(i)]);
    }
    dx_.segment<3>(n_pose + 3 * static_cast<Eigen::Index>(p)) = -(inverses_[p] * minus_rhs);
  }
  return dx_.allFinite();
}

double SchurBundleProblem::model_decrease(const Linearization& at) const {
  const Eigen::Index n_pose = g_poses_.size();
  double decrease = 0.0;
  for (const Residual& r : residuals_) {
    const double* values = at.values.data() + r.offset;
    const double* next = values + r.rows;
    double model[kMaxRows] = {0, 0, 0, 0, 0, 0};
    if (r.point >= 0) {
      const double* dp = dx_.data() + n_pose + 3 * r.point;
      for (int i = 0; i < r.rows; ++i) {
        model[i] += next[3 * i] * dp[0] + next[3 * i + 1] * dp[1] + next[3 * i + 2] * dp[2];
      }
      next += 3 * r.rows;
    }
    for (int k = 0; k < r.num_blocks; ++k) {
      if (r.free_pose[k] < 0) continue;
      const double* dc = dx_.data() + 6 * r.free_pose[k];
      for (int i = 0; i < r.rows; ++i) {
        for (int j = 0; j < 6; ++j) model[i] += next[6 * i + j] * dc[j];
      }
      next += 6 * r.rows;
    }
    for (int i = 0; i < r.rows; ++i) decrease -= model[i] * (values[i] + 0.5 * model[i]);
  }
  return decrease;
}

double SchurBundleProblem::gradient_max_norm() const {
  double norm = g_poses_.size() > 0 ? g_poses_.lpNorm<Eigen::Infinity>() : 0.0;
  for (const auto& g : g_points_) norm = std::max(norm, g.lpNorm<Eigen::Infinity>());
  return norm;
}

void SchurBundleProblem::save_parameters(std::vector<double>& out) {
  out.clear();
  for (size_t c = 0; c < free_pose_slot_.size(); ++c) {
    const double* x = pose_block(static_cast<int>(c));
    out.insert(out.end(), x, x + 7);
  }
  for (size_t p = 0; p < point_slot_.size(); ++p) {
    const double* x = point_block(static_cast<int>(p));
    out.insert(out.end(), x, x + 3);
  }
}

void SchurBundleProblem::restore_parameters(const std::vector<double>& from) {
  const double* next = from.data();
  for (size_t c = 0; c < free_pose_slot_.size(); ++c, next += 7) {
    std::copy(next, next + 7, pose_block(static_cast<int>(c)));
  }
  for (size_t p = 0; p < point_slot_.size(); ++p, next += 3) {
    std::copy(next, next + 3, point_block(static_cast<int>(p)));
  }
}

void SchurBundleProblem::apply_step() {
  for (size_t c = 0; c < free_pose_slot_.size(); ++c) {
    double* x = pose_block(static_cast<int>(c));
    const SE3::Tangent d = dx_.segment<6>(6 * static_cast<Eigen::Index>(c));
    SE3Manifold::to_params(SE3Manifold::from_params(x) * SE3::exp(d), x);
  }
  const Eigen::Index n_pose = g_poses_.size();
  for (size_t p = 0; p < point_slot_.size(); ++p) {
    Eigen::Map<Eigen::Vector3d>(point_block(static_cast<int>(p))) +=
        dx_.segment<3>(n_pose + 3 * static_cast<Eigen::Index>(p));
  }
}

BundleSolveSummary SchurBundleProblem::solve(const BundleSolveOptions& options) {
  if (!prepared_) prepare();
  BundleSolveSummary summary;
  Linearization at, next;
  if (!evaluate(at)) {
    summary.initial_cost = summary.final_cost = std::numeric_limits<double>::infinity();
    return summary;
  }
  summary.initial_cost = summary.final_cost = at.cost;
  summary.iterations = 1;  // Ceres counts the evaluation at the start as its iteration zero
  accumulate(at);
  if (gradient_max_norm() <= kGradientTolerance) return summary;

  LevenbergMarquardtRadius radius;
  int invalid_in_a_row = 0;
  std::vector<double> saved, candidate;
  for (int step = 0;; ++step) {
    if (options.abort && options.abort->load(std::memory_order_relaxed)) {
      summary.aborted = true;
      break;
    }
    if (step >= options.max_iterations) break;
    double predicted = 0.0;
    if (!solve_step(radius) || !((predicted = model_decrease(at)) > 0.0)) {  // Ceres' invalid step
      if (++invalid_in_a_row > kMaxConsecutiveInvalidSteps) break;
      radius.reject();
      ++summary.iterations;
      continue;
    }
    invalid_in_a_row = 0;
    save_parameters(saved);
    apply_step();
    save_parameters(candidate);
    double step_norm = 0.0, x_norm = 0.0;
    for (size_t i = 0; i < saved.size(); ++i) {
      step_norm += (candidate[i] - saved[i]) * (candidate[i] - saved[i]);
      x_norm += saved[i] * saved[i];
    }
    if (below_parameter_tolerance(std::sqrt(step_norm), std::sqrt(x_norm))) {
      restore_parameters(saved);
      break;
    }
    if (evaluate(next)) {
      // Ceres ends here, before taking the step, when the cost barely changes.
      if (std::abs(at.cost - next.cost) <= options.function_tolerance * at.cost) {
        restore_parameters(saved);
        break;
      }
      const double ratio = (at.cost - next.cost) / predicted;
      if (ratio > kMinRelativeDecrease) {
        std::swap(at, next);
        accumulate(at);
        radius.accept(ratio);
        summary.final_cost = at.cost;
        ++summary.iterations;
        if (gradient_max_norm() <= kGradientTolerance) break;
        continue;
      }
    }
    restore_parameters(saved);
    radius.reject();
    ++summary.iterations;
    if (radius.collapsed()) break;
  }
  return summary;
}

}  // namespace

std::unique_ptr<BundleProblem> make_schur_bundle_problem(double* poses, int num_poses,
                                                         double* points, int num_points) {
  return std::make_unique<SchurBundleProblem>(poses, num_poses, points, num_points);
}

}  // namespace motslam
