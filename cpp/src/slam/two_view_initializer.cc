#include "motslam/slam/two_view_initializer.h"

#include <Eigen/LU>
#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <optional>
#include <random>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "motslam/geometry/chi_square.h"
#include "motslam/geometry/triangulation.h"

namespace motslam {
namespace {

constexpr double kCheckParallaxCosine = 0.99998;  // ORB-SLAM's CheckRT bound
constexpr int kRobustParallaxIndex = 50;
constexpr int kRefitRounds = 5;  // inlier refits after RANSAC
constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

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

ModelFit find_homography(const std::vector<Eigen::Vector2d>& x1,
                         const std::vector<Eigen::Vector2d>& x2,
                         const std::vector<double>& inv_sigma2,
                         const std::vector<std::array<int, 8>>& sets, int refit_rounds) {
  const auto estimate = [](const std::vector<Eigen::Vector2d>& a,
                           const std::vector<Eigen::Vector2d>& b, const Eigen::Matrix3d& T1,
                           const Eigen::Matrix3d& T2) -> std::optional<Eigen::Matrix3d> {
    const Eigen::Matrix3d H = T2.inverse() * two_view::homography_dlt(a, b) * T1;
    if (!H.allFinite() || std::abs(H.determinant()) < 1e-300) return std::nullopt;
    return H;
  };
  const auto score = [&](const Eigen::Matrix3d& H, std::vector<std::uint8_t>* inliers) {
    return two_view::homography_score(H, x1, x2, inv_sigma2, inliers);
  };
  return fit_model(x1, x2, sets, refit_rounds, estimate, score);
}

ModelFit find_fundamental(const std::vector<Eigen::Vector2d>& x1,
                          const std::vector<Eigen::Vector2d>& x2,
                          const std::vector<double>& inv_sigma2,
                          const std::vector<std::array<int, 8>>& sets, int refit_rounds) {
  const auto estimate = [](const std::vector<Eigen::Vector2d>& a,
                           const std::vector<Eigen::Vector2d>& b, const Eigen::Matrix3d& T1,
                           const Eigen::Matrix3d& T2) -> std::optional<Eigen::Matrix3d> {
    const Eigen::Matrix3d F = T2.transpose() * two_view::fundamental_dlt(a, b) * T1;
    if (!F.allFinite()) return std::nullopt;
    return F;
  };
  const auto score = [&](const Eigen::Matrix3d& F, std::vector<std::uint8_t>* inliers) {
    return two_view::fundamental_score(F, x1, x2, inv_sigma2, inliers);
  };
  return fit_model(x1, x2, sets, refit_rounds, estimate, score);
}

// Triangulation and checks of one motion hypothesis (ORB-SLAM's CheckRT).
struct HypothesisCheck {
  int n_good = 0;
  double parallax_deg = 0.0;
  std::vector<Eigen::Vector3d> points;     // reference frame
  std::vector<std::uint8_t> triangulated;  // good and with parallax
  std::vector<std::uint8_t> good;          // counted in n_good
};

HypothesisCheck check_motion(const PinholeCamera& camera, const Eigen::Matrix3d& R,
                             const Eigen::Vector3d& t, const std::vector<Eigen::Vector2d>& x1,
                             const std::vector<Eigen::Vector2d>& x2,
                             const std::vector<double>& sigma2,
                             const std::vector<std::uint8_t>& inliers) {
  const std::size_t n = x1.size();
  HypothesisCheck out;
  out.points.assign(n, Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN()));
  out.triangulated.assign(n, 0);
  out.good.assign(n, 0);
  const SE3 T_rw;  // reference = world
  SE3 T_cw;
  try {
    T_cw = SE3(R, t, 1e-6);
  } catch (const std::invalid_argument&) {
    return out;
  }
  const Eigen::Vector3d c2 = -R.transpose() * t;  // current camera centre, reference frame
  std::vector<double> cos_parallax;
  cos_parallax.reserve(n);
  const auto project = [&camera](const Eigen::Vector3d& p) {
    // Like ORB-SLAM, a point behind the camera projects through its mirror image.
    return Eigen::Vector2d(camera.fx() * p.x() / p.z() + camera.cx(),
                           camera.fy() * p.y() / p.z() + camera.cy());
  };
  for (std::size_t i = 0; i < n; ++i) {
    if (!inliers[i]) continue;
    const std::optional<Eigen::Vector3d> p1 =
        triangulate_dlt(T_rw, T_cw, normalised_coordinates(camera, x1[i]),
                        normalised_coordinates(camera, x2[i]));
    if (!p1) continue;
    const double cos_p = point_parallax_cosine(*p1, Eigen::Vector3d::Zero(), c2);
    // ORB-SLAM keeps points too far to tell their side (cos >= 0.99998) in the count: they
    // carry no information on the hypothesis but they are not evidence against it either.
    if (p1->z() <= 0.0 && cos_p < kCheckParallaxCosine) continue;
    const Eigen::Vector3d p2 = R * *p1 + t;
    if (p2.z() <= 0.0 && cos_p < kCheckParallaxCosine) continue;
    const double th2 = 4.0 * sigma2[i];
    if ((project(*p1) - x1[i]).squaredNorm() > th2) continue;
    if ((project(p2) - x2[i]).squaredNorm() > th2) continue;
    cos_parallax.push_back(cos_p);
    ++out.n_good;
    out.good[i] = 1;
    if (cos_p < kCheckParallaxCosine) {
      out.points[i] = *p1;
      out.triangulated[i] = 1;
    }
  }
  if (!cos_parallax.empty()) {
    std::sort(cos_parallax.begin(), cos_parallax.end());
    const std::size_t idx =
        std::min<std::size_t>(kRobustParallaxIndex, cos_parallax.size() - 1);
    out.parallax_deg = std::acos(std::clamp(cos_parallax[idx], -1.0, 1.0)) * kRadToDeg;
  }
  return out;
}

// Sampson distances (pixels at the focal length, divided by sigma) of the matches `use` under
// the essential matrix [t]x R, on normalised coordinates.
void sampson_residuals(const Eigen::Matrix3d& R, const Eigen::Vector3d& t,
                       const std::vector<Eigen::Vector3d>& h1,
                       const std::vector<Eigen::Vector3d>& h2, const std::vector<double>& scale,
                       Eigen::VectorXd* r) {
  const Eigen::Matrix3d E = SO3::hat(t) * R;
  r->resize(static_cast<Eigen::Index>(h1.size()));
  for (std::size_t i = 0; i < h1.size(); ++i) {
    const Eigen::Vector3d Ex1 = E * h1[i];
    const Eigen::Vector3d Etx2 = E.transpose() * h2[i];
    const double denom = Ex1.head<2>().squaredNorm() + Etx2.head<2>().squaredNorm();
    (*r)(static_cast<Eigen::Index>(i)) =
        denom > 0.0 ? h2[i].dot(Ex1) / std::sqrt(denom) * scale[i] : 0.0;
  }
}

// Not in ORB-SLAM (its global BA follows): Levenberg-Marquardt on the Huber-weighted Sampson
// error of the matches flagged in `use`, over R (3) and the direction of t (2), from (R, t).
void refine_motion(const PinholeCamera& camera, const std::vector<Eigen::Vector2d>& x1,
                   const std::vector<Eigen::Vector2d>& x2, const std::vector<double>& sigma2,
                   const std::vector<std::uint8_t>& use, Eigen::Matrix3d* R, Eigen::Vector3d* t) {
  std::vector<Eigen::Vector3d> h1, h2;
  std::vector<double> scale;
  const double f = 0.5 * (camera.fx() + camera.fy());
  for (std::size_t i = 0; i < x1.size(); ++i) {
    if (!use[i]) continue;
    h1.push_back(normalised_coordinates(camera, x1[i]).homogeneous());
    h2.push_back(normalised_coordinates(camera, x2[i]).homogeneous());
    scale.push_back(f / std::sqrt(sigma2[i]));
  }
  if (h1.size() < 8) return;
  const double huber = std::sqrt(kChi2OneDof);
  const auto cost = [&](const Eigen::VectorXd& r, Eigen::VectorXd* w) {
    double c = 0.0;
    w->resize(r.size());
    for (Eigen::Index i = 0; i < r.size(); ++i) {
      const double a = std::abs(r(i));
      (*w)(i) = a <= huber ? 1.0 : huber / a;
      c += a <= huber ? a * a : 2.0 * huber * a - huber * huber;
    }
    return c;
  };
  Eigen::Matrix3d R_cur = *R;
  Eigen::Vector3d t_cur = t->normalized();
  Eigen::VectorXd r, w;
  sampson_residuals(R_cur, t_cur, h1, h2, scale, &r);
  double c_cur = cost(r, &w);
  double lambda = 1e-3;
  const auto apply = [](const Eigen::Matrix3d& R0, const Eigen::Vector3d& t0,
                        const Eigen::Matrix<double, 3, 2>& B, const Eigen::Matrix<double, 5, 1>& d,
                        Eigen::Matrix3d* R1, Eigen::Vector3d* t1) {
    *R1 = R0 * SO3::exp(d.head<3>()).matrix();
    *t1 = (t0 + B * d.tail<2>()).normalized();
  };
  for (int it = 0; it < 20; ++it) {
    // Tangent basis of the unit sphere at t.
    Eigen::Matrix<double, 3, 2> B;
    const Eigen::Vector3d a =
        std::abs(t_cur.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
    B.col(0) = t_cur.cross(a).normalized();
    B.col(1) = t_cur.cross(B.col(0));
    Eigen::MatrixXd J(r.size(), 5);
    for (int k = 0; k < 5; ++k) {
      Eigen::Matrix<double, 5, 1> d = Eigen::Matrix<double, 5, 1>::Zero();
      const double h = 1e-6;
      Eigen::Matrix3d Rp, Rm;
      Eigen::Vector3d tp, tm;
      d(k) = h;
      apply(R_cur, t_cur, B, d, &Rp, &tp);
      d(k) = -h;
      apply(R_cur, t_cur, B, d, &Rm, &tm);
      Eigen::VectorXd rp, rm;
      sampson_residuals(Rp, tp, h1, h2, scale, &rp);
      sampson_residuals(Rm, tm, h1, h2, scale, &rm);
      J.col(k) = (rp - rm) / (2.0 * h);
    }
    const Eigen::Matrix<double, 5, 5> JtJ = J.transpose() * w.asDiagonal() * J;
    const Eigen::Matrix<double, 5, 1> Jtr = J.transpose() * w.asDiagonal() * r;
    bool improved = false;
    for (int tries = 0; tries < 10 && !improved; ++tries) {
      Eigen::Matrix<double, 5, 5> A = JtJ;
      A.diagonal() += lambda * JtJ.diagonal().cwiseMax(1e-12);
      const Eigen::Matrix<double, 5, 1> d = -A.ldlt().solve(Jtr);
      if (!d.allFinite()) break;
      Eigen::Matrix3d R_new;
      Eigen::Vector3d t_new;
      apply(R_cur, t_cur, B, d, &R_new, &t_new);
      Eigen::VectorXd r_new, w_new;
      sampson_residuals(R_new, t_new, h1, h2, scale, &r_new);
      const double c_new = cost(r_new, &w_new);
      if (c_new < c_cur) {
        const double gain = c_cur - c_new;
        R_cur = R_new;
        t_cur = t_new;
        r = r_new;
        w = w_new;
        lambda = std::max(lambda / 10.0, 1e-9);
        improved = true;
        if (gain < 1e-10 * c_cur) it = 1000;  // converged
        c_cur = c_new;
      } else {
        lambda *= 10.0;
      }
    }
    if (!improved) break;
  }
  // Re-orthonormalise (products of exponentials drift by rounding only).
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(R_cur, Eigen::ComputeFullU | Eigen::ComputeFullV);
  *R = svd.matrixU() * svd.matrixV().transpose();
  *t = t_cur;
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
    std::thread worker(
        [&] { fit_f = find_fundamental(uv_ref, uv_cur, inv_sigma2, sets, refits); });
    fit_h = find_homography(uv_ref, uv_cur, inv_sigma2, sets, refits);
    worker.join();
  } else {
    fit_h = find_homography(uv_ref, uv_cur, inv_sigma2, sets, refits);
    fit_f = find_fundamental(uv_ref, uv_cur, inv_sigma2, sets, refits);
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

  std::vector<HypothesisCheck> checks;
  checks.reserve(hypotheses.size());
  int best = 0;
  for (std::size_t k = 0; k < hypotheses.size(); ++k) {
    checks.push_back(check_motion(camera_, hypotheses[k].R, hypotheses[k].t, uv_ref, uv_cur,
                                  sigma2, result.inliers));
    if (checks[k].n_good > checks[best].n_good) best = static_cast<int>(k);
  }
  int second = 0;
  int n_similar = 0;
  for (std::size_t k = 0; k < checks.size(); ++k) {
    if (static_cast<int>(k) != best) second = std::max(second, checks[k].n_good);
    if (checks[k].n_good > params_.similar_ratio_f * checks[best].n_good) ++n_similar;
  }
  const HypothesisCheck& winner = checks[best];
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
  HypothesisCheck final_check = winner;
  if (params_.refine) {
    Eigen::Matrix3d R_ref = R_best;
    Eigen::Vector3d t_ref = t_best;
    refine_motion(camera_, uv_ref, uv_cur, sigma2, winner.good, &R_ref, &t_ref);
    HypothesisCheck refined =
        check_motion(camera_, R_ref, t_ref, uv_ref, uv_cur, sigma2, result.inliers);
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

namespace two_view {

Eigen::Matrix3d hartley_normalisation(const std::vector<Eigen::Vector2d>& points,
                                      std::vector<Eigen::Vector2d>* normalised) {
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const auto& p : points) mean += p;
  if (!points.empty()) mean /= static_cast<double>(points.size());
  double mean_dist = 0.0;
  for (const auto& p : points) mean_dist += (p - mean).norm();
  if (!points.empty()) mean_dist /= static_cast<double>(points.size());
  const double s = mean_dist > 0.0 ? std::sqrt(2.0) / mean_dist : 1.0;
  Eigen::Matrix3d T;
  T << s, 0.0, -s * mean.x(), 0.0, s, -s * mean.y(), 0.0, 0.0, 1.0;
  if (normalised != nullptr) {
    normalised->resize(points.size());
    for (std::size_t i = 0; i < points.size(); ++i) (*normalised)[i] = s * (points[i] - mean);
  }
  return T;
}

Eigen::Matrix3d homography_dlt(const std::vector<Eigen::Vector2d>& x1,
                               const std::vector<Eigen::Vector2d>& x2) {
  const int n = static_cast<int>(x1.size());
  Eigen::MatrixXd A(2 * n, 9);
  for (int i = 0; i < n; ++i) {
    const double u1 = x1[i].x(), v1 = x1[i].y(), u2 = x2[i].x(), v2 = x2[i].y();
    A.row(2 * i) << 0.0, 0.0, 0.0, -u1, -v1, -1.0, v2 * u1, v2 * v1, v2;
    A.row(2 * i + 1) << u1, v1, 1.0, 0.0, 0.0, 0.0, -u2 * u1, -u2 * v1, -u2;
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeFullV);
  const Eigen::VectorXd h = svd.matrixV().col(8);
  Eigen::Matrix3d H;
  H << h(0), h(1), h(2), h(3), h(4), h(5), h(6), h(7), h(8);
  return H;
}

Eigen::Matrix3d fundamental_dlt(const std::vector<Eigen::Vector2d>& x1,
                                const std::vector<Eigen::Vector2d>& x2) {
  const int n = static_cast<int>(x1.size());
  Eigen::MatrixXd A(n, 9);
  for (int i = 0; i < n; ++i) {
    const double u1 = x1[i].x(), v1 = x1[i].y(), u2 = x2[i].x(), v2 = x2[i].y();
    A.row(i) << u2 * u1, u2 * v1, u2, v2 * u1, v2 * v1, v2, u1, v1, 1.0;
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeFullV);
  const Eigen::VectorXd f = svd.matrixV().col(8);
  Eigen::Matrix3d F;
  F << f(0), f(1), f(2), f(3), f(4), f(5), f(6), f(7), f(8);
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd_f(F, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Vector3d d = svd_f.singularValues();
  d(2) = 0.0;
  return svd_f.matrixU() * d.asDiagonal() * svd_f.matrixV().transpose();
}

double homography_score(const Eigen::Matrix3d& H21, const std::vector<Eigen::Vector2d>& x1,
                        const std::vector<Eigen::Vector2d>& x2,
                        const std::vector<double>& inv_sigma2,
                        std::vector<std::uint8_t>* inliers) {
  const Eigen::Matrix3d H12 = H21.inverse();
  const std::size_t n = x1.size();
  if (inliers != nullptr) inliers->assign(n, 0);
  double score = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    bool in = true;
    // Current point into the reference image.
    const Eigen::Vector3d p1 = H12 * x2[i].homogeneous();
    const double chi1 = (p1.hnormalized() - x1[i]).squaredNorm() * inv_sigma2[i];
    if (!(chi1 <= kChi2TwoDof)) {
      in = false;
    } else {
      score += kChi2TwoDof - chi1;
    }
    // Reference point into the current image.
    const Eigen::Vector3d p2 = H21 * x1[i].homogeneous();
    const double chi2 = (p2.hnormalized() - x2[i]).squaredNorm() * inv_sigma2[i];
    if (!(chi2 <= kChi2TwoDof)) {
      in = false;
    } else {
      score += kChi2TwoDof - chi2;
    }
    if (inliers != nullptr) (*inliers)[i] = in ? 1 : 0;
  }
  return score;
}

double fundamental_score(const Eigen::Matrix3d& F21, const std::vector<Eigen::Vector2d>& x1,
                         const std::vector<Eigen::Vector2d>& x2,
                         const std::vector<double>& inv_sigma2,
                         std::vector<std::uint8_t>* inliers) {
  const std::size_t n = x1.size();
  if (inliers != nullptr) inliers->assign(n, 0);
  // Inliers by the 1-DoF bound, scored on the homography's 2-DoF scale so that S_H and S_F
  // compare (ORB-SLAM).
  double score = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    bool in = true;
    const Eigen::Vector3d h1 = x1[i].homogeneous(), h2 = x2[i].homogeneous();
    // Epipolar line of x1 in image 2, distance of x2 to it.
    const Eigen::Vector3d l2 = F21 * h1;
    const double num2 = l2.dot(h2);
    const double chi2 = num2 * num2 / l2.head<2>().squaredNorm() * inv_sigma2[i];
    if (!(chi2 <= kChi2OneDof)) {
      in = false;
    } else {
      score += kChi2TwoDof - chi2;
    }
    // Epipolar line of x2 in image 1.
    const Eigen::Vector3d l1 = F21.transpose() * h2;
    const double num1 = l1.dot(h1);
    const double chi1 = num1 * num1 / l1.head<2>().squaredNorm() * inv_sigma2[i];
    if (!(chi1 <= kChi2OneDof)) {
      in = false;
    } else {
      score += kChi2TwoDof - chi1;
    }
    if (inliers != nullptr) (*inliers)[i] = in ? 1 : 0;
  }
  return score;
}

bool decompose_homography(const Eigen::Matrix3d& A, std::vector<MotionHypothesis>* hypotheses) {
  hypotheses->clear();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(A, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d U = svd.matrixU();
  const Eigen::Matrix3d V = svd.matrixV();
  const double s = U.determinant() * V.determinant();
  const double d1 = svd.singularValues()(0);
  const double d2 = svd.singularValues()(1);
  const double d3 = svd.singularValues()(2);
  if (!(d3 > 0.0) || d1 / d2 < 1.00001 || d2 / d3 < 1.00001) return false;

  // Faugeras & Lustman: in the SVD frame the normal is (x1, 0, x3) with these magnitudes.
  const double a1 = std::sqrt((d1 * d1 - d2 * d2) / (d1 * d1 - d3 * d3));
  const double a3 = std::sqrt((d2 * d2 - d3 * d3) / (d1 * d1 - d3 * d3));
  const double x1[4] = {a1, a1, -a1, -a1};
  const double x3[4] = {a3, -a3, a3, -a3};
  const auto add = [&](const Eigen::Matrix3d& Rp, const Eigen::Vector3d& tp,
                       const Eigen::Vector3d& np) {
    MotionHypothesis h;
    h.R = s * U * Rp * V.transpose();
    h.t = (U * tp).normalized();
    h.n = V * np;
    if (h.n.z() < 0.0) h.n = -h.n;
    hypotheses->push_back(h);
  };

  // d' = +d2: a rotation about the second axis by theta.
  const double sin_theta_abs =
      std::sqrt((d1 * d1 - d2 * d2) * (d2 * d2 - d3 * d3)) / ((d1 + d3) * d2);
  const double cos_theta = (d2 * d2 + d1 * d3) / ((d1 + d3) * d2);
  const double sin_theta[4] = {sin_theta_abs, -sin_theta_abs, -sin_theta_abs, sin_theta_abs};
  for (int i = 0; i < 4; ++i) {
    Eigen::Matrix3d Rp = Eigen::Matrix3d::Identity();
    Rp(0, 0) = cos_theta;
    Rp(0, 2) = -sin_theta[i];
    Rp(2, 0) = sin_theta[i];
    Rp(2, 2) = cos_theta;
    add(Rp, Eigen::Vector3d(x1[i], 0.0, -x3[i]) * (d1 - d3), Eigen::Vector3d(x1[i], 0.0, x3[i]));
  }

  // d' = -d2: a reflection-rotation.
  const double sin_phi_abs =
      std::sqrt((d1 * d1 - d2 * d2) * (d2 * d2 - d3 * d3)) / ((d1 - d3) * d2);
  const double cos_phi = (d1 * d3 - d2 * d2) / ((d1 - d3) * d2);
  const double sin_phi[4] = {sin_phi_abs, -sin_phi_abs, -sin_phi_abs, sin_phi_abs};
  for (int i = 0; i < 4; ++i) {
    Eigen::Matrix3d Rp = Eigen::Matrix3d::Zero();
    Rp(0, 0) = cos_phi;
    Rp(0, 2) = sin_phi[i];
    Rp(1, 1) = -1.0;
    Rp(2, 0) = sin_phi[i];
    Rp(2, 2) = -cos_phi;
    add(Rp, Eigen::Vector3d(x1[i], 0.0, x3[i]) * (d1 + d3), Eigen::Vector3d(x1[i], 0.0, x3[i]));
  }
  return true;
}

std::array<MotionHypothesis, 4> decompose_essential(const Eigen::Matrix3d& E) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(E, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d U = svd.matrixU();
  const Eigen::Matrix3d V = svd.matrixV();
  Eigen::Matrix3d W;
  W << 0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0;
  Eigen::Matrix3d R1 = U * W * V.transpose();
  if (R1.determinant() < 0.0) R1 = -R1;
  Eigen::Matrix3d R2 = U * W.transpose() * V.transpose();
  if (R2.determinant() < 0.0) R2 = -R2;
  const Eigen::Vector3d t = U.col(2).normalized();
  std::array<MotionHypothesis, 4> out;
  out[0].R = R1;
  out[0].t = t;
  out[1].R = R1;
  out[1].t = -t;
  out[2].R = R2;
  out[2].t = t;
  out[3].R = R2;
  out[3].t = -t;
  return out;
}

}  // namespace two_view
}  // namespace motslam
