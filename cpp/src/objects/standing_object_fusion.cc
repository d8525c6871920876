#include "motslam/objects/standing_object_fusion.h"

#include <algorithm>
#include <cmath>
#include <iterator>

#include <Eigen/Cholesky>
#include <Eigen/LU>

#include "motslam/geometry/least_squares_slope.h"

namespace motslam {

DetectionCentreSigmas detection_centre_sigmas(double range, double depth_sigma,
                                              double lateral_ratio, double min_sigma) {
  return {std::max(depth_sigma * range, min_sigma),
          std::max(depth_sigma * lateral_ratio * range, min_sigma)};
}

Eigen::Matrix3d StandingObjectFusion::covariance(const Sample& s,
                                                 const Eigen::Vector3d& camera_w) const {
  const Eigen::Vector3d ray = s.centre - s.camera;
  const double range = ray.norm();
  const DetectionCentreSigmas sd = detection_centre_sigmas(
      range, options_.depth_sigma, options_.lateral_ratio, options_.min_sigma);
  const double s_drift = options_.drift_ratio * (s.camera - camera_w).norm();
  Eigen::Matrix3d uu = Eigen::Matrix3d::Zero();
  if (range > 0.0) uu = (ray / range) * (ray / range).transpose();
  return sd.along * sd.along * uu + sd.across * sd.across * (Eigen::Matrix3d::Identity() - uu) +
         s_drift * s_drift * Eigen::Matrix3d::Identity();
}

std::pair<Eigen::Vector3d, Eigen::Matrix3d> StandingObjectFusion::fuse(
    const std::deque<Sample>& samples, const Eigen::Vector3d& camera_w) const {
  Eigen::Matrix3d info = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (const Sample& s : samples) {
    // Every covariance is at least min_sigma^2 I, so its inverse exists.
    const Eigen::Matrix3d W = covariance(s, camera_w).inverse();
    info += W;
    b += W * s.centre;
  }
  return {info.ldlt().solve(b), info};
}

void StandingObjectFusion::add(int track_id, double t, const Eigen::Vector3d& centre_w,
                               const Eigen::Vector3d& camera_w) {
  if (!std::isfinite(t) || !centre_w.allFinite() || !camera_w.allFinite()) return;
  std::deque<Sample>& h = history_[track_id];
  if (!h.empty() && t <= h.back().t) return;
  const Sample sample{t, centre_w, camera_w};
  if (h.size() >= 2) {
    // The innovation of the new centre against the earlier ones' fusion, both seen from here.
    const auto [mean, info] = fuse(h, camera_w);
    const Eigen::Matrix3d S = info.inverse() + covariance(sample, camera_w);
    const Eigen::Vector3d e = centre_w - mean;
    if (e.dot(S.ldlt().solve(e)) > options_.gate) h.clear();
  }
  h.push_back(sample);
  while (static_cast<int>(h.size()) > std::max(1, options_.max_samples)) h.pop_front();
}

std::optional<double> StandingObjectFusion::speed(int track_id) const {
  const auto it = history_.find(track_id);
  if (it == history_.end()) return std::nullopt;
  const auto v = least_squares_slope(
      it->second, [](const Sample& s) { return s.t; }, [](const Sample& s) { return s.centre; });
  if (!v) return std::nullopt;
  return v->norm();
}

std::optional<Eigen::Vector3d> StandingObjectFusion::fused_centre(
    int track_id, const Eigen::Vector3d& camera_w) const {
  if (!(options_.max_speed > 0.0)) return std::nullopt;
  const auto it = history_.find(track_id);
  if (it == history_.end()) return std::nullopt;
  const std::deque<Sample>& h = it->second;
  if (static_cast<int>(h.size()) < std::max(2, options_.min_samples) ||
      h.back().t - h.front().t < options_.min_span) {
    return std::nullopt;
  }
  const std::optional<double> v = speed(track_id);
  if (!v || *v >= options_.max_speed) return std::nullopt;
  return fuse(h, camera_w).first;
}

void StandingObjectFusion::retain(const std::set<int>& live) {
  for (auto it = history_.begin(); it != history_.end();) {
    it = live.count(it->first) ? std::next(it) : history_.erase(it);
  }
}

}  // namespace motslam
