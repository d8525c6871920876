#pragma once

// SORT's constant-velocity Kalman filter on a 2D box (Bewley et al., ICIP 2016), with the
// matrices of the reference implementation (abewley/sort, sort.py, KalmanBoxTracker on
// filterpy's KalmanFilter):
//
//   state x = [u, v, s, r, du, dv, ds]   u, v box centre (px), s area (px^2), r = w / h;
//                                        r has no velocity (the aspect ratio is constant)
//   measurement z = [u, v, s, r]
//   F = I + (u, v, s rows get du, dv, ds)  H = [I_4 0]
//   R = diag(1, 1, 10, 10)
//   P0 = diag(10, 10, 10, 10, 1e4, 1e4, 1e4)   (velocities unobserved at birth)
//   Q = diag(1, 1, 1, 1, 1e-2, 1e-2, 1e-4)
//
// predict(): if s + ds <= 0 the area velocity is zeroed first, then x = F x, P = F P F^T + Q.
// update(z): the standard gain K = P H^T (H P H^T + R)^-1, x += K (z - H x), and the covariance
// in Joseph form P = (I - K H) P (I - K H)^T + K R K^T, as filterpy computes it.

#include <Eigen/Core>

namespace motslam {

class ArchiveReader;
class ArchiveWriter;

class BoxKalmanFilter {
 public:
  using State = Eigen::Matrix<double, 7, 1>;
  using Covariance = Eigen::Matrix<double, 7, 7>;
  using Measurement = Eigen::Vector4d;

  /// A filter born at `box` [x1, y1, x2, y2] (width and height > 0), zero velocity.
  explicit BoxKalmanFilter(const Eigen::Vector4d& box);

  /// One frame ahead (area velocity clamped as above).
  void predict();
  /// Fuses the measured box [x1, y1, x2, y2] (width and height > 0).
  void update(const Eigen::Vector4d& box);

  /// The state's box [x1, y1, x2, y2]: w = sqrt(s r), h = s / w. NaN when s r < 0.
  Eigen::Vector4d box() const { return state_to_box(x_); }
  const State& state() const { return x_; }
  const Covariance& covariance() const { return P_; }

  /// [x1, y1, x2, y2] -> [u, v, s, r].
  static Measurement box_to_measurement(const Eigen::Vector4d& box);
  /// The box [x1, y1, x2, y2] of a state (or of a measurement in its first four entries).
  static Eigen::Vector4d state_to_box(const Eigen::Ref<const Eigen::VectorXd>& x);

  static const Eigen::Matrix<double, 7, 7>& F();
  static const Eigen::Matrix4d& R();
  static const Covariance& Q();
  static const Covariance& P0();

  /// Archive (io/system_archive.h): the state and covariance.
  void save(ArchiveWriter& w) const;
  static BoxKalmanFilter load(ArchiveReader& r);

 private:
  State x_;
  Covariance P_;
};

}  // namespace motslam
