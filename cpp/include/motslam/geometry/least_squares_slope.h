#pragma once
// The least-squares velocity of a time series of positions (the slope of a straight-line fit),
// shared by the classifiers that ask whether an object stands still (StaticObjectClassifier,
// StandingObjectFusion).
#include <optional>

#include <Eigen/Core>

namespace motslam {

/// The slope d p / d t of the straight line fitted by least squares to the samples' positions
/// against their times; none for fewer than two samples or no spread in time. `time(s)` and
/// `position(s)` read a sample (a double and an Eigen::Vector3d).
template <class Samples, class Time, class Position>
std::optional<Eigen::Vector3d> least_squares_slope(const Samples& samples, Time time,
                                                   Position position) {
  double n = 0.0, t_mean = 0.0;
  Eigen::Vector3d p_mean = Eigen::Vector3d::Zero();
  for (const auto& s : samples) {
    t_mean += time(s);
    p_mean += position(s);
    n += 1.0;
  }
  if (n < 2.0) return std::nullopt;
  t_mean /= n;
  p_mean /= n;
  double stt = 0.0;
  Eigen::Vector3d stp = Eigen::Vector3d::Zero();
  for (const auto& s : samples) {
    const double dt = time(s) - t_mean;
    stt += dt * dt;
    stp += dt * (position(s) - p_mean);
  }
  if (!(stt > 0.0)) return std::nullopt;
  return Eigen::Vector3d(stp / stt);
}

}  // namespace motslam
