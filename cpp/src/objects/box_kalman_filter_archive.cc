#include "motslam/io/archive.h"
#include "motslam/objects/box_kalman_filter.h"

namespace motslam {

void BoxKalmanFilter::save(ArchiveWriter& w) const {
  w.matrix(x_);
  w.matrix(P_);
}

BoxKalmanFilter BoxKalmanFilter::load(ArchiveReader& r) {
  BoxKalmanFilter filter(Eigen::Vector4d(0.0, 0.0, 1.0, 1.0));
  filter.x_ = r.matrix<State>("track filter state");
  filter.P_ = r.matrix<Covariance>("track filter covariance");
  return filter;
}

}  // namespace motslam
