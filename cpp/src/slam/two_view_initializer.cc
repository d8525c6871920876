#include "motslam/slam/two_view_initializer.h"

#include <Eigen/LU>

#include <algorithm>
#include <array>
#include <cstdint>
#include <limits>
#include <numeric>
#include <optional>
#include <random>
#include <sstream>
#include <stdexcept>
#include <thread>

namespace motslam {
namespace {

constexpr int kRefitRounds = 5;  // inlier refits after RANSAC

// Best model of one RANSAC loop.
struct ModelFit {
  Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
  double score = 0.0;         // score of M
  double ransac_score = 0.0;  // best score of the minimal-set fits (ORB-SLAM's S_H or S_F)
  std::vector<std::uint8_t> inliers;
};

// max_iterations sets of 8 distinct indices in [0, n), drawn as ORB-SLAM does (each set from
// the full index list) with a portable generator: mt19937_64 outputs reduced modulo the range.
std::vector<std::array<int, 8>> draw_sets(int n, int iterations, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<std::array<int, 8>> sets(iterations);
  std::vector<int> available(n);
  for (auto& set : sets) {
    std::iota(available.begin(), available.end(), 0);
    int remaining = n;
    for (int j = 0; j < 8; ++j) {
      const int k = static_cast<int>(rng() % static_cast<std::uint64_t>(remaining));
      set[j] = available[k];
      available[k] = available[remaining - 1];
      --remaining;
    }
  }
  return sets;
}

// RANSAC over the shared 8-point sets, then (not in ORB-SLAM, whose global BA follows) refits
// on all inliers while the score improves. `estimate` maps normalised correspondences to a
// model in pixel coordinates, or nothing when degenerate; `score` is ORB-SLAM's transfer score.
template <typename Estimate, typename Score>
ModelFit fit_model(const std::vector<Eigen::Vector2d>& x1, const std::vector<Eigen::Vector2d>& x2,
                   const std::vector<std::array<int, 8>>& sets, int refit_rounds,
                   const Estimate& estimate, const Score& score_of) {
  std::vector<Eigen::Vector2d> n1, n2;
  const Eigen::Matrix3d T1 = two_view::hartley_normalisation(x1, &n1);
  const Eigen::Matrix3d T2 = two_view::hartley_normalisation(x2, &n2);
  ModelFit best;
  best.inliers.assign(x1.size(), 0);
  std::vector<std::uint8_t> inliers;
  // Keeps M when it scores better than the best so far.
  const auto try_model = [&](const std::optional<Eigen::Matrix3d>& M) {
    if (!M) return false;
    const double score = score_of(*M, &inliers);
    if (!(score > best.score)) return false;
    best.M = *M;
    best.score = score;
    best.inliers = inliers;
    return true;
  };
  std::vector<Eigen::Vector2d> s1(8), s2(8);
  for (const auto& set : sets) {
    for (int j = 0; j < 8; ++j) {
      s1[j] = n1[set[j]];
      s2[j] = n2[set[j]];
    }
    try_model(estimate(s1, s2, T1, T2));
  }
  best.ransac_score = best.score;
  for (int round = 0; round < refit_rounds; ++round) {
    std::vector<Eigen::Vector2d> a, b;
    for (std::size_t i = 0; i < x1.size(); ++i) {
      if (best.inliers[i]) {
        a.push_back(n1[i]);
        b.push_back(n2[i]);
      }
    }
    if (a.size() < 8 || !try_model(estimate(a, b, T1, T2))) break;
  }
  return best;
}

// One RANSAC loop of the initialiser: the homography's or the fundamental matrix's.
ModelFit find_model(TwoViewModel model, const std::vector<Eigen::Vector2d>& x1,
                    const std::vector<Eigen::Vector2d>& x2, const std::vector<double>& inv_sigma2,
                    const std::vector<std::array<int, 8>>& sets, int refit_rounds) {
  const bool homography = model == TwoViewModel::kHomography;
  const auto estimate = homography ? &two_view::homography_from_normalised
                                   : &two_view::fundamental_from_normalised;
  const auto score_of = homography ? &two_view::homography_score : &two_view::fundamental_score;
  const auto score = [&](const Eigen::Matrix3d& M, std::vector<std::uint8_t>* inliers) {
    return score_of(M, x1, x2, inv_sigma2, inliers);
  };
  return fit_model(x1, x2, sets, refit_rounds, estimate, score);
}

std::string describe(const char* what, int best, int second, int needed, double parallax,
                     double min_parallax) {
  std::ostringstream s;
  s << what << ": best hypothesis " << best << " good points (needed > " << needed
    << "), second " << second << ", parallax " << parallax << " deg (needed " << min_parallax
    << ")";
  return s.str();
}

}  // namespace

const char* to_string(TwoViewStatus status) {
  switch (status) {
    case TwoViewStatus::kOk:
      return "ok";
    case TwoViewStatus::kTooFewMatches:
      return "too few matches";
    case TwoViewStatus::kDegenerate:
      return "degenerate";
    case TwoViewStatus::kLowParallax:
      return "low parallax";
    case TwoViewStatus::kTooFewTriangulated:
      return "too few triangulated";
    case TwoViewStatus::kAmbiguous:
      return "ambiguous";
  }
  return "unknown";
}

const char* to_string(TwoViewModel model) {
  switch (model) {
    case TwoViewModel::kNone:
      return "none";
    case TwoViewModel::kHomography:
      return "homography";
    case TwoViewModel::kFundamental:
      return "fundamental";
  }
  return "unknown";
}

TwoViewInitializer::TwoViewInitializer(const PinholeCamera& camera, const TwoViewParams& params)
    : camera_(camera), params_(params) {
  const auto require = [](bool ok, const char* what) {
    if (!ok) throw std::invalid_argument(std::string("TwoViewParams: ") + what);
  };
  require(params.max_iterations >= 1, "max_iterations must be >= 1");
  require(params.sigma > 0.0, "sigma must be > 0");
  require(params.homography_ratio >= 0.0 && params.homography_ratio <= 1.0,
          "homography_ratio must be in [0, 1]");
  require(params.min_matches >= 8, "min_matches must be >= 8");
  require(params.min_triangulated >= 0, "min_triangulated must be >= 0");
  require(params.min_good_fraction >= 0.0 && params.min_good_fraction <= 1.0,
          "min_good_fraction must be in [0, 1]");
  require(params.max_second_ratio_h >= 0.0 && params.max_second_ratio_h <= 1.0,
          "max_second_ratio_h must be in [0, 1]");
  require(params.similar_ratio_f >= 0.0 && params.similar_ratio_f <= 1.0,
          "similar_ratio_f must be in [0, 1]");
  require(params.min_parallax_deg >= 0.0, "min_parallax_deg must be >= 0");
}

TwoViewResult TwoViewInitializer::initialize(const std::vector<cv::KeyPoint>& keypoints_ref,
                                             const std::vector<cv::KeyPoint>& keypoints_cur,
                                             const std::vector<DescriptorMatch>& matches,
                                             const std::vector<double>& level_sigma2) const {
  std::vector<Eigen::Vector2d> uv_ref, uv_cur;
  std::vector<double> sigma2;
  uv_ref.reserve(matches.size());
  uv_cur.reserve(matches.size());
  const int n_ref = static_cast<int>(keypoints_ref.size());
  const int n_cur = static_cast<int>(keypoints_cur.size());
  const int n_levels = static_cast<int>(level_sigma2.size());
  for (const DescriptorMatch& m : matches) {
    if (m.query < 0 || m.query >= n_ref || m.train < 0 || m.train >= n_cur) {
      throw std::invalid_argument(
          "matches: query must index keypoints_ref and train keypoints_cur");
    }
    const cv::KeyPoint& a = keypoints_ref[m.query];
    const cv::KeyPoint& b = keypoints_cur[m.train];
    uv_ref.emplace_back(a.pt.x, a.pt.y);
    uv_cur.emplace_back(b.pt.x, b.pt.y);
    if (!level_sigma2.empty()) {
      const int octave = std::max(a.octave, b.octave);
      if (std::min(a.octave, b.octave) < 0 || octave >= n_levels) {
        throw std::invalid_argument("level_sigma2: needs one entry per keypoint octave");
      }
      sigma2.push_back(level_sigma2[octave]);
    }
  }
  return initialize(uv_ref, uv_cur, sigma2);
}

TwoViewResult TwoViewInitializer::initialize(const std::vector<Eigen::Vector2d>& uv_ref,
                                             const std::vector<Eigen::Vector2d>& uv_cur,
                                             const std::vector<double>& sigma2_in) const {
  if (uv_ref.size() != uv_cur.size()) {
    throw std::invalid_argument("uv_cur: must have as many points as uv_ref");
  }
  if (!sigma2_in.empty() && sigma2_in.size() != uv_ref.size()) {
    throw std::invalid_argument("sigma2: must be empty or have one variance per match");
  }
  const int n = static_cast<int>(uv_ref.size());
  TwoViewResult result;
  result.inliers.assign(n, 0);
  result.triangulated.assign(n, 0);
  result.points_w.assign(n, Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN()));
  if (n < params_.min_matches) {
    result.status = TwoViewStatus::kTooFewMatches;
    result.message = std::to_string(n) + " matches, at least " +
                     std::to_string(params_.min_matches) + " needed";
    return result;
  }
  std::vector<double> sigma2 = sigma2_in;
  if (sigma2.empty()) sigma2.assign(n, params_.sigma * params_.sigma);
  std::vector<double> inv_sigma2(n);
  for (int i = 0; i < n; ++i) {
    if (!(sigma2[i] > 0.0)) throw std::invalid_argument("sigma2: variances must be > 0");
    inv_sigma2[i] = 1.0 / sigma2[i];
  }

  // Both loops see the same 8-point sets.
  const std::vector<std::array<int, 8>> sets = draw_sets(n, params_.max_iterations, params_.seed);
  ModelFit fit_h, fit_f;
  const int refits = params_.refine ? kRefitRounds : 0;
  if (params_.parallel) {
    std::thread worker([&] {
      fit_f = find_model(TwoViewModel::kFundamental, uv_ref, uv_cur, inv_sigma2, sets, refits);
    });
    fit_h = find_model(TwoViewModel::kHomography, uv_ref, uv_cur, inv_sigma2, sets, refits);
    worker.join();
  } else {
    fit_h = find_model(TwoViewModel::kHomography, uv_ref, uv_cur, inv_sigma2, sets, refits);
    fit_f = find_model(TwoViewModel::kFundamental, uv_ref, uv_cur, inv_sigma2, sets, refits);
  }
  // Model selection on the minimal-set scores, as ORB-SLAM (the inlier refits favour F on
  // planar scenes, where the eight-point system is degenerate).
  result.score_h = fit_h.ransac_score;
  result.score_f = fit_f.ransac_score;
  result.H_cr = fit_h.M;
  result.F_cr = fit_f.M;
  if (result.score_h + result.score_f <= 0.0) {
    result.status = TwoViewStatus::kDegenerate;
    result.message = "neither a homography nor a fundamental matrix explains any match";
    return result;
  }
  result.ratio_h = result.score_h / (result.score_h + result.score_f);
  const bool use_h = result.ratio_h > params_.homography_ratio;
  result.model = use_h ? TwoViewModel::kHomography : TwoViewModel::kFundamental;
  result.inliers = use_h ? fit_h.inliers : fit_f.inliers;
  result.n_inliers = static_cast<int>(
      std::count(result.inliers.begin(), result.inliers.end(), std::uint8_t{1}));

  const Eigen::Matrix3d K = camera_.K();
  const Eigen::Matrix3d K_inv = K.inverse();
  std::vector<two_view::MotionHypothesis> hypotheses;
  if (use_h) {
    if (!two_view::decompose_homography(K_inv * fit_h.M * K, &hypotheses)) {
      result.status = TwoViewStatus::kDegenerate;
      result.message =
          "the homography has repeated singular values (no translation, or a motion along the "
          "plane normal)";
      return result;
    }
  } else {
    const std::array<two_view::MotionHypothesis, 4> e =
        two_view::decompose_essential(K.transpose() * fit_f.M * K);
    hypotheses.assign(e.begin(), e.end());
  }

  std::vector<two_view::HypothesisCheck> checks;
  checks.reserve(hypotheses.size());
  int best = 0;
  for (std::size_t k = 0; k < hypotheses.size(); ++k) {
    checks.push_back(two_view::check_motion(camera_, hypotheses[k].R, hypotheses[k].t, uv_ref,
                                            uv_cur, sigma2, result.inliers));
    if (checks[k].n_good > checks[best].n_good) best = static_cast<int>(k);
  }
  int second = 0;
  int n_similar = 0;
  for (std::size_t k = 0; k < checks.size(); ++k) {
    if (static_cast<int>(k) != best) second = std::max(second, checks[k].n_good);
    if (checks[k].n_good > params_.similar_ratio_f * checks[best].n_good) ++n_similar;
  }
  const two_view::HypothesisCheck& winner = checks[best];
  result.best_good = winner.n_good;
  result.second_good = second;
  result.parallax_deg = winner.parallax_deg;

  const int needed = std::max(static_cast<int>(params_.min_good_fraction * result.n_inliers),
                              params_.min_triangulated);
  const bool enough = winner.n_good > needed;
  const bool clear = use_h ? second < params_.max_second_ratio_h * winner.n_good : n_similar <= 1;
  const bool parallax = winner.parallax_deg >= params_.min_parallax_deg;
  if (!parallax || !enough || !clear) {
    result.status = !parallax ? TwoViewStatus::kLowParallax
                    : !enough ? TwoViewStatus::kTooFewTriangulated
                              : TwoViewStatus::kAmbiguous;
    result.message = describe(to_string(result.status), winner.n_good, second, needed,
                              winner.parallax_deg, params_.min_parallax_deg);
    return result;
  }

  // Refine the winner's motion on its good matches and re-triangulate; keep the refined motion
  // unless it loses good points (more than 5 %).
  Eigen::Matrix3d R_best = hypotheses[best].R;
  Eigen::Vector3d t_best = hypotheses[best].t;
  two_view::HypothesisCheck final_check = winner;
  if (params_.refine) {
    Eigen::Matrix3d R_ref = R_best;
    Eigen::Vector3d t_ref = t_best;
    two_view::refine_motion(camera_, uv_ref, uv_cur, sigma2, winner.good, &R_ref, &t_ref);
    two_view::HypothesisCheck refined =
        two_view::check_motion(camera_, R_ref, t_ref, uv_ref, uv_cur, sigma2, result.inliers);
    if (refined.n_good >= 0.95 * winner.n_good && refined.n_good > 0) {
      R_best = R_ref;
      t_best = t_ref;
      final_check = std::move(refined);
    }
  }

  // Scale: median depth of the triangulated points in the reference camera becomes 1.
  std::vector<double> depths;
  for (int i = 0; i < n; ++i) {
    if (final_check.triangulated[i]) depths.push_back(final_check.points[i].z());
  }
  if (depths.empty()) {
    result.status = TwoViewStatus::kTooFewTriangulated;
    result.message = "no triangulated point with parallax";
    return result;
  }
  std::nth_element(depths.begin(), depths.begin() + depths.size() / 2, depths.end());
  const double median = depths[depths.size() / 2];
  if (!(median > 0.0)) {
    result.status = TwoViewStatus::kDegenerate;
    result.message = "the median depth of the triangulated points is not positive";
    return result;
  }
  result.median_depth = median;
  const double inv_median = 1.0 / median;
  result.T_cw = SE3(R_best, t_best * inv_median, 1e-6);
  result.triangulated = final_check.triangulated;
  for (int i = 0; i < n; ++i) {
    if (final_check.triangulated[i]) result.points_w[i] = final_check.points[i] * inv_median;
  }
  result.n_triangulated = static_cast<int>(
      std::count(result.triangulated.begin(), result.triangulated.end(), std::uint8_t{1}));
  result.status = TwoViewStatus::kOk;
  std::ostringstream s;
  s << to_string(result.model) << " (S_H / (S_H + S_F) = " << result.ratio_h << "), "
    << result.n_triangulated << " points, parallax " << result.parallax_deg << " deg";
  result.message = s.str();
  return result;
}

}  // namespace motslam
