#include "motslam/io/archive.h"
#include "motslam/objects/box3d_kalman_filter.h"

namespace motslam {

void Box3dKalmanFilter::save(ArchiveWriter& w) const {
  w.matrix(x_);
  w.matrix(P_);
}

Box3dKalmanFilter Box3dKalmanFilter::load(ArchiveReader& r) {
  Box3dKalmanFilter filter(Measurement::Zero());
  filter.x_ = r.matrix<State>("3D track filter state");
  filter.P_ = r.matrix<Covariance>("3D track filter covariance");
  return filter;
}

}  // namespace motslam
