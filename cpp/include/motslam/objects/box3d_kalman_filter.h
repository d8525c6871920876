#pragma once

// AB3DMOT's constant-velocity Kalman filter on a 3D box (Weng et al., IROS 2020; AB3DMOT's
// model/kalman_filter.py on filterpy's KalmanFilter), in the world frame of the SLAM map:
//
//   state x = [x, y, z, yaw, l, w, h, vx, vy, vz]   centre (m), heading about the world's
//                                                   vertical (y) axis, size, centre velocity
//                                                   (m per frame)
//   measurement z = [x, y, z, yaw, l, w, h]
//   F = I + (x, y, z rows get vx, vy, vz)   H = [I_7 0]
//   R = I_7
//   P0 = 10 I with the velocity block 10^4 (AB3DMOT: P[7:, 7:] *= 1000, then P *= 10)
//   Q = I with the velocity block 0.01
//
// predict(): x = F x, P = F P F^T + Q, then the yaw wrapped to (-pi, pi].
// update(z): AB3DMOT's orientation correction first (the state's yaw is turned by pi when it
// and the measured yaw differ by more than 90 degrees, and by 2 pi when they lie on either side
// of the +-pi seam), then the gain K = P H^T (H P H^T + R)^-1, x += K (z - H x), the Joseph-form
// covariance P = (I - K H) P (I - K H)^T + K R K^T as filterpy computes it, and the yaw wrapped.
// update_velocity(v, variance): the same update on a measured centre velocity, H = [0 I_3],
// R = variance I_3 (World3dTracker's feedback from the object states; not in AB3DMOT).

#include <Eigen/Core>

namespace motslam {

class ArchiveReader;
class ArchiveWriter;

class Box3dKalmanFilter {
 public:
  using State = Eigen::Matrix<double, 10, 1>;
  using Covariance = Eigen::Matrix<double, 10, 10>;
  using Measurement = Eigen::Matrix<double, 7, 1>;

  /// A filter born at the measurement [x, y, z, yaw, l, w, h], zero velocity.
  explicit Box3dKalmanFilter(const Measurement& z);

  void predict();
  void update(const Measurement& z);
  /// Fuses a measured centre velocity v (m per frame) of the given variance (m^2 per frame^2).
  void update_velocity(const Eigen::Vector3d& v, double variance);

  /// The state's box [x, y, z, yaw, l, w, h].
  Measurement box() const { return x_.head<7>(); }
  const State& state() const { return x_; }
  const Covariance& covariance() const { return P_; }

  /// The yaw (of a state's or a measurement's entry 3) that AB3DMOT's correction gives before
  /// fusing a measured yaw: within 90 degrees of `measured`, the box's axis kept.
  static double corrected_yaw(double predicted, double measured);

  static const Covariance& F();
  static const Covariance& Q();
  static const Covariance& P0();
  static const Eigen::Matrix<double, 7, 7>& R();

  /// Archive (io/system_archive.h): the state and covariance.
  void save(ArchiveWriter& w) const;
  static Box3dKalmanFilter load(ArchiveReader& r);

 private:
  State x_;
  Covariance P_;
};

}  // namespace motslam
