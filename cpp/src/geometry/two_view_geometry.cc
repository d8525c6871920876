#include "motslam/geometry/two_view_geometry.h"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "motslam/geometry/chi_square.h"
#include "motslam/geometry/se3.h"
#include "motslam/geometry/so3.h"
#include "motslam/geometry/triangulation.h"

namespace motslam {
namespace two_view {
namespace {

constexpr double kCheckParallaxCosine = 0.99998;  // ORB-SLAM's CheckRT bound
constexpr int kRobustParallaxIndex = 50;
constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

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

// One transfer error of a match: within `bound` it adds (kChi2TwoDof - chi2) to *score (ORB-SLAM
// scores H and F alike on the 2-DoF scale, so S_H and S_F compare); returns whether it was.
bool score_error(double chi2, double bound, double* score) {
  if (!(chi2 <= bound)) return false;
  *score += kChi2TwoDof - chi2;
  return true;
}

}  // namespace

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

std::optional<Eigen::Matrix3d> homography_from_normalised(const std::vector<Eigen::Vector2d>& n1,
                                                          const std::vector<Eigen::Vector2d>& n2,
                                                          const Eigen::Matrix3d& T1,
                                                          const Eigen::Matrix3d& T2) {
  const Eigen::Matrix3d H = T2.inverse() * homography_dlt(n1, n2) * T1;
  if (!H.allFinite() || std::abs(H.determinant()) < 1e-300) return std::nullopt;
  return H;
}

std::optional<Eigen::Matrix3d> fundamental_from_normalised(const std::vector<Eigen::Vector2d>& n1,
                                                           const std::vector<Eigen::Vector2d>& n2,
                                                           const Eigen::Matrix3d& T1,
                                                           const Eigen::Matrix3d& T2) {
  const Eigen::Matrix3d F = T2.transpose() * fundamental_dlt(n1, n2) * T1;
  if (!F.allFinite()) return std::nullopt;
  return F;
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
    // Current point into the reference image, then reference point into the current image.
    const Eigen::Vector3d p1 = H12 * x2[i].homogeneous();
    const double chi1 = (p1.hnormalized() - x1[i]).squaredNorm() * inv_sigma2[i];
    const bool in1 = score_error(chi1, kChi2TwoDof, &score);
    const Eigen::Vector3d p2 = H21 * x1[i].homogeneous();
    const double chi2 = (p2.hnormalized() - x2[i]).squaredNorm() * inv_sigma2[i];
    const bool in2 = score_error(chi2, kChi2TwoDof, &score);
    if (inliers != nullptr) (*inliers)[i] = in1 && in2 ? 1 : 0;
  }
  return score;
}

double fundamental_score(const Eigen::Matrix3d& F21, const std::vector<Eigen::Vector2d>& x1,
                         const std::vector<Eigen::Vector2d>& x2,
                         const std::vector<double>& inv_sigma2,
                         std::vector<std::uint8_t>* inliers) {
  const std::size_t n = x1.size();
  if (inliers != nullptr) inliers->assign(n, 0);
  double score = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d h1 = x1[i].homogeneous(), h2 = x2[i].homogeneous();
    // Distance of x2 to the epipolar line of x1 in image 2, then of x1 to that of x2.
    const Eigen::Vector3d l2 = F21 * h1;
    const double num2 = l2.dot(h2);
    const double chi2 = num2 * num2 / l2.head<2>().squaredNorm() * inv_sigma2[i];
    const bool in2 = score_error(chi2, kChi2OneDof, &score);
    const Eigen::Vector3d l1 = F21.transpose() * h2;
    const double num1 = l1.dot(h1);
    const double chi1 = num1 * num1 / l1.head<2>().squaredNorm() * inv_sigma2[i];
    const bool in1 = score_error(chi1, kChi2OneDof, &score);
    if (inliers != nullptr) (*inliers)[i] = in1 && in2 ? 1 : 0;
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

}  // namespace two_view
}  // namespace motslam
